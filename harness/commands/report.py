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
import os
import tempfile
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from harness.commands.config import UsageError
from harness.commands.publish import command_line, publish
from harness.commands.runs import download
from harness.runtime.tracking import Tracker, git_commit, method_runs, resolve_tracking_uri
from results.figures import ablation_deltas, success_bars
from results.report import (
    Table,
    ablation_tables,
    main_table,
    multiscale_table,
    rl_table,
    stability_table,
)


@dataclass
class ReportConfig:
    stores: list[str] = field(default_factory=lambda: ["runs"])  # output dirs or MLflow URIs
    suite: str = "univtac"
    sim: str = "pybullet"
    protocol: str = "full"
    output: str = "docs/results/report"
    log: bool = True  # log the report folder to MLflow (the first store)

    def validate(self) -> None:
        if not self.stores:
            raise UsageError("stores must name at least one run folder or MLflow URI")
        from harness.kernel.catalog import SIMS

        if self.sim not in SIMS.names():
            raise UsageError(f"unknown sim {self.sim!r}; valid: {', '.join(SIMS.names())}")


def _uri(store: str) -> str:
    if "://" in store or store.startswith("sqlite:"):
        return store
    if not (Path(store) / "mlflow.db").exists():
        raise UsageError(f"store {store!r}: no mlflow.db there (give a run folder with its "
                         f"SQLite store, or an MLflow URI)")
    return resolve_tracking_uri(None, Path(store))


def find_runs(cfg: ReportConfig) -> dict[tuple[str, str], tuple[dict, str, str]]:
    """(method, variant): (summary, run id, store URI) of the newest finished run."""
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    from mlflow.artifacts import download_artifacts
    from mlflow.tracking import MlflowClient

    newest: dict[tuple[str, str], tuple[tuple[bool, int], object, str]] = {}
    for store in cfg.stores:
        uri = _uri(store)
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name(cfg.suite)
        if exp is None:
            continue
        filt = (f"tags.sim = '{cfg.sim}' and tags.protocol = '{cfg.protocol}' and "
                "attributes.status = 'FINISHED'")
        for r in method_runs(client, [exp.experiment_id], filt):
            tags = r.data.tags
            key = (tags["method"], tags.get("variant", "default"))
            # a plain run beats a matched cohort; then the newest
            rank = (tags.get("role") != "matched_reference", r.info.start_time)
            if key not in newest or rank > newest[key][0]:
                newest[key] = (rank, r, uri)
    found = {}
    for key, (_, run, uri) in newest.items():
        path = download_artifacts(run_id=run.info.run_id, artifact_path="summary.json",
                                  tracking_uri=uri)
        found[key] = (json.loads(Path(path).read_text()), run.info.run_id, uri)
    return found


PLATFORMS = {"univtac": "UniVTAC", "physical": "Physical"}  # suite: the paper's row
PROTOCOL_NOTE = ("Measured by `harness {kind}` on a finished ViTaR run (its source run is "
                 "in sources.json); a row marked not run here has no such run in the stores.")


def find_protocols(cfg: ReportConfig, kind: str) -> dict[str, tuple[dict, str]]:
    """suite: (the newest finished `harness <kind>` result on a run of cfg.sim and
    cfg.protocol, its run name)."""
    from mlflow.tracking import MlflowClient

    newest: dict[str, tuple[int, object, str]] = {}
    for store in cfg.stores:
        uri = _uri(store)
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name(kind)
        if exp is None:
            continue
        for r in client.search_runs([exp.experiment_id], filter_string=(
                f"tags.sim = '{cfg.sim}' and tags.protocol = '{cfg.protocol}' and "
                "attributes.status = 'FINISHED'")):
            suite = r.data.tags.get("suite")
            if suite and (suite not in newest or r.info.start_time > newest[suite][0]):
                newest[suite] = (r.info.start_time, r, uri)
    found = {}
    with tempfile.TemporaryDirectory() as tmp:
        for suite, (_, run, uri) in newest.items():
            path = download(MlflowClient(uri), run.info.run_id, f"{kind}.json", Path(tmp))
            found[suite] = (json.loads(path.read_text()), run.info.run_name)
    return found


def build_tables(runs: dict[tuple[str, str], dict],
                 protocols: dict[str, dict[str, tuple[dict, str]]] | None = None
                 ) -> list[Table]:
    """The 9 tables; `protocols` (kind: suite: (result, run name)) fill the last two."""
    protocols = protocols or {}
    stability = {PLATFORMS[suite]: (result["overall"], name) for suite, (result, name)
                 in protocols.get("stability", {}).items() if suite in PLATFORMS}
    scales = protocols.get("multiscale", {})
    main_suite = next(iter(scales), None)
    return [main_table(runs), rl_table(runs), *ablation_tables(runs),
            stability_table(stability, PROTOCOL_NOTE.format(kind="stability")),
            multiscale_table((scales[main_suite][0]["overall"], scales[main_suite][1])
                             if main_suite else None,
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
    runs = {k: s for k, (s, _, _) in found.items()}
    sources = {f"{m}/{v}": {"run_name": s.get("run_name"), "run_id": rid, "store": uri}
               for (m, v), (s, rid, uri) in found.items()}
    protocols = {kind: find_protocols(cfg, kind) for kind in ("stability", "multiscale")}
    protocols["multiscale"] = {k: v for k, v in protocols["multiscale"].items()
                               if k == cfg.suite}
    for kind, found_kind in protocols.items():
        sources.update({f"{kind}/{suite}": {"run_name": name}
                        for suite, (_, name) in found_kind.items()})
    tables = build_tables(runs, protocols)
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


CONFIG, RUN = ReportConfig, run_report
