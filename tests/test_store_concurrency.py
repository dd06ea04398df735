"""Many writers, one embedded store: runs started together on a new SQLite store all
finish (MLflow's migrations run once, under the lock beside the store; a locked database
is waited for)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow


def test_four_runs_started_together_on_a_new_store_all_finish(tmp_path):
    from mlflow.tracking import MlflowClient

    out = tmp_path / "runs"
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    procs = [subprocess.Popen([sys.executable, "-m", "harness", "run", "tasks=[lift_can]",
                               "episodes=1", "videos=0", "executor=serial",
                               "progress_bar=false", f"run_name=r{i}", f"output_dir={out}"],
                              cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True) for i in range(4)]
    outputs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, "\n".join(outputs)
    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    experiments = [e.name for e in client.search_experiments()]
    assert experiments.count("univtac") == 1
    runs = client.search_runs([client.get_experiment_by_name("univtac").experiment_id])
    parents = sorted(r.info.run_name for r in runs if "mlflow.parentRunId" not in r.data.tags)
    assert parents == ["r0", "r1", "r2", "r3"]
