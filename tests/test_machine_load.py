"""The machine's load beside a run: what says whether its wall times are its own."""

from __future__ import annotations

import os

from harness.runtime.records.machine_load import LoadSampler, shared


def test_the_sampler_keeps_the_mean_and_peak_and_carries_earlier_sessions():
    values = iter([1.0, 3.0, 2.0])
    s = LoadSampler(every_s=3600, read=lambda: next(values)).start()  # one sample at start
    s.sample()
    figures = s.stop()  # and one at the end
    assert figures["samples"] == 3 and figures["mean"] == 2.0 and figures["max"] == 3.0
    assert figures["cores"] == (os.cpu_count() or 1)
    resumed = LoadSampler(every_s=3600, read=lambda: 5.0, earlier=figures)
    resumed.sample()
    again = resumed.figures()
    assert again["samples"] == 4 and again["mean"] == 11.0 / 4 and again["max"] == 5.0


def test_a_load_above_the_cores_is_a_shared_machine():
    assert not shared(2.3, 2)  # the run's own two workers and its driver
    assert shared(3.9, 2)  # another two-worker job beside it
    assert not shared(9.0, 8) and shared(10.5, 8)
