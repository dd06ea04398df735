"""The nightly gate's report (report.md), from its report.json."""

from __future__ import annotations

SEEDS_SHOWN = 12  # changed episodes named per task; the rest are in report.json


def _distinct(items) -> list:
    out: list = []
    for x in items:
        if x not in out:
            out.append(x)
    return out


def _points(drop: float | None) -> str:
    return "-" if drop is None else f"{100 * drop:.0f}"


def _changed(r: dict) -> str:
    if "comparison" not in r:
        return "-"
    overall = r["comparison"]["overall"]
    return f"{len(overall['changed_seeds'])}/{overall['pairs']}"


def _gate_line(sims: list[str], gate: dict) -> str:
    return (f"{', '.join(sims)}: a drop of {100 * gate['drop_task']:.0f} points on one task, "
            f"or {100 * gate['drop_pooled']:.0f} over a cell's tasks, found with "
            f"{100 * gate['power']:.0f}% power, assuming {100 * gate['churn']:.0f}% churn.")


def report_markdown(report: dict) -> str:
    gates = report["gates"]
    gate = next(iter(gates.values()))
    budget = gate["budget_minutes"] * 60
    within = "within" if report["wall_seconds"] <= budget else "OVER"
    rows = ["| simulator | suite | entry | episodes/task | finds: task / pooled pts | verdict "
            "| changed | baseline | seconds |", "|---|---|---|---|---|---|---|---|---|"]
    for r in report["results"]:
        verdict = r["verdict"] + (" (identical)" if r.get("identical") else "")
        d = r["detectable"]
        rows.append(f"| {r['sim']} | {r['suite']} | {r['entry']} | {d['episodes']} | "
                    f"{_points(d['task'])} / {_points(d['pooled'])} | {verdict} | "
                    f"{_changed(r)} | {r.get('baseline', '-')} | {r['seconds']:.0f} |")
    parts = [
        f"{len(report['results'])} runs in {report['wall_seconds']:.0f} s ({within} the "
        f"{gate['budget_minutes']:.0f}-minute budget); {report['regressions']} regressed or "
        f"failed, {report['underpowered']} underpowered; exit status "
        f"{report['exit_status']}. Overrides for every run: {report['overrides'] or 'none'}.",
        "",
        "The gate (harness/conf/nightly.yaml, analysis/power.py; churn: the share of "
        "episodes whose outcome flips either way when the code changes):", "",
        *[f"- {_gate_line([s for s in gates if gates[s] == g], g)}"
          for g in _distinct(gates.values())], "",
        "`finds` is the smallest drop, in points, that a cell's episodes find with that power "
        "(`-`: none); `changed` counts the episodes that differ from the accepted run's.",
        "", *rows]
    changed = [r for r in report["results"] if r.get("changed")]
    if changed:
        parts += ["", "## Changed episodes", ""]
        for r in changed:
            for task, seeds in r["changed"].items():
                shown = ", ".join(map(str, seeds[:SEEDS_SHOWN]))
                extra = len(seeds) - SEEDS_SHOWN
                more = f", ... ({extra} more)" if extra > 0 else ""
                parts.append(f"- {r['sim']} / {r['suite']} / {r['entry']}, {task}: "
                             f"{len(seeds)} episodes (seeds {shown}{more})")
    for r in report["results"]:
        if r.get("table") and not r.get("identical"):
            parts += ["", f"### {r['sim']} / {r['suite']} / {r['entry']}", "", r["table"]]
        if r.get("error"):
            parts += ["", f"### {r['sim']} / {r['suite']} / {r['entry']}: error", "", "```",
                      r["traceback"].rstrip(), "```"]
    return "\n".join(parts)
