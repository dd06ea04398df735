"""`harness report`: the paper's tables on this port, regenerated from MLflow (not rerun).

    harness report                                        # the store under runs/
    harness report stores=[runs_set,runs_pb] sim=pybullet output=docs/results/report

For each (method, variant) of the suite in the chosen simulator, the newest finished run in
the stores is taken (a learned method's matched reference cohort stands in for the
reference when no plain reference run exists). Written under `output`: report.md (every
table, port beside paper, and the figures), one CSV (the numbers, with intervals and run
names) and one LaTeX file per table, the figures as PNG, and sources.json (the runs, the
commit, the command). The whole folder is logged to MLflow (experiment `report`).
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from analysis.figures import ablation_deltas, success_bars
from analysis.paper_tables import (
    Table,
    ablation_tables,
    main_table,
    multiscale_table,
    rl_table,
    stability_table,
)
from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.publish import command_line, publish
from harness.commandline.settings import CommandSettings
from harness.pipeline.lookup import download
from harness.runtime.records.tracking import Tracker, git_commit, method_runs, resolve_tracking_uri


@dataclass
class ReportConfig(CommandSettings):
    stores: list[str] = field(default_factory=lambda: ["runs"])  # output dirs or MLflow URIs
    suite: str = "univtac"
    sim: str = "pybullet"
    protocol: str = "full"
    output: str = "docs/results/report"
    log: bool = True  # log the report folder to MLflow (the first store)
    allow_mixed: bool = False  # join runs of several commits, or of a dirty tree

    def validate(self) -> None:
        from harness.kernel.catalog import SIMS

        super().validate()
        if not self.stores:
            raise UsageError("stores must name at least one run folder or MLflow URI")
        self.check_choice("sim", SIMS.names())


def _uri(store: str) -> str:
    if "://" in store or store.startswith("sqlite:"):
        return store
    if not (Path(store) / "mlflow.db").exists():
        raise UsageError(f"store {store!r}: no mlflow.db there (give a run folder with its "
                         f"SQLite store, or an MLflow URI)")
    return resolve_tracking_uri(None, Path(store))


RUN_FILTER = ("tags.sim = '{sim}' and tags.protocol = '{protocol}' and "
              "attributes.status = 'FINISHED'")


def _newest(cfg: ReportConfig, experiment: str, key, rank, runs_of) -> dict:
    """key(run): the newest-ranked (rank(run)) finished run of cfg.sim and cfg.protocol in
    `experiment` of every store, with its store URI: {key: (run, uri)}. `runs_of(client,
    experiment ids, filter)` lists a store's candidates."""
    from mlflow.tracking import MlflowClient

    newest: dict = {}
    filt = RUN_FILTER.format(sim=cfg.sim, protocol=cfg.protocol)
    for store in cfg.stores:
        uri = _uri(store)
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name(experiment)
        if exp is None:
            continue
        for r in runs_of(client, [exp.experiment_id], filt):
            k = key(r)
            if k is not None and (k not in newest or rank(r) > newest[k][0]):
                newest[k] = (rank(r), r, uri)
    return {k: (r, uri) for k, (_, r, uri) in newest.items()}


def _json(run, uri: str, name: str, where: Path) -> dict:
    from mlflow.tracking import MlflowClient

    return json.loads(download(MlflowClient(uri), run.info.run_id, name,
                               where / run.info.run_id).read_text())


def check_commits(commits: dict[str, str], allow_mixed: bool) -> None:
    """UsageError unless every run (name: its commit) comes from one clean commit: a table
    joins runs only when one commit made them all (or allow_mixed says so)."""
    distinct = sorted(set(commits.values()))
    dirty = [c for c in distinct if c.endswith("-dirty") or c in ("unknown", "")]
    if allow_mixed or (len(distinct) == 1 and not dirty):
        return
    names = {c: sorted(n for n, k in commits.items() if k == c) for c in distinct}
    listing = "; ".join(f"{c or 'unknown'}: {', '.join(names[c])}" for c in distinct)
    why = "several commits" if len(distinct) > 1 else "a dirty tree"
    raise UsageError(f"the newest runs come from {why} ({listing}): a report's tables must "
                     f"come from one clean commit. Re-run them at one commit (harness "
                     f"benchmark), or pass allow_mixed=true: each run's commit is then listed")


def find_runs(cfg: ReportConfig) -> dict[tuple[str, str], tuple[dict, str, str]]:
    """(method, variant): (summary, run id, store URI) of the newest finished run; a plain
    run beats a matched cohort, then the newest."""
    newest = _newest(cfg, cfg.suite,
                     lambda r: (r.data.tags["method"], r.data.tags.get("variant", "default")),
                     lambda r: (r.data.tags.get("role") != "matched_reference",
                                r.info.start_time),
                     method_runs)
    with tempfile.TemporaryDirectory() as tmp:
        return {k: ({**_json(run, uri, "summary.json", Path(tmp)),
                     "commit": run.data.tags.get("git_commit", "unknown")},
                    run.info.run_id, uri)
                for k, (run, uri) in newest.items()}


PLATFORMS = {"univtac": "UniVTAC", "physical": "Physical"}  # suite: the paper's row
PROTOCOL_NOTE = ("Measured by `harness {kind}` on a finished ViTaR run (its source run is "
                 "in sources.json); a row marked not run here has no such run in the stores.")


def find_protocols(cfg: ReportConfig, kind: str) -> dict[str, tuple[dict, str]]:
    """suite: (the newest finished `harness <kind>` result on a run of cfg.sim and
    cfg.protocol, its run name)."""
    newest = _newest(cfg, kind, lambda r: r.data.tags.get("suite"),
                     lambda r: r.info.start_time,
                     lambda client, ids, filt: client.search_runs(ids, filter_string=filt))
    with tempfile.TemporaryDirectory() as tmp:
        return {suite: (_json(run, uri, f"{kind}.json", Path(tmp)), run.info.run_name)
                for suite, (run, uri) in newest.items()}


def build_tables(runs: dict[tuple[str, str], dict],
                 stability: dict[str, tuple[dict, str]] | None = None,
                 multiscale: tuple[dict, str] | None = None) -> list[Table]:
    """The 9 tables; the protocols' results (stability: suite: (result, run name);
    multiscale: the suite's (result, run name)) fill the last two."""
    platforms = {PLATFORMS[suite]: (result["overall"], name) for suite, (result, name)
                 in (stability or {}).items() if suite in PLATFORMS}
    return [main_table(runs), rl_table(runs), *ablation_tables(runs),
            stability_table(platforms, PROTOCOL_NOTE.format(kind="stability")),
            multiscale_table((multiscale[0]["overall"], multiscale[1]) if multiscale else None,
                             PROTOCOL_NOTE.format(kind="multiscale"))]


def write_report(cfg: ReportConfig, tables: list[Table], sources: dict[str, dict]) -> Path:
    out = Path(cfg.output)
    out.mkdir(parents=True, exist_ok=True)
    commit = git_commit()  # before this writes over tracked files
    stamp = (f"Written by `{command_line()}` at commit `{commit}` on "
             f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC}")
    figures = []
    main = tables[0]
    if not main.numbers.empty:
        figures.append(("Success per task, every method", success_bars(
            main.numbers, out / "fig_success_per_task.png")))
    families = [(t.key, t.numbers) for t in tables if t.key in
                ("contact", "egm", "ram", "restoration", "option_set") and t.sources]
    if families:
        figures.append(("Ablations: mean success minus full ViTaR's", ablation_deltas(
            families, out / "fig_ablation_deltas.png")))
    parts = [f"Suite {cfg.suite}, simulator {cfg.sim}, {cfg.protocol} protocol; from the "
             f"MLflow stores {', '.join(cfg.stores)}. Each cell: this port's figure (the "
             "paper's). The runs behind each table are in sources.json and in the CSV beside "
             "it."]
    for t in tables:
        parts += [f"## {t.title}", "", t.shown.to_markdown(disable_numparse=True), ""]
        if t.note:
            parts += [t.note, ""]
        if t.sources:
            parts += ["Runs: " + ", ".join(f"`{s}`" for s in t.sources), ""]
        t.numbers.to_csv(out / f"{t.key}.csv", index=False)
        (out / f"{t.key}.tex").write_text(f"% {t.title}. {stamp}.\n" + t.shown.to_latex())
    for title, path in figures:
        parts += [f"## {title}", "", f"![{title}]({path.name})", ""]
    runs = [s for s in sources.values() if "run_id" in s]
    if runs:  # every row's run and the commit that made it
        parts += ["## Runs", "", "| row | run | commit |", "|---|---|---|",
                  *(f"| {k} | {s['run_name']} | {s['commit']} |" for k, s in
                    sorted(sources.items()) if "run_id" in s), ""]
    (out / "sources.json").write_text(json.dumps(
        {"command": command_line(), "commit": commit, "stores": cfg.stores,
         "suite": cfg.suite, "sim": cfg.sim, "protocol": cfg.protocol, "runs": sources},
        indent=2, sort_keys=True))
    return publish(out / "report.md", f"The paper's tables on this port ({cfg.suite}, "
                   f"{cfg.sim})", "\n".join(parts), commit=commit)


def run_report(cfg: ReportConfig, echo=print) -> Path:
    found = find_runs(cfg)
    if not found:
        raise UsageError(f"no finished {cfg.protocol}-protocol run of suite {cfg.suite!r} on "
                         f"{cfg.sim} in the stores {cfg.stores}")
    check_commits({s.get("run_name", rid): s["commit"] for s, rid, _ in found.values()},
                  cfg.allow_mixed)
    runs = {k: s for k, (s, _, _) in found.items()}
    sources = {f"{m}/{v}": {"run_name": s.get("run_name"), "run_id": rid, "store": uri,
                            "commit": s["commit"]}
               for (m, v), (s, rid, uri) in found.items()}
    stability = find_protocols(cfg, "stability")
    multiscale = find_protocols(cfg, "multiscale").get(cfg.suite)
    sources.update({f"stability/{suite}": {"run_name": name}
                    for suite, (_, name) in stability.items()})
    if multiscale:
        sources[f"multiscale/{cfg.suite}"] = {"run_name": multiscale[1]}
    tables = build_tables(runs, stability, multiscale)
    path = write_report(cfg, tables, sources)
    echo(tables[0].shown.to_markdown(disable_numparse=True))
    echo(f"report: {path} ({len(tables)} tables, from {len(found)} runs)")
    if cfg.log:
        first = cfg.stores[0]
        home = first if (Path(first) / "mlflow.db").exists() else cfg.output
        tracker, rid = Tracker.report_run(_uri(first), home, "report",
                                          f"report__{cfg.suite}__{cfg.sim}",
                                          {"stores": cfg.stores, "sim": cfg.sim,
                                           "suite": cfg.suite, "protocol": cfg.protocol})
        tracker.log_path(rid, path.parent, "report")
        tracker.client.set_terminated(rid, "FINISHED")
    return path


COMMAND = Command("the paper's tables and figures from the MLflow stores, port beside\n"
                  "paper (stores=[runs] sim=pybullet output=docs/results/report)",
                  run_report, ReportConfig)
