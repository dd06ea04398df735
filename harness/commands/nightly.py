"""`harness nightly`: every method in every simulator on every task of every suite, each
compared with its last accepted run; one report; exit 1 on a regression.

    harness nightly                                    # the whole gate (conf/nightly.yaml)
    harness nightly sims=[pybullet] entries=[reference,vitar] output_dir=/srv/nightly
    harness nightly suites=[physical] tasks=[wipe_board]   # part of it
    harness nightly accept=true                        # these runs become the baselines
    harness nightly overrides=[base.perception_noise=2]   # overrides for every run
    harness nightly churn=0.05 drop_task=0.20           # the gate's power settings

A cell is an entry (a method with its nightly-sized overrides) in one simulator on one
suite. The reference and the expert get the episodes that find the gate's stated drops with
its power (harness/pipeline/nightly_plan.py); the learned methods the episodes their budget
allows, and the report says which drop each cell could have found.

The first night of a cell has nothing to compare with: its run is accepted as the baseline
(verdict NEW). Later nights compare with `harness compare`'s rules
(analysis/paired_comparison.py: success and progress, paired by start). The accepted runs
are listed in <output_dir>/nightly/accepted.json; `accept=true` replaces them with
tonight's. Each night writes report.md and report.json under <output_dir>/nightly/<time>/
and logs them to MLflow (experiment `nightly_reports`; the runs themselves are in their
suite's experiment).

Exit status: 1 when a cell is REGRESSED or its run failed (ERROR); else 3 when a cell is
UNDERPOWERED (its episodes changed, and too few of them to rule out the margin's drop: not
a pass); else 0.

Cron (02:00 every night):
    0 2 * * * cd /srv/vitar-harness && harness nightly output_dir=/srv/nightly \
        >> /srv/nightly/log.txt 2>&1        (one line in the crontab)
A CI workflow doing the same: .ci/nightly.yml.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from harness.commandline.command import Command
from harness.commandline.compose import UsageError, check_names, compose
from harness.commandline.publish import publish
from harness.commandline.settings import PairedTestSettings, StoreSettings
from harness.kernel.catalog import SIMS
from harness.pipeline.lookup import compare_runs, load_run
from harness.pipeline.nightly_plan import (
    POWER,
    Cell,
    Gate,
    detectable,
    night_cells,
    nightly_plan,
    powered_episodes,
)
from harness.pipeline.nightly_report import report_markdown
from harness.pipeline.phases import Run
from harness.pipeline.plan import plan_run
from harness.runtime.episode.protocol import load_suite, suite_names
from harness.runtime.records.progress import say
from harness.runtime.records.tracking import Tracker

REPORT_EXPERIMENT = "nightly_reports"
EXIT_REGRESSED, EXIT_UNDERPOWERED = 1, 3


@dataclass
class NightlyConfig(StoreSettings, PairedTestSettings):
    sims: list[str] | None = None  # None: conf/nightly.yaml's
    suites: list[str] | None = None  # None: conf/nightly.yaml's
    tasks: list[str] | None = None  # None: every task of the suites
    entries: list[str] | None = None  # None: all of conf/nightly.yaml's
    accept: bool = False  # tonight's runs become the accepted baselines
    # given to every run (e.g. executor=serial, or base.perception_noise=2 to degrade)
    overrides: list[str] = field(default_factory=list)
    # the gate (None: conf/nightly.yaml's): the drops to find, with what power, at what churn
    drop_task: float | None = None
    drop_pooled: float | None = None
    power: float | None = None
    churn: float | None = None

    def gate(self, sim: str | None = None) -> Gate:
        """The gate in `sim` (None: the default's): conf/nightly.yaml's, then these."""
        given = {k: getattr(self, k) for k in ("drop_task", "drop_pooled", "power", "churn")
                 if getattr(self, k) is not None}
        return Gate.from_plan(nightly_plan(), given, sim)

    def validate(self) -> None:
        super().validate()
        plan = nightly_plan()
        check_names(SIMS, self.sims or plan["sims"])
        for (one, many), given, valid in ((("suite", "suites"), self.suites, suite_names()),
                                          (("entry", "entries"), self.entries,
                                           list(plan["entries"]))):
            bad = [x for x in (given or []) if x not in valid]
            if bad:
                raise UsageError(f"unknown nightly {one if len(bad) == 1 else many} {bad}; "
                                 f"valid: {', '.join(valid)}")
        if self.tasks is not None:
            known = {t for s in self.suites or plan["suites"] for t in load_suite(s).tasks}
            bad = [t for t in self.tasks if t not in known]
            if bad or not self.tasks:
                raise UsageError(f"tasks {bad or self.tasks} are not in the nightly suites "
                                 f"{self.suites or plan['suites']}; valid: "
                                 f"{', '.join(sorted(known))}")
        for sim in self.sims or plan["sims"]:
            self.gate(sim)


def cell_tasks(cfg: NightlyConfig, cell: Cell) -> list[str]:
    tasks = load_suite(cell.suite).tasks
    return [t for t in tasks if cfg.tasks is None or t in cfg.tasks]


def run_overrides(cfg: NightlyConfig, cell: Cell, tasks: list[str], episodes: int | None,
                  name: str) -> list[str]:
    ov = [f"suite={cell.suite}", f"sim={cell.sim}", f"method={cell.spec['method']}",
          f"tasks=[{','.join(tasks)}]", *cell.spec.get("overrides", []),
          f"output_dir={cfg.output_dir}", f"run_name={name}", "progress_bar=false",
          "videos=0", *cfg.overrides]
    if episodes is not None:
        ov.append(f"episodes={episodes}")
    if cfg.tracking_uri:
        ov.append(f"tracking.uri={cfg.tracking_uri}")
    return ov


def gated(cfg: dict[str, Any], echo) -> Path:
    """One cell's run, without the extras: the gate reads the episodes against the accepted
    run's, not a learned method's matched reference (nor videos)."""
    run = Run(cfg, echo)
    run.prepare()
    run.train()
    run.evaluate()
    return run.finish()


def accepted_records(cfg: NightlyConfig, base: dict | None) -> dict[str, list] | None:
    """The accepted run's episodes, to cap each task's churn; None when it is gone."""
    if base is None:
        return None
    try:
        return load_run(base["run"], cfg.output_dir, cfg.tracking_uri).records
    except UsageError:
        return None


def cell_episodes(cfg: NightlyConfig, gate: Gate, cell: Cell, tasks: list[str],
                  accepted: dict[str, list] | None) -> int | None:
    """A `power` entry's episodes per task; else the entry's (None: the suite's)."""
    episodes = cell.spec.get("episodes")
    if episodes == POWER:
        return powered_episodes(gate, tasks, cfg.alpha, accepted)
    return episodes


def judge(row: dict[str, Any], cfg: NightlyConfig, base: dict, name: str) -> None:
    row["baseline"] = base["run"]
    comparison, text = compare_runs(base["run"], name, cfg.output_dir, cfg.tracking_uri,
                                    cfg.alpha, cfg.margin)
    row.update(verdict=comparison.overall.verdict, identical=comparison.identical,
               comparison=comparison.to_dict(), table=text,
               changed={t: r.changed_seeds for t, r in comparison.tasks.items() if r.changed})


def last_night_seconds(nightly_dir: Path) -> dict[str, float]:
    """Each cell's seconds in the newest night that wrote its report (key: sim/suite/entry);
    {} when there is none."""
    reports = sorted(nightly_dir.glob("*/report.json"))
    if not reports:
        return {}
    last = json.loads(reports[-1].read_text())
    return {f"{r['sim']}/{r.get('suite', '?')}/{r['entry']}": float(r["seconds"])
            for r in last.get("results", [])}


def estimate_minutes(cells: list[Cell], last: dict[str, float]) -> float | None:
    """Tonight's minutes by last night's times, if last night ran every one of its cells."""
    if not cells or any(c.key not in last for c in cells):
        return None
    return sum(last[c.key] for c in cells) / 60


def save_accepted(path: Path, accepted: dict[str, Any]) -> None:
    """accepted.json, replaced whole (a kill mid-write leaves the old one)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(accepted, indent=2, sort_keys=True))
    os.replace(tmp, path)


def run_nightly(cfg: NightlyConfig, echo=say) -> int:
    plan = nightly_plan()
    gates = {sim: cfg.gate(sim) for sim in cfg.sims or plan["sims"]}
    out = Path(cfg.output_dir)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
    night_dir = out / "nightly" / stamp
    accepted_path = out / "nightly" / "accepted.json"
    accepted = json.loads(accepted_path.read_text()) if accepted_path.exists() else {}

    asked = night_cells(plan, cfg.sims, cfg.suites, cfg.entries)
    tasks_of = {c.key: cell_tasks(cfg, c) for c in asked}
    cells = [c for c in asked if tasks_of[c.key]]
    if not cells:
        raise UsageError("no nightly cell has any of the tasks asked for")
    configs, sizes = {}, {}
    for cell in cells:  # every run's config checked before the first one starts
        tasks = tasks_of[cell.key]
        before = None if cfg.accept else accepted_records(cfg, accepted.get(cell.key))
        gate = gates[cell.sim]
        episodes = cell_episodes(cfg, gate, cell, tasks, before)
        configs[cell.key] = compose(run_overrides(cfg, cell, tasks, episodes,
                                                  cell.run_name(stamp)))
        run_plan = plan_run(configs[cell.key])
        sizes[cell.key] = detectable(gate, run_plan.episodes, tasks, cfg.alpha, before)
        echo(f"nightly plan: {cell.key}: {run_plan.episodes} episodes x {len(tasks)} tasks "
             f"(finds {sizes[cell.key].describe()})")

    estimate = estimate_minutes(cells, last_night_seconds(out / "nightly"))
    budget = gates[cells[0].sim].budget_minutes
    if estimate is not None:
        echo(f"nightly plan: about {estimate:.0f} min by last night's times, against the "
             f"{budget:.0f}-minute budget" + (" (OVER it)" if estimate > budget else ""))

    results = []
    t_all = time.perf_counter()
    for cell in cells:
        name = cell.run_name(stamp)
        echo(f"nightly: {cell.key}")
        t0 = time.perf_counter()
        row: dict[str, Any] = {"sim": cell.sim, "suite": cell.suite, "entry": cell.entry,
                               "run": name, "tasks": tasks_of[cell.key],
                               "detectable": sizes[cell.key].__dict__}
        try:
            gated(configs[cell.key], echo)
            base = accepted.get(cell.key)
            if base is None or cfg.accept:
                row["verdict"] = "NEW" if base is None else "ACCEPTED"
                accepted[cell.key] = {"run": name, "accepted": stamp}
                save_accepted(accepted_path, accepted)  # a night killed later keeps it
            else:
                judge(row, cfg, base, name)
        except Exception as exc:  # noqa: BLE001 - one failed cell is reported; the night goes on
            row.update(verdict="ERROR", error=f"{type(exc).__name__}: {exc}",
                       traceback=traceback.format_exc(limit=8))
            echo(f"nightly: {cell.key} failed: {row['error']}")
        row["seconds"] = time.perf_counter() - t0
        results.append(row)
        echo(f"nightly: {cell.key}: {row['verdict']}" + (" (identical)" if row.get("identical")
                                                         else ""))
    wall = time.perf_counter() - t_all
    save_accepted(accepted_path, accepted)

    failed = [r for r in results if r["verdict"] in ("REGRESSED", "ERROR")]
    underpowered = [r for r in results if r["verdict"] == "UNDERPOWERED"]
    status = EXIT_REGRESSED if failed else EXIT_UNDERPOWERED if underpowered else 0
    report = {"stamp": stamp, "wall_seconds": wall, "sims": cfg.sims or plan["sims"],
              "suites": cfg.suites or plan["suites"], "tasks": cfg.tasks,
              "entries": cfg.entries or list(plan["entries"]),
              "gates": {sim: g.__dict__ for sim, g in gates.items()},
              "alpha": cfg.alpha, "margin": cfg.margin, "overrides": cfg.overrides,
              "regressions": len(failed), "underpowered": len(underpowered),
              "estimated_minutes": estimate,
              "exit_status": status, "results": results}
    night_dir.mkdir(parents=True, exist_ok=True)
    (night_dir / "report.json").write_text(json.dumps(report, indent=2, sort_keys=True))
    md = publish(night_dir / "report.md", f"Nightly regression {stamp}", report_markdown(report))
    echo(md.read_text())
    tracker, rid = Tracker.report_run(cfg.tracking_uri, out, REPORT_EXPERIMENT,
                                      f"nightly__{stamp}",
                                      {"sims": report["sims"], "suites": report["suites"],
                                       "entries": report["entries"], "tasks": cfg.tasks,
                                       "overrides": cfg.overrides, "accept": cfg.accept,
                                       **{f"gate.{sim}.{k}": v for sim, g in gates.items()
                                          for k, v in g.__dict__.items()}})
    tracker.log_metrics(rid, {"regressions": float(len(failed)), "wall_seconds": wall,
                              "underpowered": float(len(underpowered)),
                              "cells": float(len(results)), "exit_status": float(status)})
    tracker.log_path(rid, night_dir, "nightly")
    for r in results:
        tracker.client.set_tag(rid, f"verdict/{r['sim']}/{r['suite']}/{r['entry']}",
                               r["verdict"])
    tracker.client.set_terminated(rid, "FINISHED")
    echo(f"nightly report: {md} (MLflow run {rid} in {cfg.store_uri()}); exit {status}")
    return status


COMMAND = Command("every method in every sim on every task of every suite against its\n"
                  "accepted run, episodes sized by power; report in MLflow; exit 1 on\n"
                  "REGRESSED, 3 on UNDERPOWERED (sims=[...] suites=[...] tasks=[...]\n"
                  "entries=[...] accept=true overrides=[...] churn= drop_task= ...)",
                  run_nightly, NightlyConfig)
