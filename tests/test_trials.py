"""The physical protocol (harness/trials.py), the physical suite through `harness run`, and
the task gallery."""

from __future__ import annotations

import json
from collections import Counter

import cv2
import pytest

from harness.commands.trials import (
    OperatorVerdict,
    TrialsConfig,
    run_trials,
    schedule,
    simulator_verdict,
)
from tests.harness_cli import harness


def test_schedule_interleaves_methods_in_a_seeded_order_on_matched_starts():
    tasks, methods = ["insert_hole", "wipe_board"], ["reference", "vitar", "expert"]
    plan = schedule(tasks, methods, 20, seed=3)
    assert [s.order for s in plan] == list(range(len(plan)))
    assert Counter((s.task, s.method, s.trial) for s in plan) == Counter(
        {(t, m, i): 1 for t in tasks for m in methods for i in range(20)})
    for t in tasks:  # interleaved: not one method's block after another's
        seq = [s.method for s in plan if s.task == t]
        assert sum(a != b for a, b in zip(seq, seq[1:])) > 20
    by_trial = {}
    for s in plan:  # the same start for every method
        by_trial.setdefault((s.task, s.trial), set()).add(s.seed)
    assert all(len(seeds) == 1 for seeds in by_trial.values())
    assert sorted({s.label for s in plan}) == ["A", "B", "C"]
    assert schedule(tasks, methods, 20, seed=3) == plan
    assert schedule(tasks, methods, 20, seed=4) != plan


def test_operator_verdict_asks_again_on_a_bad_answer_and_keeps_the_note():
    answers = iter(["perhaps", "N", "the tube jammed on the rim", "yes"])
    said = []
    verdict = OperatorVerdict(read=lambda prompt: next(answers), write=said.append)
    spec = schedule(["insert_hole"], ["reference"], 2, 0)
    assert verdict(spec[0], None) == (False, "the tube jammed on the rim")
    assert any("'perhaps' not understood; valid: y, yes, n, no" in s for s in said)
    assert verdict(spec[1], None) == (True, "")
    assert all("method A" in s for s in said if s.startswith("trial"))  # blinded


@pytest.mark.slow
def test_a_session_records_every_trial_resumes_after_a_kill_and_is_tracked(tmp_path):
    cfg = TrialsConfig(methods=["reference", "expert"], tasks=["wipe_board"], trials=2,
                       output_dir=str(tmp_path))
    calls = []

    def dies_on_the_third(spec, rec):
        calls.append(spec.order)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return simulator_verdict(spec, rec)

    with pytest.raises(KeyboardInterrupt):
        run_trials(cfg, echo=lambda *_: None, verdict=dies_on_the_third)
    session = next(tmp_path.glob("trials__*"))
    lines = (session / "trials.jsonl").read_text().splitlines()
    assert [json.loads(x)["order"] for x in lines] == [0, 1]

    said = []
    summary = json.loads(run_trials(TrialsConfig(resume=session.name, output_dir=str(tmp_path)),
                                    echo=said.append).read_text())
    assert any("2 of 4 trials done" in s for s in said)
    records = [json.loads(x) for x in (session / "trials.jsonl").read_text().splitlines()]
    assert sorted(r["order"] for r in records) == [0, 1, 2, 3]
    cell = summary["tasks"]["wipe_board"]
    assert cell["expert"]["successes"] == 2 and cell["expert"]["trials"] == 2
    assert cell["reference"]["agreement_with_simulator"] == 1.0
    assert "paired_vs_reference" in cell["expert"]
    for r in records:
        assert r["verdict_by"] == "simulator" and r["success"] == r["simulator_success"]
        assert (r["note"] == "") == r["success"]
    assert (session / "trials.csv").read_text().count("\n") == 5
    # a finished session publishes its table on resume, without running a trial again
    doc = tmp_path / "docs" / "trials.md"
    run_trials(TrialsConfig(resume=session.name, output_dir=str(tmp_path), publish=str(doc)),
               echo=lambda *_: None)
    text = doc.read_text()
    assert f"Session `{session.name}`" in text and "expert - reference, paired" in text
    assert "| wipe_board | " in text and " | 2/2 [" in text
    assert len((session / "trials.jsonl").read_text().splitlines()) == 4

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    run = client.search_runs([client.get_experiment_by_name("physical").experiment_id])[0]
    assert run.data.metrics["trials/wipe_board/expert/success_rate"] == 1.0
    assert {a.path for a in client.list_artifacts(run.info.run_id)} >= {"trials.csv",
                                                                        "summary.json"}


@pytest.mark.slow
def test_operator_mode_from_the_command_line(tmp_path):
    res = harness("trials", "methods=[reference,expert]", "tasks=[wipe_board]", "trials=1",
                  "verdict=operator", f"output_dir={tmp_path}", cwd=tmp_path,
                  input_text="what\ny\nn\nslid off the board\n")
    assert res.returncode == 0, res.stderr
    assert "not understood; valid: y, yes, n, no" in res.stdout
    rec = [json.loads(x) for x in next(tmp_path.glob("trials__*/trials.jsonl")).read_text()
           .splitlines()]
    assert [r["success"] for r in rec] == [True, False]
    assert rec[1]["note"] == "slid off the board" and rec[1]["verdict_by"] == "operator"


@pytest.mark.parametrize("override,needle", [
    ("verdict=maybe", "unknown verdict 'maybe'; valid: simulator, operator"),
    ("methods=[reference,reference]", "without repeats"),
    ("tasks=[lift_can]", "unknown task of suite 'physical' 'lift_can'"),
    ("sim=gazebo", "unknown sim 'gazebo'"),
])
def test_trials_reject_bad_values_before_running(tmp_path, override, needle):
    res = harness("trials", override, f"output_dir={tmp_path}", cwd=tmp_path)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert not list(tmp_path.glob("trials__*"))


@pytest.mark.slow
def test_physical_suite_runs_under_its_profile(tmp_path):
    res = harness("run", "suite=physical", "protocol=smoke", "episodes=1", "executor=serial",
                  "videos=0",
                  f"output_dir={tmp_path}", "run_name=phys", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "phys" / "summary.json").read_text())
    assert set(summary["tasks"]) == {"insert_hole", "lift_bottle_physical", "wipe_board"}
    assert summary["num_errors"] == 0
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    parent = client.get_run(summary["mlflow"]["parent_run_id"])
    assert parent.data.tags["realism"] == "physical"


@pytest.mark.slow
def test_gallery_shows_start_and_success_per_simulator(tmp_path):
    out = tmp_path / "g.png"
    res = harness("gallery", "sims=[pybullet]", "tasks=[grasp_classify,insert_HDMI]",
                  "width=64", "height=48", f"output={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    img = cv2.imread(str(out))
    assert img.shape == (2 * (48 + 18), 2 * 64, 3)
    assert img[18:, :64].std() > 5 and img[18:, 64:].std() > 5  # rendered scenes
