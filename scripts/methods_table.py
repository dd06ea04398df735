"""Every method's run side by side, with the paper's reported rows (not run here).

    python scripts/methods_table.py RUN_DIR [RUN_DIR ...] [--publish docs/results/baselines.md]

RUN_DIR: a run folder (its summary.json) or the summary file itself. Each row: per task the
successes with their Wilson interval, the mean, the unsafe/early-stop rate, and the wall
time of training (collection included) and of evaluation; the paper's rows for the runs'
suite (benchmarks.baselines.methods_page, which the whole-set benchmark publishes too).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.baselines import methods_page
from harness.commandline.publish import publish


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--publish", default=None)
    ap.add_argument("--notes", default="", help="a sentence for the page (how the runs ran)")
    args = ap.parse_args()
    summaries = []
    for run in args.runs:
        path = Path(run) / "summary.json" if Path(run).is_dir() else Path(run)
        if not path.exists():
            raise SystemExit(f"no summary at {path}: give a run folder or its summary.json")
        summaries.append(json.loads(path.read_text()))
    title, table, notes = methods_page(summaries, args.notes)
    print(table)
    if args.publish:
        print(f"published: {publish(args.publish, title, table, notes)}")


if __name__ == "__main__":
    main()
