"""`harness archive`: a benchmark's finished runs and pages kept in the repository, and put
back on a new machine.

    harness archive output_dir=/work/runs/bench worktree=/work/bench   # export what is new
    harness archive restore=true output_dir=/work/runs/bench worktree=/work/bench
    harness archive benchmarks=[univtac_pybullet] archive=results/benchmarks

A benchmark is hours of compute and a machine may not outlive it. Exporting writes each
finished run of every benchmark in `output_dir` (or of `benchmarks=[...]`) that the archive
does not hold yet to `<archive>/<benchmark>/runs/<run>/` (the run folder and its MLflow
runs, without videos, demonstrations or model copies: harness.runtime.records.run_archive),
with the benchmark's state, the runs' logs and the matched reference cohorts' episode
caches; and each finished page (`harness benchmark pages=[...]`) with what it published in
`worktree` (the checkout the benchmark ran in) and the runs it made for later pages
(harness.pipeline.benchmark_archive). What is archived is written once and never again, so
committing the archive as it grows adds each run's files once.

Restoring puts every archived run into `output_dir` and its store (new MLflow ids), the
pages' runs beside them and their published files into `worktree`, and the benchmark's
state with them: `harness benchmark` run there afterwards keeps them as finished and runs
the rest. Without `worktree` pages are neither archived nor restored (they are made again).

`in_progress=true` also keeps what a running run has finished of its training (each
task's job: harness.pipeline.kept_jobs), for a machine about to stop: restored into the
same output folder, the run starts again and takes them instead of training those tasks
again (a job is named by its fields, the demonstrations' path among them, so another
output folder trains them again). They leave the archive when the run is archived.

Model files are kept only for the runs conf/benchmark.yaml names (a frozen base, a learning
curve's trained point, a stability protocol's run): `keep_models=[...]` names others,
`keep_models=[all]` keeps every run's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from harness.commandline.command import Command
from harness.commandline.compose import UsageError
from harness.commandline.settings import StoreSettings
from harness.pipeline.benchmark_archive import (
    BenchmarkArchive,
    benchmark_folders,
    runs_the_plan_reads,
)
from harness.runtime.records.progress import say


@dataclass
class ArchiveConfig(StoreSettings):
    archive: str = "results/benchmarks"  # the folder in the repository that keeps the runs
    restore: bool = False  # put the archive back into output_dir (and its store)
    benchmarks: list[str] | None = None  # null: every benchmark found
    keep_models: list[str] | None = None  # runs whose model files are kept; null: the plan's
    worktree: str | None = None  # the checkout the pages published into; null: no pages
    in_progress: bool = False  # also a running run's finished training jobs (before a stop)

    def validate(self) -> None:
        super().validate()
        if self.restore and not Path(self.archive).is_dir():
            raise UsageError(f"archive {self.archive!r} is not a folder: nothing to restore")
        if not self.restore and not (Path(self.output_dir) / "benchmarks").is_dir():
            raise UsageError(f"no benchmarks in output_dir {self.output_dir!r} (no "
                             f"benchmarks/ folder): give the output_dir of `harness "
                             f"benchmark`")
        if self.worktree is not None and not Path(self.worktree).is_dir():
            raise UsageError(f"worktree {self.worktree!r} is not a folder: give the checkout "
                             f"the benchmark ran its pages in")
        if not self.restore and self.benchmarks is not None:
            found = [p.name for p in benchmark_folders(Path(self.output_dir))]
            bad = [b for b in self.benchmarks if b not in found]
            if bad:
                raise UsageError(f"no benchmark {bad} in {self.output_dir}; found: "
                                 f"{', '.join(found) or 'none'}")


def run_archive(cfg: ArchiveConfig, echo=say) -> int:
    archive = BenchmarkArchive(Path(cfg.archive), Path(cfg.output_dir), cfg.tracking_uri,
                               echo)
    worktree = Path(cfg.worktree) if cfg.worktree else None
    if cfg.restore:
        archive.restore(cfg.benchmarks, worktree)
        return 0
    benchmarks = benchmark_folders(Path(cfg.output_dir), cfg.benchmarks)
    keep = runs_the_plan_reads() if cfg.keep_models is None else set(cfg.keep_models)
    failed = archive.export(benchmarks, keep, worktree, cfg.in_progress)
    echo(f"archive: {archive.added} run(s) added to {cfg.archive}"
         + (f"; {failed} could not be archived" if failed else ""))
    return 1 if failed else 0


COMMAND = Command("keep a benchmark's finished runs and pages in the repository (archive=\n"
                  "results/benchmarks), or put them back on a new machine (restore=true)",
                  run_archive, ArchiveConfig)
