"""A benchmark's progress kept in the repository (`harness archive`), and put back.

Under `<archive>/<benchmark>/`:

    benchmark.json                 the benchmark's state (its commit, its cells)
    runs/<run>/                    each finished run (harness.runtime.records.run_archive)
    logs/<run>.log                 its output
    pages/<page>/published/...     a finished page's published files, by their path in the
                                   checkout the page ran in (its `worktree`)
    pages/<page>/outputs/<sub>/    the runs it made in `<output_dir>/<sub>` (a later page
                                   reads them: multiscale and the report read the
                                   ablations'), and that folder's JSON files
    pages/<page>/page.json         its record in the state, written last: the page is whole
    kept_jobs/<run>/               (in_progress) an unfinished run's finished training jobs
                                   (harness.pipeline.kept_jobs): on a new machine the run,
                                   started again in the same output folder, takes them
                                   instead of training those tasks again; dropped once the
                                   run is archived finished

and `<archive>/datasets/`: the matched reference cohorts' episode caches. Everything is
written once; only benchmark.json is rewritten, and it is small.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from harness.pipeline.benchmark import STATE, BenchmarkState, benchmark_plan, run_status
from harness.runtime.records.run_archive import RECORDS, export_run, restore_run
from harness.runtime.records.tracking import Tracker, resolve_tracking_uri

RUN_NAME = re.compile(r"[A-Za-z0-9_]+__[a-z]+__[A-Za-z0-9_]+__t\d+")
CACHES = "datasets/reference_episodes_*.json"  # the matched reference cohorts' episodes
PAGE = "page.json"
KEPT = "kept_jobs"

Echo = Callable[[str], Any]


def runs_the_plan_reads() -> set[str]:
    """The runs conf/benchmark.yaml's entries and pages read again (by run name)."""
    plan = benchmark_plan()
    texts = [str(o) for spec in plan["entries"].values() for o in spec.get("overrides", [])]
    texts += [str(part) for spec in plan["pages"].values() for part in spec["command"]]
    return {m for text in texts for m in RUN_NAME.findall(text)}


def benchmark_folders(output_dir: Path, wanted: list[str] | None = None) -> list[Path]:
    """The benchmarks' folders under `output_dir` (those named in `wanted`; null: all)."""
    return sorted(p.parent for p in (Path(output_dir) / "benchmarks").glob(f"*/{STATE}")
                  if wanted is None or p.parent.name in wanted)


def page_outputs(command: list[str], output_dir: Path) -> tuple[list[str], list[str]]:
    """(what a page's command published, as given: files or folders relative to where it
    ran; the folders under `output_dir` it gave its runs, relative to `output_dir`)."""
    published, subs = [], []
    root = str(output_dir).rstrip("/") + "/"
    for i, part in enumerate(command):
        key, sep, value = part.partition("=")
        if sep and key in ("publish", "output"):
            published.append(value)
        elif part == "--publish" and i + 1 < len(command):
            published.append(command[i + 1])
        elif sep and key == "output_dir" and value.startswith(root):
            subs.append(value.removeprefix(root))
    return published, subs


class BenchmarkArchive:
    """The archive folder, and the output folder (with its store) it is written from or
    put back into."""

    def __init__(self, archive: Path, output_dir: Path, tracking_uri: str | None,
                 echo: Echo) -> None:
        self.root, self.out, self.echo = Path(archive), Path(output_dir), echo
        self.tracker = Tracker(resolve_tracking_uri(tracking_uri, self.out), self.out)
        self.added = 0  # runs archived by this export

    # ------------------------------------------------------------------ export
    def export(self, benchmarks: list[Path], keep: set[str], worktree: Path | None,
               in_progress: bool = False) -> int:
        """Every finished run and page not archived yet (`in_progress`: and the training
        jobs a running run has finished); the number that failed."""
        failed = 0
        for bench in benchmarks:
            dest = self.root / bench.name
            state = json.loads((bench / STATE).read_text())
            for key, record in state["cells"].items():
                if in_progress and record.get("status") == "running" and record.get("run"):
                    self._export_kept_jobs(record["run"], dest)
                if record.get("status") != "finished":
                    continue
                if key.startswith("page/"):
                    failed += self._export_page(record, dest, worktree)
                elif record.get("run"):
                    failed += self._export_cell(bench, record["run"], dest, keep)
            if dest.is_dir():
                shutil.copy2(bench / STATE, dest / STATE)
        for cache in sorted(self.out.glob(CACHES)):
            _copy_new(cache, self.root / cache.relative_to(self.out))
        return failed

    def _export_one(self, client, folder: Path, dest: Path, keep_models: bool,
                    label: str) -> int:
        """One finished run folder into `dest` (nothing if it is there); 1 if it failed."""
        if (dest / RECORDS).exists() or run_status(folder) != "finished":
            return 0
        try:
            done = export_run(client, folder, dest, keep_models=keep_models)
        except ValueError as exc:  # one run that cannot be kept; the others still are
            self.echo(f"archive: {label}: not archived: {exc}")
            return 1
        self.added += 1
        self.echo(f"archive: {label}: {done.runs} MLflow runs, {done.files} files, "
                  f"{done.bytes / 1e6:.1f} MB ({len(done.left_out)} left out"
                  f"{', models kept' if keep_models else ''})")
        return 0

    def _export_cell(self, bench: Path, run: str, dest: Path, keep: set[str]) -> int:
        failed = self._export_one(self.tracker.client, self.out / run, dest / "runs" / run,
                                  "all" in keep or run in keep, f"{bench.name}/{run}")
        log = bench / "logs" / f"{run}.log"
        if not failed and (dest / "runs" / run).is_dir():
            if log.exists():
                _copy_new(log, dest / "logs" / log.name)
            shutil.rmtree(dest / KEPT / run, ignore_errors=True)  # the run is whole now
        return failed

    def _export_kept_jobs(self, run: str, dest: Path) -> None:
        jobs = sorted((self.out / run / "train" / "jobs").glob("*.pkl"))
        for job in jobs:
            _copy_new(job, dest / KEPT / run / job.name)
        if jobs:
            self.echo(f"archive: {dest.name}/{run}: running; {len(jobs)} finished training "
                      f"job(s) kept")

    def _export_page(self, record: dict[str, Any], dest: Path, worktree: Path | None) -> int:
        page = dest / "pages" / record["page"]
        if (page / PAGE).exists():
            return 0
        if worktree is None:
            self.echo(f"archive: page {record['page']}: not archived (give worktree=, the "
                      f"checkout it published into)")
            return 0
        published, subs = page_outputs(record.get("command", []), self.out)
        tmp = page.with_name(page.name + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        failed = 0
        for rel in published:
            src = worktree / rel
            for path in ([src] if src.is_dir() else sorted(src.parent.glob(src.stem + ".*"))):
                target = tmp / "published" / path.relative_to(worktree)
                if path.is_dir():
                    shutil.copytree(path, target)
                elif path.is_file():
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(path, target)
        for sub in subs:
            folder = self.out / sub
            runs = sorted(p.parent for p in folder.glob("*/run.json"))
            client = Tracker(resolve_tracking_uri(None, folder), folder).client if runs else None
            for run in runs:
                failed += self._export_one(client, run, tmp / "outputs" / sub / "runs" /
                                           run.name, False, f"page {record['page']}/{run.name}")
            for path in sorted(folder.glob("*.json")):
                _copy_new(path, tmp / "outputs" / sub / "files" / path.name)
        if failed:
            shutil.rmtree(tmp, ignore_errors=True)
            return failed
        (tmp / PAGE).write_text(json.dumps(record, indent=2, sort_keys=True))
        shutil.rmtree(page, ignore_errors=True)
        tmp.replace(page)
        self.echo(f"archive: page {record['page']}: {len(published)} published, "
                  f"{len(subs)} output folder(s)")
        return 0

    # ------------------------------------------------------------------ restore
    def restore(self, wanted: list[str] | None, worktree: Path | None) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        for src in sorted(self.root.glob(f"*/{STATE}")):
            name = src.parent.name
            if wanted is not None and name not in wanted:
                continue
            runs = sorted(p.parent for p in (src.parent / "runs").glob(f"*/{RECORDS}"))
            for done in self._restore_runs(self.tracker, runs, self.out):
                self.echo(f"archive: {name}/{done}: restored into {self.out}")
            for log in sorted((src.parent / "logs").glob("*.log")):
                _copy_new(log, self.out / "benchmarks" / name / "logs" / log.name)
            for jobs in sorted((src.parent / KEPT).glob("*")):
                if run_status(self.out / jobs.name) != "finished":
                    for job in sorted(jobs.glob("*.pkl")):
                        _copy_new(job, self.out / jobs.name / "train" / "jobs" / job.name)
                    self.echo(f"archive: {name}/{jobs.name}: its finished training jobs put "
                              f"back (the run starts again and takes them)")
            pages = self._restore_pages(src.parent / "pages", worktree)
            merge_state(src, self.out / "benchmarks" / name, {p.name for p in runs}, pages)
            self.echo(f"archive: {name}: {len(runs)} run(s), {len(pages)} page(s) in place")
        for cache in sorted(self.root.glob(CACHES)):
            _copy_new(cache, self.out / cache.relative_to(self.root))

    @staticmethod
    def _restore_runs(tracker: Tracker, archived: list[Path], folder: Path) -> list[str]:
        """The archived runs not finished in `folder` put back there; their names."""
        todo = [a for a in archived if run_status(folder / a.name) != "finished"]
        for a in todo:
            restore_run(tracker, a, folder)
        return [a.name for a in todo]

    def _restore_pages(self, pages: Path, worktree: Path | None) -> dict[str, dict]:
        """The archived pages put back (their runs, files and published pages); their
        records. Without a worktree a page is not put back: it will be made again."""
        records = {}
        for marker in sorted(pages.glob(f"*/{PAGE}")):
            page = marker.parent
            if worktree is None:
                self.echo(f"archive: page {page.name}: not restored (give worktree=, the "
                          f"checkout to publish into); the benchmark makes it again")
                continue
            for sub in sorted((page / "outputs").glob("*")):
                folder = self.out / sub.name
                tracker = Tracker(resolve_tracking_uri(None, folder), folder)
                self._restore_runs(tracker, sorted(p.parent for p in
                                                   sub.glob(f"runs/*/{RECORDS}")), folder)
                for path in sorted((sub / "files").glob("*")):
                    _copy_new(path, folder / path.name)
            published = page / "published"
            if published.is_dir():
                shutil.copytree(published, worktree, dirs_exist_ok=True)
            records[f"page/{page.name}"] = json.loads(marker.read_text())
        return records


def merge_state(archived: Path, folder: Path, runs: set[str],
                pages: dict[str, dict]) -> None:
    """The archived benchmark state's finished cells (of the runs the archive holds, and
    the pages put back) into the benchmark's own state, which is made if there is none."""
    data = json.loads(archived.read_text())
    cells = {k: v for k, v in data["cells"].items()
             if v.get("run") in runs and v.get("status") == "finished"}
    cells.update(pages)
    path = folder / STATE
    if path.exists():
        mine = json.loads(path.read_text())
        for key, cell in cells.items():
            if mine["cells"].get(key, {}).get("status") != "finished":
                mine["cells"][key] = cell
        data = mine
    else:
        data["cells"] = cells
    BenchmarkState(path, data["name"], data["commit"], data["started"], data["cells"],
                   data.get("history", [])).save()


def _copy_new(src: Path, target: Path) -> None:
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)
