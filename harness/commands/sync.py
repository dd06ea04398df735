"""`harness sync <run>`: send what a run could not send to MLflow while its tracking server
was down (its `mlflow_outbox/`), then put the real MLflow ids in its run.json and
summary.json.

    harness sync runs/univtac__reference__default__pybullet__0__20261217T080000

Sending twice sends nothing twice (harness/runtime/records/outbox.py); `tracking_uri=` sends to
another server than the run's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.settings import StoreSettings
from harness.runtime.records.outbox import OUTBOX, pending, sync_outbox
from harness.runtime.records.tracking import resolve_tracking_uri


@dataclass
class SyncConfig(StoreSettings):
    run: str = ""

    def validate(self) -> None:
        super().validate()
        if not self.run:
            raise UsageError("sync needs a run: harness sync <run folder or name>")


def _folder(cfg: SyncConfig) -> Path:
    for folder in (Path(cfg.run), Path(cfg.output_dir) / cfg.run):
        if (folder / "run.json").is_file():
            return folder
    raise UsageError(f"no run folder {cfg.run!r} (nor under {cfg.output_dir})")


def _replace_ids(value, ids: dict[str, str]):
    if isinstance(value, dict):
        return {k: _replace_ids(v, ids) for k, v in value.items()}
    if isinstance(value, list):
        return [_replace_ids(v, ids) for v in value]
    return ids.get(value, value) if isinstance(value, str) else value


def run_sync(cfg: SyncConfig, echo=print) -> int:
    from mlflow.tracking import MlflowClient

    folder = _folder(cfg)
    outbox = folder / OUTBOX
    waiting = pending(outbox)
    if not waiting:
        echo(f"{folder.name}: nothing waits to be sent to MLflow")
        return 0
    state = json.loads((folder / "run.json").read_text())
    uri = cfg.tracking_uri or resolve_tracking_uri(
        state["config"]["tracking"].get("uri"), Path(state["config"]["output_dir"]))
    ids = sync_outbox(MlflowClient(uri), outbox)
    for name in ("run.json", "summary.json"):
        path = folder / name
        if path.exists():
            data = _replace_ids(json.loads(path.read_text()), ids)
            if name == "summary.json":
                data.setdefault("mlflow", {})["unsynced"] = 0
            path.write_text(json.dumps(data, indent=2, sort_keys=True))
    echo(f"{folder.name}: sent {waiting} MLflow operations to {uri}")
    return 0


COMMAND = Command("send the MLflow writes a run queued while its tracking server was\n"
                  "down (its mlflow_outbox/), once: harness sync RUN",
                  run_sync, SyncConfig, positional=("run",))
