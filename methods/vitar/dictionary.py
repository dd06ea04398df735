"""The residual option set R: the structured dictionary derived from the frozen reference's
action chunks on training seeds, and the matched random 7D control.

Structured: for every action coordinate, the reference's mean signed motion relative to
that coordinate's safety bound; the coordinates with the largest such share are kept, each
with its predominant sign. The gripper command is absolute, so its motion is the change of
the command along the chunk (closing is negative). Magnitude: a global fraction of the
safety bound, never tuned per task. Random: as many entries, the same normalised norm,
random 7D directions.
"""

from __future__ import annotations

import numpy as np

from harness.runtime.rollout import RolloutConfig

COORDINATES = ("dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper")


def safety_bounds(cfg: RolloutConfig | None = None) -> np.ndarray:
    cfg = cfg or RolloutConfig()
    return np.array([cfg.max_translation] * 3 + [cfg.max_rotation] * 3
                    + [cfg.max_gripper_change])


def chunk_motion(chunk: np.ndarray, gripper_now: float) -> np.ndarray:
    """(H, 7) per-step motion: the deltas as they are, the gripper as command changes."""
    motion = np.array(chunk, dtype=float)
    grip = np.concatenate([[gripper_now], motion[:, 6]])
    motion[:, 6] = np.diff(grip)
    return motion


def structured_dictionary(motions: list[np.ndarray], size: int, fraction: float,
                          bounds: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """(size, 7) residual deltas and their names, from the reference's per-step motions."""
    if not motions:
        raise ValueError("no reference chunks to derive the residual dictionary from")
    mean = np.concatenate(motions).mean(axis=0) / bounds
    order = np.argsort(-np.abs(mean), kind="stable")[:size]
    deltas = np.zeros((len(order), 7))
    names = []
    for row, j in enumerate(order):
        sign = 1.0 if mean[j] >= 0 else -1.0
        deltas[row, j] = sign * fraction * bounds[j]
        names.append(("+" if sign > 0 else "-") + COORDINATES[j])
    return deltas, names


def random_dictionary(size: int, fraction: float, bounds: np.ndarray,
                      seed: int = 0) -> tuple[np.ndarray, list[str]]:
    """The matched control: same count, same norm in bound units, random directions."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(size, 7))
    v *= fraction / np.linalg.norm(v, axis=1, keepdims=True)
    return v * bounds, [f"random{k}" for k in range(size)]
