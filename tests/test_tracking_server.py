"""A team's tracking server: `mlflow server` on PostgreSQL with an artifact root it serves,
and N harness runs writing to it at once. Each run, each of its metrics and each of its
artifacts is on the server exactly once, as the run recorded it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.mlflow_server import free_port, serve, stop
from tests.postgres import binaries, start_postgres

pytestmark = pytest.mark.slow
RUNS = 4
TASKS = ("lift_can", "insert_tube")


@pytest.fixture
def postgres():
    if binaries() is None:
        pytest.skip("PostgreSQL is not installed (scripts/install-postgres.sh)")
    pytest.importorskip("psycopg")
    db = start_postgres()
    yield db
    db.stop()


def test_runs_started_together_write_to_a_postgres_backed_server_exactly_once(tmp_path,
                                                                               postgres):
    from mlflow.tracking import MlflowClient

    port, artifacts = free_port(), tmp_path / "artifacts"
    server = serve(postgres.uri, port, tmp_path / "server.log", artifacts, proxied=True,
                   workers=2)
    uri = f"http://127.0.0.1:{port}"
    try:
        env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
        out = tmp_path / "runs"
        procs = [subprocess.Popen([sys.executable, "-m", "harness", "run",
                                   f"tasks=[{','.join(TASKS)}]", "episodes=2", "videos=0",
                                   "executor=serial", "progress_bar=false",
                                   f"tracking.uri={uri}", f"run_name=r{i}", f"output_dir={out}"],
                                  cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True) for i in range(RUNS)]
        outputs = [p.communicate(timeout=600)[0] for p in procs]
        assert [p.returncode for p in procs] == [0] * RUNS, "\n".join(outputs)

        client = MlflowClient(uri)
        assert [e.name for e in client.search_experiments()].count("univtac") == 1
        exp = client.get_experiment_by_name("univtac").experiment_id
        every = client.search_runs([exp], max_results=1000)
        assert len(every) == RUNS * (1 + len(TASKS))  # a parent and a child per task, each once
        for i in range(RUNS):
            summary = json.loads((out / f"r{i}" / "summary.json").read_text())
            assert summary["mlflow"].get("unsynced", 0) == 0
            (parent,) = [r for r in every if r.info.run_name == f"r{i}"]
            assert parent.info.run_id == summary["mlflow"]["parent_run_id"]
            assert parent.info.status == "FINISHED"
            kids = [r for r in every if r.data.tags.get("mlflow.parentRunId") == parent.info.run_id]
            assert sorted(k.info.run_name for k in kids) == sorted(f"r{i}__{t}" for t in TASKS)
            for run in (parent, *kids):
                for key in run.data.metrics:  # one value each, never a repeated write
                    assert len(client.get_metric_history(run.info.run_id, key)) == 1, key
            assert parent.data.metrics["eval/mean_success_rate"] == pytest.approx(
                summary["mean_success_rate"])
            names = [a.path for a in client.list_artifacts(parent.info.run_id)]
            assert sorted(names) == ["config.json", "summary.json"]
            got = client.download_artifacts(parent.info.run_id, "summary.json", str(tmp_path))
            assert json.loads(open(got).read())["mean_success_rate"] == summary["mean_success_rate"]
            for kid in kids:
                names = sorted(a.path for a in client.list_artifacts(kid.info.run_id))
                assert names == ["episodes.csv", "episodes.json"]
        # the artifacts went through the server into its root, one copy each
        assert len(list(artifacts.rglob("summary.json"))) == RUNS
        assert len(list(artifacts.rglob("episodes.json"))) == RUNS * len(TASKS)
    finally:
        stop(server)
