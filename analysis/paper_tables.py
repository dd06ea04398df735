"""The paper's tables on this port, from run summaries: each cell is "port (paper)".

Input: the summaries (summary.json) of finished runs, as `harness report` reads them from
MLflow. A table's rows are runs picked by (method, variant); its columns are figures
computed from a summary (success, pooled Rec / Pres, unsafe rate, held-out diagnostics
weighted by branch groups). Output: pandas DataFrames of display strings, plus the numbers
behind them for the CSV files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from analysis.paper import (
    CONTACT_TABLE,
    EGM_TABLE,
    MAIN_TABLE,
    MULTISCALE_TABLE,
    OPTION_TABLE,
    RAM_TABLE,
    RESTORATION_TABLE,
    RL_TABLE,
    STABILITY_TABLE,
    TASK_ORDER,
)

Summary = dict


def pooled_matched(s: Summary, which: str) -> float | None:
    """Rec (success where the reference failed) or Pres (where it succeeded), pooled over
    the tasks' matched starts."""
    num = den = 0.0
    for m in s.get("matched", {}).values():
        n = m["reference_successes"] if which == "pres" else m["matched"] - m[
            "reference_successes"]
        if m.get(which) is not None and n:
            num += m[which] * n
            den += n
    return num / den if den else None


def held_out(s: Summary, key: str) -> float | None:
    """A held-out diagnostic (branch groups of training seeds), averaged over tasks with
    their group counts as weights."""
    num = den = 0.0
    for d in s.get("diagnostics", {}).values():
        if d.get(key) is not None and d.get("groups"):
            num += d[key] * d["groups"]
            den += d["groups"]
    return num / den if den else None


# column key: (header, figure from a summary, how the paper prints it: rate or percent)
METRICS: dict[str, tuple[str, Callable[[Summary], float | None], str]] = {
    "rec": ("Rec.", lambda s: pooled_matched(s, "rec"), "rate"),
    "pres": ("Pres.", lambda s: pooled_matched(s, "pres"), "rate"),
    "unsafe": ("Unsafe.", lambda s: s["unsafe_rate"], "rate"),
    "avg": ("Avg. (%)", lambda s: 100 * s["mean_success_rate"], "percent"),
    "p_gt_b": ("P>B", lambda s: held_out(s, "p_gt_b"), "rate"),
    "b_gt_n": ("B>N", lambda s: held_out(s, "b_gt_n"), "rate"),
    "fpr_at_80_recall": ("FPR@80", lambda s: held_out(s, "fpr_at_80_recall"), "rate"),
    "off_t1": ("Off. T1", lambda s: held_out(s, "off_t1"), "rate"),
    "positive_coverage": ("Pos. cov.", lambda s: held_out(s, "positive_coverage"), "rate"),
    "best_gain": ("Best gain", lambda s: held_out(s, "best_gain"), "rate"),
}


def cell(port: float | None, paper: float | None, kind: str) -> str:
    def fmt(v: float) -> str:
        return f"{v:.1f}%" if kind == "percent" else f"{v:.2f}"

    if port is None and paper is None:
        return "-"
    if paper is None:
        return fmt(port)  # type: ignore[arg-type]
    return f"{'-' if port is None else fmt(port)} ({fmt(paper)})"


@dataclass
class Table:
    """One of the paper's tables on this port."""

    key: str
    title: str
    shown: pd.DataFrame  # "port (paper)" strings, as printed
    numbers: pd.DataFrame  # long form: row, column, port, paper (the CSV)
    sources: list[str]  # run names behind the rows
    note: str = ""


def _rows_table(key: str, title: str, paper: dict[str, dict[str, float]],
                runs: dict[str, Summary | None], labels: dict[str, str], columns: list[str],
                note: str = "") -> Table:
    """Rows `labels` (row id: shown label), each the run `runs[id]` (None: not run here),
    beside the paper's row of the same id."""
    shown, numbers, sources = {}, [], []
    for rid, label in labels.items():
        s = runs.get(rid)
        row = {}
        for c in columns:
            header, fn, kind = METRICS[c]
            port = fn(s) if s is not None else None
            ref = paper.get(rid, {}).get(c)
            row[header] = cell(port, ref, kind)
            numbers.append({"row": label, "column": header, "port": port, "paper": ref,
                            "run": s["run_name"] if s else None})
        shown[label if s is not None else f"{label} (not run here)"] = row
        if s is not None:
            sources.append(s["run_name"])
    return Table(key, title, pd.DataFrame.from_dict(shown, orient="index"),
                 pd.DataFrame(numbers), sources, note)


MAIN_ROWS: dict[tuple[str, str], str] = {  # (method, variant): the paper's row
    ("reference", "default"): "OpenVLA-OFT (ref.)",
    ("act", "default"): "ACT",
    ("act", "tactile=True"): "ACT + UniVTAC",
    ("tactile_vla", "default"): "Tactile-VLA",
    ("ppo_option", "default"): "",
    ("sac_residual", "default"): "",
    ("vitar", "default"): "ViTaR",
}
PAPER_ONLY = ("VITaL", "pi0.5")


def main_table(runs: dict[tuple[str, str], Summary]) -> Table:
    """Table 1: success per UniVTAC task, every method that ran, beside its paper row; the
    paper's rows with no counterpart here are listed as reported there."""
    shown, numbers, sources = {}, [], []
    for (method, variant), paper_name in MAIN_ROWS.items():
        s = runs.get((method, variant))
        if s is None:
            continue
        label = method if variant == "default" else f"{method} ({variant})"
        paper = MAIN_TABLE.get(paper_name)
        row = {}
        for i, t in enumerate(TASK_ORDER):
            stats = s["tasks"].get(t)
            port = stats["success_rate"] if stats else None
            ref = paper[i] if paper else None
            row[t] = cell(port, ref, "rate")
            numbers.append({"row": label, "column": t, "port": port, "paper": ref,
                            "ci_low": stats["success_ci_low"] if stats else None,
                            "ci_high": stats["success_ci_high"] if stats else None,
                            "episodes": stats["episodes"] if stats else None,
                            "run": s["run_name"]})
        ran = [s["tasks"][t]["success_rate"] for t in TASK_ORDER if t in s["tasks"]]
        port_mean = sum(ran) / len(ran) if ran else None
        ref_mean = sum(paper) / len(paper) if paper else None
        row["mean"] = cell(port_mean, ref_mean, "rate")
        numbers.append({"row": label, "column": "mean", "port": port_mean, "paper": ref_mean,
                        "run": s["run_name"]})
        shown[label + (f" / {paper_name}" if paper_name else "")] = row
        sources.append(s["run_name"])
    for name in PAPER_ONLY:
        values = MAIN_TABLE[name]
        shown[f"{name} (paper, not run here)"] = {
            **{t: f"({v:.2f})" for t, v in zip(TASK_ORDER, values)},
            "mean": f"({sum(values) / len(values):.2f})"}
    return Table("main", "Success per UniVTAC task (Table 1)",
                 pd.DataFrame.from_dict(shown, orient="index"), pd.DataFrame(numbers),
                 sources, "Each cell: this port's success rate (the paper's). A row's label "
                 "names the port's method / the paper's row it stands for; the port's base is "
                 "the scripted reference, the paper's a frozen OpenVLA-OFT.")


def rl_table(runs: dict[tuple[str, str], Summary]) -> Table:
    paper = {"ppo_option": RL_TABLE["PPO-option"], "sac_residual": RL_TABLE["SAC-residual"],
             "vitar": RL_TABLE["ViTaR"]}
    paper = {k: {**v, "avg": 100 * v["mean"]} for k, v in paper.items()}
    return _rows_table("rl", "Direct residual RL against ViTaR (tab:rl_comparison)", paper,
                       {m: runs.get((m, "default")) for m in paper},
                       {"ppo_option": "PPO-option", "sac_residual": "SAC-residual",
                        "vitar": "Full ViTaR"}, ["rec", "pres", "unsafe", "avg"],
                       "Rec. / Pres.: success on the matched starts where the reference "
                       "failed / succeeded, pooled over the tasks.")


def _full(runs: dict[tuple[str, str], Summary]) -> Summary | None:
    return runs.get(("vitar", "full")) or runs.get(("vitar", "default"))


def ablation_table(key: str, title: str, paper: dict[str, dict[str, float]],
                   labels: dict[str, str], columns: list[str],
                   runs: dict[tuple[str, str], Summary], note: str = "") -> Table:
    chosen = {v: (_full(runs) if v == "full" else runs.get(("vitar", v))) for v in labels}
    return _rows_table(key, title, paper, chosen, labels, columns, note)


HELD_OUT_NOTE = ("P>B, B>N, FPR@80, Off. T1, Pos. cov. and Best gain are held-out "
                 "diagnostics on branch groups of training seeds, averaged over the tasks "
                 "weighted by their groups.")


def ablation_tables(runs: dict[tuple[str, str], Summary]) -> list[Table]:
    return [
        ablation_table("contact", "Contact information and scaling (tab:contact_magnitude)",
                       CONTACT_TABLE, {"wo_state": "w/o State", "wo_tac": "w/o Tac.",
                                       "wo_both": "w/o Both", "fixed_scale": "Fixed Scale",
                                       "full": "Full ViTaR"},
                       ["rec", "unsafe", "avg"], runs),
        ablation_table("egm", "EGM ablation (tab:egm_offline)", EGM_TABLE,
                       {"egm_raw_score": "RawScore", "egm_pair_rank": "PairRank",
                        "egm_gap": "+ Gap", "full": "+ Restore (Full ViTaR)"},
                       ["p_gt_b", "b_gt_n", "fpr_at_80_recall", "avg"], runs, HELD_OUT_NOTE),
        ablation_table("ram", "RAM ablation (tab:ram_offline)", RAM_TABLE,
                       {"ram_egm_greedy": "EGM-Greedy", "ram_outcome_only": "Outcome-only",
                        "ram_effect_only": "Effect-only", "ram_unweighted": "Unweighted",
                        "ram_two_stage": "Two-stage", "full": "Full RAM"},
                       ["off_t1", "rec", "avg"], runs, HELD_OUT_NOTE),
        ablation_table("restoration", "Restoration-quality treatment (tab:sensitivity a)",
                       RESTORATION_TABLE,
                       {"restore_strict_pass": "Strict-pass", "full": "Strict + downwtd.",
                        "restore_none": "No restoration wt.",
                        "restore_relaxed": "Relaxed threshold"},
                       ["p_gt_b", "b_gt_n", "fpr_at_80_recall", "avg"], runs, HELD_OUT_NOTE),
        ablation_table("option_set", "Residual option set (tab:option_set)", OPTION_TABLE,
                       {"option_random": "Matched random 7D set",
                        "full": "Structured 7D (Full ViTaR)"},
                       ["positive_coverage", "best_gain", "rec", "pres", "unsafe", "avg"],
                       runs, HELD_OUT_NOTE),
    ]


# column key: (header, how it is printed: count, rate, rate3, percent or pp)
STABILITY_COLUMNS = {"groups": ("Groups", "count"), "k": ("K", "count"),
                     "sd_dq": ("SD(dq)", "rate3"), "spearman": ("Spearman", "rate"),
                     "kendall": ("Kendall", "rate"), "labels": ("Labels", "rate"),
                     "p_gt_b": ("P>B agr.", "rate"), "b_gt_n": ("B>N agr.", "rate")}
MULTISCALE_COLUMNS = {"states": ("States", "count"), "exact": ("Exact", "rate"),
                      "w1": ("W1", "rate"), "error": ("Error", "rate"),
                      "regret": ("Regret", "rate"), "success": ("Success (%)", "percent"),
                      "unsafe": ("Unsafe.", "rate"),
                      "vs_fixed": ("Success vs Fixed-1.0 (pp)", "pp")}
# the multiscale protocol's rows (analysis/multiscale_figures.py) as the paper names them
MULTISCALE_ROWS = {"fixed_1.0": "Fixed-1.0", "no_tactile": "No fine tactile",
                   "vitar": "ViTaR scaling", "oracle": "Discrete oracle"}


def _figure_cell(port: float | None, paper: float | None, kind: str) -> str:
    if kind == "count":
        fmt = (lambda v: f"{v:.0f}")
    elif kind == "rate3":
        fmt = (lambda v: f"{v:.3f}")
    elif kind == "pp":  # a difference of rates, in percentage points
        fmt = (lambda v: f"{v:+.1f}")
    else:
        return cell(port, paper, kind)
    if port is None and paper is None:
        return "-"
    return (f"{'-' if port is None else fmt(port)}" +
            ("" if paper is None else f" ({fmt(paper)})"))


def protocol_table(key: str, title: str, paper: dict[str, dict[str, float]],
                   measured: dict[str, tuple[dict[str, float], str]],
                   columns: dict[str, tuple[str, str]], note: str) -> Table:
    """A diagnostic protocol's table: rows `measured` (row: (figures, source run name)),
    beside the paper's rows of the same name; a paper row with no measurement is marked
    as not run here. Percent columns take rates and show percent."""
    shown, numbers, sources = {}, [], []
    for row in dict.fromkeys([*paper, *measured]):
        figures, run = measured.get(row, (None, None))
        cells = {}
        for c, (header, kind) in columns.items():
            port = None if figures is None else figures.get(c)
            if port is not None and kind in ("percent", "pp"):
                port = 100 * port
            ref = paper.get(row, {}).get(c)
            cells[header] = _figure_cell(port, ref, kind)
            numbers.append({"row": row, "column": header, "port": port, "paper": ref,
                            "run": run})
        shown[row if figures is not None else f"{row} (paper, not run here)"] = cells
        if run:
            sources.append(run)
    return Table(key, title, pd.DataFrame.from_dict(shown, orient="index"),
                 pd.DataFrame(numbers), sorted(set(sources)), note)


def stability_table(measured: dict[str, tuple[dict[str, float], str]], note: str) -> Table:
    """measured: platform ("UniVTAC", "Physical"): (the overall figures, source run)."""
    return protocol_table("stability", "Repeated branch outcomes (tab:sensitivity b)",
                          STABILITY_TABLE, measured, STABILITY_COLUMNS, note)


def multiscale_table(result: tuple[dict[str, dict[str, float]], str] | None, note: str
                     ) -> Table:
    """result: (the protocol's rows by key, source run), or None."""
    measured = {} if result is None else {
        MULTISCALE_ROWS[k]: (v, result[1]) for k, v in result[0].items()}
    return protocol_table("multiscale", "Held-out multiscale evaluation "
                          "(tab:multiscale_scaling)", MULTISCALE_TABLE, measured,
                          MULTISCALE_COLUMNS, note)
