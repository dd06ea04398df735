"""The README's headline is written from the benchmark report's figures."""

from __future__ import annotations

import json

import pytest

from benchmarks.headline import END, START, main


def estimate(v, lo, hi):
    return {"value": v, "low": lo, "high": hi}


REPORT = {"benchmark": "univtac_pybullet", "commit": "ecdee1c0123456789", "sims": {
    "pybullet": {"tasks": ["lift_can", "insert_tube"], "entries": {
        "reference": {"seeds": 1, "iqm": estimate(0.45, 0.40, 0.50),
                      "vs_vitar": {"poi": estimate(0.71, 0.60, 0.80),
                                   "paired": {"difference": 0.114, "ci_low": 0.09,
                                              "ci_high": 0.14}}},
        "vitar": {"seeds": 3, "iqm": estimate(0.57, 0.52, 0.61)},
        "act": {"seeds": 3, "iqm": estimate(0.49, 0.44, 0.53),
                "vs_vitar": {"poi": estimate(0.62, 0.50, 0.73), "paired": None}}}}}}


def test_the_headline_block_is_rewritten_from_the_report(tmp_path):
    report, readme = tmp_path / "univtac_pybullet.json", tmp_path / "README.md"
    report.write_text(json.dumps(REPORT))
    readme.write_text(f"# Title\n\n{START}\nold figures\n{END}\n\n## Next\n")
    assert main(["--report", str(report), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old figures" not in text and text.endswith("## Next\n")
    assert "commit `ecdee1c012`" in text and "0.570 [0.520, 0.610] (3 training seeds)" in text
    assert "| reference | 1 | 0.450 [0.400, 0.500] | +0.120 | 0.710 [0.600, 0.800] | " \
           "+0.114 [+0.090, +0.140] |" in text
    assert "| act | 3 | 0.490 [0.440, 0.530] | +0.080 | 0.620 [0.500, 0.730] | - |" in text
    main(["--report", str(report), "--readme", str(readme)])  # idempotent
    assert readme.read_text() == text


def test_a_readme_without_markers_or_a_report_without_vitar_is_an_error(tmp_path):
    report, readme = tmp_path / "r.json", tmp_path / "README.md"
    report.write_text(json.dumps(REPORT))
    readme.write_text("# no markers\n")
    with pytest.raises(ValueError, match="no headline markers"):
        main(["--report", str(report), "--readme", str(readme)])
    bad = json.loads(json.dumps(REPORT))
    del bad["sims"]["pybullet"]["entries"]["vitar"]
    report.write_text(json.dumps(bad))
    readme.write_text(f"{START}\n{END}\n")
    with pytest.raises(ValueError, match="no 'vitar' entry; it has reference, act"):
        main(["--report", str(report), "--readme", str(readme)])
