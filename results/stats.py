"""Success-rate statistics: Wilson score intervals and per-task summaries."""

from __future__ import annotations

import math
from collections.abc import Iterable

from harness.types import EpisodeRecord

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
