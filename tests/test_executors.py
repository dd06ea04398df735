"""Executors return the same results whichever process runs a job; jobs run themselves."""

from dataclasses import dataclass

import pytest

from harness.runtime.execution import executors, pool
from harness.runtime.execution.jobs import EpisodeJob, Job
from harness.runtime.execution.worker import WorkerSpec

SPEC = WorkerSpec(sim="pybullet", method="reference")
EPISODES = [EpisodeJob(t, i, 1_000_000 + i) for t in ("lift_can", "insert_tube")
            for i in range(2)]


@dataclass(frozen=True)
class HandOverHeight(Job):
    """A job of the test's own: the grasp height at a task's hand-over."""

    task: str
    seed: int

    def run(self, ctx):
        ctx.task(self.task).reset(ctx.sim, self.seed)
        return self.seed, float(ctx.sim.state().robot.ee_pose.p[2])


def _key(records):
    return sorted((r.task, r.index, r.success, r.stop_reason, r.steps, round(r.progress, 12))
                  for r in records)


def test_processes_match_serial():
    serial = list(executors.run("serial", SPEC, EPISODES))
    parallel = list(executors.run("processes", SPEC, EPISODES, workers=2))
    assert len(parallel) == len(EPISODES)
    assert _key(serial) == _key(parallel)


def test_a_new_kind_of_job_runs_on_the_workers_unchanged():
    jobs = [HandOverHeight("lift_can", 1_000_000 + i) for i in range(3)]
    serial = sorted(executors.run("serial", SPEC, jobs))
    parallel = sorted(executors.run("processes", SPEC, jobs, workers=2))
    assert serial == parallel and len({h for _, h in serial}) == 3


def test_an_episode_job_needs_a_method():
    spec = WorkerSpec(sim="pybullet", method=None)
    with pytest.raises(RuntimeError, match="needs a worker built with a method"):
        list(executors.run("serial", spec, EPISODES[:1]))


@dataclass(frozen=True)
class Misbehaves(Job):
    """Returns its index, unless told to die (SIGKILL of its own worker), hang or raise;
    `once` (a file) makes it misbehave only on its first try."""

    index: int
    how: str = ""
    once: str = ""
    retries_when_lost = 0  # it records its loss (failed below), as an episode does

    def run(self, ctx):
        import os
        import signal
        import time
        from pathlib import Path

        if self.how and not (self.once and Path(self.once).exists()):
            if self.once:
                Path(self.once).touch()
            if self.how == "die":
                os.kill(os.getpid(), signal.SIGKILL)
            if self.how == "hang":
                time.sleep(600)
            if self.how == "raise":
                raise ValueError("the simulator said no")
        return self.index

    def failed(self, reason):
        return ("lost", self.index, reason)


BARE = WorkerSpec(sim="pybullet", method=None)


def test_a_killed_worker_costs_only_its_job_and_the_others_finish():
    jobs = [Misbehaves(i, "die" if i == 2 else "") for i in range(6)]
    out = list(executors.run("processes", BARE, jobs, workers=2))
    assert sorted(r for r in out if isinstance(r, int)) == [0, 1, 3, 4, 5]
    (lost,) = [r for r in out if isinstance(r, tuple)]
    assert lost[:2] == ("lost", 2) and "worker died (signal SIGKILL)" in lost[2]


def test_a_lost_job_is_retried_on_a_fresh_worker_when_asked(tmp_path):
    jobs = [Misbehaves(0, "die", str(tmp_path / "died")), Misbehaves(1)]
    out = list(executors.run("processes", BARE, jobs, workers=1,
                             faults=pool.Faults(retries=1)))
    assert sorted(out) == [0, 1] and (tmp_path / "died").exists()


def test_a_hung_job_is_stopped_by_its_time_limit():
    import time

    t0 = time.monotonic()
    # 10 s: the quick job must not be timed out while a loaded machine starts its worker
    out = list(executors.run("processes", BARE, [Misbehaves(0, "hang"), Misbehaves(1)],
                             workers=2, faults=pool.Faults(job_timeout_s=10)))
    assert 1 in out and ("lost", 0, "timed out after 10 s; tried 1 time(s)") in out
    assert time.monotonic() - t0 < 60


class ScriptedPool(pool.Pool):
    """A one-worker pool without processes: each start reports `on_start(n)` (n: how many
    starts so far), after `build_s` seconds; a given job then answers at once."""

    def __init__(self, on_start, build_s=0.0):
        self.on_start, self.build_s, self.starts, self.news = on_start, build_s, 0, []

    def start(self, i):
        self.starts += 1
        self.news = [self.on_start(self.starts)]

    def give(self, i, job):
        self.job = job

    def wait(self, busy, timeout):
        import time

        if self.news:  # the build
            time.sleep(self.build_s)
            return [self.news.pop()]
        return [(0, pool.DONE, self.job.index)]

    def kill(self, i):
        pass

    def close(self, i):
        pass


def test_a_time_limit_counts_from_when_the_worker_is_built():
    slow = ScriptedPool(lambda n: (0, pool.READY, None), build_s=0.3)  # > the job's limit
    out = list(pool.drive(slow, [Misbehaves(0), Misbehaves(1)], 1,
                          pool.Faults(job_timeout_s=0.2)))
    assert out == [0, 1]


def test_an_exception_in_a_job_propagates_with_the_workers_traceback():
    with pytest.raises(pool.JobError, match="the simulator said no"):
        list(executors.run("processes", BARE, [Misbehaves(0, "raise")], workers=1))
    with pytest.raises(ValueError, match="retries must be an integer >= 0, got -1"):
        pool.Faults(retries=-1)


def test_a_lost_episode_is_an_error_record():
    rec = EPISODES[0].failed("worker died (signal SIGKILL)")
    assert (rec.task, rec.index, rec.seed, rec.stop_reason) == ("lift_can", 0, 1_000_000,
                                                                 "error")
    assert not rec.success and rec.error == "worker died (signal SIGKILL)"


@pytest.mark.slow
def test_a_smoke_suite_on_ray_equals_processes_episode_by_episode(tmp_path):
    pytest.importorskip("ray")
    import json

    from tests.harness_cli import harness

    journals = {}
    for ex in ("processes", "ray"):
        res = harness("run", "protocol=smoke", "videos=0", f"executor={ex}", "progress_bar=false",
                      f"output_dir={tmp_path}", f"run_name={ex}", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        lines = (tmp_path / ex / "journal.jsonl").read_text().splitlines()
        rows = [json.loads(x) for x in lines]
        journals[ex] = sorted(({k: v for k, v in r.items() if k != "seconds"} for r in rows),
                              key=lambda r: (r["task"], r["index"]))
    assert len(journals["ray"]) == 21 and journals["ray"] == journals["processes"]


@pytest.mark.slow
def test_a_killed_ray_actor_costs_only_its_job():
    pytest.importorskip("ray")
    jobs = [Misbehaves(i, "die" if i == 1 else "") for i in range(4)]
    out = list(executors.run("ray", BARE, jobs, workers=2))
    assert sorted(r for r in out if isinstance(r, int)) == [0, 2, 3]
    (lost,) = [r for r in out if isinstance(r, tuple)]
    assert lost[:2] == ("lost", 1) and "worker died" in lost[2]




def dies_while_building(deaths):
    """A pool whose worker is killed while it is being built its first `deaths` starts."""
    return ScriptedPool(lambda n: (0, pool.READY, None) if n > deaths else
                        (0, pool.UNBUILT, "worker died (signal SIGKILL) before it was built"))


def test_a_worker_killed_while_it_is_built_is_built_again_and_its_job_runs():
    fake = dies_while_building(1)
    assert list(pool.drive(fake, [Misbehaves(0), Misbehaves(1)], 1, pool.Faults())) == [0, 1]
    assert fake.starts == 2
    with pytest.raises(pool.JobError, match="before it was built \\(2 times in a row\\)"):
        list(pool.drive(dies_while_building(2), [Misbehaves(0)], 1, pool.Faults()))


def test_a_worker_that_cannot_be_built_stops_the_run_with_its_reason():
    spec = WorkerSpec(sim="pybullet", method="reference", engine={"bogus": 1})
    with pytest.raises(pool.JobError, match="could not start: ValueError: unknown pybullet"):
        list(executors.run("processes", spec, EPISODES[:2], workers=1))


@dataclass(frozen=True)
class Unrecorded(Job):
    """A job with no record of its loss (as training is): dies on its first try."""

    once: str

    def run(self, ctx):
        import os
        import signal
        from pathlib import Path

        if not Path(self.once).exists():
            Path(self.once).touch()
            os.kill(os.getpid(), signal.SIGKILL)
        return "trained"


def test_a_job_without_a_record_of_its_loss_is_retried_once_by_default(tmp_path):
    out = list(executors.run("processes", BARE, [Unrecorded(str(tmp_path / "died"))],
                             workers=1))
    assert out == ["trained"] and (tmp_path / "died").exists()


@dataclass(frozen=True)
class WhichProcess(Job):
    """Its index and the id of the process that ran it."""

    index: int

    def run(self, ctx):
        import os

        return self.index, os.getpid()


def test_a_session_runs_its_batches_on_the_same_workers():
    workers = executors.session("processes", BARE, workers=2)
    try:
        first = list(workers.run([WhichProcess(i) for i in range(4)]))
        second = list(workers.run([WhichProcess(i) for i in range(4, 6)]))
        abandoned = workers.run([WhichProcess(i) for i in range(6, 10)])
        next(abandoned)  # left unfinished: the next batch takes its workers back
        third = list(workers.run([Misbehaves(10), Misbehaves(11, "die"), Misbehaves(12)]))
    finally:
        workers.close()
    assert sorted(i for i, _ in first + second) == list(range(6))
    assert {pid for _, pid in second} <= {pid for _, pid in first}  # built once
    assert sorted(r for r in third if isinstance(r, int)) == [10, 12]  # a death costs one job
    assert not workers.running


def test_a_session_refuses_a_bad_executor_before_starting_anything():
    with pytest.raises(Exception, match="executor"):
        executors.session("threads", BARE)
    with pytest.raises(ValueError, match="executor.workers must be >= 1, got -1"):
        executors.session("processes", BARE, workers=-1)


DRIVER = """
import sys
from harness.runtime.execution import executors
from tests.test_executors import BARE, Misbehaves
for _ in executors.run("processes", BARE, [Misbehaves(0, "hang"), Misbehaves(1, "hang")],
                       workers=2):
    pass
"""


def test_workers_die_with_a_killed_driver(tmp_path):
    """A driver killed mid-job (SIGKILL: no clean-up runs) leaves no worker running."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    driver = subprocess.Popen([sys.executable, "-c", DRIVER], cwd=root,
                              env={**os.environ, "PYTHONPATH": str(root)})

    def workers() -> list[int]:
        found = []
        for proc in Path("/proc").iterdir():
            try:
                if proc.name.isdigit() and int((proc / "stat").read_text().split()[3]) \
                        == driver.pid and b"spawn_main" in (proc / "cmdline").read_bytes():
                    found.append(int(proc.name))
            except OSError:
                pass
        return found

    deadline = time.monotonic() + 120
    while len(workers()) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    spawned = workers()
    assert len(spawned) == 2
    time.sleep(3)  # both are built and hanging in their jobs
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    deadline = time.monotonic() + 10
    alive = spawned
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [p for p in spawned if Path(f"/proc/{p}").exists()
                 and (Path(f"/proc/{p}/stat").read_text().split()[2] != "Z")]
    assert not alive, f"workers {alive} outlived their driver"
