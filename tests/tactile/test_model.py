"""Physics of the tactile model on hand-made contact patches, one test per property the
model claims (docs/design.md, "The tactile model"; the adapters' wiring is in
test_in_adapters.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.checks.tactile_checks import held_out_accuracy
from harness.kernel.geometry import Pose
from harness.kernel.scene import Body, Cylinder, Scene, Shape, Sphere, TactileTexture
from harness.kernel.types import ContactPatch
from harness.tactile.descriptors import M_NAMES, Z_NAMES
from harness.tactile.gel import press_depth_mm
from harness.tactile.sensor import TactileSensor
from harness.tactile.settings import TactileConfig, marker_reference_mm

MU = 0.8
SCENE = Scene(bodies=(
    Body("ball", (Shape(Sphere(0.006)),), Pose(), mass=0.1, friction=MU),
    Body("can", (Shape(Cylinder(0.02, 0.1)),), Pose(), mass=0.1, friction=MU),
    Body("ridged", (Shape(Cylinder(0.02, 0.1)),), Pose(), mass=0.1, friction=MU,
         texture=TactileTexture("ridges", pitch_mm=2.0, amplitude_mm=0.3)),
))
M = {n: i for i, n in enumerate(M_NAMES)}


def ball_at(x: float = 0.0, y: float = 0.0) -> Pose:
    return Pose([x, y, 0.006])  # touching the gel plane at (x, y)


def can_across(x: float = 0.0) -> Pose:
    return Pose.from_euler([x, 0.0, 0.02], [np.pi / 2, 0.0, 0.0])  # axis along pad y


def patch(body: str, force: float, pose: Pose, motion=(0.0, 0.0), twist: float = 0.0
          ) -> ContactPatch:
    touch = np.array([pose.p[0], pose.p[1], 0.0])
    return ContactPatch(body, force, touch, np.asarray(motion, float), twist, touch[None], pose)


def sensor_after(steps: list[dict[str, list[ContactPatch]]],
                 cfg: TactileConfig | None = None) -> TactileSensor:
    s = TactileSensor(cfg)
    s.reset(SCENE)
    for k, patches in enumerate(steps):
        s.integrate(k + 1, {"left": [], "right": [], **patches})
    return s


def left(*patches: ContactPatch) -> dict[str, list[ContactPatch]]:
    return {"left": list(patches)}


def test_no_contact_gives_zero_depth_still_markers_and_the_reference_image():
    r = sensor_after([{}, {}]).reading()
    for pad in ("left", "right"):
        assert not r[pad].press_depth.any()
        np.testing.assert_array_equal(r[pad].markers[0], r[pad].markers[1])
        np.testing.assert_array_equal(r[pad].rgb, r.reference_rgb)
    assert r.m.shape == (len(M_NAMES),) and r.z.shape == (len(Z_NAMES),)
    assert not r.m.any() and not r.z.any()


def test_after_release_everything_returns_to_rest():
    r = sensor_after([left(patch("ball", 8.0, ball_at(), (3e-4, 0.0))), {}]).reading()
    assert not r["left"].press_depth.any() and not r["left"].marker_motion_mm.any()
    np.testing.assert_array_equal(r["left"].rgb, r.reference_rgb)


def test_depth_area_and_divergence_grow_with_normal_force():
    peaks, areas, divs = [], [], []
    for force in (0.5, 2.0, 6.0, 15.0):
        r = sensor_after([left(patch("ball", force, ball_at()))]).reading()
        d = r["left"].press_depth
        peaks.append(d.max())
        areas.append((d > 0.01).mean())
        divs.append(r.m[M["left/divergence"]])
    assert np.all(np.diff(peaks) > 0) and np.all(np.diff(areas) > 0)
    assert np.all(np.diff(divs) > 0) and divs[0] > 0
    # The force law gives ~0.1 mm at 0.5 N (the GelSight calibration point); the gel's blur
    # spreads a 6 mm ball's small footprint, so its imaged peak is a little lower.
    assert press_depth_mm(0.5) == pytest.approx(0.1, abs=0.02)
    assert press_depth_mm(6.0) == pytest.approx(0.6)
    assert 0.05 < peaks[0] < press_depth_mm(0.5)


def test_shear_moves_markers_along_the_motion_and_saturates_after_slip():
    cfg = TactileConfig()
    force, step = 10.0, 3e-4  # 0.3 mm per step; saturation at mu F / k_t = 1 mm
    s = TactileSensor(cfg)
    s.reset(SCENE)
    mags = []
    for k in range(10):
        s.integrate(k + 1, {"left": [patch("can", force, can_across(), (step, 0.0))],
                            "right": []})
        r = s.reading()
        motion = r["left"].marker_motion_mm - sensor_after(
            [left(patch("can", force, can_across()))]).reading()["left"].marker_motion_mm
        mean = motion.mean(axis=0)
        assert mean @ [1.0, 0.0] / np.linalg.norm(mean) > 0.9
        mags.append(r.m[M["left/mean_mag"]])
    limit = MU * force / cfg.shear_stiffness
    spring = s.reading()["left"].springs["can"]
    assert np.linalg.norm(spring.shift) == pytest.approx(limit)
    assert s.reading()["left"].slip_utilisation == pytest.approx(1.0)
    assert np.all(np.diff(mags[:3]) > 0)  # sticking: grows with the drag
    assert mags[-1] == pytest.approx(mags[-2], abs=1e-12)  # slipping: saturated
    # a lighter grip lowers the cap and pulls the shift in
    s.integrate(11, {"left": [patch("can", force / 2, can_across(), (0.0, 0.0))], "right": []})
    assert np.linalg.norm(s.reading()["left"].springs["can"].shift) == pytest.approx(limit / 2)


def test_a_centred_press_gives_a_radial_field_with_no_mean_and_no_curl():
    r = sensor_after([left(patch("ball", 8.0, ball_at()))]).reading()
    motion = r["left"].marker_motion_mm
    mag = np.linalg.norm(motion, axis=1)
    active = mag > 0.2 * mag.max()
    radial = marker_reference_mm(TactileConfig())[active]
    cos = np.einsum("ij,ij->i", motion[active], radial) / (
        mag[active] * np.linalg.norm(radial, axis=1))
    assert active.sum() >= 4 and cos.min() > 0.9
    assert np.linalg.norm(motion.mean(axis=0)) < 0.01 * mag.mean()
    assert abs(r.m[M["left/curl"]]) < 1e-6 * abs(r.m[M["left/divergence"]]) + 1e-9


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_twist_gives_curl_of_its_sign(sign):
    steps = [left(patch("ball", 8.0, ball_at(), twist=sign * 0.02)) for _ in range(3)]
    r = sensor_after(steps).reading()
    assert np.sign(r.m[M["left/curl"]]) == sign
    assert abs(r.m[M["left/curl"]]) > 10 * abs(r.m[M["left/mean_dx"]])


def test_a_symmetric_grasp_gives_mirrored_pads_and_no_bilateral_difference():
    # The right pad's y axis points the other way: the same object seen from it has y -> -y.
    pose_l = Pose.from_euler([0.002, 0.003, 0.02], [np.pi / 2, 0.0, 0.3])
    pose_r = Pose.from_euler([0.002, -0.003, 0.02], [-np.pi / 2, 0.0, -0.3])
    motion_l, motion_r = (2e-4, 1e-4), (2e-4, -1e-4)
    for body in ("can", "ridged"):
        steps = [{"left": [patch(body, 9.0, pose_l, motion_l, 0.01)],
                  "right": [patch(body, 9.0, pose_r, motion_r, -0.01)]} for _ in range(2)]
        r = sensor_after(steps).reading()
        np.testing.assert_allclose(r["right"].press_depth, r["left"].press_depth[::-1],
                                   atol=1e-9)
        n = len(M_NAMES) // 3
        np.testing.assert_allclose(r.m[2 * n:], 0.0, atol=1e-9)
        assert np.abs(r.z[2 * len(Z_NAMES) // 3:]).max() < 0.02  # antialiased marker dots


def test_a_ridged_and_a_smooth_can_are_told_apart_from_z_on_held_out_presses():
    """Same shape, same load range: only the texture differs. A logistic regression on the
    per-pad z (fitted on 60 presses) classifies 40 held-out ones."""
    rng = np.random.default_rng(0)
    feats, labels = [], []
    for i in range(100):
        body = ("can", "ridged")[i % 2]
        pose = Pose.from_euler([rng.uniform(-4e-3, 4e-3), rng.uniform(-3e-3, 3e-3), 0.02],
                               [np.pi / 2, 0.0, rng.uniform(-0.3, 0.3)])
        r = sensor_after([left(patch(body, rng.uniform(2.0, 15.0), pose))]).reading()
        feats.append(r.z[:len(Z_NAMES) // 3])
        labels.append(i % 2)
    accuracy = held_out_accuracy(np.array(feats), np.array(labels), n_train=60)
    assert accuracy >= 0.9


def test_readings_are_deterministic_and_noise_is_seeded_by_step():
    steps = [left(patch("ridged", 5.0, can_across(0.001), (1e-4, 0.0), 0.01))] * 3
    a, b = sensor_after(steps).reading(), sensor_after(steps).reading()
    np.testing.assert_array_equal(a["left"].rgb, b["left"].rgb)
    np.testing.assert_array_equal(a.m, b.m)
    np.testing.assert_array_equal(a.z, b.z)
    noisy = TactileConfig(noise_std=2.0)
    c, d = sensor_after(steps, noisy).reading(), sensor_after(steps, noisy).reading()
    np.testing.assert_array_equal(c["left"].rgb, d["left"].rgb)
    assert not np.array_equal(c["left"].rgb, a["left"].rgb)


def test_the_temporal_difference_sees_change_only():
    still = [left(patch("can", 6.0, can_across()))] * 3
    moving = still[:2] + [left(patch("can", 6.0, can_across(), (4e-4, 0.0)))]
    z = {n: i for i, n in enumerate(Z_NAMES)}
    assert sensor_after(still).reading().z[z["left/dt_r"]] == 0.0
    assert sensor_after(moving).reading().z[z["left/dt_r"]] > 0.0


@pytest.mark.parametrize("force", [0.0, 0.05, 0.3, 2.0, 8.0])
def test_markers_moved_is_m_active_above_zero_on_each_pad(force):
    """The branch rollouts' cheap "held" test reads the same markers as m's active."""
    touch = {"left": [patch("ball", force, ball_at(0.002))],
             "right": [patch("can", force, can_across(-0.003), motion=(2e-4, 0.0))]}
    r = sensor_after([touch, touch], TactileConfig(marker_noise_px=0.3)).reading()
    for pad in ("left", "right"):
        assert r[pad].markers_moved == (r.m[M[f"{pad}/active"]] > 0)
    assert not sensor_after([{}]).reading()["left"].markers_moved


def test_bad_settings_are_refused_with_the_value():
    with pytest.raises(ValueError, match="shear_stiffness.*-1"):
        TactileConfig(shear_stiffness=-1.0)
