"""`harness nightly`: the first night is accepted, and a reference with doubled perception
noise is caught (exit 1), with the report in MLflow. (An unchanged rerun compares as
identical: tests/test_compare.py.)"""

from __future__ import annotations

import json

import pytest

from tests.harness_cli import harness

NIGHT = ["sims=[pybullet]", "entries=[reference]"]


@pytest.mark.slow
def test_nightly_accepts_then_catches_a_degraded_base(tmp_path):
    out = tmp_path / "out"
    first = harness("nightly", *NIGHT, f"output_dir={out}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "| pybullet | reference | NEW |" in first.stdout
    accepted = json.loads((out / "nightly" / "accepted.json").read_text())
    assert list(accepted) == ["pybullet/reference"]

    worse = harness("nightly", *NIGHT, "overrides=[base.perception_noise=2]",
                    f"output_dir={out}", cwd=tmp_path)
    assert worse.returncode == 1, worse.stderr
    assert "| pybullet | reference | REGRESSED |" in worse.stdout
    # the baseline stays the accepted one; the night's report is in its folder and MLflow
    assert json.loads((out / "nightly" / "accepted.json").read_text()) == accepted
    nights = sorted(p for p in (out / "nightly").iterdir() if p.is_dir())
    report = json.loads((nights[-1] / "report.json").read_text())
    assert report["regressions"] == 1 and report["results"][0]["verdict"] == "REGRESSED"
    assert report["results"][0]["comparison"]["overall"]["pairs"] == 60

    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{out / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("nightly_reports").experiment_id],
                              order_by=["attributes.start_time DESC"])
    assert len(runs) == 2 and runs[0].data.tags["verdict/pybullet/reference"] == "REGRESSED"
    assert runs[0].data.metrics["regressions"] == 1
    names = {a.path for a in client.list_artifacts(runs[0].info.run_id, "nightly")}
    assert {"nightly/report.md", "nightly/report.json"} <= names


def test_nightly_refuses_an_unknown_entry_or_sim_before_running(tmp_path):
    res = harness("nightly", "entries=[refrence]", f"output_dir={tmp_path / 'out'}",
                  cwd=tmp_path)
    assert res.returncode == 2 and "refrence" in res.stderr and "reference" in res.stderr
    res = harness("nightly", "sims=[gazebo]", f"output_dir={tmp_path / 'out'}", cwd=tmp_path)
    assert res.returncode == 2 and "gazebo" in res.stderr
    assert not (tmp_path / "out").exists()
