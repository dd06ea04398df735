"""Shared fixtures: every registered simulator (with its tactile pads), the way a run
builds it."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_limits

from harness.kernel.catalog import SIMS
from harness.runtime.episode.simulator import make_sim

# One BLAS thread, as in every worker (harness.runtime.execution.worker): the last bits of a linear
# solve depend on the thread count, and a marginal contact can turn on them, so a test that
# builds its own simulator must see the numbers a run's workers see.
threadpool_limits(1)


@pytest.fixture(params=SIMS.names(), scope="module")
def adapter(request):
    sim = make_sim(request.param)
    yield sim
    sim.close()
