"""Two runs compared on matched seeds: is B better, the same, or worse than A?

Per task the episodes are paired by seed. Where every pair is the same episode (every
field of the record but its wall time), the task is *identical*: a deterministic rerun
says so exactly, without a test. Otherwise two paired signals are tested:

- success: the exact McNemar test on the discordant pairs (statsmodels), with Newcombe's
  interval (his method 10: Wilson intervals of the two marginal rates, corrected for their
  correlation) for the paired difference B - A;
- progress, the task's own measure of how far an episode got (0-1): the Wilcoxon
  signed-rank test on the paired differences B - A (scipy; pairs that did not move are
  left out). It sees an episode that got less far without failing, or failed later, so it
  is the more sensitive of the two.

All 2 x tasks p-values are Holm-corrected together (statsmodels' multipletests), so a
comparison calls a false regression no more often than `alpha` whatever its number of
tasks and signals. The verdict of a task, with `alpha` (default 0.05) and `margin`
(default 0.10):

- REGRESSED / IMPROVED: a signal's Holm-adjusted p < alpha, by the sign of its
  difference (a drop in either signal is a regression);
- HELD: neither significant, and Newcombe's interval for success rules out a drop larger
  than the margin; an identical task is HELD;
- UNDERPOWERED: neither significant, and a drop larger than the margin is not ruled out
  (too few episodes to say it held).

The pooled line tests every task's pairs together, both signals Holm-corrected as a pair,
with the same rules; the overall verdict is REGRESSED as soon as a task or the pool is.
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


def wilcoxon_progress(pairs: list[tuple[EpisodeRecord, EpisodeRecord]]) -> float:
    """Two-sided Wilcoxon signed-rank p-value of the progress differences B - A; 1.0 when
    no pair moved."""
    diffs = [b.progress - a.progress for a, b in pairs]
    if not any(diffs):
        return 1.0
    from scipy.stats import wilcoxon

    return float(wilcoxon(diffs, zero_method="wilcox").pvalue)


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
    progress_difference: float = 0.0  # mean over the pairs of B's progress - A's
    progress_p_value: float = 1.0
    # the pairs that are not the same episode: their seeds; pooled over tasks, "task:seed"
    # (every task starts from the same seeds, so a bare seed would name several episodes)
    changed_seeds: list[int | str] = field(default_factory=list)
    p_adjusted: float = 1.0
    progress_p_adjusted: float = 1.0
    verdict: str = "UNDERPOWERED"

    @property
    def changed(self) -> int:
        return len(self.changed_seeds)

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
    changed = [b.seed for a, b in pairs if not same_episode(a, b)]
    p_progress = wilcoxon_progress(pairs) if changed else 1.0
    return PairedResult(pairs=len(pairs), a_successes=both + a_only, b_successes=both + b_only,
                        a_only=a_only, b_only=b_only, identical=not changed,
                        difference=(b_only - a_only) / len(pairs), ci_low=lo, ci_high=hi,
                        p_value=p, p_adjusted=p,
                        progress_difference=sum(b.progress - a.progress for a, b in pairs)
                        / len(pairs),
                        progress_p_value=p_progress, progress_p_adjusted=p_progress,
                        changed_seeds=changed)


def verdict(r: PairedResult, alpha: float, margin: float) -> str:
    if r.identical:
        return "HELD"
    signals = ((r.p_adjusted, r.difference), (r.progress_p_adjusted, r.progress_difference))
    if any(p < alpha and d < 0 for p, d in signals):
        return "REGRESSED"
    if any(p < alpha and d > 0 for p, d in signals):
        return "IMPROVED"
    return "HELD" if r.ci_low > -margin else "UNDERPOWERED"


def holm(p_values: list[float], alpha: float) -> list[float]:
    """Holm-adjusted p-values (statsmodels)."""
    from statsmodels.stats.multitest import multipletests

    return [float(p) for p in multipletests(p_values, alpha=alpha, method="holm")[1]]


def _adjust(results: list[PairedResult], alpha: float) -> None:
    """One Holm family: both signals of every result."""
    adjusted = holm([r.p_value for r in results] + [r.progress_p_value for r in results], alpha)
    for r, p_success, p_progress in zip(results, adjusted, adjusted[len(results):]):
        r.p_adjusted, r.progress_p_adjusted = p_success, p_progress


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
    _adjust([tasks[t] for t in shared], alpha)
    for t in shared:
        tasks[t].verdict = verdict(tasks[t], alpha, margin)
    overall = paired_result(pooled)
    overall.changed_seeds = [f"{t}:{s}" for t in shared for s in tasks[t].changed_seeds]
    _adjust([overall], alpha)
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
    and Holm-adjusted), the progress difference with Wilcoxon's p (raw and Holm-adjusted),
    the episodes that changed and the verdict; then the pooled line and the overall
    verdict."""
    rows = [f"| task | A: {name_a} | B: {name_b} | B - A [95% Newcombe] | discordant A/B "
            "| McNemar p (Holm) | progress B - A | Wilcoxon p (Holm) | changed | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|"]

    def line(label: str, r: PairedResult) -> str:
        v = r.verdict + (" (identical)" if r.identical else "")
        return (f"| {label} | {r.a_successes}/{r.pairs} | {r.b_successes}/{r.pairs} | "
                f"{r.difference:+.2f} [{r.ci_low:+.2f}, {r.ci_high:+.2f}] | "
                f"{r.a_only}/{r.b_only} | {r.p_value:.3g} ({r.p_adjusted:.3g}) | "
                f"{r.progress_difference:+.3f} | {r.progress_p_value:.3g} "
                f"({r.progress_p_adjusted:.3g}) | {r.changed} | {v} |")

    for t, r in c.tasks.items():
        rows.append(line(t, r))
    rows.append(line("**all (pooled)**", c.overall))
    n = c.overall.pairs
    head = (f"identical: all {n} matched episodes are the same in A and B." if c.identical
            else f"verdict: {c.overall.verdict} over {n} matched episodes "
                 f"({c.overall.changed} of them changed).")
    notes = [head, "", *rows, "",
             f"Thresholds: alpha {c.alpha} on the exact McNemar test (success) and the "
             f"Wilcoxon signed-rank test (progress), Holm-corrected across the "
             f"{2 * len(c.tasks)} tests of the {len(c.tasks)} tasks (and across the pooled "
             f"line's two); HELD needs Newcombe's 95% interval above -{c.margin:.2f}, else "
             f"UNDERPOWERED. `changed`: matched episodes that are not the same episode."]
    if c.unmatched:
        notes.append("Unmatched episodes (compared only on shared seeds): " + ", ".join(
            f"{t} A {u['a']} B {u['b']}" for t, u in c.unmatched.items()) + ".")
    return "\n".join(notes)
