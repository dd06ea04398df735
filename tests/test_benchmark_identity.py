"""The identity benchmark's episodes, compared by scripts/same_outcomes.py, find a changed
episode (benchmarks/identity.py)."""

import json
import subprocess
import sys
from pathlib import Path

SAME_OUTCOMES = str(Path(__file__).resolve().parents[1] / "scripts" / "same_outcomes.py")


def _run(*args):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True,
                          timeout=300)


def test_identical_folders_pass_and_a_changed_episode_is_named(tmp_path):
    before, after = tmp_path / "before", tmp_path / "after"
    res = _run("-m", "benchmarks.identity", str(before), "--sims", "pybullet",
               "--episodes", "1")
    assert res.returncode == 0, res.stderr
    assert _run(SAME_OUTCOMES, str(before), str(before)).returncode == 0
    lines = (before / "pybullet__reference" / "journal.jsonl").read_text().splitlines()
    assert len(lines) == 10  # one per task
    records = [json.loads(line) for line in lines]
    records[3]["progress"] += 1e-12
    (after / "pybullet__reference").mkdir(parents=True)
    (after / "pybullet__reference" / "journal.jsonl").write_text(
        "".join(json.dumps(r) + "\n" for r in records))
    res = _run(SAME_OUTCOMES, str(before), str(after))
    assert res.returncode == 1
    task = records[3]["task"]
    (row,) = [line for line in res.stdout.splitlines() if line.strip().startswith(task)]
    assert "differing   1" in row and "1 episodes differ" in res.stdout
    # a folder that already holds journals is refused, naming it
    res = _run("-m", "benchmarks.identity", str(before), "--sims", "pybullet")
    assert res.returncode == 2 and "already holds episode journals" in res.stderr
