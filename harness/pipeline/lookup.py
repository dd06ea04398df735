"""Naming a finished `harness run` run: by its MLflow run id, its run name, or
`latest[:tag=value,...]` (the newest finished run whose tags match), in the store of
`output_dir` (or `tracking_uri`). `harness compare` also takes run folders; the protocols
that read a run's models and branch groups (stability, multiscale) take a folder too, by
the MLflow run its summary names."""

from __future__ import annotations

import json
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

from analysis.paired_comparison import Comparison, compare_records, format_comparison
from harness.commandline.compose import UsageError
from harness.kernel.types import EpisodeRecord
from harness.runtime.records.journal import Journal
from harness.runtime.records.numerics import numerics_differences
from harness.runtime.records.tracking import method_runs, resolve_tracking_uri

RUN_TAGS = ("suite", "method", "sim", "base", "variant", "seed", "protocol", "realism", "role")
RUN_ID = re.compile(r"^[0-9a-f]{32}$")


def client_for(output_dir: str, tracking_uri: str | None = None):
    """A client of the store; a local SQLite store must exist (looking a run up must not
    create an empty one)."""
    from mlflow.tracking import MlflowClient

    uri = resolve_tracking_uri(tracking_uri, Path(output_dir))
    if uri.startswith("sqlite:///") and not Path(uri.removeprefix("sqlite:///")).exists():
        raise UsageError(f"no MLflow store at {uri.removeprefix('sqlite:///')}: give the "
                         f"output_dir of the runs (or tracking_uri=...)")
    return MlflowClient(uri)


def latest_run(client, spec: str):
    """The newest finished run matching `latest[:tag=value,...]`."""
    wanted: dict[str, str] = {}
    for part in filter(None, spec.removeprefix("latest").removeprefix(":").split(",")):
        key, sep, value = part.partition("=")
        if not sep or key not in RUN_TAGS:
            raise UsageError(f"bad run {spec!r}: {part!r} is not TAG=VALUE with a tag in "
                             f"{', '.join(RUN_TAGS)}")
        wanted[key] = value
    filt = " and ".join([f"tags.{k} = '{v}'" for k, v in wanted.items()]
                        + ["attributes.status = 'FINISHED'"])
    runs = method_runs(client, [e.experiment_id for e in client.search_experiments()], filt)
    if not runs:
        raise UsageError(f"no finished run matches {spec!r} in {client.tracking_uri}")
    return runs[0]


def mlflow_run(client, ref: str, hint: str = ""):
    """The run `ref` names (latest:..., a run id or a run name); UsageError, with `hint`
    appended, when none does."""
    if ref == "latest" or ref.startswith("latest:"):
        return latest_run(client, ref)
    if RUN_ID.match(ref):
        from mlflow.exceptions import MlflowException

        try:
            return client.get_run(ref)
        except MlflowException:
            pass
    named = method_runs(client, [e.experiment_id for e in client.search_experiments()],
                        f"attributes.run_name = '{ref}'")
    if named:
        return named[0]
    raise UsageError(f"no run {ref!r}: not an MLflow run id or run name in "
                     f"{client.tracking_uri}; or name one as latest:method=...,sim=...{hint}")


def tracked_run(ref: str, output_dir: str, tracking_uri: str | None = None):
    """(client, run) for a run named by a folder (its summary's MLflow run) or as
    mlflow_run takes it."""
    for folder in (Path(ref), Path(output_dir) / ref):
        summary = folder / "summary.json"
        if summary.exists():
            info = json.loads(summary.read_text()).get("mlflow") or {}
            if not info.get("parent_run_id"):
                raise UsageError(f"run folder {folder} has no MLflow run in its summary")
            client = client_for(output_dir, info.get("tracking_uri") or tracking_uri)
            return client, client.get_run(info["parent_run_id"])
    client = client_for(output_dir, tracking_uri)
    return client, mlflow_run(client, ref)


def download(client, run_id: str, path: str, dst: Path) -> Path:
    """One artifact (file or folder) of a run, into dst."""
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    from mlflow.artifacts import download_artifacts

    dst.mkdir(parents=True, exist_ok=True)
    return Path(download_artifacts(run_id=run_id, artifact_path=path, dst_path=str(dst),
                                   tracking_uri=client.tracking_uri))


@dataclass
class LoadedRun:
    label: str  # how the report names it
    records: dict[str, list[EpisodeRecord]]  # task: episodes
    numerics: dict[str, str] | None = None  # what decided its bits; None: not recorded


def _from_folder(folder: Path) -> LoadedRun:
    journal = Journal(folder / "journal.jsonl")
    try:
        by_task: dict[str, list[EpisodeRecord]] = {}
        for r in journal.where(lambda r: True):
            by_task.setdefault(r.task, []).append(r)
    finally:
        journal.close()
    if not by_task:
        raise UsageError(f"run folder {folder} has no journaled episodes")
    summary = folder / "summary.json"
    numerics = json.loads(summary.read_text()).get("numerics") if summary.exists() else None
    return LoadedRun(folder.name, by_task, numerics)


def _from_mlflow(client, run) -> LoadedRun:
    children = client.search_runs(
        [run.info.experiment_id],
        filter_string=f"tags.mlflow.parentRunId = '{run.info.run_id}'")
    by_task: dict[str, list[EpisodeRecord]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for c in children:
            task = c.data.tags.get("task")
            if task is None:
                continue
            path = download(client, c.info.run_id, "episodes.json", Path(tmp) / c.info.run_id)
            by_task[task] = [EpisodeRecord.from_dict(d)
                             for d in json.loads(Path(path).read_text())]
    if not by_task:
        raise UsageError(f"MLflow run {run.info.run_id} ({run.info.run_name}) has no task "
                         f"runs with episodes")
    raw = run.data.tags.get("numerics")
    return LoadedRun(run.info.run_name or run.info.run_id, dict(sorted(by_task.items())),
                     json.loads(raw) if raw else None)


def load_run(ref: str, output_dir: str, tracking_uri: str | None = None) -> LoadedRun:
    """A run's episodes by task, from whatever names it (the module's docstring)."""
    if not ref.startswith("latest"):
        for folder in (Path(ref), Path(output_dir) / ref):
            if (folder / "journal.jsonl").exists():
                return _from_folder(folder)
    client = client_for(output_dir, tracking_uri)
    folders = sorted(p.parent.name for p in Path(output_dir).glob("*/journal.jsonl"))
    hint = f"; nor a run folder (runs under {output_dir}: {', '.join(folders) or 'none'})"
    return _from_mlflow(client, mlflow_run(client, ref, hint))


def compare_runs(a_ref: str, b_ref: str, output_dir: str, tracking_uri: str | None,
                 alpha: float, margin: float) -> tuple[Comparison, str]:
    """Run b against run a on matched seeds (analysis.paired_comparison), and its table."""
    a, b = load_run(a_ref, output_dir, tracking_uri), load_run(b_ref, output_dir, tracking_uri)
    try:
        comparison = compare_records(a.records, b.records, alpha, margin)
    except ValueError as exc:
        raise UsageError(f"cannot compare {a.label} with {b.label}: {exc}") from exc
    text = format_comparison(comparison, a.label, b.label)
    differ = numerics_differences(a.numerics, b.numerics)
    if differ:  # a last-bit difference is another contact-rich episode
        text = (f"A and B ran with different numerics ({', '.join(differ)}): their episodes "
                f"cannot be identical one by one, so only the statistical verdicts below "
                f"apply.\n\n" + text)
    return comparison, text
