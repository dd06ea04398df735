"""`harness benchmark`: the whole comparison as one resumable command at one commit.

    harness benchmark table=univtac_pybullet                      # conf/benchmark.yaml's
    harness benchmark suite=univtac sims=[pybullet] methods=[vitar,act] seeds=[0,1,2]
    harness benchmark table=univtac_pybullet methods=[reference,vitar] publish=docs/results/x.md
    harness benchmark pages=[all]                                  # every other page

Every cell (an entry, in one simulator, under one training seed) is its own `harness run`
and MLflow run, tagged `benchmark=<name>`; all are evaluated on run seed 0's starts, so
the seeds of a method and the methods themselves are paired episode by episode. Started
again, a benchmark keeps what it finished, resumes what it had started and runs the rest
(harness.pipeline.benchmark): across sessions of a machine, if it must. It refuses to mix
commits (a benchmark started at another commit, or a dirty tree) unless allow_mixed=true.
At the end it writes its report (analysis.benchmark_report): per task the mean over seeds
and its spread, the interquartile mean over task x seed with stratified bootstrap
intervals, the probability that ViTaR beats each method, the paired test per task pooled
over seeds and the cost of training on one scale, published where the table says (the
whole table only: a part of it, such as a smoke with overrides=, is not). Exit status 1 if
a run failed.

`pages=[...]` makes the other pages of docs/results/ instead, each by the command that
measures it (conf/benchmark.yaml's `pages`), once the tables it reads have finished.

Runs are in portable mode by default (portable=true): numpy, torch, BLAS and numba are
pinned to the x86-64-v3 (AVX2) kernels in every run and worker, so that another x86-64
machine with AVX2 gives the same episodes (harness.runtime.records.numerics).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import UsageError, check_names
from harness.commandline.settings import PublishSettings, StoreSettings
from harness.kernel.catalog import SIMS
from harness.pipeline.benchmark import (
    BenchmarkState,
    Page,
    benchmark_plan,
    plan_cells,
    run_cells,
    run_pages,
)
from harness.runtime.records.numerics import PORTABLE_LEVELS, portable_environment
from harness.runtime.records.progress import say
from harness.runtime.records.tracking import Tracker, git_commit


@dataclass
class BenchmarkConfig(StoreSettings, PublishSettings):
    table: str | None = None  # a table of conf/benchmark.yaml (its suite, sims and seeds)
    name: str | None = None  # the benchmark's id (its folder and tag); null: table or suite
    suite: str = "univtac"  # without a table: this suite ...
    sims: list[str] = field(default_factory=lambda: ["pybullet"])  # ... in these simulators
    methods: list[str] | None = None  # entries of conf/benchmark.yaml; null: the table's
    seeds: list[int] | None = None  # training seeds of the learned entries; null: table's
    overrides: list[str] = field(default_factory=list)  # given to every run it starts
    portable: str = "x86-64-v3"  # the pinned kernels' level, or "off"
    allow_mixed: bool = False  # join runs of several commits (or a dirty tree)
    report: bool = True  # write the report when every run is done
    pages: list[str] | None = None  # pages of conf/benchmark.yaml to make ([all]: every one)

    def validate(self) -> None:
        super().validate()
        plan = benchmark_plan()
        if self.table is not None:
            self.check_choice("table", plan["tables"])
        check_names(SIMS, self.sims)
        entries = list(plan["entries"])
        bad = [m for m in (self.methods or []) if m not in entries]
        if bad:
            raise UsageError(f"unknown benchmark entr{'ies' if len(bad) > 1 else 'y'} {bad}; "
                             f"valid: {', '.join(entries)}")
        for s in self.seeds or []:
            if not isinstance(s, int) or isinstance(s, bool) or s < 0:
                raise UsageError(f"seeds must be non-negative integers, got {s!r}")
        self.check_choice("portable", ["off", *PORTABLE_LEVELS])
        if self.pages is not None:
            bad = [n for n in self.pages if n != "all" and n not in plan["pages"]]
            if bad:
                raise UsageError(f"unknown page{'s' if len(bad) > 1 else ''} {bad}; valid: "
                                 f"all, {', '.join(plan['pages'])}")
            if self.table is not None or self.methods is not None:
                raise UsageError("give pages=[...] or a table of runs (table=, methods=), "
                                 "not both: a page waits for its tables to finish")
        if self.name is not None and ("/" in self.name or "__" in self.name):
            raise UsageError(f"name {self.name!r} may not hold '/' or '__'")

    def layout(self) -> tuple[str, list[str], dict[str, int], str]:
        """(suite, simulators, entry: its number of training seeds, the entry the report
        compares every other with)."""
        plan = benchmark_plan()
        focus = "vitar"
        if self.table is not None:
            t = plan["tables"][self.table]
            suite, sims, seeds_of = t["suite"], t["sims"], dict(t["seeds"])
            focus = t.get("focus", focus)
        else:
            suite, sims = self.suite, self.sims
            seeds_of = {m: 1 for m in (self.methods or plan["entries"])}
        if self.methods is not None:
            missing = [m for m in self.methods if m not in seeds_of]
            if missing:
                raise UsageError(f"table {self.table!r} has no entr"
                                 f"{'ies' if len(missing) > 1 else 'y'} {missing}; its "
                                 f"entries: {', '.join(seeds_of)}")
            seeds_of = {m: seeds_of[m] for m in self.methods}
        return suite, sims, seeds_of, focus


def child_environment(level: str) -> dict[str, str]:
    """The runs' environment: this one, with the portable pins (or without any)."""
    env = dict(os.environ)
    if level != "off":
        env.update(portable_environment(level))
    return env


def _locked(folder: Path, name: str) -> Path:
    """The benchmark's lock file, taken (UsageError if a live process holds it)."""
    lock = folder / "lock"
    if lock.exists() and _alive(int(lock.read_text() or 0)):
        raise UsageError(f"benchmark {name!r} is running already (pid {lock.read_text()}); "
                         f"wait for it or stop it before starting it again")
    lock.write_text(str(os.getpid()))
    return lock


def _table_page(cfg: BenchmarkConfig, echo) -> str | None:
    """The table's page in docs/results/, for the table as it stands only: a part of it
    (some entries or seeds, other overrides, another name) would overwrite the table's
    page with something else."""
    if cfg.table is None:
        return None
    page = benchmark_plan()["tables"][cfg.table].get("publish")
    parts = [f"{k}={v}" for k, v in (("methods", cfg.methods), ("seeds", cfg.seeds),
                                     ("overrides", cfg.overrides or None),
                                     ("name", cfg.name if cfg.name != cfg.table else None))
             if v is not None]
    if page and parts:
        echo(f"not published to {page}: this is a part of table {cfg.table} "
             f"({', '.join(parts)}); publish=<path> publishes it elsewhere")
        return None
    return page


def make_pages(cfg: BenchmarkConfig, echo) -> int:
    specs = benchmark_plan()["pages"]
    wanted = list(specs) if "all" in (cfg.pages or []) else list(cfg.pages or [])
    name = cfg.name or "pages"
    out = Path(cfg.output_dir)
    folder = out / "benchmarks" / name
    state = BenchmarkState.open(folder, name, git_commit(), cfg.allow_mixed)
    lock = _locked(folder, name)
    try:
        outcomes = run_pages(state, [Page.of(n, specs[n]) for n in wanted], out,
                             child_environment(cfg.portable), echo)
    finally:
        lock.unlink(missing_ok=True)
    for o in outcomes:
        if o["status"] != "finished":
            echo(f"benchmark: page {o['page']} {o['status']}"
                 + (f": its log is {o['log']}" if o.get("log") else ""))
    return 1 if any(o["status"] == "failed" for o in outcomes) else 0


def run_benchmark(cfg: BenchmarkConfig, echo=say) -> int:
    from harness.pipeline.benchmark_report import write_benchmark_report

    if cfg.pages is not None:
        return make_pages(cfg, echo)
    suite, sims, seeds_of, focus = cfg.layout()
    name = cfg.name or cfg.table or suite
    out = Path(cfg.output_dir)
    folder = out / "benchmarks" / name
    cells = plan_cells(suite, sims, seeds_of, cfg.seeds, benchmark_plan()["entries"])
    state = BenchmarkState.open(folder, name, git_commit(), cfg.allow_mixed)
    lock = _locked(folder, name)
    try:
        echo(f"benchmark {name} at {state.commit}: {len(cells)} runs "
             f"({', '.join(sorted({c.entry for c in cells}))}; training seeds "
             f"{sorted({c.train_seed for c in cells})}; sims {', '.join(sims)})")
        common = [f"tracking.uri={cfg.tracking_uri}"] if cfg.tracking_uri else []
        outcomes = run_cells(state, cells, out, [*common, *cfg.overrides],
                             child_environment(cfg.portable), echo)
    finally:
        lock.unlink(missing_ok=True)
    failed = [o for o in outcomes if o["status"] != "finished"]
    if cfg.report and not failed:
        runs = [out / o["run"] for o in outcomes]
        page = write_benchmark_report(name, state.commit, runs, folder / "report.md",
                                      cfg.allow_mixed, focus)
        echo(page.read_text())
        publish_to = cfg.publish or _table_page(cfg, echo)
        if publish_to:
            published = write_benchmark_report(name, state.commit, runs, Path(publish_to),
                                               cfg.allow_mixed, focus)
            echo(f"published: {published}")
        tracker, rid = Tracker.report_run(cfg.tracking_uri, out, "benchmark",
                                          f"benchmark__{name}",
                                          {"benchmark": name, "commit": state.commit,
                                           "cells": len(cells)})
        tracker.client.set_tag(rid, "benchmark", name)
        tracker.log_path(rid, folder / "report.md", "benchmark")
        tracker.log_path(rid, folder / "report.json", "benchmark")
        tracker.client.set_terminated(rid, "FINISHED")
    for o in failed:
        echo(f"benchmark: {o['run']} {o['status']}: its log is {o.get('log')}")
    (folder / "outcomes.json").write_text(json.dumps(outcomes, indent=2, sort_keys=True))
    return 1 if failed else 0


def _alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


COMMAND = Command("the whole comparison at one commit: every run of a table, resumable,\n"
                  "and its report (table=univtac_pybullet | suite=... sims=[...]\n"
                  "methods=[...] seeds=[0,1,2]; publish=docs/results/... allow_mixed=true)",
                  run_benchmark, BenchmarkConfig)
