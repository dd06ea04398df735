"""A real `mlflow server` for the tests that need one, on 127.0.0.1 and a free port."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(backend_uri: str, port: int, log: Path, artifacts: Path | None = None,
          wait_s: float = 120.0, proxied: bool = False, workers: int = 1) -> subprocess.Popen:
    """The server, once its /health answers; its output goes to `log`. Job execution (the
    server's background job runner, for GenAI jobs) is off: the harness never uses it, and
    its consumer processes cost ~4 s of each start. `proxied`: the clients send their
    artifacts through the server (`--artifacts-destination`), as a team's server is run,
    instead of writing to the artifact root themselves."""
    cmd = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", backend_uri,
           "--host", "127.0.0.1", "--port", str(port), "--workers", str(workers)]
    if artifacts is not None:
        cmd += ["--artifacts-destination" if proxied else "--default-artifact-root",
                str(artifacts)]
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
    with open(log, "a") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)  # its own group: stop() ends all
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        try:
            if urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=2).read() \
                    == b"OK":
                return proc
        except OSError:
            time.sleep(0.3)
    stop(proc)
    raise AssertionError(f"mlflow server did not come up: {log.read_text()[-2000:]}")


def stop(proc: subprocess.Popen) -> None:
    """The server and its uvicorn workers, at once."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()
