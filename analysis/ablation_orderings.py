"""The paper's ablation orderings, checked against a port's ablation runs.

Each family of the paper's ablation tables (contact/scale, EGM, RAM, restoration, option set)
reports an average success per variant, with the full method best in every family. Here, per
family: each variant's mean success on this port beside the paper's, its paired difference
from the full method on the same evaluation starts (every task pooled, 95% interval), and
whether "the full method beats this variant" holds, is reversed, or is not resolved by the
episodes; then how well the family's whole ordering agrees (Kendall's tau).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from scipy.stats import kendalltau

from analysis.paper import ABLATION_FAMILIES
from analysis.stats import paired_difference
from harness.kernel.types import EpisodeRecord

# Average success (%) per variant in the paper's ablation tables (analysis/paper.py); "full"
# is Full ViTaR (61.3%) in every family.
PAPER_FULL = 61.3
PAPER_ABLATIONS: dict[str, dict[str, float]] = {
    family: {v: row["avg"] for v, row in table.items() if v != "full"}
    for family, table in ABLATION_FAMILIES.items()}


def full_versus(full: Iterable[EpisodeRecord], variant: Iterable[EpisodeRecord]) -> dict:
    """Full minus variant on matched starts, pooled over tasks (pairs keyed by task and
    seed, so tasks that share evaluation seeds are never mixed)."""
    other = {(r.task, r.seed): r.success for r in variant}
    pairs = [(r.success, other[(r.task, r.seed)]) for r in full if (r.task, r.seed) in other]
    return paired_difference(pairs)


def verdict(diff: dict) -> str:
    if diff["a_only"] == diff["b_only"] == 0:
        return "identical episodes"
    if diff["ci_low"] > 0:
        return "holds"
    if diff["ci_high"] < 0:
        return "reversed"
    return "not resolved"


def ordering_report(means: Mapping[str, float],
                    episodes: Mapping[str, list[EpisodeRecord]]) -> str:
    """Markdown: one table of every ablated variant that ran (and the full method), then one
    line per family on its ordering. `means` are mean success rates over tasks (0-1)."""
    if "full" not in means:
        raise ValueError("the paper's orderings are against the full method; run names=[full,...]")
    rows = ["| family | variant | paper avg | port mean | full - variant, paired [95% CI] "
            "| full beats it? (paper: yes) |", "|---|---|---|---|---|---|"]
    rows.append(f"| all | full | {PAPER_FULL:.1f}% | {100 * means['full']:.1f}% | | |")
    lines = []
    for family, paper in PAPER_ABLATIONS.items():
        ran = [v for v in paper if v in means]
        if not ran:
            continue
        for v in ran:
            d = full_versus(episodes["full"], episodes[v])
            rows.append(f"| {family} | {v} | {paper[v]:.1f}% | {100 * means[v]:.1f}% | "
                        f"{100 * d['difference']:+.1f} [{100 * d['ci_low']:+.1f}, "
                        f"{100 * d['ci_high']:+.1f}] | {verdict(d)} |")
        names = ["full", *ran]
        ours = sorted(names, key=lambda n: -means[n])
        theirs = sorted(names, key=lambda n: -(PAPER_FULL if n == "full" else paper[n]))
        line = (f"- **{family}**: paper {' > '.join(theirs)}; port "
                f"{' > '.join(f'{n} ({100 * means[n]:.1f})' for n in ours)}")
        if len(names) > 2:
            tau = kendalltau([PAPER_FULL if n == "full" else paper[n] for n in names],
                             [means[n] for n in names]).statistic
            line += (f"; Kendall tau {tau:+.2f}" if tau == tau
                     else "; Kendall tau undefined (every variant scores the same)")
        lines.append(line)
    return "\n".join(rows) + "\n\nOrderings (mean success over the tasks, %):\n\n" + \
        "\n".join(lines)
