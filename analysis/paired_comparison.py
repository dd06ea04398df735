"""Two runs compared on matched seeds: is B better, the same, or worse than A?

Per task the episodes are paired by seed. Where every pair is the same episode (every
field of the record but its wall time), the task is *identical*: a deterministic rerun
says so exactly, without a test. Otherwise:

- the exact McNemar test on the discordant pairs (statsmodels), Holm-corrected across the
  tasks (statsmodels' multipletests);
- Newcombe's interval (his method 10: Wilson intervals of the two marginal rates, corrected
  for their correlation) for the paired difference B - A.

The verdict of a task, with `alpha` (default 0.05) and `margin` (default 0.10):

- IMPROVED / REGRESSED: the Holm-adjusted p < alpha, by the sign of the difference;
- HELD: not significant, and the interval's lower end is above -margin (a drop larger than
  the margin is ruled out); an identical task is HELD;
- UNDERPOWERED: not significant, and a drop larger than the margin is not ruled out (too
  few episodes to say it held).

The overall verdict pools every task's pairs into one more test with the same rules, and
is REGRESSED as soon as any task is.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from analysis.stats import wilson_interval
from harness.kernel.types import EpisodeRecord

VERDICTS = ("IMPROVED", "HELD", "REGRESSED", "UNDERPOWERED")
IGNORED_FIELDS = ("seconds",)  # wall time differs between two runs of the same episode


def same_episode(a: EpisodeRecord, b: EpisodeRecord) -> bool:
    """Every field of the two records equal, but their wall time."""
    da, db = a.to_dict(), b.to_dict()
    for f in IGNORED_FIELDS:
        da.pop(f), db.pop(f)
    return da == db


def newcombe_paired_interval(both: int, a_only: int, b_only: int, neither: int
                             ) -> tuple[float, float]:
    """Newcombe's (1998) method-10 95% interval for p_b - p_a over matched pairs: the
    square-and-add of the two rates' Wilson intervals, with the correlation correction phi
    (Stat. Med. 17:2635). Counts: successes of both, of A only, of B only, of neither."""
    n = both + a_only + b_only + neither
    if n == 0:
        raise ValueError("no matched pairs")
    pa, pb = (both + a_only) / n, (both + b_only) / n
    la, ua = wilson_interval(both + a_only, n)
    lb, ub = wilson_interval(both + b_only, n)
    margins = ((both + a_only), (b_only + neither), (both + b_only), (a_only + neither))
    phi = 0.0
    if min(margins) > 0:  # phi is 0 when a margin is empty (Newcombe's convention)
        cross = both * neither - a_only * b_only
        corrected = cross - n / 2 if cross > n / 2 else (cross if cross < 0 else 0.0)
        phi = corrected / math.sqrt(math.prod(margins))
    d = pb - pa
    lower = d - math.sqrt(max(0.0, (pb - lb) ** 2 - 2 * phi * (pb - lb) * (ua - pa)
                              + (ua - pa) ** 2))
    upper = d + math.sqrt(max(0.0, (ub - pb) ** 2 - 2 * phi * (ub - pb) * (pa - la)
                              + (pa - la) ** 2))
    return max(-1.0, lower), min(1.0, upper)


def mcnemar_exact(a_only: int, b_only: int) -> float:
    """Two-sided exact McNemar p-value on the discordant pairs (statsmodels)."""
    if a_only + b_only == 0:
        return 1.0
    from statsmodels.stats.contingency_tables import mcnemar

    return float(mcnemar([[0, a_only], [b_only, 0]], exact=True).pvalue)


@dataclass
class PairedResult:
    """One task's (or the pooled) comparison."""

    pairs: int
    a_successes: int
    b_successes: int
    a_only: int
    b_only: int
    identical: bool
    difference: float
    ci_low: float
    ci_high: float
    p_value: float
    p_adjusted: float = 1.0
    verdict: str = "UNDERPOWERED"

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def paired_result(pairs: list[tuple[EpisodeRecord, EpisodeRecord]]) -> PairedResult:
    if not pairs:
        raise ValueError("no matched pairs")
    a_only = sum(a.success and not b.success for a, b in pairs)
    b_only = sum(b.success and not a.success for a, b in pairs)
    both = sum(a.success and b.success for a, b in pairs)
    neither = len(pairs) - a_only - b_only - both
    lo, hi = newcombe_paired_interval(both, a_only, b_only, neither)
    p = mcnemar_exact(a_only, b_only)
    return PairedResult(pairs=len(pairs), a_successes=both + a_only, b_successes=both + b_only,
                        a_only=a_only, b_only=b_only,
                        identical=all(same_episode(a, b) for a, b in pairs),
                        difference=(b_only - a_only) / len(pairs), ci_low=lo, ci_high=hi,
                        p_value=p, p_adjusted=p)


def verdict(r: PairedResult, alpha: float, margin: float) -> str:
    if r.identical:
        return "HELD"
    if r.p_adjusted < alpha:
        return "IMPROVED" if r.difference > 0 else "REGRESSED"
    return "HELD" if r.ci_low > -margin else "UNDERPOWERED"


@dataclass
class Comparison:
    tasks: dict[str, PairedResult]
    overall: PairedResult
    unmatched: dict[str, dict[str, int]] = field(default_factory=dict)  # task: {a:, b:}
    alpha: float = 0.05
    margin: float = 0.10

    @property
    def identical(self) -> bool:
        return all(r.identical for r in self.tasks.values())

    @property
    def regressed(self) -> bool:
        return self.overall.verdict == "REGRESSED"

    def to_dict(self) -> dict:
        return {"identical": self.identical, "verdict": self.overall.verdict,
                "alpha": self.alpha, "margin": self.margin,
                "overall": self.overall.to_dict(),
                "tasks": {t: r.to_dict() for t, r in self.tasks.items()},
                "unmatched": self.unmatched}


def compare_records(a: Mapping[str, Iterable[EpisodeRecord]],
                    b: Mapping[str, Iterable[EpisodeRecord]],
                    alpha: float = 0.05, margin: float = 0.10) -> Comparison:
    """Per task (the tasks both runs have), pairs by seed; a task with no shared seed is an
    error. Records in one run's task only are counted as unmatched."""
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if not 0 <= margin <= 1:
        raise ValueError(f"margin must be in [0, 1], got {margin}")
    shared = [t for t in a if t in b]
    if not shared:
        raise ValueError(f"the runs share no task: A has {sorted(a)}, B has {sorted(b)}")
    tasks: dict[str, PairedResult] = {}
    unmatched: dict[str, dict[str, int]] = {}
    pooled: list[tuple[EpisodeRecord, EpisodeRecord]] = []
    for t in shared:
        ra = {r.seed: r for r in a[t]}
        rb = {r.seed: r for r in b[t]}
        seeds = sorted(set(ra) & set(rb))
        if not seeds:
            raise ValueError(f"task {t}: the runs share no episode seed")
        pairs = [(ra[s], rb[s]) for s in seeds]
        pooled += pairs
        tasks[t] = paired_result(pairs)
        if len(ra) != len(seeds) or len(rb) != len(seeds):
            unmatched[t] = {"a": len(ra) - len(seeds), "b": len(rb) - len(seeds)}
    from statsmodels.stats.multitest import multipletests

    p = [tasks[t].p_value for t in shared]
    adjusted = multipletests(p, alpha=alpha, method="holm")[1]
    for t, padj in zip(shared, adjusted):
        tasks[t].p_adjusted = float(padj)
        tasks[t].verdict = verdict(tasks[t], alpha, margin)
    overall = paired_result(pooled)
    overall.verdict = ("REGRESSED" if any(r.verdict == "REGRESSED" for r in tasks.values())
                       else verdict(overall, alpha, margin))
    for t in a:
        if t not in b:
            unmatched[t] = {"a": len(list(a[t])), "b": 0}
    for t in b:
        if t not in a:
            unmatched[t] = {"a": 0, "b": len(list(b[t]))}
    return Comparison(tasks, overall, unmatched, alpha, margin)


def format_comparison(c: Comparison, name_a: str, name_b: str) -> str:
    """Markdown: per task A, B, the difference with Newcombe's interval, McNemar's p (raw
    and Holm-adjusted) and the verdict; then the pooled line and the overall verdict."""
    rows = [f"| task | A: {name_a} | B: {name_b} | B - A [95% Newcombe] | discordant A/B "
            "| McNemar p | Holm p | verdict |", "|---|---|---|---|---|---|---|---|"]

    def line(label: str, r: PairedResult, holm: str) -> str:
        v = r.verdict + (" (identical)" if r.identical else "")
        return (f"| {label} | {r.a_successes}/{r.pairs} | {r.b_successes}/{r.pairs} | "
                f"{r.difference:+.2f} [{r.ci_low:+.2f}, {r.ci_high:+.2f}] | "
                f"{r.a_only}/{r.b_only} | {r.p_value:.3g} | {holm} | {v} |")

    for t, r in c.tasks.items():
        rows.append(line(t, r, f"{r.p_adjusted:.3g}"))
    rows.append(line("**all (pooled)**", c.overall, "-"))
    n = c.overall.pairs
    head = (f"identical: all {n} matched episodes are the same in A and B." if c.identical
            else f"verdict: {c.overall.verdict} over {n} matched episodes.")
    notes = [head, "", *rows, "",
             f"Thresholds: alpha {c.alpha} on the exact McNemar test, Holm-corrected across "
             f"the {len(c.tasks)} tasks; HELD needs Newcombe's 95% interval above "
             f"-{c.margin:.2f}, else UNDERPOWERED."]
    if c.unmatched:
        notes.append("Unmatched episodes (compared only on shared seeds): " + ", ".join(
            f"{t} A {u['a']} B {u['b']}" for t, u in c.unmatched.items()) + ".")
    return "\n".join(notes)
