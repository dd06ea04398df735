"""Where touch is meant to decide a task, the signal is in the tactile reading: the texture
in grasp_classify, the shear before the bottle is lost in lift_bottle_physical, the edge
contact when a peg lands on the rim in insertion. (PyBullet; the cross-simulator
agreement of the model itself is tests/tactile/test_in_adapters.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from harness.bases.scripted import ScriptedReference
from harness.checks.tactile_checks import SHEAR_ONSET_MM, coherent_shift_mm, held_out_accuracy
from harness.kernel.types import PADS
from harness.runtime.episode.protocol import load_realism
from harness.runtime.episode.rollout import Progress as Counters
from harness.runtime.episode.rollout import RolloutConfig, execute, observe, start_episode
from harness.runtime.episode.simulator import make_sim
from harness.tasks import TASKS


@pytest.fixture(scope="module")
def sim():
    s = make_sim("pybullet")
    yield s
    s.close()


def shear(sim) -> float:
    r = sim.tactile_reading()
    active = sim.sensor.cfg.active_marker_mm
    return max(coherent_shift_mm(r[p].marker_motion_mm, active) for p in PADS)


def reference_trace(sim, task, seed, probe):
    """Run the frozen reference and call probe(sim, ep) after every action."""
    cfg, counters, out = RolloutConfig(), Counters(), []
    base = ScriptedReference()
    ep = start_episode(sim, task, base, seed, cfg)
    for _ in range(task.horizon):
        stop = execute(sim, task, ep, base.act(observe(sim, task, ep))[0], cfg, counters)
        out.append(probe(sim, ep))
        if stop:
            return out, stop
    return out, "horizon"


def test_grasp_classify_texture_is_in_z_and_nowhere_the_camera_sees(sim):
    task = TASKS.get("grasp_classify")()
    feats, labels = [], []
    for i in range(24):
        ep = task.reset(sim, 1_000_000 + i)
        feats.append(sim.tactile_reading().z)
        labels.append(ep.params["rough"])
    labels = np.array(labels)
    assert 0 < labels.sum() < len(labels)
    assert held_out_accuracy(np.array(feats), labels, n_train=12) >= 0.9
    # the scene a camera renders is the same for both classes (colour, size, friction)
    a = task.scene(dict(ep.params, rough=True)).bodies[-1]
    b = task.scene(dict(ep.params, rough=False)).bodies[-1]
    assert a.shapes[0].geometry == b.shapes[0].geometry and a.shapes[0].rgba == b.shapes[0].rgba
    assert a.friction == b.friction and a.mass == b.mass and a.texture != b.texture


def test_lift_bottle_shear_comes_before_the_bottle_is_lost():
    sim = make_sim("pybullet", realism=load_realism("physical"))
    task = TASKS.get("lift_bottle_physical")()
    leads = []
    try:
        for i in range(12):
            trace, stop = reference_trace(sim, task, 1_000_000 + i,
                                          lambda s, ep: (shear(s), task.slip(s, ep)))
            lost = next((k for k, (_, slip) in enumerate(trace) if slip > 0.01), None)
            if lost is None:
                continue
            onset = next(k for k, (sh, _) in enumerate(trace) if sh > SHEAR_ONSET_MM)
            leads.append(lost - onset)
    finally:
        sim.close()
    assert len(leads) >= 3, "the reference should lose some bottles on these seeds"
    assert min(leads) >= 1 and np.median(leads) >= 2, leads


def test_insertion_rim_contact_shows_as_shear_that_free_approach_does_not(sim):
    """The held tube's weight already shears the gels (~0.7 mm); landing on the rim adds to
    that, while moving through free space leaves it steady."""
    task = TASKS.get("insert_tube")()
    at_rim, free_spread = [], []
    for i in range(12):
        trace, stop = reference_trace(sim, task, 1_000_000 + i,
                                      lambda s, ep: (shear(s), task.in_hole(s, ep)[0]))
        free = [sh for sh, depth in trace if depth < -0.01]  # 1 cm or more above the hole
        free_spread.append(max(free) - min(free))
        if stop != "success":  # jammed: the tube sat on the rim
            at_rim.append(max(sh for sh, depth in trace if abs(depth) < 0.004) - np.median(free))
    assert len(at_rim) >= 3
    assert np.median(at_rim) > SHEAR_ONSET_MM > max(free_spread), (at_rim, free_spread)
