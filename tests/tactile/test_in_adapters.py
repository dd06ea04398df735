"""The tactile model wired into every adapter: readings on both pads, mirrored pads,
restore, and the same press-and-drag giving the same descriptors in every simulator
within the tolerances of harness/checks/tactile_checks.py."""

from __future__ import annotations

import numpy as np
import pytest

from harness.checks import tactile_checks as checks
from harness.checks.adapter_checks import grasp_block
from harness.checks.probe import press_and_drag
from harness.commandline.compose import UsageError, compose_command
from harness.kernel.catalog import SIMS
from harness.kernel.types import PADS
from harness.runtime.episode.simulator import make_sim
from harness.tactile.descriptors import M_NAMES, Z_NAMES

# m after restoring a mid-drag snapshot and replaying 4 steps, per adapter: PhysX's restore
# is not bit-exact (seen: 1.3e-3 mm, a hundredth of a pixel).
RESTORE_TOLERANCE_MM = {"pybullet": 1e-9, "maniskill": 5e-3, "robosuite": 1e-9}


def test_a_grasp_gives_images_markers_and_descriptors_on_both_pads(adapter):
    grasp_block(adapter)
    r = adapter.tactile_reading()
    cfg = adapter.sensor.cfg
    for pad in PADS:
        assert [p.body for p in r[pad].patches] == ["block"]
        assert r[pad].rgb.shape == (cfg.height, cfg.width, 3) and r[pad].rgb.dtype == np.uint8
        assert r[pad].markers.shape == (2, 63, 2)
        assert r[pad].press_depth.max() > 0.5  # ~20 N per pad: ~1.3 mm by the force law
        assert not np.array_equal(r[pad].rgb, r.reference_rgb)
    assert r.m.shape == (len(M_NAMES),) and r.z.shape == (len(Z_NAMES),)
    assert np.all(np.isfinite(r.m)) and np.all(np.isfinite(r.z))


def test_an_open_gripper_reads_the_reference(adapter):
    grasp_block(adapter, opening=0.039, steps=2)
    r = adapter.tactile_reading()
    for pad in PADS:
        assert not r[pad].patches
        np.testing.assert_array_equal(r[pad].rgb, r.reference_rgb)
    assert not r.m.any()


def test_the_symmetric_probe_gives_mirrored_pads(adapter):
    frames = press_and_drag(adapter, slip_steps=2)
    r = frames.press
    np.testing.assert_allclose(r["right"].press_depth, r["left"].press_depth[::-1], atol=0.05)
    n = len(M_NAMES) // 3
    for reading in (frames.press, frames.drag):
        assert np.abs(reading.m[2 * n:]).max() < checks.MIRROR_TOLERANCE_MM


def test_restore_reproduces_the_tactile_reading(adapter):
    press_and_drag(adapter, stick_steps=1, slip_steps=0)
    at_snapshot = adapter.tactile_reading().m
    snap = adapter.snapshot()
    rise = np.array([0.0, 0.0, 0.0004, 0.0, 0.0, 0.0, 0.01])
    first = []
    for _ in range(4):
        adapter.step(rise)
        first.append(adapter.tactile_reading().m)
    adapter.restore(snap)
    np.testing.assert_array_equal(adapter.tactile_reading().m, at_snapshot)
    err = 0.0
    for ref in first:
        adapter.step(rise)
        err = max(err, float(np.abs(adapter.tactile_reading().m - ref).max()))
    print(f"{adapter.name}: max m error after restore + 4 steps = {err:.2e}")
    assert err <= RESTORE_TOLERANCE_MM.get(adapter.name, 5e-3)
    adapter.release(snap)


def test_slip_shows_before_the_can_is_lost(adapter):
    lead = checks.slip_lead(adapter, seed=1_000_000)
    assert lead.drop_step is not None and lead.onset_step is not None
    assert lead.lead_steps >= 2


def test_the_same_press_and_drag_agrees_across_simulators():
    features = {}
    for name in SIMS.names():
        sim = make_sim(name)
        try:
            features[name] = checks.probe_features(press_and_drag(sim))
        finally:
            sim.close()
    spread = checks.cross_sim_spread(features)
    print(spread)
    for phase, names in checks.CROSS_SIM_TOLERANCE.items():
        for feature, tol in names.items():
            assert spread[phase][feature] <= tol + 1e-12, (phase, feature, spread[phase])


def test_texture_is_detectable_on_held_out_presses():
    sim = make_sim("pybullet")
    try:
        x, y = checks.texture_presses(sim, 40)
    finally:
        sim.close()
    assert checks.held_out_accuracy(x, y, n_train=24) >= 0.9


@pytest.mark.parametrize("bad,needle", [
    ("sims=[nope]", "unknown sim 'nope'; valid: maniskill, pybullet, robosuite"),
    ("presses=2", "presses must be an integer >= 4, got 2"),
    ("colour=red", "unknown tactile setting 'colour'; valid: "),
    ("presses=many", "presses"),
])
def test_the_tactile_command_refuses_bad_settings(bad, needle):
    from harness.commands.tactile import TactileReportConfig

    with pytest.raises(UsageError, match=needle.replace("[", r"\[")):
        TactileReportConfig(**compose_command(TactileReportConfig, [bad], "tactile")).validate()
