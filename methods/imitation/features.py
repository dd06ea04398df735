"""Model inputs from recorded observations: the same function for the demonstrations (whole
episodes) and for deployment (the episode so far), so training and deployment cannot
disagree on what an input means."""

from __future__ import annotations

import numpy as np

from harness.runtime.records.demos import IMAGE_KEYS, PROPRIO_KEYS
from methods.imitation.settings import ImitationConfig


def history(cfg: ImitationConfig) -> int:
    return int(getattr(cfg, "tactile_history", 1))


def tokens(obs: dict[str, np.ndarray], cfg: ImitationConfig) -> dict[str, np.ndarray]:
    """Per step t of a recording (arrays of T steps): one vector per token, and the images.
    The tactile token holds steps t-h+1..t of (m, z), the first step repeated before it."""
    out = {"proprio": np.concatenate([obs[k] for k in PROPRIO_KEYS], axis=1),
           "object": obs["object"]}
    if cfg.tactile:
        touch = np.concatenate([obs["tactile_m"], obs["tactile_z"]], axis=1)
        h = history(cfg)
        padded = np.concatenate([np.repeat(touch[:1], h - 1, axis=0), touch])
        out["tactile"] = np.concatenate([padded[k:k + len(touch)] for k in range(h)], axis=1)
    if cfg.images:
        cams = np.stack([obs[k] for k in IMAGE_KEYS.values()], axis=1)  # (T, 2, S, S, 3)
        out["images"] = np.ascontiguousarray(cams.transpose(0, 1, 4, 2, 3))
    return out


def action_chunks(actions: np.ndarray, chunk: int) -> tuple[np.ndarray, np.ndarray]:
    """For every step t, actions t..t+chunk-1 (padded with the last one) and a mask of the
    real ones: the chunk the policy learns to emit at t."""
    n = len(actions)
    idx = np.minimum(np.arange(n)[:, None] + np.arange(chunk)[None], n - 1)
    mask = (np.arange(n)[:, None] + np.arange(chunk)[None]) < n
    return actions[idx], mask.astype(np.float32)
