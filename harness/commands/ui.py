"""`harness ui [port=5000] [KEY=VALUE ...]`: the MLflow UI on the store a run with these
overrides would use."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import compose
from harness.runtime.records.tracking import resolve_tracking_uri


def open_ui(overrides: list[str]) -> int:
    port = "5000"
    rest = []
    for ov in overrides:
        if ov.startswith("port="):
            port = ov.split("=", 1)[1]
        else:
            rest.append(ov)
    cfg = compose(rest)
    uri = resolve_tracking_uri(cfg["tracking"].get("uri"), Path(cfg["output_dir"]))
    print(f"MLflow UI for {uri} on http://127.0.0.1:{port}")
    # the server's GenAI job runner: the harness never queues a job, and it costs ~4 s a start
    os.environ.setdefault("MLFLOW_SERVER_ENABLE_JOB_EXECUTION", "false")
    os.execvp(sys.executable, [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri,
                               "--host", "127.0.0.1", "--port", port])
    return 0  # not reached


COMMAND = Command("open the MLflow UI on the store a run would use (port=5000)", open_ui)
