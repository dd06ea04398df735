"""`harness benchmark` and the reports' one-commit rule: the cells' order, the refusal of
mixed commits (benchmark, its report and `harness report`), and a killed benchmark that
resumes without redoing a finished run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness.kernel.types import EpisodeRecord
from harness.pipeline.benchmark import BenchmarkState, benchmark_plan, plan_cells
from harness.pipeline.benchmark_report import write_benchmark_report
from harness.pipeline.plan import ConfigError
from tests.harness_cli import harness

TASKS = ("lift_can", "put_bottle")


def fake_run(root: Path, entry: str, seed: int, commit: str, rates: dict[str, float],
             n: int = 20) -> Path:
    """A finished run folder as the report reads it: summary.json and journal.jsonl."""
    folder = root / f"bench__pybullet__{entry}__t{seed}"
    folder.mkdir(parents=True)
    records = [EpisodeRecord(t, i, 1_000_000 + i, i < rates[t] * n, False,
                             "success" if i < rates[t] * n else "horizon", 10, 0.5, 0.1)
               for t in TASKS for i in range(n)]
    (folder / "journal.jsonl").write_text("".join(json.dumps(r.to_dict()) + "\n"
                                                  for r in records))
    (folder / "summary.json").write_text(json.dumps({
        "run_name": folder.name, "suite": "univtac", "sim": "pybullet", "method": entry,
        "variant": "default", "seed": 0, "train_seed": seed, "commit": commit,
        "episodes_per_task": n, "tasks": {t: {} for t in TASKS},
        "numerics": {"portable": "x86-64-v3"},
        "timing": {"training_s": 10.0, "evaluation_s": 2.0},
        "training_cost": {"sim_steps": 1000 * (seed + 1), "gradient_steps": 50}}))
    return folder


def test_cells_run_the_reference_first_then_seed_by_seed():
    entries = benchmark_plan()["entries"]
    cells = plan_cells("univtac", ["pybullet"], {"vitar": 2, "reference": 1, "act": 2}, None,
                       entries)
    assert [(c.entry, c.train_seed) for c in cells] == [
        ("reference", 0), ("vitar", 0), ("act", 0), ("vitar", 1), ("act", 1)]
    cells = plan_cells("univtac", ["pybullet"], {"reference": 1, "vitar": 1}, [4, 7], entries)
    assert [(c.entry, c.train_seed) for c in cells] == [
        ("reference", 0), ("vitar", 4), ("vitar", 7)]
    assert cells[1].run_name("b") == "b__pybullet__vitar__t4"


def test_the_time_left_comes_from_each_entrys_finished_runs(tmp_path):
    from harness.pipeline.benchmark import time_left

    entries = benchmark_plan()["entries"]
    cells = plan_cells("univtac", ["pybullet"], {"reference": 1, "vitar": 3, "act": 2}, None,
                       entries)  # reference, vitar t0, act t0, vitar t1, act t1, vitar t2
    state = BenchmarkState.open(tmp_path, "b", "1" * 40, allow_mixed=False)
    state.record(cells[0], "r", status="finished", seconds=90.0)
    state.record(cells[1], "v0", status="finished", seconds=400.0)
    state.record(cells[2], "a0", status="failed", seconds=50.0)  # a failure says nothing
    assert time_left(state, cells[2:]) == (800.0, 2)  # vitar t1, t2; act t0, t1 unknown
    state.record(cells[3], "v1", status="finished", seconds=500.0)
    assert time_left(state, cells[4:]) == (450.0, 1)


def test_report_refuses_runs_of_several_commits_unless_allowed(tmp_path):
    runs = [fake_run(tmp_path, "vitar", 0, "a" * 40, {"lift_can": 0.9, "put_bottle": 0.5}),
            fake_run(tmp_path, "vitar", 1, "a" * 40, {"lift_can": 0.8, "put_bottle": 0.6}),
            fake_run(tmp_path, "act", 0, "b" * 40, {"lift_can": 0.5, "put_bottle": 0.2})]
    page = tmp_path / "report.md"
    with pytest.raises(ConfigError, match="several commits") as err:
        write_benchmark_report("bench", "a" * 40, runs, page)
    assert "a" * 40 in str(err.value) and "b" * 40 in str(err.value)
    assert not page.exists()
    text = write_benchmark_report("bench", "a" * 40, runs, page, allow_mixed=True).read_text()
    assert "| vitar | 2 | 0.85 (0.80-0.90) | 0.55 (0.50-0.60) | 0.700 |" in text
    assert "aaaaaaaaaa |" in text and "bbbbbbbbbb |" in text  # each row names its commit
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["sims"]["pybullet"]["entries"]["act"]["vs_vitar"]["paired"]["pairs"] == 40
    assert data["sims"]["pybullet"]["entries"]["vitar"]["cost"]["sim_steps"] == 1500


def test_wall_times_come_from_runs_that_had_the_machine_to_themselves(tmp_path):
    runs = [fake_run(tmp_path, "vitar", s, "a" * 40, {"lift_can": 0.5, "put_bottle": 0.5})
            for s in (0, 1)]
    runs += [fake_run(tmp_path, "act", 0, "a" * 40, {"lift_can": 0.4, "put_bottle": 0.3})]

    def load(folder, wall, is_shared):
        summary = json.loads((folder / "summary.json").read_text())
        summary["timing"]["training_s"] = wall
        summary["machine_load"] = {"mean": 4.0 if is_shared else 2.1, "shared": is_shared}
        (folder / "summary.json").write_text(json.dumps(summary))

    load(runs[0], 100.0, False)
    load(runs[1], 300.0, True)  # vitar's second seed ran beside other work
    load(runs[2], 500.0, True)  # act's only seed too
    text = write_benchmark_report("bench", "a" * 40, runs, tmp_path / "r.md").read_text()
    cost = {line.split(" | ")[0]: line for line in text.splitlines()
            if line.startswith(("| vitar |", "| act |")) and line.count("|") == 9}
    assert "| 100 | 2 |" in cost["| vitar"] and "†" not in cost["| vitar"]
    assert "| 500 † | 2 † |" in cost["| act"]
    assert "†: every run of the entry shared the machine" in text


def test_report_refuses_a_dirty_tree(tmp_path):
    runs = [fake_run(tmp_path, "vitar", 0, "c" * 40 + "-dirty", {"lift_can": 1, "put_bottle": 1})]
    with pytest.raises(ConfigError, match="dirty tree"):
        write_benchmark_report("bench", "c" * 40, runs, tmp_path / "r.md")


def test_a_published_page_does_not_make_the_tree_dirty_but_a_code_change_does(tmp_path):
    # a benchmark rewrites docs/results/ pages while its later runs still start: those
    # must keep the clean commit; a change to code must not
    from harness.runtime.records.tracking import git_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    (tmp_path / "docs" / "results").mkdir(parents=True)
    (tmp_path / "docs" / "results" / "page.md").write_text("old\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    head = git_commit(tmp_path)
    assert len(head) == 40
    (tmp_path / "docs" / "results" / "page.md").write_text("new\n")
    assert git_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(tmp_path) == head + "-dirty"


def test_a_benchmark_started_at_one_commit_refuses_another(tmp_path):
    BenchmarkState.open(tmp_path, "b", "1" * 40, allow_mixed=False)
    with pytest.raises(ConfigError, match="was started at commit 1111111111"):
        BenchmarkState.open(tmp_path, "b", "2" * 40, allow_mixed=False)
    assert BenchmarkState.open(tmp_path, "b", "2" * 40, allow_mixed=True).commit == "1" * 40
    with pytest.raises(ConfigError, match="uncommitted changes"):
        BenchmarkState.open(tmp_path / "new", "b", "3" * 40 + "-dirty", allow_mixed=False)


def test_harness_report_refuses_runs_of_several_commits(tmp_path):
    from mlflow.tracking import MlflowClient

    out = tmp_path / "runs"
    for name in ("r1", "r2"):
        res = harness("run", "method=reference", "tasks=[lift_can]", "episodes=1", "videos=0",
                      "variant=" + name, f"run_name={name}", f"output_dir={out}",
                      cwd=tmp_path)
        assert res.returncode == 0, res.stderr
    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("univtac").experiment_id])
    commits = {"r1": "d" * 40, "r2": "e" * 40}
    for run in runs:
        if run.info.run_name in commits:
            client.set_tag(run.info.run_id, "git_commit", commits[run.info.run_name])
    res = harness("report", f"stores=[{out}]", f"output={tmp_path / 'rep'}", "log=false",
                  cwd=tmp_path)
    assert res.returncode == 2 and "several commits" in res.stderr
    assert "d" * 40 + ": r1" in res.stderr and "e" * 40 + ": r2" in res.stderr
    res = harness("report", f"stores=[{out}]", f"output={tmp_path / 'rep'}", "log=false",
                  "allow_mixed=true", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "rep" / "report.md").read_text()
    assert f"| r1 | {'d' * 40} |" in text and f"| r2 | {'e' * 40} |" in text


def test_bad_benchmark_settings_name_the_value(tmp_path):
    res = harness("benchmark", "methods=[vitar,nope]", cwd=tmp_path)
    assert res.returncode == 2 and "unknown benchmark entry ['nope']" in res.stderr
    res = harness("benchmark", "table=univtac_pybullet", "methods=[vitar_over_act]",
                  cwd=tmp_path)
    assert res.returncode == 2 and "has no entry ['vitar_over_act']" in res.stderr
    res = harness("benchmark", "pages=[speed,nope]", cwd=tmp_path)
    assert res.returncode == 2 and "unknown page ['nope']; valid: all, speed" in res.stderr
    res = harness("benchmark", "pages=[speed]", "table=univtac_pybullet", cwd=tmp_path)
    assert res.returncode == 2 and "not both" in res.stderr
    res = harness("benchmark", "portable=v9", cwd=tmp_path)
    assert res.returncode == 2 and "unknown portable 'v9'" in res.stderr
    assert not (tmp_path / "runs").exists()


def test_only_the_whole_table_publishes_to_its_page():
    # a part of a table (a smoke, some entries) must not overwrite the table's page
    from harness.commands.benchmark import BenchmarkConfig, _table_page

    said: list[str] = []
    whole = BenchmarkConfig(table="univtac_pybullet")
    assert _table_page(whole, said.append) == "docs/results/univtac_pybullet.md"
    assert _table_page(BenchmarkConfig(table="univtac_pybullet", name="univtac_pybullet"),
                       said.append) == "docs/results/univtac_pybullet.md"
    assert not said
    for part in ({"methods": ["act"]}, {"seeds": [0]}, {"overrides": ["protocol=smoke"]},
                 {"name": "smoke"}):
        assert _table_page(BenchmarkConfig(table="univtac_pybullet", **part),
                           said.append) is None
    assert len(said) == 4 and "not published to docs/results/univtac_pybullet.md" in said[0]
    assert "methods=['act']" in said[0]
    assert _table_page(BenchmarkConfig(), said.append) is None


@pytest.mark.slow
def test_a_killed_benchmark_resumes_without_redoing_a_finished_run(tmp_path):
    out = tmp_path / "runs"
    args = [sys.executable, "-m", "harness", "benchmark", "name=kill",
            "methods=[reference,expert]", "overrides=[protocol=smoke,'tasks=[lift_can]',"
            "episodes=2,videos=0,executor=serial]", f"output_dir={out}", "allow_mixed=true"]
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    proc = subprocess.Popen(args, cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    first = out / "kill__pybullet__reference__t0"
    state = out / "benchmarks" / "kill" / "benchmark.json"
    deadline = time.time() + 240
    # kill it once the first run has finished and the second one has started
    while time.time() < deadline:
        cells = json.loads(state.read_text())["cells"] if state.exists() else {}
        if cells.get("univtac/pybullet/expert/t0", {}).get("status") == "running":
            break
        assert proc.poll() is None, proc.stdout.read()
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = (first / "summary.json").stat().st_mtime_ns
    journal = (first / "journal.jsonl").read_text()

    res = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "univtac/pybullet/reference/t0: finished earlier, kept" in res.stdout
    assert (first / "summary.json").stat().st_mtime_ns == finished  # not redone
    assert (first / "journal.jsonl").read_text() == journal
    second = json.loads((out / "kill__pybullet__expert__t0" / "summary.json").read_text())
    assert second["tasks"]["lift_can"]["episodes"] == 2
    cells = json.loads(state.read_text())["cells"]
    assert cells["univtac/pybullet/reference/t0"]["attempts"] == 1
    assert "Benchmark kill" in (out / "benchmarks" / "kill" / "report.md").read_text()


def test_every_table_of_the_benchmark_composes():
    """Each cell's `harness run` config composes: no unknown entry, key or value in
    conf/benchmark.yaml waits to fail hours into a benchmark."""
    from harness.commandline.compose import compose

    plan = benchmark_plan()
    from harness.kernel.catalog import SIMS

    distinct = {}  # one composition per entry (its simulator and seed change no key)
    for name, table in plan["tables"].items():
        assert set(table["seeds"]) <= set(plan["entries"]), name
        assert table.get("focus", "vitar") in table["seeds"], name
        assert set(table["sims"]) <= set(SIMS.names()), name
        for cell in plan_cells(table["suite"], table["sims"], table["seeds"], None,
                               plan["entries"]):
            distinct.setdefault(cell.entry, cell)
    for cell in distinct.values():
        cfg = compose([f"suite={cell.suite}", f"sim={cell.sim}", f"method={cell.method}",
                       *cell.overrides, f"train_seed={cell.train_seed}"])
        assert cfg["method"]["name"] == cell.method


def test_pages_wait_for_their_tables_and_are_made_once(tmp_path):
    from harness.pipeline.benchmark import Page, run_pages

    out = tmp_path / "runs"
    state = BenchmarkState.open(out / "benchmarks" / "pages", "pages", "f" * 40, False)
    marker = tmp_path / "made.txt"
    pages = [Page("waits", ("python", "-c", "print(1)"), ("univtac_pybullet",)),
             Page("made", ("python", "-c", f"open({str(marker)!r}, 'a').write('x')"))]
    said: list[str] = []
    outcomes = run_pages(state, pages, out, dict(os.environ), said.append)
    assert [o["status"] for o in outcomes] == ["waiting", "finished"]
    assert outcomes[0]["waits_for"] == ["univtac_pybullet"] and marker.read_text() == "x"
    (out / "benchmarks" / "univtac_pybullet").mkdir(parents=True)
    (out / "benchmarks" / "univtac_pybullet" / "outcomes.json").write_text(
        json.dumps([{"status": "finished"}]))
    state = BenchmarkState.open(out / "benchmarks" / "pages", "pages", "f" * 40, False)
    outcomes = run_pages(state, pages, out, dict(os.environ), said.append)
    assert [o["status"] for o in outcomes] == ["finished", "finished"]
    assert marker.read_text() == "x"  # made once
    assert "benchmark: page made: made earlier, kept" in said
