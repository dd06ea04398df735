"""A tracking server that dies mid-run: the run goes on and finishes, what it could not
send waits in the run folder, and `harness sync` sends it once the server is back, without
duplicates; the MLflow runs then hold what an uninterrupted run's would."""

import json
import os
import subprocess
import sys
import time

import pytest

from tests.harness_cli import harness
from tests.mlflow_server import free_port, serve, stop

pytestmark = pytest.mark.slow


def test_a_run_outlives_its_tracking_server_and_sync_sends_the_rest_once(tmp_path):
    from mlflow.tracking import MlflowClient

    store, out, port = tmp_path / "server", tmp_path / "out", free_port()
    store.mkdir()
    uri = f"http://127.0.0.1:{port}"
    server = serve(f"sqlite:///{store / 'server.db'}", port, store / "server.log",
                   store / "artifacts")
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["MLFLOW_HTTP_REQUEST_MAX_RETRIES"] = "0"  # fail fast: the test waits on nothing
    run = subprocess.Popen([sys.executable, "-m", "harness", "run", "tasks=[lift_can,insert_tube]",
                            "episodes=3", "videos=0", "executor=serial", "progress_bar=false",
                            f"tracking.uri={uri}", f"output_dir={out}", "run_name=r"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    state = out / "r" / "run.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # kill the server once the run's parent exists
        if state.exists() and json.loads(state.read_text()).get("parent_run_id"):
            break
        time.sleep(0.05)
    stop(server)
    stdout, stderr = run.communicate(timeout=300)
    assert run.returncode == 0, stderr
    summary = json.loads((out / "r" / "summary.json").read_text())
    waiting = summary["mlflow"]["unsynced"]
    assert waiting > 0 and "harness sync" in stdout
    assert len((out / "r" / "journal.jsonl").read_text().splitlines()) == 6  # nothing lost

    server = serve(f"sqlite:///{store / 'server.db'}", port, store / "server.log",
                   store / "artifacts")
    try:
        for attempt in range(2):  # the second sends nothing
            res = harness("sync", str(out / "r"), cwd=tmp_path, env_extra=env)
            assert res.returncode == 0, res.stderr
            assert (f"sent {waiting} MLflow operations" if attempt == 0 else
                    "nothing waits") in res.stdout
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name("univtac")
        runs = client.search_runs([exp.experiment_id])
        synced = json.loads((out / "r" / "summary.json").read_text())
        parent = client.get_run(synced["mlflow"]["parent_run_id"])
        assert parent.info.status == "FINISHED"
        assert parent.data.metrics["eval/mean_success_rate"] == summary["mean_success_rate"]
        children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") ==
                    parent.info.run_id]
        assert sorted(c.data.tags["task"] for c in children) == ["insert_tube", "lift_can"]
        assert len(runs) == 3  # the parent and one child per task: none twice
        for c in children:
            task = c.data.tags["task"]
            assert c.data.metrics["eval/success_rate"] == summary["tasks"][task]["success_rate"]
            assert synced["tasks"][task]["mlflow_run_id"] == c.info.run_id
            assert {"episodes.csv", "episodes.json"} <= {
                a.path for a in client.list_artifacts(c.info.run_id)}  # files sent too
    finally:
        stop(server)
