"""Success-rate statistics: Wilson score intervals and per-task summaries."""

from __future__ import annotations

import math
from collections.abc import Iterable

from harness.kernel.types import EpisodeRecord

Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (0, 1) when n == 0."""
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes}/{n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def summarise(records: Iterable[EpisodeRecord]) -> dict:
    """Counts, rates and intervals over one task's episodes."""
    recs = list(records)
    n = len(recs)
    succ = sum(r.success for r in recs)
    unsafe = sum(r.unsafe for r in recs)
    errors = sum(r.error is not None for r in recs)
    lo, hi = wilson_interval(succ, n)
    reasons: dict[str, int] = {}
    for r in recs:
        reasons[r.stop_reason] = reasons.get(r.stop_reason, 0) + 1
    return {
        "episodes": n,
        "successes": succ,
        "success_rate": succ / n if n else 0.0,
        "success_ci_low": lo,
        "success_ci_high": hi,
        "unsafe": unsafe,
        "unsafe_rate": unsafe / n if n else 0.0,
        "num_errors": errors,
        "mean_progress": sum(r.progress for r in recs) / n if n else 0.0,
        "seconds_per_episode": sum(r.seconds for r in recs) / n if n else 0.0,
        "stop_reasons": dict(sorted(reasons.items())),
    }


def paired_difference(pairs: Iterable[tuple[bool, bool]]) -> dict:
    """Success rate of a minus b over matched pairs (a_success, b_success), with a 95% Wald
    interval for matched pairs (on the discordant pairs): the interval every paired
    comparison here reports."""
    pairs = list(pairs)
    n = len(pairs)
    if n == 0:
        raise ValueError("no matched pairs")
    b = sum(x and not y for x, y in pairs)  # a only
    c = sum(y and not x for x, y in pairs)  # b only
    diff = (b - c) / n
    se = math.sqrt(max(0.0, b + c - (b - c) ** 2 / n)) / n
    return {"pairs": n, "a_only": b, "b_only": c, "difference": diff,
            "ci_low": diff - Z95 * se, "ci_high": diff + Z95 * se}


def matched_start(method: Iterable[EpisodeRecord], reference: Iterable[EpisodeRecord]
                  ) -> dict:
    """Paired comparison on the same starts (matched by seed): Rec = success where the
    reference failed, Pres = success where it succeeded, the paired difference in success
    rate with a 95% interval for matched pairs (Wald on the discordant pairs)."""
    ref = {r.seed: r for r in reference}
    pairs = [(r, ref[r.seed]) for r in method if r.seed in ref]
    n = len(pairs)
    if n == 0:
        raise ValueError("no matched starts between the two runs")
    failed = [m for m, r in pairs if not r.success]
    kept = [m for m, r in pairs if r.success]
    d = paired_difference((m.success, r.success) for m, r in pairs)
    return {
        "matched": n,
        "reference_successes": sum(r.success for _, r in pairs),
        "method_successes": sum(m.success for m, _ in pairs),
        "rec": sum(m.success for m in failed) / len(failed) if failed else None,
        "pres": sum(m.success for m in kept) / len(kept) if kept else None,
        "unsafe": sum(m.unsafe for m, _ in pairs) / n,
        "paired_difference": d["difference"],
        "paired_ci_low": d["ci_low"],
        "paired_ci_high": d["ci_high"],
        "method_only": d["a_only"],
        "reference_only": d["b_only"],
    }
