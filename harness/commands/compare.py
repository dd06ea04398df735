"""`harness compare A B`: per task, is run B better, the same, or worse than run A on the
same seeds? (The statistics and thresholds: analysis/paired_comparison.py.)

    harness compare runs/univtac__reference__...  runs/univtac__reference__...
    harness compare <mlflow run id> <run name> output_dir=runs
    harness compare latest:method=reference,sim=pybullet latest:method=vitar
    harness compare A B alpha=0.01 margin=0.05 output=docs/results/compare_x   # .md + .json

A run is named by its folder (a path, or a name under output_dir), its MLflow run id or run
name, or `latest[:tag=value,...]`: the newest finished run whose tags match (suite, method,
sim, base, variant, seed, protocol, realism; role=matched_reference for the reference
cohort a learned method's run is paired with). Exit status: 0, or 1 when the verdict is
REGRESSED (for CI and cron), 2 for a bad argument.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.publish import publish
from harness.commandline.settings import PairedTestSettings, StoreSettings
from harness.pipeline.lookup import compare_runs


@dataclass
class CompareConfig(StoreSettings, PairedTestSettings):
    a: str = ""
    b: str = ""
    output: str | None = None  # a path stem: the report is written to <stem>.md and .json

    def validate(self) -> None:
        super().validate()
        if not self.a or not self.b:
            raise UsageError("compare needs two runs: harness compare A B [KEY=VALUE ...]")


def run_compare(cfg: CompareConfig) -> int:
    comparison, text = compare_runs(cfg.a, cfg.b, cfg.output_dir, cfg.tracking_uri, cfg.alpha,
                                    cfg.margin)
    print(text)
    if cfg.output:
        stem = Path(cfg.output)
        publish(stem.with_suffix(".md"), f"Comparison: {cfg.a} vs {cfg.b}", text,
                f"harness compare {cfg.a} {cfg.b}")
        stem.with_suffix(".json").write_text(json.dumps(
            {"a": cfg.a, "b": cfg.b, **comparison.to_dict()}, indent=2, sort_keys=True))
    return 1 if comparison.regressed else 0


COMMAND = Command("run B against run A on matched seeds, per task: IMPROVED / HELD /\n"
                  "REGRESSED / UNDERPOWERED (exit 1 on REGRESSED); A, B: run folders, MLflow\n"
                  "run ids or names, latest:method=...,sim=... (alpha=0.05 margin=0.10 output=)",
                  run_compare, CompareConfig, positional=("a", "b"))
