"""The residual option set R: the structured dictionary derived from the frozen reference's
action chunks on training seeds, and the matched random 7D control.

Structured (the paper's rule: coordinate-aligned directions from the predominant signed
motion components of the base's chunks): every action coordinate has two signed components,
its mean positive part and its mean negative part over all steps of the reference's chunks,
each relative to that coordinate's safety bound; the largest signed components are kept.
A coordinate the base moves both ways (the carry towards either pad of grasp_classify) may
keep both signs; one it moves one way only keeps that sign. The gripper command is
absolute, so its motion is the change of the command along the chunk: "-gripper" closes
(a tighter grip, which the scripts keep: they only ever tighten towards their own grip) and
"+gripper" opens (a looser grip while it lasts, or a release where the base lets go).
Magnitude: a global fraction of the safety bound, never tuned per task. Random: as many
entries, the same normalised norm, random 7D directions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.protocol import train_seed
from harness.runtime.episode.rollout import RolloutConfig
from methods.vitar.jobs import BaseChunksJob
from methods.vitar.settings import ViTaRConfig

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
    steps = np.concatenate(motions) / bounds
    # components in the order (+dx, -dx, +dy, -dy, ...): ties keep that order
    mass = np.stack([np.maximum(steps, 0.0).mean(axis=0),
                     np.maximum(-steps, 0.0).mean(axis=0)], axis=1).reshape(-1)
    order = np.argsort(-mass, kind="stable")[:size]
    deltas = np.zeros((len(order), 7))
    names = []
    for row, c in enumerate(order):
        j, sign = divmod(int(c), 2)[0], (1.0 if c % 2 == 0 else -1.0)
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


def at_scales(deltas: np.ndarray, names: list[str], scales: tuple[float, ...]
              ) -> tuple[np.ndarray, list[str]]:
    """Every direction at each scale, scale by scale; (1.0,) leaves the dictionary as is."""
    rows = np.concatenate([deltas * s for s in scales])
    return rows, [n if s == 1.0 else f"{n}x{s:g}" for s in scales for n in names]


def base_runs(task: str, ctx: TrainContext, episodes: int) -> list[dict[str, Any]]:
    """The base's chunks on training seeds 0 .. episodes - 1, through the context's
    workers, in seed order (results arrive in any order: sorted, the sums over them are
    bit-identical)."""
    jobs = [BaseChunksJob(task, train_seed(ctx.seed, i)) for i in range(episodes)]
    return sorted(ctx.run(jobs), key=lambda r: r["seed"])


def task_dictionary(cfg: ViTaRConfig, runs: list[dict[str, Any]], bounds: np.ndarray,
                    seed: int) -> tuple[np.ndarray, list[str]]:
    """R for one task as `cfg` asks: structured from the base's `runs` (base_runs), or the
    matched random set (which reads no run), at cfg.residual_scales. The one definition
    of the option set, shared by ViTaR and the baselines over its interface (methods/rl)."""
    size, fraction = cfg.branches.residuals_per_group, cfg.residual_fraction
    if cfg.option_set == "random":
        return at_scales(*random_dictionary(size, fraction, bounds, seed=seed),
                         cfg.residual_scales)
    motions = [chunk_motion(np.array(c), g) for run in runs for c, g in run["chunks"]]
    return at_scales(*structured_dictionary(motions, size, fraction, bounds),
                     cfg.residual_scales)
