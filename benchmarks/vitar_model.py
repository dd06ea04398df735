"""A trained ViTaR for the speed benchmarks: a finished run's folder, or a smoke run trained
on the spot (the smoke protocol: a few minutes on 2 cores). Timing needs a real model, not
a good one: the episode cost is the same for any weights."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from harness.runtime.execution.worker import WorkerSpec

SMOKE_TASKS = ("lift_can", "insert_tube")


def train_smoke_vitar(where: Path, tasks: tuple[str, ...] = SMOKE_TASKS) -> Path:
    """`harness run method=vitar protocol=smoke` into `where`; the run's folder."""
    cmd = [sys.executable, "-m", "harness", "run", "method=vitar", "protocol=smoke",
           f"tasks=[{','.join(tasks)}]", f"output_dir={where}", "videos=0",
           f"tracking.uri=sqlite:///{where}/mlflow.db"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    runs = sorted(where.glob("*__vitar__*"))
    if not runs:
        raise RuntimeError(f"no vitar run folder under {where} after: {' '.join(cmd)}")
    return runs[-1]


def vitar_spec(run: Path, sim: str = "pybullet") -> WorkerSpec:
    """A worker that evaluates the ViTaR of a finished run folder, as the run did."""
    method = json.loads((run / "run.json").read_text())["config"]["method"]
    settings = {k: v for k, v in method.items() if k != "name"}
    return WorkerSpec(sim=sim, method="vitar",
                      method_config={**settings, "model_dir": str(run / "train")})


def trained_tasks(run: Path) -> list[str]:
    """The tasks a run trained on: its tasks=, or its suite's (tasks=null)."""
    config = json.loads((run / "run.json").read_text())["config"]
    return list(config["tasks"] or config["suite"]["tasks"])
