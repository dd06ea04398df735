"""Realism profiles (harness/kernel/realism.py): the physical suite's 10 Hz control over
30 Hz sensing, latency from the hand-over, and seeded sensor noise, all in the simulator
contract's template (harness/kernel/sim.py) and the tactile model."""

import numpy as np
import pytest

from harness.checks.adapter_checks import BLOCK_HALF, GRASP_DOWN, block_scene
from harness.kernel.geometry import Pose
from harness.kernel.realism import RealismProfile
from harness.kernel.registry import UnknownName
from harness.kernel.types import GRIPPER_MAX
from harness.runtime.episode.protocol import load_realism, realism_names
from harness.runtime.episode.simulator import make_sim
from harness.tactile.sensor import reference_image


def make(**profile):
    return make_sim("pybullet", realism=RealismProfile(**profile))


def start(sim):
    sim.load_scene(block_scene())
    sim.reset_robot(Pose([0.5, 0.0, BLOCK_HALF + 0.15], GRASP_DOWN), GRIPPER_MAX)
    sim.begin_policy()
    return sim.state().robot.ee_pose.p.copy()


def rise(sim, steps=1):
    for _ in range(steps):
        sim.step([0, 0, 0.01, 0, 0, 0, GRIPPER_MAX])
    return sim.state().robot.ee_pose.p[2]


def test_an_action_is_spread_over_the_sensing_ticks_and_moves_as_much():
    fast = make(control_hz=10, sensing_hz=30)
    ideal = make_sim("pybullet")
    try:
        z0f, z0i = start(fast)[2], start(ideal)[2]
        assert fast.config.control_hz == 30 and fast.config.actuation.ticks_per_action == 3
        zf, zi = rise(fast, 5) - z0f, rise(ideal, 5) - z0i
        assert fast.tick_count == 15 and fast.step_count == 5 and ideal.tick_count == 5
        assert zf == pytest.approx(0.05, abs=0.006) and zi == pytest.approx(0.05, abs=0.006)
    finally:
        fast.close()
        ideal.close()


def test_latency_holds_the_first_tick_and_delivers_it_on_the_next_step():
    late, prompt = make(control_hz=10, sensing_hz=30, latency_s=0.034), make(
        control_hz=10, sensing_hz=30)
    try:
        assert late.config.actuation.latency_ticks == 1
        z0l, z0p = start(late)[2], start(prompt)[2]
        first_late, first_prompt = rise(late) - z0l, rise(prompt) - z0p
        assert first_late < 0.8 * first_prompt  # a third of the command is still queued
        for sim in (late, prompt):
            sim.step([0, 0, 0, 0, 0, 0, GRIPPER_MAX])
        # the queued third arrives with the next step: both end up as high
        assert late.state().robot.ee_pose.p[2] - z0l == pytest.approx(
            prompt.state().robot.ee_pose.p[2] - z0p, abs=0.002)
    finally:
        late.close()
        prompt.close()


def test_a_scripted_reset_runs_without_latency():
    sim = make(control_hz=10, sensing_hz=30, latency_s=0.034)
    try:
        sim.load_scene(block_scene())  # no begin_policy: the reset's own steps are prompt
        assert sim._pending == []
        sim.begin_policy()
        assert len(sim._pending) == 1
    finally:
        sim.close()


def test_perceived_pose_is_noisy_and_seeded_and_the_true_state_is_not():
    sim = make(ee_noise_m=0.001)
    try:
        start(sim)
        true = sim.state().robot.ee_pose.p
        a, b = sim.perceived_robot().ee_pose.p, sim.perceived_robot().ee_pose.p
        np.testing.assert_array_equal(a, b)
        assert 1e-5 < np.linalg.norm(a - true) < 0.01
        rise(sim)
        assert not np.allclose(sim.perceived_robot().ee_pose.p - sim.state().robot.ee_pose.p,
                               a - true)
    finally:
        sim.close()


def test_sensor_noise_shows_on_frames_without_contact_too():
    noisy, clean = make(tactile_image_noise=2.0, marker_noise_px=0.3), make()
    try:
        for sim in (noisy, clean):
            start(sim)
            rise(sim)
        rn, rc = noisy.tactile_reading()["left"], clean.tactile_reading()["left"]
        assert not rn.patches and not rc.patches
        np.testing.assert_array_equal(rc.rgb, reference_image(clean.sensor.cfg))
        assert np.abs(rn.rgb.astype(int) - rc.rgb.astype(int)).mean() > 0.5
        assert np.abs(rc.marker_motion_mm).max() == 0.0
        assert 0.0 < np.abs(rn.marker_motion_mm).max() < 0.5
    finally:
        noisy.close()
        clean.close()


def test_profiles_load_and_bad_values_name_themselves():
    assert {"nominal", "physical"} <= set(realism_names())
    physical = RealismProfile.from_dict(load_realism("physical"))
    assert (physical.control_hz, physical.sensing_hz) == (10, 30) and physical.latency_s > 0
    with pytest.raises(UnknownName, match="mars.*nominal, physical"):
        load_realism("mars")
    with pytest.raises(ValueError, match="whole multiple"):
        RealismProfile(control_hz=10, sensing_hz=25)
    with pytest.raises(ValueError, match="latency_s must be >= 0"):
        RealismProfile(latency_s=-1)
    with pytest.raises(ValueError, match="unknown keys \\['speed'\\]"):
        RealismProfile.from_dict({"speed": 3})


def test_a_noise_stream_draws_fresh_sensor_noise_and_stream_0_is_the_usual_one():
    sim = make(ee_noise_m=0.001, tactile_image_noise=2.0, marker_noise_px=0.3)
    try:
        start(sim)
        rise(sim, 2)

        def seen():
            reading = sim.tactile_reading()
            return (sim.perceived_robot().ee_pose.p.copy(), reading["left"].markers.copy(),
                    reading["left"].rgb.copy())

        snap = sim.snapshot()
        usual = seen()
        after = [rise(sim, 1), seen()]
        sim.restore(snap)
        with sim.noise(0):  # stream 0 is the usual streams, bit for bit
            assert all(np.array_equal(a, b) for a, b in zip(seen(), usual))
            same = [rise(sim, 1), seen()]
        assert same[0] == after[0] and all(np.array_equal(a, b)
                                           for a, b in zip(same[1], after[1]))
        sim.restore(snap)
        with sim.noise(2):
            # the restored frame keeps the noise it was read with; new frames draw fresh
            assert all(np.array_equal(a, b) for a, b in zip(seen()[1:], usual[1:]))
            rise(sim, 1)
            fresh = seen()
        assert all(not np.array_equal(a, b) for a, b in zip(fresh, after[1]))
        assert sim.noise_stream == () and sim.sensor.noise_stream == ()  # put back
        with pytest.raises(ValueError, match="noise stream must be an integer >= 0, got -1"):
            with sim.noise(-1):
                pass
    finally:
        sim.close()
