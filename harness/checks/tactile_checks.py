"""Measurements that show the tactile signal is there, shared by the tests, the
`harness tactile` report and the benchmarks (one procedure each, so a reported figure is
the tested one)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from harness.checks.adapter_checks import BLOCK_HALF, GRASP_DOWN
from harness.checks.probe import ProbeFrames, press_and_drag, probe_scene
from harness.kernel.geometry import Pose
from harness.kernel.scene import TactileTexture
from harness.kernel.sim import SimAdapter
from harness.kernel.types import GRIPPER_MAX, PADS
from harness.tactile.descriptors import M_NAMES
from harness.tactile.sensor import TactileSensor
from harness.tasks import TASKS
from harness.tasks.lift_can import CAN_FRICTION, CAN_MASS

RIDGES = TactileTexture("ridges", pitch_mm=2.0, amplitude_mm=0.3)


def held_out_accuracy(features: np.ndarray, labels: np.ndarray, n_train: int,
                      steps: int = 2000) -> float:
    """A plain logistic regression (standardised features, L2, full-batch gradient
    descent: deterministic, no extra dependency) fitted on the first n_train rows and
    scored on the rest."""
    x_tr, y_tr = features[:n_train], labels[:n_train].astype(float)
    mu, sd = x_tr.mean(axis=0), x_tr.std(axis=0) + 1e-9
    xs = (features - mu) / sd
    w, b = np.zeros(xs.shape[1]), 0.0
    for _ in range(steps):
        p = 1.0 / (1.0 + np.exp(-(xs[:n_train] @ w + b)))
        g = p - y_tr
        w -= 0.1 * (xs[:n_train].T @ g / n_train + 1e-3 * w)
        b -= 0.1 * float(g.mean())
    predicted = (xs[n_train:] @ w + b) > 0
    return float(np.mean(predicted == labels[n_train:].astype(bool)))


def texture_presses(sim: SimAdapter, presses: int, seed: int = 0
                    ) -> tuple[np.ndarray, np.ndarray]:
    """z of both pads after closing on a fixed block, alternately smooth and ridged, with a
    random grip (10-30 N per pad), height (+-4 mm) and yaw (+-3 deg).
    Returns (features, labels), label 1 = ridged."""
    rng = np.random.default_rng(seed)
    feats, labels = [], []
    for i in range(presses):
        ridged = i % 2 == 1
        sim.load_scene(probe_scene(RIDGES if ridged else None))
        about_approach = Pose.from_euler([0, 0, 0], [0, 0, rng.uniform(-0.05, 0.05)])
        start = Pose([0.5, 0.0, BLOCK_HALF + rng.uniform(-0.004, 0.004)],
                     GRASP_DOWN) * about_approach
        sim.reset_robot(start, GRIPPER_MAX)
        opening = BLOCK_HALF - rng.uniform(10.0, 30.0) / sim.config.gripper.stiffness
        for k in range(5):
            sim.step([0, 0, 0, 0, 0, 0, max(opening, GRIPPER_MAX - 0.01 * (k + 1))])
        feats.append(sim.tactile_reading().z)
        labels.append(int(ridged))
    return np.array(feats), np.array(labels)


@dataclass(frozen=True)
class SlipLead:
    seed: int
    grip_n: float
    onset_step: int | None  # first step the shear magnitude passes SHEAR_ONSET_MM
    drop_step: int | None  # first step the can has slid 1 cm in the hand, or fell

    @property
    def lead_steps(self) -> int | None:
        if self.onset_step is None or self.drop_step is None:
            return None
        return self.drop_step - self.onset_step


SHEAR_ONSET_MM = 0.1  # coherent marker shift on either pad: about 2/3 of a pixel


def coherent_shift_mm(motion_mm: np.ndarray, active_mm: float) -> float:
    """|mean displacement| of the moving markers: a contact's shear moves them together,
    while its dilation pushes them apart and largely cancels in the mean."""
    active = np.linalg.norm(motion_mm, axis=1) > active_mm
    return float(np.linalg.norm(motion_mm[active].mean(axis=0))) if active.any() else 0.0
DROP_SLIP_M = 0.01


def slip_lead(sim: SimAdapter, seed: int, grip_fraction: float = 0.8,
              lift_step: float = 0.002, max_steps: int = 60) -> SlipLead:
    """lift_can with too little grip: after the task's own pre-phase, squeeze with
    grip_fraction of the force that holds the can (m g / (2 mu) per pad) and lift
    lift_step per control step. Reports the first step the shear magnitude (the coherent
    marker shift, either pad) passes SHEAR_ONSET_MM, and the step the can is lost (slid
    1 cm in the hand, or the task's early stop)."""

    task = TASKS.get("lift_can")()
    ep = task.reset(sim, seed)
    grip_n = grip_fraction * CAN_MASS * 9.81 / (2.0 * CAN_FRICTION)
    command = ep.params["diameter"] / 2.0 - grip_n / sim.config.gripper.stiffness
    active = sim.sensor.cfg.active_marker_mm
    onset = drop = None
    for k in range(1, max_steps + 1):
        sim.step([0, 0, lift_step, 0, 0, 0, command])
        reading = sim.tactile_reading()
        shear = max(coherent_shift_mm(reading[pad].marker_motion_mm, active) for pad in PADS)
        if onset is None and shear > SHEAR_ONSET_MM:
            onset = k
        if task.slip(sim, ep) > DROP_SLIP_M or task.early_stop(sim, ep):
            drop = k
            break
    return SlipLead(seed, grip_n, onset, drop)


def tactile_cost_ms(sim: SimAdapter, steps: int = 40) -> dict[str, float]:
    """ms per control step for both pads, at the default resolution, of: the stick-slip
    update alone, markers + m, and markers + images + m + z. The contact patches come from
    a real press-and-drag in `sim`; only the tactile work is timed."""
    frames = press_and_drag(sim, slip_steps=steps)
    inputs = [{pad: r[pad].patches for pad in PADS} for _, r in frames.sequence]
    scene = probe_scene()

    def ms_per_step(read) -> float:
        sensor = TactileSensor(sim.sensor.cfg)
        sensor.reset(scene)
        t0 = time.perf_counter()
        for k, patches in enumerate(inputs):
            sensor.integrate(k + 1, patches)
            read(sensor.reading())
        return (time.perf_counter() - t0) / len(inputs) * 1e3

    ms_per_step(lambda r: (r.m, r.z))  # untimed: loads the compiled loops (once a process)
    return {f"tactile_ms_per_step_{label}": ms_per_step(read)
            for label, read in (("update", lambda r: None), ("markers", lambda r: r.m),
                                ("images", lambda r: (r.m, r.z)))}
# Cross-simulator agreement of the press-and-drag probe (tactile/probe.py): per phase, the
# largest relative spread (max - min) / max |value| of an m feature across simulators.
# Loose where the engines really differ: while the gel sticks, the shear follows how far
# each engine's arm has actually moved under the friction load.
CROSS_SIM_TOLERANCE = {
    "press": {"left/divergence": 0.10, "left/max_mag": 0.20, "left/active": 0.0},
    "drag": {"left/mean_dx": 0.35, "left/divergence": 0.10},
    "slip": {"left/mean_dx": 0.10, "left/mean_mag": 0.10, "left/divergence": 0.10},
}
MIRROR_TOLERANCE_MM = 0.05  # |left - mirrored right| of every m feature, symmetric probe


def probe_features(frames: ProbeFrames) -> dict[str, dict[str, float]]:
    """The probe's m at the end of each phase, by feature name."""
    return {phase: dict(zip(M_NAMES, map(float, getattr(frames, phase).m)))
            for phase in CROSS_SIM_TOLERANCE}


def cross_sim_spread(features: dict[str, dict[str, dict[str, float]]]
                     ) -> dict[str, dict[str, float]]:
    """features[sim][phase][name] -> spread[phase][name] over the simulators."""
    out: dict[str, dict[str, float]] = {}
    for phase, names in CROSS_SIM_TOLERANCE.items():
        out[phase] = {}
        for name in names:
            values = np.array([features[sim][phase][name] for sim in features])
            scale = float(np.abs(values).max())
            out[phase][name] = float(values.max() - values.min()) / scale if scale else 0.0
    return out
