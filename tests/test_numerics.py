"""Every run records what decides its last bits (harness.runtime.records.numerics), and
`harness compare` says when two runs cannot be identical one by one for that reason."""

from __future__ import annotations

import json

from harness.pipeline.lookup import compare_runs
from harness.runtime.records.journal import Journal
from harness.runtime.records.numerics import (
    numerics_differences,
    numerics_fingerprint,
    numerics_id,
)
from tests.test_compare import record


def test_the_fingerprint_names_the_dispatch_and_the_libraries():
    fp = numerics_fingerprint()
    assert {"cpu", "numpy_simd", "torch_cpu", "blas", "version/numpy", "version/torch",
            "version/scipy", "version/opencv-python", "version/pybullet"} <= set(fp)
    assert "SSE2" in fp["numpy_simd"].split()  # x86-64's baseline, always dispatched
    assert numerics_id(fp) == numerics_id({**fp, "cpu": "another name, same features"})
    assert numerics_id(fp) != numerics_id({**fp, "numpy_simd": fp["numpy_simd"] + " AVX512F"})


def run_folder(path, numerics):
    path.mkdir(parents=True)
    journal = Journal(path / "journal.jsonl")
    for seed in range(1_000_000, 1_000_020):
        journal.append(record("lift_can", seed, seed % 3 == 0))
    journal.close()
    (path / "summary.json").write_text(json.dumps({"numerics": numerics}))


def test_compare_says_when_numerics_differ_and_stays_quiet_when_they_agree(tmp_path):
    fp = numerics_fingerprint()
    run_folder(tmp_path / "a", fp)
    run_folder(tmp_path / "same", fp)
    run_folder(tmp_path / "avx512", {**fp, "numpy_simd": fp["numpy_simd"] + " AVX512F"})
    run_folder(tmp_path / "old", None)  # from before fingerprints were recorded
    _, text = compare_runs("a", "avx512", str(tmp_path), None, 0.05, 0.1)
    assert text.startswith("A and B ran with different numerics (numpy_simd): their "
                           "episodes cannot be identical one by one")
    for other in ("same", "old"):
        _, text = compare_runs("a", other, str(tmp_path), None, 0.05, 0.1)
        assert "different numerics" not in text
    assert numerics_differences(fp, None) == []
