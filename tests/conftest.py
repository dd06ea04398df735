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


# `make test` runs the tests on two xdist workers (--dist loadgroup): each test goes to
# whichever worker is free, except in these modules, whose module-scoped fixtures are costly
# (a method trained per name, a recorded run, a served base, Ray's local cluster): all of a
# module's tests go to one worker, so each fixture is built once. A new module with such a
# fixture belongs here.
ONE_WORKER_MODULES = ("test_method_contract", "test_demos", "test_faults", "test_remote_base",
                      "test_shards", "test_executors")


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the groups
def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        if module in ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group(module))
