"""`harness nightly`: every method in every simulator on the nightly suite, each compared
with its last accepted run; one report; exit 1 on a regression.

    harness nightly                                    # all entries, all sims (conf/nightly.yaml)
    harness nightly sims=[pybullet] entries=[reference,vitar] output_dir=/srv/nightly
    harness nightly accept=true                        # these runs become the baselines
    harness nightly overrides=[base.perception_noise=2]   # overrides for every run

The first night of an entry in a simulator has nothing to compare with: its run is accepted
as the baseline (verdict NEW). Later nights compare with `harness compare`'s rules
(analysis/paired_comparison.py). The accepted runs are listed in <output_dir>/nightly/accepted.json;
`accept=true` replaces them with tonight's. Each night writes report.md and report.json
under <output_dir>/nightly/<time>/ and logs them to MLflow (experiment `nightly_reports`;
the runs themselves are in the suite's experiment, `nightly`). Exit
status 1 when any entry is REGRESSED or its run failed (ERROR), else 0.

Cron (02:00 every night):
    0 2 * * * cd /srv/vitar-harness && harness nightly output_dir=/srv/nightly \
        >> /srv/nightly/log.txt 2>&1        (one line in the crontab)
A CI workflow doing the same: .ci/nightly.yml.
"""

from __future__ import annotations

import json
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from harness.commandline.command import Command
from harness.commandline.compose import UsageError, check_names, compose
from harness.commandline.publish import publish
from harness.commandline.settings import PairedTestSettings, StoreSettings
from harness.kernel.catalog import SIMS
from harness.pipeline.lookup import compare_runs
from harness.pipeline.phases import Run
from harness.pipeline.plan import plan_run
from harness.runtime.records.progress import say
from harness.runtime.records.tracking import Tracker

REPORT_EXPERIMENT = "nightly_reports"


def nightly_plan() -> dict[str, Any]:
    """conf/nightly.yaml: the suite, the simulators and the entries."""
    text = resources.files("harness").joinpath("conf/nightly.yaml").read_text()
    return yaml.safe_load(text)


@dataclass
class NightlyConfig(StoreSettings, PairedTestSettings):
    sims: list[str] | None = None  # None: conf/nightly.yaml's
    entries: list[str] | None = None  # None: all of conf/nightly.yaml's
    accept: bool = False  # tonight's runs become the accepted baselines
    # given to every run (e.g. executor=serial, or base.perception_noise=2 to degrade)
    overrides: list[str] = field(default_factory=list)

    def validate(self) -> None:
        super().validate()
        plan = nightly_plan()
        check_names(SIMS, self.sims or plan["sims"])
        bad = [e for e in (self.entries or []) if e not in plan["entries"]]
        if bad:
            raise UsageError(f"unknown nightly entr{'ies' if len(bad) > 1 else 'y'} {bad}; "
                             f"valid: {', '.join(plan['entries'])}")


def run_overrides(cfg: NightlyConfig, plan: dict, entry: str, sim: str, name: str) -> list[str]:
    spec = plan["entries"][entry]
    ov = [f"suite={plan['suite']}", f"sim={sim}", f"method={spec['method']}",
          *spec.get("overrides", []), f"output_dir={cfg.output_dir}", f"run_name={name}",
          "progress_bar=false", "videos=0", *cfg.overrides]
    if spec.get("episodes") is not None:
        ov.append(f"episodes={spec['episodes']}")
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


def run_nightly(cfg: NightlyConfig, echo=say) -> int:
    plan = nightly_plan()
    sims, entries = cfg.sims or plan["sims"], cfg.entries or list(plan["entries"])
    out = Path(cfg.output_dir)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
    night_dir = out / "nightly" / stamp
    accepted_path = out / "nightly" / "accepted.json"
    accepted = json.loads(accepted_path.read_text()) if accepted_path.exists() else {}

    cells = [(sim, entry) for sim in sims for entry in entries]
    configs = {}
    for sim, entry in cells:  # every run's config checked before the first one starts
        ov = run_overrides(cfg, plan, entry, sim, f"nightly__{entry}__{sim}__{stamp}")
        configs[(sim, entry)] = compose(ov)
        plan_run(configs[(sim, entry)])

    results = []
    t_all = time.perf_counter()
    for sim, entry in cells:
        key, name = f"{sim}/{entry}", f"nightly__{entry}__{sim}__{stamp}"
        echo(f"nightly: {key}")
        t0 = time.perf_counter()
        row: dict[str, Any] = {"sim": sim, "entry": entry, "run": name}
        try:
            gated(configs[(sim, entry)], echo)
        except Exception as exc:  # noqa: BLE001 - one failed cell is reported; the night goes on
            row.update(verdict="ERROR", error=f"{type(exc).__name__}: {exc}",
                       traceback=traceback.format_exc(limit=8))
            results.append(row | {"seconds": time.perf_counter() - t0})
            echo(f"nightly: {key} failed: {row['error']}")
            continue
        base = accepted.get(key)
        if base is None or cfg.accept:
            row["verdict"] = "NEW" if base is None else "ACCEPTED"
            accepted[key] = {"run": name, "accepted": stamp}
        else:
            row["baseline"] = base["run"]
            comparison, text = compare_runs(base["run"], name, cfg.output_dir,
                                            cfg.tracking_uri, cfg.alpha, cfg.margin)
            row.update(verdict=comparison.overall.verdict, identical=comparison.identical,
                       comparison=comparison.to_dict(), table=text)
        row["seconds"] = time.perf_counter() - t0
        results.append(row)
        echo(f"nightly: {key}: {row['verdict']}" + (" (identical)" if row.get("identical")
                                                    else ""))
    wall = time.perf_counter() - t_all
    accepted_path.parent.mkdir(parents=True, exist_ok=True)
    accepted_path.write_text(json.dumps(accepted, indent=2, sort_keys=True))

    failed = [r for r in results if r["verdict"] in ("REGRESSED", "ERROR")]
    report = {"stamp": stamp, "wall_seconds": wall, "sims": sims, "entries": entries,
              "overrides": cfg.overrides, "regressions": len(failed), "results": results}
    night_dir.mkdir(parents=True, exist_ok=True)
    (night_dir / "report.json").write_text(json.dumps(report, indent=2, sort_keys=True))
    md = publish(night_dir / "report.md", f"Nightly regression {stamp}", report_markdown(report))
    echo(md.read_text())
    tracker, rid = Tracker.report_run(cfg.tracking_uri, out, REPORT_EXPERIMENT,
                                      f"nightly__{stamp}",
                                      {"sims": sims, "entries": entries, "overrides": cfg.overrides,
                                       "accept": cfg.accept})
    tracker.log_metrics(rid, {"regressions": float(len(failed)), "wall_seconds": wall,
                              "cells": float(len(results))})
    tracker.log_path(rid, night_dir, "nightly")
    for r in results:
        tracker.client.set_tag(rid, f"verdict/{r['sim']}/{r['entry']}", r["verdict"])
    tracker.client.set_terminated(rid, "FINISHED")
    echo(f"nightly report: {md} (MLflow run {rid} in {cfg.store_uri()})")
    return 1 if failed else 0


def report_markdown(report: dict) -> str:
    rows = ["| simulator | entry | verdict | baseline | seconds |", "|---|---|---|---|---|"]
    for r in report["results"]:
        verdict = r["verdict"] + (" (identical)" if r.get("identical") else "")
        rows.append(f"| {r['sim']} | {r['entry']} | {verdict} | {r.get('baseline', '-')} | "
                    f"{r['seconds']:.0f} |")
    parts = [f"{len(report['results'])} runs in {report['wall_seconds']:.0f} s; "
             f"{report['regressions']} regressed or failed. Overrides for every run: "
             f"{report['overrides'] or 'none'}.", "", *rows]
    for r in report["results"]:
        if r.get("table") and not r.get("identical"):
            parts += ["", f"### {r['sim']} / {r['entry']}", "", r["table"]]
        if r.get("error"):
            parts += ["", f"### {r['sim']} / {r['entry']}: error", "", "```",
                      r["traceback"].rstrip(), "```"]
    return "\n".join(parts)


COMMAND = Command("every method in every sim on the nightly suite against its accepted\n"
                  "run; report in MLflow; exit 1 on REGRESSED\n"
                  "(sims=[...] entries=[...] accept=true overrides=[...])",
                  run_nightly, NightlyConfig)
