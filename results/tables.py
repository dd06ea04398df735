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
