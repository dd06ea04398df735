"""Tables people read, from summaries the commands write (plain text and Markdown)."""

from __future__ import annotations


def format_run_table(summary: dict) -> str:
    """A run's per-task success with Wilson intervals, unsafe stops, errors and time."""
    head = (f"{summary['suite']} / {summary['method']} ({summary['variant']}) on "
            f"{summary['sim']}, seed {summary['seed']}, {summary['protocol']} protocol")
    w = max(16, *(len(t) + 2 for t in summary["tasks"]))
    rows = [f"{'task':<{w}}{'success':>10}{'95% CI':>16}{'unsafe':>8}{'errors':>8}{'s/ep':>8}"]
    for t, s in summary["tasks"].items():
        ci = f"[{s['success_ci_low']:.2f}, {s['success_ci_high']:.2f}]"
        rows.append(f"{t:<{w}}{s['successes']:>4}/{s['episodes']:<5}{ci:>16}{s['unsafe']:>8}"
                    f"{s['num_errors']:>8}{s['seconds_per_episode']:>8.2f}")
    rows.append(f"{'mean':<{w}}{summary['mean_success_rate']:>10.3f}")
    return "\n".join([head, *rows])


def _num(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def format_matched_table(summary: dict) -> str:
    """Markdown: per task the frozen base alone, the method, and the paired difference on
    the same starts with its 95% interval, Rec, Pres and the method's unsafe rate."""
    rows = ["| task | reference | " + summary["method"] + " | paired difference [95% CI] "
            "| Rec | Pres | Unsafe |", "|---|---|---|---|---|---|---|"]
    ref_rates, rates = [], []
    for task, m in summary["matched"].items():
        n = m["matched"]
        ref_rates.append(m["reference_successes"] / n)
        rates.append(m["method_successes"] / n)
        rows.append(f"| {task} | {m['reference_successes']}/{n} | {m['method_successes']}/{n} | "
                    f"{m['paired_difference']:+.2f} [{m['paired_ci_low']:+.2f}, "
                    f"{m['paired_ci_high']:+.2f}] | {_num(m['rec'])} | {_num(m['pres'])} | "
                    f"{m['unsafe']:.2f} |")
    ref, mean = sum(ref_rates) / len(ref_rates), sum(rates) / len(rates)
    rows.append(f"| mean | {ref:.3f} | {mean:.3f} | {mean - ref:+.3f} | | | |")
    return "\n".join(rows)


def format_oracle_table(summary: dict) -> str:
    """Markdown: per task, the branch oracle on the held-out groups (what the dictionary and
    the decision points allow any selector, before one is trained) and the selector's own
    held-out diagnostics."""
    rows = ["| task | held-out groups | base fails | fixable share | oracle success | "
            "breakage | positive coverage | best gain | Off.T1 | base success | "
            "chosen success | chosen fixes | chosen breaks |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for task, d in summary["diagnostics"].items():
        rows.append(f"| {task} | {int(d['groups'])} | {int(d['base_failures'])} | "
                    f"{_num(d['fixable_share'])} | {_num(d['oracle_success'])} | "
                    f"{_num(d['breakage'])} | {_num(d['positive_coverage'])} | "
                    f"{_num(d['best_gain'])} | {_num(d['off_t1'])} | "
                    f"{_num(d['base_success'])} | {_num(d.get('chosen_success'))} | "
                    f"{_num(d.get('chosen_fixes'))} | {_num(d.get('chosen_breaks'))} |")
    return "\n".join(rows)


def run_label(summary: dict) -> str:
    """A run's row name: method (variant), and the frozen base when it is not the scripted
    one (`vitar over act`)."""
    label = summary["method"] + ("" if summary["variant"] == "default"
                                 else f" ({summary['variant']})")
    base = summary.get("base", "scripted")
    if base != "scripted":
        label += f" over {summary.get('base_method') or base}"
    return label


def format_methods_table(summaries: list[dict], paper: dict[str, tuple[float, ...]] | None = None,
                         task_order: tuple[str, ...] | None = None) -> str:
    """Markdown: one row per run (method and variant) with each task's successes and Wilson
    interval, the mean, the unsafe/early-stop rate and the phases' wall times; then the
    paper's rows, marked as reported there and not run here."""
    tasks = list(task_order or summaries[0]["tasks"])
    rows = ["| method | " + " | ".join(tasks) + " | mean | unsafe | train s | eval s |",
            "|---" * (len(tasks) + 5) + "|"]
    for s in summaries:
        label = run_label(s)
        cells = []
        for t in tasks:
            r = s["tasks"].get(t)
            cells.append("-" if r is None else f"{r['successes']}/{r['episodes']} "
                         f"[{r['success_ci_low']:.2f}, {r['success_ci_high']:.2f}]")
        timing = s.get("timing", {})
        train = timing.get("collection_s", 0.0) + timing.get("training_s", 0.0)
        rows.append(f"| {label} | " + " | ".join(cells) + f" | {s['mean_success_rate']:.3f} | "
                    f"{s['unsafe_rate']:.2f} | {train:.0f} | "
                    f"{timing.get('evaluation_s', 0.0):.0f} |")
    for name, values in (paper or {}).items():
        rows.append(f"| {name} (paper, not run here) | " + " | ".join(f"{v:.2f}" for v in values)
                    + f" | {sum(values) / len(values):.3f} | | | |")
    return "\n".join(rows)
