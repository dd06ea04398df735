"""Executors return the same records whichever process runs an episode."""

from harness import executors
from harness.worker import EpisodeSpec, WorkerSpec

SPEC = WorkerSpec(sim="pybullet", method="reference")
EPISODES = [EpisodeSpec(t, i, 1_000_000 + i) for t in ("lift_can", "insert_tube")
            for i in range(2)]


def _key(records):
    return sorted((r.task, r.index, r.success, r.stop_reason, r.steps, round(r.progress, 12))
                  for r in records)


def test_processes_match_serial():
    serial = list(executors.run("serial", SPEC, EPISODES))
    parallel = list(executors.run("processes", SPEC, EPISODES, workers=2))
    assert len(parallel) == len(EPISODES)
    assert _key(serial) == _key(parallel)
