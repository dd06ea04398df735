import pytest

from harness.kernel.types import EpisodeRecord
from results.stats import summarise, wilson_interval


@pytest.mark.parametrize("k,n,lo,hi", [
    (0, 10, 0.0, 0.2775),      # standard table values of the Wilson score interval
    (5, 10, 0.2366, 0.7634),
    (10, 10, 0.7225, 1.0),
    (30, 100, 0.2189, 0.3958),
])
def test_wilson_interval_matches_reference_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-4)


def test_wilson_rejects_impossible_counts():
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def _rec(i, success, unsafe=False, error=None, reason=None):
    return EpisodeRecord("t", i, 1_000_000 + i, success, unsafe,
                         reason or ("success" if success else "horizon"), 10, 0.5, 0.1,
                         error=error)


def test_summarise_counts_errors_as_failures():
    recs = [_rec(0, True), _rec(1, False, unsafe=True, reason="slip"),
            _rec(2, False, error="boom", reason="error"), _rec(3, True)]
    s = summarise(recs)
    assert (s["episodes"], s["successes"], s["unsafe"], s["num_errors"]) == (4, 2, 1, 1)
    assert s["success_rate"] == 0.5
    assert s["stop_reasons"] == {"error": 1, "slip": 1, "success": 2}
