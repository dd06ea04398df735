"""`harness archive`: a benchmark's finished runs kept in the repository, and put back.

    harness archive output_dir=/work/runs/bench                  # export what is new
    harness archive restore=true output_dir=/work/runs/bench     # on a new machine
    harness archive benchmarks=[univtac_pybullet] archive=results/benchmarks

A benchmark is hours of compute and a machine may not outlive it. Exporting writes each
finished run of every benchmark in `output_dir` (or of `benchmarks=[...]`) that the archive
does not hold yet to `<archive>/<benchmark>/runs/<run>/` (harness.runtime.records.run_archive:
the run folder and its MLflow runs, without videos, demonstrations or model copies), with
the benchmark's state, the runs' logs and the matched reference cohorts' episode caches. A
run is written once and never again, so committing the archive as it grows adds each run's
files once.

Restoring puts every archived run into `output_dir` and its store (new MLflow ids), and
the benchmark's state with it: `harness benchmark` run there afterwards keeps them as
finished and runs the rest. Pages are not archived: a restored benchmark makes them again.

Model files are kept only for the runs conf/benchmark.yaml names (a frozen base, a learning
curve's trained point, a stability protocol's run): `keep_models=[...]` names others,
`keep_models=[all]` keeps every run's.
"""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.settings import StoreSettings
from harness.pipeline.benchmark import STATE, benchmark_plan, run_status
from harness.runtime.records.progress import say
from harness.runtime.records.run_archive import RECORDS, export_run, restore_run
from harness.runtime.records.tracking import Tracker

RUN_NAME = re.compile(r"[A-Za-z0-9_]+__[a-z]+__[A-Za-z0-9_]+__t\d+")
CACHES = "datasets/reference_episodes_*.json"  # the matched reference cohorts' episodes


@dataclass
class ArchiveConfig(StoreSettings):
    archive: str = "results/benchmarks"  # the folder in the repository that keeps the runs
    restore: bool = False  # put the archive back into output_dir (and its store)
    benchmarks: list[str] | None = None  # null: every benchmark found
    keep_models: list[str] | None = None  # runs whose model files are kept; null: the plan's

    def validate(self) -> None:
        super().validate()
        if self.restore and not Path(self.archive).is_dir():
            raise UsageError(f"archive {self.archive!r} is not a folder: nothing to restore")
        if not self.restore and not (Path(self.output_dir) / "benchmarks").is_dir():
            raise UsageError(f"no benchmarks in output_dir {self.output_dir!r} (no "
                             f"benchmarks/ folder): give the output_dir of `harness "
                             f"benchmark`")


def runs_the_plan_reads() -> set[str]:
    """The runs conf/benchmark.yaml's entries and pages read again (by run name)."""
    plan = benchmark_plan()
    texts = [str(o) for spec in plan["entries"].values() for o in spec.get("overrides", [])]
    texts += [str(part) for spec in plan["pages"].values() for part in spec["command"]]
    return {m for text in texts for m in RUN_NAME.findall(text)}


def _benchmarks(root: Path, wanted: list[str] | None) -> list[Path]:
    found = sorted(p.parent for p in root.glob(f"*/{STATE}"))
    if wanted is None:
        return found
    names = [p.name for p in found]
    bad = [w for w in wanted if w not in names]
    if bad:
        raise UsageError(f"no benchmark {bad} under {root}; found: {', '.join(names) or 'none'}")
    return [p for p in found if p.name in wanted]


def export(cfg: ArchiveConfig, echo=say) -> int:
    out, archive = Path(cfg.output_dir), Path(cfg.archive)
    keep = runs_the_plan_reads() if cfg.keep_models is None else set(cfg.keep_models)
    tracker = Tracker(cfg.store_uri(), out)
    new = failed = 0
    for bench in _benchmarks(out / "benchmarks", cfg.benchmarks):
        dest = archive / bench.name
        state = json.loads((bench / STATE).read_text())
        for record in state["cells"].values():
            run = record.get("run")
            if not run or record.get("status") != "finished" or \
                    run_status(out / run) != "finished":
                continue
            if (dest / "runs" / run / RECORDS).exists():
                continue
            try:
                done = export_run(tracker.client, out / run, dest / "runs" / run,
                                  keep_models="all" in keep or run in keep)
            except ValueError as exc:  # one run that cannot be kept; the others still are
                echo(f"archive: {bench.name}/{run}: not archived: {exc}")
                failed += 1
                continue
            log = bench / "logs" / f"{run}.log"
            if log.exists():
                (dest / "logs").mkdir(parents=True, exist_ok=True)
                shutil.copy2(log, dest / "logs" / log.name)
            new += 1
            echo(f"archive: {bench.name}/{run}: {done.runs} MLflow runs, {done.files} files, "
                 f"{done.bytes / 1e6:.1f} MB ({len(done.left_out)} left out"
                 f"{', models kept' if 'all' in keep or run in keep else ''})")
        if dest.is_dir():
            shutil.copy2(bench / STATE, dest / STATE)
    for cache in sorted(out.glob(CACHES)):
        target = archive / cache.relative_to(out)
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(cache, target)
    echo(f"archive: {new} run(s) added to {archive}")
    return 1 if failed else 0


def restore(cfg: ArchiveConfig, echo=say) -> int:
    out, archive = Path(cfg.output_dir), Path(cfg.archive)
    out.mkdir(parents=True, exist_ok=True)
    tracker = Tracker(cfg.store_uri(), out)
    for src in sorted(archive.glob(f"*/{STATE}")):
        name = src.parent.name
        if cfg.benchmarks is not None and name not in cfg.benchmarks:
            continue
        restored = []
        for archived in sorted((src.parent / "runs").glob(f"*/{RECORDS}")):
            run = archived.parent.name
            if run_status(out / run) == "finished":
                continue
            restore_run(tracker, archived.parent, out)
            restored.append(run)
            echo(f"archive: {name}/{run}: restored into {out}")
        _merge_state(src, out / "benchmarks" / name, {p.parent.name for p in
                                                       (src.parent / "runs").glob(f"*/{RECORDS}")})
        for log in sorted((src.parent / "logs").glob("*.log")):
            target = out / "benchmarks" / name / "logs" / log.name
            if not target.exists():
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(log, target)
        echo(f"archive: {name}: {len(restored)} run(s) restored")
    for cache in sorted(archive.glob(CACHES)):
        target = out / cache.relative_to(archive)
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(cache, target)
    return 0


def _merge_state(archived: Path, folder: Path, runs: set[str]) -> None:
    """The archived benchmark state's finished cells (of the runs the archive holds) into
    the benchmark's own state, which is created if there is none; pages are made again."""
    data = json.loads(archived.read_text())
    cells = {k: v for k, v in data["cells"].items()
             if v.get("run") in runs and v.get("status") == "finished"}
    path = folder / STATE
    if path.exists():
        mine = json.loads(path.read_text())
        for key, cell in cells.items():
            if mine["cells"].get(key, {}).get("status") != "finished":
                mine["cells"][key] = cell
        data = mine
    else:
        data["cells"] = cells
    folder.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True))
    tmp.replace(path)


def run_archive(cfg: ArchiveConfig, echo=say) -> int:
    return restore(cfg, echo) if cfg.restore else export(cfg, echo)


COMMAND = Command("keep a benchmark's finished runs in the repository (archive=\n"
                  "results/benchmarks), or put them back on a new machine (restore=true)",
                  run_archive, ArchiveConfig)
