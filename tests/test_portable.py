"""Portable mode (harness.portable): with the kernels pinned, runs on machines of different
CPU features give the same episodes; unpinned, they do not.

A "machine" here is this one with features turned off in the libraries that dispatch on
them (what NPY_DISABLE_CPU_FEATURES, ATEN_CPU_CAPABILITY, OPENBLAS_CORETYPE and
NUMBA_CPU_NAME do). This machine has no AVX-512, so its "AVX-512 on" and "off" runs are the
same machine and the v3 case checks only the mechanism here; on a machine with AVX-512 it
is the real check. The v2 case shows the pinning at work on this machine: AVX2 on or off
changes every contact-rich episode unpinned, and none in portable mode.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.portable import PORTABLE_LEVELS
from tests.harness_cli import harness

pytestmark = pytest.mark.slow

WITHOUT_AVX512 = {"NPY_DISABLE_CPU_FEATURES": PORTABLE_LEVELS["x86-64-v3"][
    "NPY_DISABLE_CPU_FEATURES"], "ATEN_CPU_CAPABILITY": "avx2"}
WITHOUT_AVX2 = {k: v for k, v in PORTABLE_LEVELS["x86-64-v2"].items()}  # same kernels, unpinned


def episodes(tmp_path: Path, name: str, portable: str, machine: dict[str, str]) -> list[dict]:
    out = tmp_path / "runs"
    res = harness("run", "tasks=[put_bottle]", "episodes=2", "videos=0", "executor=serial",
                  f"portable={portable}", f"run_name={name}", f"output_dir={out}",
                  cwd=tmp_path, env_extra=machine, isolated=True)
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / name / "summary.json").read_text())
    assert summary["numerics"]["portable"] == portable
    records = [json.loads(line) for line in (out / name / "journal.jsonl").read_text()
               .splitlines()]
    return [{k: v for k, v in r.items() if k != "seconds"} for r in records]


def test_portable_v3_runs_equal_with_avx512_on_and_off(tmp_path):
    on = episodes(tmp_path, "v3_on", "x86-64-v3", {})
    off = episodes(tmp_path, "v3_off", "x86-64-v3", WITHOUT_AVX512)
    assert on == off


def test_avx2_changes_episodes_unpinned_and_not_in_portable_mode(tmp_path):
    with_avx2 = episodes(tmp_path, "off_avx2", "off", {})
    without = episodes(tmp_path, "off_no_avx2", "off", WITHOUT_AVX2)
    assert with_avx2 != without  # the last bits differ: progress, press or slip
    pinned = episodes(tmp_path, "v2_avx2", "x86-64-v2", {})
    pinned_without = episodes(tmp_path, "v2_no_avx2", "x86-64-v2", WITHOUT_AVX2)
    assert pinned == pinned_without
