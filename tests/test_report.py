"""The report's figures from summaries: pooled Rec / Pres, group-weighted diagnostics, and
cells that put the port beside the paper."""

from __future__ import annotations

import pytest

from analysis.paper_tables import cell, held_out, main_table, pooled_matched, rl_table


def summary(name: str, **extra) -> dict:
    return {"run_name": name, "mean_success_rate": 0.5, "unsafe_rate": 0.1,
            "tasks": {"lift_can": {"success_rate": 0.5, "success_ci_low": 0.3,
                                   "success_ci_high": 0.7, "episodes": 20}}, **extra}


def test_rec_and_pres_are_pooled_over_the_tasks_matched_starts():
    s = summary("v", matched={
        "a": {"matched": 10, "reference_successes": 8, "rec": 0.5, "pres": 1.0},   # 2 fails
        "b": {"matched": 10, "reference_successes": 2, "rec": 0.25, "pres": 0.5},  # 8 fails
    })
    assert pooled_matched(s, "rec") == pytest.approx((0.5 * 2 + 0.25 * 8) / 10)
    assert pooled_matched(s, "pres") == pytest.approx((1.0 * 8 + 0.5 * 2) / 10)
    assert pooled_matched(summary("r"), "rec") is None


def test_held_out_diagnostics_are_weighted_by_groups_and_skip_missing():
    s = summary("v", diagnostics={"a": {"groups": 30, "off_t1": 0.9},
                                  "b": {"groups": 10, "off_t1": 0.1},
                                  "c": {"groups": 5, "off_t1": None}})
    assert held_out(s, "off_t1") == pytest.approx((0.9 * 30 + 0.1 * 10) / 40)


def test_cells_and_tables_put_the_port_beside_the_paper():
    assert cell(0.456, 0.45, "rate") == "0.46 (0.45)"
    assert cell(63.94, 61.3, "percent") == "63.9% (61.3%)"
    assert cell(None, 0.2, "rate") == "- (0.20)" and cell(0.3, None, "rate") == "0.30"
    table = main_table({("reference", "default"): summary("ref")})
    assert table.shown.loc["reference / OpenVLA-OFT (ref.)", "lift_can"] == "0.50 (0.21)"
    assert table.shown.loc["reference / OpenVLA-OFT (ref.)", "lift_bottle"] == "- (0.45)"
    assert "VITaL (paper, not run here)" in table.shown.index and table.sources == ["ref"]
    rl = rl_table({})  # nothing ran: every row says so, with the paper's figures
    assert list(rl.shown.index) == ["PPO-option (not run here)", "SAC-residual (not run here)",
                                    "Full ViTaR (not run here)"]
    assert rl.shown.iloc[2]["Avg. (%)"] == "- (61.3%)"


def test_a_variant_run_name_passes_whole_in_a_list_of_runs():
    # a variant with two settings is 'preset=small,tactile=True'; its folder name must
    # stay one item of stores=[...] (and not be read as a sweep when alone)
    from harness.commandline.compose import compose_command
    from harness.commands.report import ReportConfig
    from harness.pipeline.state import default_run_name

    cfg = {"suite": {"name": "univtac"}, "method": {"name": "act"}, "sim": {"name": "pybullet"},
           "variant": "preset=small,tactile=True", "seed": 0}
    name = default_run_name(cfg)
    assert "," not in name and "preset=small+tactile=True" in name
    assert compose_command(ReportConfig, [f"stores=[{name},other]"], "report")["stores"] \
        == [name, "other"]
