"""Shared fixtures: every adapter the registry knows, and a toy scene for contract tests."""

from __future__ import annotations

import pytest

from adapters import ADAPTERS
from adapters.checks import BLOCK_HALF, GRASP_DOWN, block_scene, grasp_block  # noqa: F401


@pytest.fixture(params=ADAPTERS.names(), scope="module")
def adapter(request):
    sim = ADAPTERS.get(request.param)()
    yield sim
    sim.close()
