"""`harness run shard=i/n` and `harness merge`: shards of a run joined give the run itself,
episode by episode; a missing episode is named and a conflicting one refused, with nothing
written."""

import json
import shutil

import pytest

from harness.cli import main

pytestmark = pytest.mark.slow

RUN = ["run", "tasks=[lift_can,insert_tube]", "episodes=3", "videos=0", "executor=serial",
       "progress_bar=false"]


def episodes(folder):
    rows = [json.loads(line) for line in (folder / "journal.jsonl").read_text().splitlines()]
    return sorted(({k: v for k, v in r.items() if k != "seconds"} for r in rows),
                  key=lambda r: (r["task"], r["index"]))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("shards")
    for i in range(2):
        assert main([*RUN, f"shard={i}/2", f"output_dir={out}"]) == 0
    assert main([*RUN, f"output_dir={out}", "run_name=whole"]) == 0
    return out, sorted(out.glob("*__shard*of2"))


def test_the_merged_shards_are_the_run(runs, capsys):
    out, (s0, s1) = runs
    assert [len(episodes(s)) for s in (s0, s1)] == [3, 3]  # every other episode
    # a shard given twice overlaps itself: its episodes are kept once
    assert main(["merge", f"shards=[{s0},{s1},{s0}]", "run_name=merged"]) == 0
    assert episodes(out / "merged") == episodes(out / "whole")
    merged, whole = (json.loads((out / n / "summary.json").read_text())
                     for n in ("merged", "whole"))
    for key in ("mean_success_rate", "unsafe_rate", "num_errors"):
        assert merged[key] == whole[key]
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    parent = client.get_run(merged["mlflow"]["parent_run_id"])
    assert parent.info.status == "FINISHED" and "shard" not in parent.data.tags
    assert client.get_run(json.loads((s0 / "summary.json").read_text())["mlflow"][
        "parent_run_id"]).data.tags["shard"] == "0/2"


def test_a_missing_or_conflicting_episode_stops_the_merge_and_writes_nothing(runs, capsys,
                                                                              tmp_path):
    out, (s0, s1) = runs
    assert main(["merge", f"shards=[{s0}]", "run_name=half"]) == 2
    assert "3 episode(s) are in no shard: lift_can#1, insert_tube#0, insert_tube#2" in \
        capsys.readouterr().err
    assert not (out / "half").exists()
    bad = tmp_path / s1.name
    shutil.copytree(s1, bad)
    lines = (bad / "journal.jsonl").read_text().splitlines()
    row = json.loads(lines[0])
    row["success"] = not row["success"]
    (bad / "journal.jsonl").write_text("\n".join([json.dumps(row), *lines[1:]]) + "\n")
    assert main(["merge", f"shards=[{s0},{s1},{bad}]", "run_name=conflict"]) == 2
    assert "differs between shards" in capsys.readouterr().err
    assert not (out / "conflict").exists()
    assert main(["run", "shard=2/2", f"output_dir={out}"]) == 2
    assert "shard must be i/n with 0 <= i < n" in capsys.readouterr().err


def test_merged_shards_of_a_learned_method_keep_its_models(tmp_path, capsys):
    """The merged run holds the trained models (its folder and its MLflow run): the shard
    folders can go, and the run still loads as a frozen base."""
    from mlflow.tracking import MlflowClient

    out = tmp_path / "runs"
    act = [*RUN, "tasks=[lift_can]", "episodes=2", "method=act", "method.demos=2",
           "method.steps=3", "variant=tiny", f"output_dir={out}"]
    for i in range(2):
        assert main([*act, f"shard={i}/2"]) == 0
    shards = sorted(out.glob("*__shard*of2"))
    assert main(["merge", f"shards=[{shards[0]},{shards[1]}]", "run_name=merged"]) == 0
    for s in shards:
        shutil.rmtree(s)
    report = json.loads((out / "merged" / "train" / "report.json").read_text())
    assert report["updates"]["model_dir"] == str((out / "merged" / "train").resolve())
    assert (out / "merged" / "train" / "lift_can.pt").exists()
    merged = json.loads((out / "merged" / "summary.json").read_text())
    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    logged = [a.path for a in client.list_artifacts(merged["mlflow"]["parent_run_id"],
                                                     "models")]
    assert "models/lift_can.pt" in logged
    # the merged run as a frozen base: its model is found and run
    assert main([*RUN, "tasks=[lift_can]", "episodes=1", "method=reference", "base=policy",
                 "base.model=merged", f"output_dir={out}", "run_name=over_merged"]) == 0
