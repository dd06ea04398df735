"""Shared fixtures: every registered simulator (with its tactile pads), the way a run
builds it."""

from __future__ import annotations

import pytest

from harness.kernel.catalog import SIMS
from harness.runtime.simulator import make_sim


@pytest.fixture(params=SIMS.names(), scope="module")
def adapter(request):
    sim = make_sim(request.param)
    yield sim
    sim.close()
