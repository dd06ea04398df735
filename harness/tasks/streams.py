"""Named random streams per (task, episode seed): the one seeding scheme of the domain layer
(the reset, each policy's own guesses, the perception model's errors)."""

from __future__ import annotations

import zlib

import numpy as np


def task_rng(task: str, seed: int, stream: str, *more: int) -> np.random.Generator:
    """Independent, named random streams per (task, seed): the reset and each policy's
    perception noise never share draws, so changing one cannot shift another. `more`
    (e.g. a step) splits a stream further, each part as independent."""
    return np.random.default_rng([zlib.crc32(task.encode()), zlib.crc32(stream.encode()),
                                  int(seed), *(int(m) for m in more)])
