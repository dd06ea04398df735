"""`python -m benchmarks.baselines`: the whole set of baselines one run after the other,
here at smoke size; a bad override is refused before anything runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def baselines(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run([sys.executable, "-m", "benchmarks.baselines", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_two_tiny_baselines_run_share_the_demos_and_publish_their_times(tmp_path):
    out = tmp_path / "out"
    res = baselines(f"output_dir={out}", "protocol=smoke", "tasks=[lift_can]", "episodes=2",
                    "executor=serial", "progress_bar=false", "videos=0", "--methods",
                    "method=act method.demos=2 method.steps=5",
                    "method=tactile_vla method.demos=2 method.steps=5",
                    "--publish", str(tmp_path / "set.md"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    page = (tmp_path / "set.md").read_text()
    assert "| act (demos=2,steps=5) |" in page and "| tactile_vla (demos=2,steps=5) |" in page
    assert "| **all** |" in page and "(paper, not run here)" in page
    # only the tasks that ran, the paper's rows cut to them
    assert "| method | lift_can | mean |" in page
    assert "| ViTaR (paper, not run here) | 0.44 |" in page
    # one demonstrations file serves both methods
    assert len(list((out / "datasets").glob("demos_lift_can_*.hdf5"))) == 1
    # a page from finished runs alone: nothing runs again
    runs = sorted(p for p in out.iterdir() if (p / "summary.json").exists())
    res = baselines("--methods", "--with", *map(str, runs), "--publish",
                    str(tmp_path / "again.md"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    again = (tmp_path / "again.md").read_text()
    assert "| act (demos=2,steps=5) |" in again and len(runs) == 2
    assert sorted(p.name for p in out.iterdir() if (p / "summary.json").exists()) == \
        [p.name for p in runs]


def test_a_page_needs_a_run(tmp_path):
    res = baselines("--methods", cwd=tmp_path)
    assert res.returncode != 0 and "no run to tabulate" in res.stderr


def test_a_bad_override_is_refused_before_any_run(tmp_path):
    res = baselines(f"output_dir={tmp_path / 'out'}", "--methods", "method=act",
                    "method=act method.stepz=3", cwd=tmp_path)
    assert res.returncode != 0
    assert "unknown method (act) setting 'method.stepz'" in res.stderr
    assert not (tmp_path / "out").exists()
