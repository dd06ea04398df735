"""MLflow: the one place that talks to the tracking server. Only the main process calls it.

Layout: one experiment per suite; a parent run per (method, variant, sim, seed); a child
run per task. Params are the full resolved config; metrics live under `eval/`.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import tempfile
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

from harness import __version__
from harness.kernel.types import EpisodeRecord
from harness.runtime.records.outbox import OutboxClient

PARAM_BATCH = 100  # MLflow accepts at most 100 params per log_batch call
PARAM_VALUE_MAX = 6000


def resolve_tracking_uri(configured: str | None, output_dir: Path) -> str:
    """As MLflow resolves it: the config, else $MLFLOW_TRACKING_URI, else a local SQLite
    store in the output folder (the embedded default)."""
    if configured:
        return configured
    if os.environ.get("MLFLOW_TRACKING_URI"):
        return os.environ["MLFLOW_TRACKING_URI"]
    return f"sqlite:///{(Path(output_dir).resolve() / 'mlflow.db')}"


def method_runs(client, experiment_ids: list[str], filter_string: str = "") -> list:
    """The parent runs `harness run` makes (tagged with a method, with no parent), newest
    first: not their per-task children, not the reports' runs."""
    runs = client.search_runs(experiment_ids, filter_string=filter_string, max_results=5000,
                              order_by=["attributes.start_time DESC"])
    return [r for r in runs if "mlflow.parentRunId" not in r.data.tags
            and "method" in r.data.tags]


# What the commands publish (docs/results/, docs/nightly.md): a change there cannot change an
# episode, and a benchmark rewrites those pages while its later runs still start
OUTPUTS = "docs"


def git_commit(root: Path | None = None) -> str:
    """HEAD of the tree the harness runs from, '-dirty' when a tracked file outside OUTPUTS
    has uncommitted changes; 'unknown' outside git."""
    root = root or Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                             text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                ".", f":(exclude){OUTPUTS}"],
                               cwd=root, capture_output=True, text=True, timeout=10).stdout
        return out.stdout.strip() + ("-dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def flatten(d: dict, prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = json.dumps(v) if isinstance(v, (list, tuple)) else str(v)
    return out


def write_episode_table(records: Iterable[EpisodeRecord], path: Path) -> None:
    rows = [r.to_dict() for r in records]
    fields = ["task", "index", "seed", "success", "unsafe", "stop_reason", "steps", "progress",
              "seconds", "clipped_actions", "max_press_mm", "max_slip_m", "error"]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


SQLITE_WAIT_MS = 120_000  # how long a write waits for another process's lock on the store


@lru_cache(maxsize=1)
def wait_for_locked_sqlite() -> None:
    """Every SQLite connection this process opens waits up to SQLITE_WAIT_MS for a lock
    held by another writer (SQLite's default is to fail after 5 s: many runs, one store)."""
    from sqlalchemy import event
    from sqlalchemy.engine import Engine

    @event.listens_for(Engine, "connect")
    def _busy_timeout(dbapi_connection, _record) -> None:
        if type(dbapi_connection).__module__ == "sqlite3":
            dbapi_connection.execute(f"PRAGMA busy_timeout = {SQLITE_WAIT_MS}")


class Tracker:
    def __init__(self, uri: str, output_dir: Path, outbox: Path | None = None) -> None:
        """`outbox`: where writes wait when the server is down (harness.runtime.records.outbox);
        None: a write to a dead server fails."""
        from mlflow.tracking import MlflowClient  # imported here: workers never need it

        self.uri = uri
        self.output_dir = Path(output_dir)
        if uri.startswith("sqlite:///"):
            self._init_sqlite(uri)
        if uri.startswith(("http://", "https://")):
            # MLflow's default retries a dead server for about 4 minutes per call; a run
            # with an outbox gives up after a few seconds and writes there instead
            os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "2")
            os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "20")
        client = MlflowClient(tracking_uri=uri)
        self.client = OutboxClient(client, outbox) if outbox is not None else client

    def unsynced(self) -> int:
        """Writes waiting in the outbox for `harness sync`."""
        return self.client.pending() if isinstance(self.client, OutboxClient) else 0

    def _init_sqlite(self, uri: str) -> None:
        """Create a new store with its default artifact root beside it (MLflow would
        otherwise point the Default experiment at ./mlruns of whatever folder we are in).
        Runs that start together on a new store would each run MLflow's migrations at
        once and break them (alembic: "Online migration expected to match one row"): the
        first to take the lock beside the store creates it, the others wait, then find
        it made. A locked database is waited for (busy_timeout), not fatal."""
        import fcntl

        from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

        wait_for_locked_sqlite()
        path = Path(uri[len("sqlite:///"):])
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path.with_name(path.name + ".lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
            # the creator holds the lock until it is done: a store found here is whole
            # (MlflowClient's own store finishes one a killed creator left half made)
            if not path.exists():
                SqlAlchemyStore(uri, (self.output_dir.resolve() / "mlartifacts").as_uri())

    def experiment(self, name: str) -> str:
        exp = self.client.get_experiment_by_name(name)
        if exp is not None:
            return exp.experiment_id
        location = None
        if self.uri.startswith("sqlite:"):
            # Keep artifacts beside the store rather than in whatever folder we run from.
            location = (self.output_dir.resolve() / "mlartifacts" / name).as_uri()
        from mlflow.exceptions import MlflowException

        try:
            return self.client.create_experiment(name, artifact_location=location)
        except MlflowException as exc:  # another run made it since we looked
            if exc.error_code != "RESOURCE_ALREADY_EXISTS":
                raise
            return self.client.get_experiment_by_name(name).experiment_id

    def start_parent(self, experiment_id: str, run_name: str, config: dict,
                     tags: dict[str, str]) -> str:
        all_tags = {**tags, "git_commit": git_commit(), "harness_version": __version__}
        run = self.client.create_run(experiment_id, run_name=run_name, tags=all_tags)
        self._log_params(run.info.run_id, config)
        with tempfile.TemporaryDirectory() as tmp:
            p = Path(tmp) / "config.json"
            p.write_text(json.dumps(config, indent=2, sort_keys=True))
            self.client.log_artifact(run.info.run_id, str(p))
        return run.info.run_id

    @staticmethod
    def report_run(tracking_uri: str | None, output_dir: str | Path, kind: str, run_name: str,
                   config: dict, tags: dict[str, str] | None = None
                   ) -> tuple["Tracker", str]:
        """A tracker and a fresh run for a report command (experiment and `kind` tag =
        kind; `tags` beside it): parity, tactile, the protocols."""
        tracker = Tracker(resolve_tracking_uri(tracking_uri, Path(output_dir)), Path(output_dir))
        run_id = tracker.start_parent(tracker.experiment(kind), run_name, config,
                                      {**(tags or {}), "kind": kind})
        return tracker, run_id

    def discard_unfinished_children(self, experiment_id: str, parent_id: str, task: str) -> None:
        """A kill between creating a child run and recording it leaves an orphan: drop it
        before logging the task again, so a resumed run has exactly one child per task."""
        runs = self.client.search_runs(
            [experiment_id],
            filter_string=f"tags.mlflow.parentRunId = '{parent_id}' and tags.task = '{task}'")
        for r in runs:
            self.client.delete_run(r.info.run_id)

    def log_task(self, experiment_id: str, parent_id: str, run_name: str, task: str,
                 stats: dict[str, Any], records: list[EpisodeRecord], tags: dict[str, str],
                 config: dict) -> str:
        self.discard_unfinished_children(experiment_id, parent_id, task)
        run = self.client.create_run(
            experiment_id, run_name=f"{run_name}__{task}",
            tags={**tags, "task": task, "mlflow.parentRunId": parent_id})
        rid = run.info.run_id
        self._log_params(rid, {**config, "task": task})
        self._log_metrics(rid, {f"eval/{k}": v for k, v in stats.items()
                                if isinstance(v, (int, float))})
        with tempfile.TemporaryDirectory() as tmp:
            table = Path(tmp) / "episodes.csv"
            write_episode_table(records, table)
            self.client.log_artifact(rid, str(table))
            full = Path(tmp) / "episodes.json"
            full.write_text(json.dumps([r.to_dict() for r in records], indent=1))
            self.client.log_artifact(rid, str(full))
        self.client.set_terminated(rid, "FINISHED")
        return rid

    def finish_parent(self, parent_id: str, metrics: dict[str, float], summary_path: Path) -> None:
        self._log_metrics(parent_id, metrics)
        self.client.log_artifact(parent_id, str(summary_path))
        self.client.set_terminated(parent_id, "FINISHED")

    def _log_params(self, run_id: str, config: dict) -> None:
        from mlflow.entities import Param

        params = [Param(k, v[:PARAM_VALUE_MAX]) for k, v in sorted(flatten(config).items())]
        for i in range(0, len(params), PARAM_BATCH):
            self.client.log_batch(run_id, params=params[i:i + PARAM_BATCH])

    def log_metrics(self, run_id: str, metrics: dict[str, float], step: int | None = None
                    ) -> None:
        """Metrics at a step (training curves) or at step 0."""
        self._log_metrics(run_id, metrics, step or 0)

    def log_path(self, run_id: str, path: Path, where: str | None = None) -> None:
        """A file, or a whole directory (an MLflow model, say), as artifacts."""
        if Path(path).is_dir():
            self.client.log_artifacts(run_id, str(path), where)
        else:
            self.client.log_artifact(run_id, str(path), where)

    def register_model(self, run_id: str, artifact_path: str, name: str,
                       tags: dict[str, str]) -> str | None:
        """A logged model as a new version of registered model `name` (created if new),
        with `tags`; the version, or None when the run is offline (its artifacts wait in
        the outbox, and a version cannot point at them yet)."""
        if run_id.startswith("offline-") or getattr(self.client, "offline", False):
            return None
        from mlflow.exceptions import MlflowException

        client = getattr(self.client, "_client", self.client)  # the registry is online only
        try:
            client.create_registered_model(name)
        except MlflowException as exc:
            if "RESOURCE_ALREADY_EXISTS" not in str(exc.error_code):
                raise
        run = client.get_run(run_id)
        source = f"{run.info.artifact_uri}/{artifact_path}"
        # once per run and model: a resumed run hands over models registered before its kill
        for v in client.search_model_versions(f"name = '{name}' and run_id = '{run_id}'"):
            if v.source == source:
                return str(v.version)
        version = client.create_model_version(name, source, run_id=run_id, tags=tags)
        return str(version.version)

    def log_dataset(self, run_id: str, path: Path, name: str, digest: str) -> None:
        """A training dataset as the run's input (MLflow's Datasets), with its file."""
        import warnings

        from mlflow.data.dataset_source_registry import resolve_dataset_source
        from mlflow.data.meta_dataset import MetaDataset
        from mlflow.entities import DatasetInput, InputTag

        with warnings.catch_warnings():  # "can be interpreted in multiple ways": a local file
            warnings.simplefilter("ignore")
            source = resolve_dataset_source(str(Path(path).resolve()))
        dataset = MetaDataset(source, name=name, digest=digest)
        self.client.log_inputs(run_id, [DatasetInput(dataset._to_mlflow_entity(),
                                                     [InputTag("mlflow.data.context",
                                                               "training")])])
        self.log_path(run_id, path, "datasets")

    def _logged_before(self, run_id: str, name: str) -> bool:
        """Whether the run has metric `name` already: a resumed run's training hands over
        the curves of jobs an earlier session finished (and logged) again. False when that
        cannot be asked (an offline run, a server that is down)."""
        if run_id.startswith("offline-") or getattr(self.client, "offline", False):
            return False
        try:
            return bool(self.client.get_metric_history(run_id, name))
        except Exception:
            return False

    def log_curve(self, run_id: str, name: str, values: list[float]) -> None:
        """A training curve in one batch: value k at step k; once per run and name."""
        import time

        from mlflow.entities import Metric

        if self._logged_before(run_id, name):
            return

        now = int(time.time() * 1000)
        self._send(run_id, [Metric(name, float(v), now, k) for k, v in enumerate(values)])

    def _log_metrics(self, run_id: str, metrics: dict[str, float], step: int = 0) -> None:
        import time

        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        self._send(run_id, [Metric(k, float(v), now, step) for k, v in sorted(metrics.items())])

    def _send(self, run_id: str, metrics: list) -> None:
        for i in range(0, len(metrics), 500):  # MLflow takes at most 1000 per batch
            self.client.log_batch(run_id, metrics=metrics[i:i + 500])
