"""A run survives what kills workers: SIGKILL of one worker mid-suite costs only its
episode (recorded as an error, or run again with executor.retries=1), against the same run
uninterrupted. (A hung job stopped by executor.job_timeout_s: tests/test_executors.py.)"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

BASE = ["run", "tasks=[lift_can]", "episodes=10",  # enough left to kill a worker mid-run
        "videos=0", "executor.workers=2"]


def start(out: Path, name: str, *extra: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    return subprocess.Popen([sys.executable, "-m", "harness", *BASE, *extra,
                             f"output_dir={out}", f"run_name={name}", "progress_bar=false"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def records(out: Path, name: str) -> dict:
    lines = (out / name / "journal.jsonl").read_text().splitlines()
    recs = [json.loads(line) for line in lines]
    return {(r["task"], r["index"]): {k: v for k, v in r.items() if k != "seconds"}
            for r in recs}


def workers_of(pid: int) -> list:
    import psutil

    return [p for p in psutil.Process(pid).children(recursive=True)
            if "spawn_main" in " ".join(p.cmdline())]


def kill_a_worker_once_episodes_run(proc: subprocess.Popen, journal: Path) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if journal.exists() and journal.read_text().count("\n") >= 2:
            victims = workers_of(proc.pid)
            if victims:
                victims[0].send_signal(signal.SIGKILL)
                return
        time.sleep(0.05)
    raise AssertionError("the run never got going")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults")
    proc = start(out, "whole")
    assert proc.wait(300) == 0, proc.stderr.read()
    return out, records(out, "whole")


@pytest.mark.parametrize("retries", [0, 1])
def test_a_killed_worker_costs_at_most_its_episode(uninterrupted, retries):
    out, whole = uninterrupted
    name = f"killed_{retries}"
    proc = start(out, name, f"executor.retries={retries}")
    kill_a_worker_once_episodes_run(proc, out / name / "journal.jsonl")
    code, stderr = proc.wait(300), proc.stderr.read()
    assert code == 0, stderr
    got = records(out, name)
    assert sorted(got) == sorted(whole)  # no episode lost or duplicated
    errors = [k for k, r in got.items() if r["stop_reason"] == "error"]
    # A worker still being built (episodes are fast: one worker can journal two before the
    # other is up) has run nothing: it is built again and the run says so.
    rebuilt = "before it was built; building it again" in stderr
    if retries or rebuilt:  # run again on a fresh worker, or never started: the very run
        assert got == whole
    else:
        assert len(errors) == 1, got  # the killed worker's episode, and no other
        assert all("worker died (signal SIGKILL)" in got[k]["error"] for k in errors)
        assert {k: r for k, r in got.items() if k not in errors} == {
            k: r for k, r in whole.items() if k not in errors}
    summary = json.loads((out / name / "summary.json").read_text())
    assert summary["num_errors"] == len(errors)
