"""`executor.address=` on a real multi-node Ray cluster: a head and two worker nodes, each
its own raylet on 127.0.0.1 (Ray's own ray.cluster_utils.Cluster). The run's actors fill
the cluster's three CPUs, its episodes land on every node, and a node removed mid-run
costs only the job it held, which runs again on another: the run equals the
single-machine run episode by episode."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.harness_cli import harness

RUN = ["protocol=smoke", "episodes=5", "videos=0", "progress_bar=false"]  # 35 episodes


def episodes(folder: Path) -> list[dict]:
    rows = [json.loads(x) for x in (folder / "journal.jsonl").read_text().splitlines()]
    return sorted(({k: v for k, v in r.items() if k != "seconds"} for r in rows),
                  key=lambda r: (r["task"], r["index"]))


@pytest.fixture
def cluster():
    pytest.importorskip("ray")
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    from ray.cluster_utils import Cluster

    # a node's death is noticed within ~1.5 s instead of Ray's default 15 s
    head = {"num_cpus": 1, "node_ip_address": "127.0.0.1", "include_dashboard": False,
            "_system_config": {"health_check_period_ms": 500,
                               "health_check_failure_threshold": 3}}
    c = Cluster(initialize_head=True, head_node_args=head)
    workers = [c.add_node(num_cpus=1, node_ip_address="127.0.0.1") for _ in range(2)]
    c.wait_for_nodes()
    yield c, workers
    c.shutdown()


@pytest.mark.slow
def test_a_cluster_run_with_a_node_removed_equals_the_single_machine_run(tmp_path, cluster):
    c, workers = cluster
    single = harness("run", *RUN, "executor=processes", f"output_dir={tmp_path}",
                     "run_name=single", cwd=tmp_path)
    assert single.returncode == 0, single.stderr

    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    log = tmp_path / "cluster.log"
    with log.open("w") as out:
        run = subprocess.Popen([sys.executable, "-m", "harness", "run", *RUN, "executor=ray",
                                f"executor.address={c.address}", f"output_dir={tmp_path}",
                                "run_name=cluster"], cwd=tmp_path, env=env, stdout=out,
                               stderr=subprocess.STDOUT)
        journal = tmp_path / "cluster" / "journal.jsonl"
        deadline = time.monotonic() + 300
        while run.poll() is None and time.monotonic() < deadline:  # a third of the way in
            if journal.exists() and len(journal.read_text().splitlines()) >= 12:
                c.remove_node(workers[1], allow_graceful=False)
                break
            time.sleep(0.1)
        assert run.wait(timeout=600) == 0, log.read_text()[-4000:]
    text = log.read_text()
    assert episodes(tmp_path / "cluster") == episodes(tmp_path / "single")
    # the three nodes ran episodes; the removed one's job ran again on another
    (placed,) = re.findall(r"ray: 35 jobs on (\d) node\(s\)", text)
    assert placed == "3", text[-3000:]
    assert "lost with its node" in text and "runs again on another" in text
