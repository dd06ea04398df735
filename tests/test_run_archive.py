"""`harness archive`: a benchmark's finished runs kept in the repository, put back on a new
machine (another folder and store) whole: the benchmark keeps them and runs nothing again,
the MLflow records are the same but for their ids, the links between runs point at the
new ids, and a frozen base named by its run gives the old store's episodes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from harness.pipeline.benchmark_archive import runs_the_plan_reads
from tests.harness_cli import harness

pytestmark = pytest.mark.slow

OVERRIDES = ("overrides=[protocol=smoke,'tasks=[lift_can]',episodes=2,videos=0,"
             "method.steps=10,method.demos=2,executor=serial]")
RUN = "arch__pybullet__act__t0"


def _benchmark(out: Path, cwd: Path, isolated: bool = False):
    return harness("benchmark", "name=arch", "methods=[act]", OVERRIDES, f"output_dir={out}",
                   "allow_mixed=true", cwd=cwd, isolated=isolated)


def _tree(out: Path) -> list[dict]:
    """The benchmark's MLflow runs in the store, ids replaced by run names, in name order."""
    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    runs = [r for e in client.search_experiments() if e.name != "benchmark"
            for r in client.search_runs([e.experiment_id]) if r.info.run_name.startswith(RUN)]
    names = {r.info.run_id: r.info.run_name for r in runs}

    def plain(value: str) -> str:
        for rid, name in names.items():
            value = value.replace(rid, f"<{name}>")
        return value.replace(str(out), "<out>")

    def artifacts(rid: str, path: str | None = None) -> list[str]:
        found = []
        for a in client.list_artifacts(rid, path):
            found += artifacts(rid, a.path) if a.is_dir else [a.path]
        return found

    tree = []
    for r in runs:
        tags = {k: plain(v) for k, v in r.data.tags.items() if k != "harness.archived_id"}
        tree.append({
            "name": r.info.run_name, "status": r.info.status,
            "experiment": client.get_experiment(r.info.experiment_id).name,
            "times": (r.info.start_time, r.info.end_time),
            "params": {k: plain(v) for k, v in r.data.params.items()}, "tags": tags,
            "metrics": {k: [(m.value, m.step, m.timestamp)
                            for m in client.get_metric_history(r.info.run_id, k)]
                        for k in r.data.metrics},
            "inputs": sorted(d.dataset.digest for d in r.inputs.dataset_inputs),
            # the archive leaves these out (demonstrations; MLflow-format model copies)
            "artifacts": sorted(a for a in artifacts(r.info.run_id)
                                if not a.startswith("datasets/") and "/policy/" not in a)})
    return sorted(tree, key=lambda t: t["name"])


def _episodes(folder: Path) -> list[dict]:
    rows = [json.loads(line) for line in (folder / "journal.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


@pytest.fixture(scope="module")
def archived(tmp_path_factory) -> tuple[Path, Path]:
    """(a finished benchmark's output folder, its archive, every model kept)."""
    root = tmp_path_factory.mktemp("archived")
    old, archive = root / "old", root / "archive"
    assert _benchmark(old, root).returncode == 0
    res = harness("archive", f"output_dir={old}", f"archive={archive}", "keep_models=[all]",
                  cwd=root)
    assert res.returncode == 0, res.stderr
    return old, archive


def test_an_archived_benchmark_is_restored_whole_and_not_run_again(archived, tmp_path):
    (old, archive), new = archived, tmp_path / "new"
    kept = archive / "arch" / "runs" / RUN
    records = json.loads((kept / "mlflow.json").read_text())
    assert len(records["runs"]) == 4  # the run, its task, its matched reference, its task
    assert "avx512" in records["archived_on"]  # the machine its wall times are from
    assert not (kept / "folder" / "videos").exists()
    assert any("demos_lift_can" in p for p in records["left_out"])  # made again, not kept
    assert "artifacts/0/models/lift_can/policy/ (an MLflow-format model)" in records["left_out"]
    model = next(a for a in records["runs"][0]["artifacts"] if a["path"].endswith(".pt"))
    assert model["same_as"] == "folder/train/lift_can.pt"  # stored once
    again = harness("archive", f"output_dir={old}", f"archive={archive}", cwd=tmp_path)
    assert "0 run(s) added" in again.stdout  # an archived run is not written twice

    res = harness("archive", "restore=true", f"output_dir={new}", f"archive={archive}",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert _tree(new) == _tree(old)
    client = MlflowClient(f"sqlite:///{new / 'mlflow.db'}")
    summary = json.loads((new / RUN / "summary.json").read_text())
    parent = client.get_run(summary["mlflow"]["parent_run_id"])
    assert parent.info.run_name == RUN
    matched = client.get_run(summary["mlflow_matched_reference"])
    assert matched.data.tags["matched_to"] == parent.info.run_id
    assert str(old) not in (new / RUN / "run.json").read_text()

    res = _benchmark(new, tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "univtac/pybullet/act/t0: finished earlier, kept" in res.stdout
    assert _episodes(new / RUN) == _episodes(old / RUN)

    # the restored run stands as a frozen base, found by its name in the new store
    frozen = [f"base.model={RUN}", "base=policy", "method=reference", "tasks=[lift_can]",
              "episodes=2", "videos=0", "executor=serial"]
    for out in (old, new):
        res = harness("run", *frozen, f"output_dir={out}", "run_name=frozen", cwd=tmp_path)
        assert res.returncode == 0, res.stderr
    assert _episodes(new / "frozen") == _episodes(old / "frozen")


def test_a_restore_cut_short_is_done_again_without_copies(archived, tmp_path, monkeypatch):
    from harness.pipeline.benchmark_archive import BenchmarkArchive

    (old, archive), new = archived, tmp_path / "new"
    calls = {"n": 0}
    real = MlflowClient.log_artifact

    def dies_on_the_third(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt("the machine went away")
        return real(self, *args, **kwargs)

    def restore() -> None:
        BenchmarkArchive(archive, new, None, lambda *_: None).restore(None, None)

    monkeypatch.setattr(MlflowClient, "log_artifact", dies_on_the_third)
    with pytest.raises(KeyboardInterrupt):
        restore()
    assert not (new / RUN).exists()  # no folder: not restored
    monkeypatch.setattr(MlflowClient, "log_artifact", real)
    restore()
    assert _tree(new) == _tree(old)  # one copy of each run


def test_models_are_kept_for_the_runs_the_plan_reads_again():
    reads = runs_the_plan_reads()
    assert "univtac_pybullet__pybullet__act__t0" in reads  # the frozen ACT base
    assert "univtac_pybullet__pybullet__tactile_vla__t0" in reads  # a learning curve
    assert "physical_pybullet__pybullet__vitar__t0" in reads  # a stability protocol
    assert "univtac_pybullet__pybullet__act__t1" not in reads


def test_bad_archive_settings_name_the_value(tmp_path):
    res = harness("archive", "restore=true", f"archive={tmp_path / 'none'}", cwd=tmp_path)
    assert res.returncode == 2 and "is not a folder" in res.stderr
    res = harness("archive", f"output_dir={tmp_path}", cwd=tmp_path)
    assert res.returncode == 2 and "no benchmarks" in res.stderr


def test_a_finished_page_is_archived_with_what_it_published_and_the_runs_it_made(tmp_path):
    from harness.pipeline.benchmark import BenchmarkState, Page, run_pages

    out, wt, archive = tmp_path / "out", tmp_path / "wt", tmp_path / "archive"
    (wt / "docs").mkdir(parents=True)
    (wt / "docs" / "abl.md").write_text("# the page\n")
    (wt / "docs" / "abl.json").write_text("{}")
    res = harness("run", "method=reference", "tasks=[lift_can]", "episodes=1", "videos=0",
                  "executor=serial", f"output_dir={out / 'abl'}", "run_name=variant",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    (out / "abl" / "ablations.json").write_text('{"variants": ["variant"]}')
    command = ["harness", "ablations", f"output_dir={out}/abl", "publish=docs/abl.md"]
    state = BenchmarkState.open(out / "benchmarks" / "pages", "pages", "c" * 40, False)
    state.cells["page/abl"] = {"page": "abl", "status": "finished", "command": command,
                               "attempts": 1}
    state.cells["page/later"] = {"page": "later", "status": "running", "attempts": 1}
    state.save()
    res = harness("archive", f"output_dir={out}", f"archive={archive}", f"worktree={wt}",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    page = archive / "pages" / "pages" / "abl"
    assert (page / "published" / "docs" / "abl.json").exists()
    assert (page / "outputs" / "abl" / "runs" / "variant" / "mlflow.json").exists()
    assert not (archive / "pages" / "pages" / "later").exists()  # not finished

    out2, wt2 = tmp_path / "out2", tmp_path / "wt2"
    wt2.mkdir()
    res = harness("archive", "restore=true", f"output_dir={out2}", f"archive={archive}",
                  f"worktree={wt2}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (wt2 / "docs" / "abl.md").read_text() == "# the page\n"
    assert json.loads((out2 / "abl" / "ablations.json").read_text()) == {"variants": ["variant"]}
    assert _episodes(out2 / "abl" / "variant") == _episodes(out / "abl" / "variant")
    client = MlflowClient(f"sqlite:///{out2 / 'abl' / 'mlflow.db'}")
    assert [r.info.run_name for e in client.search_experiments()
            for r in client.search_runs([e.experiment_id])
            if r.info.run_name == "variant"] == ["variant"]
    said = []
    state = BenchmarkState.open(out2 / "benchmarks" / "pages", "pages", "c" * 40, False)
    run_pages(state, [Page.of("abl", {"command": command})], out2, {}, said.append)
    assert said == ["benchmark: page abl: made earlier, kept"]


def test_a_running_runs_finished_training_is_kept_for_the_next_machine(tmp_path):
    """in_progress=true keeps the training jobs a run has finished; on a new machine (the
    same output folder, emptied) the run starts again, takes them and gives the same
    episodes; once archived finished, they leave the archive."""
    out, archive = tmp_path / "out", tmp_path / "archive"
    assert _benchmark(out, tmp_path).returncode == 0
    episodes = _episodes(out / RUN)
    for path, key in ((out / "benchmarks" / "arch" / "benchmark.json", "cells"),
                      (out / RUN / "run.json", None)):  # as if stopped in training
        data = json.loads(path.read_text())
        if key:
            data[key]["univtac/pybullet/act/t0"]["status"] = "running"
        else:
            data["status"] = "running"
        path.write_text(json.dumps(data))
    res = harness("archive", f"output_dir={out}", f"archive={archive}", "in_progress=true",
                  cwd=tmp_path)
    assert res.returncode == 0 and "1 finished training job(s) kept" in res.stdout
    assert not (archive / "arch" / "runs").exists()  # not finished: not archived
    shutil.rmtree(out)  # the machine is gone: new processes (this one's store is cached)
    res = harness("archive", "restore=true", f"output_dir={out}", f"archive={archive}",
                  cwd=tmp_path, isolated=True)
    assert res.returncode == 0, res.stderr
    res = _benchmark(out, tmp_path, isolated=True)
    assert res.returncode == 0, res.stdout + res.stderr
    log = (out / "benchmarks" / "arch" / "logs" / f"{RUN}.log").read_text()
    assert "1 of 1 finished before the run was stopped, kept" in log
    assert _episodes(out / RUN) == episodes
    res = harness("archive", f"output_dir={out}", f"archive={archive}", cwd=tmp_path,
                  isolated=True)
    assert res.returncode == 0, res.stderr
    assert (archive / "arch" / "runs" / RUN / "mlflow.json").exists()
    assert not (archive / "arch" / "kept_jobs" / RUN).exists()
