"""The identity benchmark finds a changed episode (benchmarks/identity.py)."""

import json
import subprocess
import sys


def _identity(*args, cwd):
    return subprocess.run([sys.executable, "-m", "benchmarks.identity", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_identical_files_pass_and_a_changed_episode_is_named(tmp_path):
    before = tmp_path / "before.json"
    res = _identity("write", str(before), "--sims", "pybullet", "--episodes", "1",
                    cwd=None)
    assert res.returncode == 0, res.stderr
    assert _identity("compare", str(before), str(before), cwd=None).returncode == 0
    records = json.loads(before.read_text())
    assert len(records["pybullet/reference"]) == 10  # one per task
    records["pybullet/reference"][3]["progress"] += 1e-12
    after = tmp_path / "after.json"
    after.write_text(json.dumps(records))
    res = _identity("compare", str(before), str(after), cwd=None)
    assert res.returncode == 1
    task = records["pybullet/reference"][3]["task"]
    assert "9/10 identical" in res.stdout and f"{task} episode 0" in res.stdout
