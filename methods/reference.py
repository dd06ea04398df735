"""`method=reference`: the frozen base alone. Its chunk is executed unmodified, so this is
the row every method is compared with (where the paper has its frozen OpenVLA-OFT)."""

from __future__ import annotations

import numpy as np

from harness.kernel.catalog import METHODS
from harness.kernel.types import Observation
from harness.runtime.episode.method_api import Method


class FrozenReference(Method):
    name = "reference"

    def act(self, obs: Observation, base_chunk: np.ndarray) -> np.ndarray:
        return base_chunk


METHODS.register("reference", "methods.reference:FrozenReference")
