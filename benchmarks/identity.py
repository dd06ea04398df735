"""Proof that a speed-up changed nothing: the per-episode records of fixed episodes, to be
written before and after a change and compared. One command each:

    python -m benchmarks.identity write before.json                # on the old commit
    python -m benchmarks.identity write after.json                 # on the new one
    python -m benchmarks.identity compare before.json after.json   # exit 1 on a difference
    python -m benchmarks.identity write f.json --sims pybullet --episodes 10 \\
        --vitar-run runs/<a vitar run>                             # ... and ViTaR's episodes

Every record field is compared except its wall time: success, stop reason, steps, progress,
press depth and slip (floats, compared exactly), clipped actions and extras. The seeds are
the benchmarks' own (1_000_000 + i, in no protocol's cohort), one worker per simulator, so
an episode also follows every episode before it on the same worker, as in a run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from benchmarks.run import SEED
from benchmarks.vitar_model import trained_tasks, vitar_spec
from harness.kernel.catalog import SIMS
from harness.runtime.jobs import EpisodeJob
from harness.runtime.worker import Worker, WorkerSpec
from harness.tasks import TASKS


def records(spec: WorkerSpec, tasks: list[str], episodes: int) -> list[dict]:
    worker = Worker(spec)
    out = []
    try:
        for task in tasks:
            for i in range(episodes):
                rec = worker(EpisodeJob(task, i, SEED + i)).to_dict()
                rec.pop("seconds")
                out.append(rec)
    finally:
        worker.close()
    return out


def write(path: Path, sims: list[str], episodes: int, vitar_run: Path | None) -> None:
    out = {f"{sim}/reference": records(WorkerSpec(sim=sim, method="reference"),
                                       TASKS.names(), episodes) for sim in sims}
    if vitar_run is not None:
        out["pybullet/vitar"] = records(vitar_spec(vitar_run), trained_tasks(vitar_run),
                                        episodes)
    path.write_text(json.dumps(out, indent=1, sort_keys=True, default=str))
    print(f"{path}: " + ", ".join(f"{k} {len(v)} episodes" for k, v in out.items()))


def compare(before: Path, after: Path) -> bool:
    a, b = json.loads(before.read_text()), json.loads(after.read_text())
    same = True
    for key in sorted(set(a) | set(b)):
        if key not in a or key not in b or len(a[key]) != len(b[key]):
            print(f"{key}: not in both files with the same episodes")
            same = False
            continue
        diffs = [(x, y) for x, y in zip(a[key], b[key]) if x != y]
        print(f"{key}: {len(a[key]) - len(diffs)}/{len(a[key])} identical")
        for x, y in diffs:
            fields = {f: (x[f], y.get(f)) for f in x if x[f] != y.get(f)}
            print(f"  {x['task']} episode {x['index']}: {fields}")
        same = same and not diffs
    return same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="write the records of the fixed episodes")
    w.add_argument("path", type=Path)
    w.add_argument("--sims", nargs="*", default=SIMS.names())
    w.add_argument("--episodes", type=int, default=3, help="per task")
    w.add_argument("--vitar-run", type=Path, help="a finished vitar run: its episodes too")
    c = sub.add_parser("compare", help="compare two files; exit 1 if they differ")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    args = ap.parse_args()
    if args.cmd == "write":
        write(args.path, args.sims, args.episodes, args.vitar_run)
    elif not compare(args.before, args.after):
        sys.exit(1)


if __name__ == "__main__":
    main()
