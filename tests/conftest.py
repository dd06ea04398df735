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
                      "test_shards", "test_executors", "test_run_archive")

# The longest tests (1-4 minutes each on 2 cores) start first, so that the two workers
# finish together instead of one running a long test alone at the end.
LONGEST = ("test_vitar_collects_trains_evaluates_and_logs_and_a_rerun_is_identical",
           "test_a_run_outlives_its_tracking_server_and_sync_sends_the_rest_once",
           "test_compare_says_identical_for_a_rerun_and_regressed_for_a_degraded_base",
           "test_the_ui_filters_a_suite_compares_methods_per_task_and_shows_videos",
           "test_an_imitation_baseline_trains_on_logged_demonstrations_and_is_tracked",
           "test_nightly_accepts_then_catches_a_degraded_build",
           "test_a_cluster_run_with_a_node_removed_equals_the_single_machine_run",
           "test_a_smoke_suite_on_ray_equals_processes_episode_by_episode")


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the groups
def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: item.originalname not in LONGEST)  # stable: else as collected
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        if module in ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group(module))
