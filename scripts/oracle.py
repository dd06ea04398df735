"""The branch oracle of ViTaR's dictionary and decision points, on training seeds only.

    python scripts/oracle.py [run overrides...]     e.g. tasks=[lift_can] sim=maniskill

Collects (or reuses from the run's dataset cache) exactly the branch groups `harness run
method=vitar` would train on, and prints, for the training and the held-out groups of each
task, the share of base failures some residual fixes, what the best choice per group would
reach, the breakage and the decision events, then the same per kind of decision event.
Nothing is trained and no evaluation seed is touched: this is the tool for judging a task's
reference, its dictionary and its decision points before tuning anything else.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

from harness.commandline.compose import compose
from harness.kernel.catalog import METHODS
from harness.pipeline.plan import plan_run
from harness.runtime.episode.method_api import TrainContext
from harness.runtime.episode.rollout import RolloutConfig
from harness.runtime.execution import executors
from methods.vitar import diagnostics
from methods.vitar.dictionary import safety_bounds
from methods.vitar.method import ViTaR


def training_context(overrides: list[str]) -> tuple[dict, list[str], ViTaR, TrainContext,
                                                    np.ndarray]:
    """What `harness run method=vitar <overrides>` trains with, without running it: the
    config, the tasks, the method, a training context on the run's dataset cache, and the
    safety bounds."""
    cfg = compose(["method=vitar", *overrides])
    plan = plan_run(cfg)
    method = METHODS.get("vitar")(**plan.worker.method_config)
    rollouts = replace(plan.worker, method=None, method_config={})
    out = Path(cfg["output_dir"])
    ctx = TrainContext(sim=plan.worker.sim, engine=plan.worker.engine,
                       control_hz=plan.worker.control_hz, rollout=plan.worker.rollout,
                       tasks=plan.tasks, seed=int(cfg["seed"]), work_dir=out / "oracle",
                       cache_dir=out / "datasets",
                       run=lambda jobs: executors.run(plan.executor, rollouts, jobs,
                                                      plan.workers),
                       base=plan.worker.base, realism=plan.worker.realism)
    return cfg, plan.tasks, method, ctx, safety_bounds(RolloutConfig(**ctx.rollout))


def main(overrides: list[str]) -> None:
    _, tasks, method, ctx, bounds = training_context(overrides)
    fmt = lambda v: "  -  " if v is None else f"{v:5.2f}"  # noqa: E731
    print(f"{'task':15s} {'part':8s} {'groups':>6s} {'base':>5s} {'oracle':>6s} "
          f"{'fails':>5s} {'fixable':>7s} {'breaks':>6s}  dictionary / events")
    for task in tasks:
        t0 = time.perf_counter()
        residuals, names = method._dictionary(task, ctx, bounds)
        parts = dict(zip(("train", "held_out"), method._groups(task, ctx, residuals, names)))
        for label, groups in parts.items():
            o = diagnostics.oracle(groups)
            events = dict(Counter(g.decision.event for g in groups))
            print(f"{task:15s} {label:8s} {len(groups):6d} {fmt(o['base_success'])} "
                  f"{fmt(o['oracle_success']):>6s} {int(o['base_failures']):5d} "
                  f"{fmt(o['fixable_share']):>7s} {fmt(o['breakage']):>6s}  "
                  f"{' '.join(names) if label == 'train' else events}")
        # the same, per kind of decision event, both parts pooled
        for kind, o in diagnostics.oracle_by_event(parts["train"] + parts["held_out"]).items():
            print(f"{'':15s} {kind:12s} fails {int(o['base_failures']):3d}  fixable "
                  f"{fmt(o['fixable_share'])}  breaks {fmt(o['breakage'])}")
        print(f"{'':15s} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
