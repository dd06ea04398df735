"""A chunk of delta_ee actions whose actions are computed as they are read.

A scripted policy's chunk is its rule rolled forward H times, and the rollout executes
only the first `open_loop_steps` of them (one, as the paper does). Most readers need no
more: the frozen reference passes the chunk through, ViTaR reads the whole chunk only at
its decision points, branch rollouts take the first action. An ActionChunk computes its
actions in order, on first read, and keeps them, so a reader of the first row pays one
rule, and every reader sees exactly the actions an eager chunk would hold.

It reads like the (H, 7) array it stands for: `len`, `shape`, row indexing and slicing
(computing only up to the rows asked for), `np.asarray` (all of them), and `chunk + delta`
(a lazy chunk of the sums). A chunk read after its policy has moved on to its next
decision would roll forward from the wrong state: it raises instead.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from harness.kernel.types import ACTION_DIM


class StaleChunk(RuntimeError):
    """A lazy chunk read after the policy that makes it has made its next chunk."""


class ActionChunk:
    """(size, 7) actions from `actions`, an iterator yielding them in order; `current`
    says whether the iterator may still be advanced (False once its policy has moved on)."""

    def __init__(self, actions: Iterator[np.ndarray], size: int,
                 current: Callable[[], bool] = lambda: True) -> None:
        self._actions, self._size, self._current = actions, size, current
        self._rows = np.zeros((size, ACTION_DIM))
        self._done = 0

    def _fill(self, upto: int) -> None:
        upto = min(upto, self._size)
        if self._done >= upto:
            return
        if not self._current():
            raise StaleChunk("a base chunk was read after its policy made its next chunk; "
                             "read what you need of it in the same decision")
        while self._done < upto:
            self._rows[self._done] = next(self._actions)
            self._done += 1

    # ------------------------------------------------------------------ the array's reads
    def __len__(self) -> int:
        return self._size

    @property
    def shape(self) -> tuple[int, int]:
        return (self._size, ACTION_DIM)

    ndim = 2

    def __getitem__(self, key: Any) -> np.ndarray:
        if isinstance(key, (int, np.integer)):
            index = int(key) + self._size if key < 0 else int(key)
            self._fill(index + 1)
        elif isinstance(key, slice) and (key.step is None or key.step > 0) \
                and key.stop is not None and key.stop >= 0 and (key.start or 0) >= 0:
            self._fill(key.stop)
        else:
            self._fill(self._size)
        return self._rows[key].copy()

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        self._fill(self._size)
        rows = self._rows.copy()
        return rows if dtype is None else rows.astype(dtype)

    def tolist(self) -> list[list[float]]:
        return np.asarray(self).tolist()

    def __add__(self, other: Any) -> "ActionChunk | np.ndarray":
        other = np.asarray(other, dtype=float)
        if other.shape == (ACTION_DIM,):  # the same change to every action: stays lazy
            return ActionChunk((self[k] + other for k in range(self._size)), self._size,
                               self._current)
        return np.asarray(self) + other

    __radd__ = __add__

    def __deepcopy__(self, memo: dict[int, Any]) -> np.ndarray:
        """A copy holds the actions themselves: a fork must not roll its original on."""
        return np.asarray(self)

    def __repr__(self) -> str:
        return f"ActionChunk({self._done} of {self._size} actions computed)"


def as_chunk(chunk: Any) -> ActionChunk | np.ndarray:
    """A base's or a method's chunk as the rollout reads it: a lazy chunk as it is, anything
    else (a remote base's rows, a learned policy's array) as a float array."""
    return chunk if isinstance(chunk, ActionChunk) else np.asarray(chunk, dtype=float)
