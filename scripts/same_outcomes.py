"""Do two sets of runs give the same per-episode outcomes on the same seeds?

    python scripts/same_outcomes.py BEFORE_DIR AFTER_DIR [--ignore-progress TASK ...]

Each directory holds run folders (as `harness run output_dir=DIR` or `python -m
benchmarks.identity DIR` makes them). Runs are paired by folder name; within a pair,
episodes by (task, seed). An episode's outcome is its success, stop reason, step count,
unsafe flag, clipped actions, press and slip maxima, progress, error and extras (floats
compared exactly); progress can be left out for named tasks (a deliberate change to a
progress measure). Prints a table per run pair and exits 1 if anything differs: the check
that a refactor changed nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

FIELDS = ("success", "stop_reason", "steps", "unsafe", "clipped_actions", "max_press_mm",
          "max_slip_m", "progress", "error", "extras")


def outcomes(run_dir: Path) -> dict[tuple[str, int], dict]:
    out = {}
    for line in (run_dir / "journal.jsonl").read_text().splitlines():
        rec = json.loads(line)
        out[(rec["task"], rec["seed"])] = rec
    return out


def compare(before: Path, after: Path, loose: set[str]) -> tuple[int, list[str]]:
    a, b = outcomes(before), outcomes(after)
    diffs, rows = 0, []
    if set(a) != set(b):
        return 1, [f"  episodes differ: {len(set(a) ^ set(b))} not in both"]
    tasks = sorted({t for t, _ in a})
    for task in tasks:
        keys = [k for k in a if k[0] == task]
        fields = [f for f in FIELDS if not (f == "progress" and task in loose)]
        bad = [k for k in keys if any(a[k].get(f) != b[k].get(f) for f in fields)]
        moved = [abs(a[k]["progress"] - b[k]["progress"]) for k in keys]
        diffs += len(bad)
        succ = (sum(a[k]["success"] for k in keys), sum(b[k]["success"] for k in keys))
        rows.append(f"  {task:<22}{len(keys):>5} episodes  success {succ[0]:>3} -> {succ[1]:>3}"
                    f"  differing {len(bad):>3}  max |progress change| {max(moved):.4f}")
    return diffs, rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--ignore-progress", nargs="*", default=[], metavar="TASK")
    args = ap.parse_args()
    total = 0
    for run in sorted(p.parent for p in args.before.glob("*/journal.jsonl")):
        other = args.after / run.name
        if not (other / "journal.jsonl").exists():
            print(f"{run.name}: missing in {args.after}")
            total += 1
            continue
        diffs, rows = compare(run, other, set(args.ignore_progress))
        total += diffs
        print(f"{run.name}: {'same' if diffs == 0 else f'{diffs} episodes differ'}")
        print("\n".join(rows))
    print("identical" if total == 0 else f"DIFFERENT: {total}")
    return 0 if total == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
