"""The `harness` command end to end, as a user runs it (tiny budgets; tests/harness_cli.py
says which calls run in a subprocess)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.runtime.episode.protocol import seed_range
from tests.harness_cli import harness

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("override,needle", [
    ("suite=univtak", "unknown suite 'univtak'; valid: physical, univtac"),
    ("realism=mars", "unknown realism 'mars'; valid: nominal, physical"),
    ("method=vitarr", "unknown method 'vitarr'; valid: "),
    ("sim=gazebo", "unknown sim 'gazebo'; valid: maniskill, pybullet, robosuite"),
    ("tasks=[lift_cn]", "unknown task 'lift_cn'; valid: "),
    ("episodes=-3", "episodes must be a positive integer, got -3"),
    ("protocol=quick", "unknown protocol 'quick'; valid: full, smoke"),
    ("executor.workers=0", "executor.workers must be a positive integer"),
    ("nonsense=1", "unknown run setting 'nonsense'; valid: base, benchmark, episodes, "),
    ("method=vitar method.ram=best", "vitar ram 'best' is not one of: egm_greedy"),
    ("method=vitar method.colour=red", "unknown method (vitar) setting 'method.colour'; valid: "
                                       "branches, egm_loss, "),
    ("method=vitar method.use_z=maybe", "method.use_z=maybe"),
    ("sim.engine.bogus=1", "unknown sim.engine (pybullet) setting 'sim.engine.bogus'; valid: "
                           "arm_position_gain, detailed_visuals"),
    ("base=vla", "unknown base 'vla'; valid: openpi, policy, remote, scripted"),
    ("base=remote base.timeout_s=-1", "base remote: remote timeout_s must be a positive number "
                                      "of seconds, got -1.0"),
    ("realism.latency_s=-1", "realism latency_s must be >= 0, got -1.0"),
])
def test_bad_values_exit_2_name_the_value_and_write_nothing(tmp_path, monkeypatch, capsys,
                                                           override, needle):
    from harness.cli import main  # in-process: the same path, without a Python start each

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    out = tmp_path / "out"
    assert main(["run", *override.split(), f"output_dir={out}"]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists(), "a rejected run must not create its output folder or store"
    assert not (tmp_path / "mlruns").exists()


def test_a_bad_value_exits_2_from_the_command_line_itself(tmp_path):
    out = tmp_path / "out"
    res = harness("run", "suite=univtak", f"output_dir={out}", cwd=tmp_path, isolated=True)
    assert res.returncode == 2, res.stderr
    assert "unknown suite 'univtak'; valid: physical, univtac" in res.stderr
    assert not out.exists() and not (tmp_path / "mlruns").exists()


def test_unknown_command_lists_commands(tmp_path):
    res = harness("fly", cwd=tmp_path)
    assert res.returncode == 2 and "unknown command 'fly'; valid: ablations, archive, benchmark, " \
        "compare, config, export-demos, gallery, list, merge, multiscale, nightly, parity, " \
        "report, run, serve-base, stability, sync, tactile, trials, ui" in res.stderr


@pytest.mark.slow
def test_smoke_run_writes_summary_and_mlflow_runs(tmp_path):
    out = tmp_path / "out"
    # isolated: the engines print their banners below Python, where only a process's own
    # output shows them
    res = harness("run", "protocol=smoke", "episodes=2", "executor=serial", "videos=1",
                  f"output_dir={out}", "run_name=smoke", cwd=tmp_path, isolated=True)
    assert res.returncode == 0, res.stderr
    summary_path = out / "smoke" / "summary.json"
    assert f"summary: {summary_path}" in res.stdout
    # not on a terminal: the log shows the phase's progress with each task's count, each
    # finished task, and no engine banner
    assert "evaluating reference: 14 ep to run" in res.stdout
    assert "evaluating reference: 14/14 ep (100%)" in res.stdout and "lift_can 2/2" in res.stdout
    assert "lift_can: " in res.stdout and " successes, " in res.stdout
    assert "build time" not in res.stdout + res.stderr and "\r" not in res.stderr
    summary = json.loads(summary_path.read_text())
    from harness.runtime.episode.protocol import load_suite

    assert set(summary["tasks"]) == set(load_suite("univtac").tasks)
    for stats in summary["tasks"].values():
        assert stats["episodes"] == 2 and stats["num_errors"] == 0
        assert 0 <= stats["success_ci_low"] <= stats["success_rate"] <= stats["success_ci_high"]

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    exp = client.get_experiment_by_name("univtac")
    runs = client.search_runs([exp.experiment_id])
    parent = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId")]
    assert len(parent) == 1 and len(children) == len(summary["tasks"])
    p = parent[0]
    assert p.info.run_id == summary["mlflow"]["parent_run_id"]
    assert [p.data.tags[k] for k in ("suite", "method", "sim", "base")] == [
        "univtac", "reference", "pybullet", "scripted"]
    assert p.data.params["base.name"] == "scripted"
    assert p.data.tags["git_commit"]
    assert p.data.params["method.name"] == "reference" and "rollout.chunk_size" in p.data.params
    assert p.data.metrics["eval/mean_success_rate"] == pytest.approx(summary["mean_success_rate"])
    # an untrained method's evaluation is timed too (the methods table's eval s)
    assert set(summary["timing"]) == {"evaluation_s"} and summary["timing"]["evaluation_s"] > 0
    assert p.data.metrics["time/evaluation_s"] == pytest.approx(summary["timing"]["evaluation_s"])
    for c in children:
        task = c.data.tags["task"]
        m = c.data.metrics
        assert m["eval/episodes"] == 2
        assert m["eval/success_rate"] == pytest.approx(summary["tasks"][task]["success_rate"])
        for key in ("eval/success_ci_low", "eval/success_ci_high", "eval/unsafe_rate",
                    "eval/num_errors", "eval/seconds_per_episode", "eval/successes"):
            assert key in m
        names = {a.path for a in client.list_artifacts(c.info.run_id)}
        assert {"episodes.csv", "episodes.json"} <= names
        # videos=1: the task's first success and first failure, replayed identically, as
        # MP4 and tactile strip in its run
        made = summary["videos"][task]
        journal = [json.loads(line) for line in
                   (out / "smoke" / "journal.jsonl").read_text().splitlines()]
        outcomes = {r["success"] for r in journal if r["task"] == task}
        assert sorted(v["outcome"] for v in made) == sorted(
            {True: "success", False: "failure"}[o] for o in outcomes)
        assert all(v["replay_identical"] for v in made)
        videos = {a.path for a in client.list_artifacts(c.info.run_id, "videos")}
        for v in made:
            stem = f"videos/{v['index']:04d}_{v['outcome']}"
            assert {stem + ".mp4", stem + "_tactile.png"} <= videos
            assert (out / "smoke" / "videos" / task / f"{stem[7:]}.mp4").stat().st_size > 1000
    assert {a.path for a in client.list_artifacts(p.info.run_id)} >= {"config.json",
                                                                      "summary.json"}


@pytest.mark.slow
def test_tracking_uri_comes_from_the_environment(tmp_path):
    store = tmp_path / "elsewhere.db"
    res = harness("run", "protocol=smoke", "episodes=1", "tasks=[lift_can]", "executor=serial",
                  "videos=0",
                  f"output_dir={tmp_path / 'out'}", cwd=tmp_path,
                  env_extra={"MLFLOW_TRACKING_URI": f"sqlite:///{store}"})
    assert res.returncode == 0, res.stderr
    assert store.exists() and not (tmp_path / "out" / "mlflow.db").exists()


def test_list_names_everything_that_can_be_chosen(tmp_path):
    res = harness("list", cwd=tmp_path)
    assert res.returncode == 0
    assert "lift_can" in res.stdout and "reference" in res.stdout and "pybullet" in res.stdout
    assert "bases:     openpi, policy, remote, scripted" in res.stdout
    assert "act, expert, ppo_option, reference, sac_residual, tactile_vla, vitar" in res.stdout


def test_config_prints_every_default_from_its_one_source(tmp_path):
    """The method's defaults come from its settings dataclass, the engine's from the
    adapter's, and a suite chooses its realism profile unless the command line does."""
    import yaml

    from adapters.robosuite.settings import RobosuiteSettings
    from methods.vitar.settings import ViTaRConfig

    res = harness("config", "method=vitar", "sim=robosuite", "suite=physical", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    cfg = yaml.safe_load(res.stdout)
    assert {k: v for k, v in cfg["method"].items() if k != "name"} == ViTaRConfig().to_dict()
    assert cfg["sim"]["engine"] == RobosuiteSettings().__dict__
    assert cfg["realism"]["name"] == "physical" and cfg["realism"]["control_hz"] == 10
    res = harness("config", "suite=physical", "realism=nominal", cwd=tmp_path)
    assert yaml.safe_load(res.stdout)["realism"]["name"] == "nominal"


@pytest.mark.slow
def test_parity_report_covers_every_cell_and_is_logged(tmp_path):
    out = tmp_path / "out"
    res = harness("parity", "sims=[pybullet]", "tasks=[lift_can]", "episodes=2", "workers=1",
                  f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    report_path = next(out.glob("parity__*/parity.json"))
    report = json.loads(report_path.read_text())
    cells = {(c["sim"], c["task"], c["method"]) for c in report["cells"]}
    assert cells == {("pybullet", "lift_can", "expert"), ("pybullet", "lift_can", "reference")}
    # calibration seeds unless the evaluation cohort is asked for
    assert all(seed_range(s) == "calibration" for c in report["cells"] for s in c["seeds"])
    assert report["adapters"]["pybullet"]["restore_error"] < 1e-6
    assert "| lift_can | pybullet |" in res.stdout

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    (run,) = client.search_runs([client.get_experiment_by_name("parity").experiment_id])
    assert "parity/pybullet/lift_can/expert_success_rate" in run.data.metrics


def test_parity_rejects_unknown_settings(tmp_path):
    res = harness("parity", "simz=[pybullet]", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert "unknown parity setting 'simz'; valid: cohort, episodes, output_dir" in res.stderr
    res = harness("parity", "cohort=eval", cwd=tmp_path)
    assert res.returncode == 2 and "unknown cohort 'eval'; valid: calibration, evaluation" \
        in res.stderr


@pytest.mark.slow
def test_tactile_report_writes_the_strip_and_logs_it(tmp_path):
    out = tmp_path / "out"
    res = harness("tactile", "sims=[pybullet]", "presses=6", "slip_seeds=1",
                  f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    report = json.loads(next(out.glob("tactile__*/tactile.json")).read_text())
    strip = Path(report["sims"]["pybullet"]["strip"])
    assert strip.exists() and strip.stat().st_size > 10_000
    assert "| pybullet |" in res.stdout and "strip (pybullet)" in res.stdout

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    (run,) = client.search_runs([client.get_experiment_by_name("tactile").experiment_id])
    assert "tactile/pybullet/texture_accuracy" in run.data.metrics
    names = [a.path for a in client.list_artifacts(run.info.run_id)]
    assert "tactile_strip_pybullet.png" in names


def test_tactile_rejects_an_unknown_simulator_before_writing(tmp_path):
    res = harness("tactile", "sims=[gazebo]", f"output_dir={tmp_path / 'out'}", cwd=tmp_path)
    assert res.returncode == 2 and "gazebo" in res.stderr and "pybullet" in res.stderr
    assert not (tmp_path / "out").exists()


TINY_VITAR = ["method=vitar", "videos=0", "tasks=[lift_can]", "episodes=3", "executor=serial",
              "method.training_episodes=3", "method.branches.groups=6",
              "method.branches.held_out_groups=2", "method.train.epochs=30"]


@pytest.mark.slow
def test_vitar_collects_trains_evaluates_and_logs_and_a_rerun_is_identical(tmp_path):
    out = tmp_path / "out"
    runs = []
    for k in range(2):  # the rerun is labelled as the ablations' full method, for the report
        variant = ["variant=full"] if k else []
        res = harness("run", *TINY_VITAR, *variant, f"output_dir={out}", f"run_name=v{k}",
                      cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        runs.append(json.loads((out / f"v{k}" / "summary.json").read_text()))
    first, second = runs
    assert set(first["timing"]) == {"collection_s", "training_s", "evaluation_s",
                                    "matched_reference_s"}
    paired = first["matched"]["lift_can"]
    assert paired["matched"] == 3 and -1 <= paired["paired_difference"] <= 1
    # the branch groups are a dataset: collected once, reused by the second run
    assert len(list((out / "datasets").glob("branches_lift_can_*.json"))) == 1
    import torch

    a = torch.load(out / "v0" / "train" / "lift_can.pt", weights_only=False)
    b = torch.load(out / "v1" / "train" / "lift_can.pt", weights_only=False)
    for part in ("egm", "selector", "scale"):
        for key in a[part]:
            assert torch.equal(a[part][key], b[part][key]), (part, key)
    records = [[json.loads(line)["success"] for line in
                (out / f"v{k}" / "journal.jsonl").read_text().splitlines()] for k in range(2)]
    assert records[0] == records[1]

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    parent = client.get_run(first["mlflow"]["parent_run_id"])
    assert parent.data.tags["variant"].startswith("training_episodes=3")  # named, not default
    curve = client.get_metric_history(parent.info.run_id, "train/lift_can/egm_loss")
    assert len(curve) == 30
    assert "diag/lift_can/held_out/positive_coverage" in parent.data.metrics
    assert "eval/lift_can/paired_difference" in parent.data.metrics
    models = [a.path for a in client.list_artifacts(parent.info.run_id, "models/lift_can/egm")]
    assert "models/lift_can/egm/MLmodel" in models
    # the reference's matched cohort is an MLflow run of its own, linked both ways, and it
    # is the very run `method=reference` makes on those starts
    ref = client.get_run(first["mlflow_matched_reference"])
    assert ref.data.tags["role"] == "matched_reference"
    assert ref.data.tags["matched_to"] == parent.info.run_id
    assert parent.data.tags["matched_reference_run"] == ref.info.run_id
    assert ref.data.metrics["eval/lift_can/success_rate"] == pytest.approx(
        paired["reference_successes"] / 3)
    # with no plain reference run in the store, the report's reference row is the cohort
    res = harness("report", f"stores=[{out}]", f"output={tmp_path / 'report0'}", "log=false",
                  "allow_mixed=true",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    import pandas as pd

    cohort = pd.read_csv(tmp_path / "report0" / "main.csv")
    assert set(cohort[cohort["row"] == "reference"]["run"]) == {"v1__matched_reference"}
    res = harness("run", "tasks=[lift_can]", "episodes=3", "videos=0", f"output_dir={out}",
                  "run_name=plain_reference", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    res = harness("compare", "plain_reference", "latest:role=matched_reference",
                  f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.startswith("identical: all 3"), res.stdout

    # the paper's tables from this store: the reference and full ViTaR rows, port (paper)
    report = tmp_path / "report"
    res = harness("report", f"stores=[{out}]", f"output={report}", "allow_mixed=true",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = (report / "report.md").read_text()
    assert text.startswith("# The paper's tables on this port (univtac, pybullet)")
    assert "| reference / OpenVLA-OFT (ref.) |" in text and "| Full ViTaR " in text
    rate = paired["reference_successes"] / 3
    assert f"| {rate:.2f} (0.21) " in text  # the reference's lift_can beside the paper's

    main = pd.read_csv(report / "main.csv")
    ref_row = main[(main["row"] == "reference") & (main["column"] == "lift_can")].iloc[0]
    assert ref_row["port"] == pytest.approx(paired["reference_successes"] / 3)
    assert ref_row["episodes"] == 3 and ref_row["run"] == "plain_reference"
    assert (report / "contact.tex").read_text().startswith("% Contact information")
    assert "UniVTAC (paper, not run here)" in text  # no stability run yet

    # the two diagnostic protocols on this run, each an MLflow run the report then reads
    res = harness("stability", "run=v0", "groups=2", "repeats=2", "executor=serial",
                  f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    res = harness("multiscale", "run=v0", "no_tactile_run=v1", "states=1", "repeats=2",
                  "executor=serial", f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 2 and "uses z (use_z=true)" in res.stderr  # v1 is not wo_tac
    res = harness("multiscale", "run=v0", "states=2", "repeats=2", "executor=serial",
                  f"output_dir={out}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    stab = client.search_runs([client.get_experiment_by_name("stability").experiment_id])
    assert [r.data.tags["source_run"] for r in stab] == ["v0"]
    # lift_can restores exactly in PyBullet: every repeat is the collected group again
    assert stab[0].data.metrics["identical"] == 1.0 and stab[0].data.metrics["sd_dq"] == 0
    assert stab[0].data.metrics["reproduced"] == 1.0 and stab[0].data.metrics["groups"] == 2
    scales = client.search_runs([client.get_experiment_by_name("multiscale").experiment_id])
    metrics = scales[0].data.metrics
    assert metrics["oracle/exact"] == 1.0 and metrics["oracle/regret"] == 0.0
    assert 1 <= metrics["vitar/states"] <= 2
    assert metrics["oracle/success"] >= metrics["fixed_1.0/success"]
    res = harness("report", f"stores=[{out}]", f"output={report}", "log=false",
                  "allow_mixed=true", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(report / "stability.csv").set_index(["row", "column"])
    assert table.loc[("UniVTAC", "SD(dq)"), "port"] == 0.0
    assert table.loc[("UniVTAC", "SD(dq)"), "paper"] == 0.074
    assert table.loc[("UniVTAC", "Groups"), "run"] == stab[0].info.run_name
    table = pd.read_csv(report / "multiscale.csv").set_index(["row", "column"])
    assert table.loc[("Discrete oracle", "Success (%)"), "port"] == pytest.approx(
        100 * metrics["oracle/success"])
    assert "Physical (paper, not run here)" in (report / "report.md").read_text()
    assert (report / "fig_success_per_task.png").stat().st_size > 10_000
    logged = client.search_runs([client.get_experiment_by_name("report").experiment_id])
    assert {a.path for a in client.list_artifacts(logged[0].info.run_id, "report")} >= {
        "report/report.md", "report/main.csv", "report/sources.json"}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["act", "tactile_vla"])
def test_an_imitation_baseline_trains_on_logged_demonstrations_and_is_tracked(tmp_path, method):
    out = tmp_path / "out"
    res = harness("run", f"method={method}", "tasks=[lift_can]", "episodes=2", "executor=serial",
                  "videos=0",
                  "method.demos=2", "method.steps=20", f"output_dir={out}", "run_name=a",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "a" / "summary.json").read_text())
    assert summary["tasks"]["lift_can"]["episodes"] == 2 and summary["num_errors"] == 0
    assert len(list((out / "datasets").glob("demos_lift_can_*.hdf5"))) == 1

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    parent = client.get_run(summary["mlflow"]["parent_run_id"])
    [dataset] = [d.dataset for d in parent.inputs.dataset_inputs]
    assert dataset.name == "demos_lift_can"  # the demonstrations are the run's input
    assert client.get_metric_history(parent.info.run_id, "train/lift_can/l1")
    models = [a.path for a in client.list_artifacts(parent.info.run_id, "models/lift_can/policy")]
    assert "models/lift_can/policy/MLmodel" in models


@pytest.mark.parametrize("args,needle,store", [
    (["stability", "repeats=1"], "repeats must be an integer >= 2, got 1", False),
    (["stability", "groups=0"], "groups must be a positive integer or null, got 0", False),
    (["stability", "executor=cloud"], "unknown executor 'cloud'; valid: ", False),
    (["multiscale", "states=0"], "states must be a positive integer, got 0", False),
    (["stability", "run=nosuchrun"], "no MLflow store at ", False),
    (["multiscale", "run=latest:colour=red"], "'colour=red' is not TAG=VALUE with a tag", True),
    (["multiscale", "run=nosuchrun"], "no run 'nosuchrun': not an MLflow run id or run", True),
])
def test_protocol_commands_refuse_bad_values_and_write_nothing(tmp_path, capsys, args, needle,
                                                               store):
    from harness.cli import main

    out = tmp_path / "out"
    if store:  # an existing, empty store
        from mlflow.tracking import MlflowClient

        out.mkdir()
        MlflowClient(f"sqlite:///{out / 'mlflow.db'}").search_experiments()
    code = main([*args, f"output_dir={out}"])  # in-process: the same main as the command
    err = capsys.readouterr().err
    assert code == 2 and needle in err, err
    assert out.exists() == store and not (out / "mlartifacts").exists()
