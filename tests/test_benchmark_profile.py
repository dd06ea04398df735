"""The profile benchmark runs and prints its figures (a smoke test: it judges nothing)."""

import subprocess
import sys


def test_the_profile_prints_the_rate_the_engine_share_and_the_functions():
    res = subprocess.run([sys.executable, "-m", "benchmarks.profile", "--task", "lift_can",
                          "--episodes", "1", "--top", "5"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    head = res.stdout.splitlines()[0]
    assert head.startswith("=== reference on lift_can (pybullet): 1 episodes, ")
    assert "steps/s; the engine's step" in head and "tottime" in res.stdout
