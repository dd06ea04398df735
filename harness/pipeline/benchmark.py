"""A benchmark: many runs at one commit, resumable, each its own `harness run`.

Its folder (<output_dir>/benchmarks/<name>/) holds benchmark.json (the commit it was
started at, its cells and what became of each) and logs/ (each run's output). A cell is one
run: an entry of conf/benchmark.yaml in one simulator under one training seed, evaluated on
the run seed's starts. The run's name is fixed by the cell, so a benchmark that is started
again finds its runs: a finished one is kept as it is, an unfinished one is resumed (its
journal keeps every episode it had finished), a missing one is started.

Each run is a child process: a killed benchmark takes its running child with it (the
child's parent-death signal), and a run's numerics are its own process's, pinned in
portable mode (harness.runtime.records.numerics) before numpy is imported.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from harness.pipeline.plan import ConfigError
from harness.runtime.execution.parent_death import die_with_parent
from harness.runtime.records.numerics import PORTABLE_VARIABLE
from harness.runtime.records.progress import duration

STATE = "benchmark.json"


def benchmark_plan() -> dict[str, Any]:
    """conf/benchmark.yaml: the entries and the named tables."""
    return yaml.safe_load(resources.files("harness").joinpath("conf/benchmark.yaml")
                          .read_text())


@dataclass(frozen=True)
class Cell:
    """One run of the benchmark."""

    suite: str
    sim: str
    entry: str
    method: str
    train_seed: int
    overrides: tuple[str, ...] = ()

    def run_name(self, benchmark: str) -> str:
        return f"{benchmark}__{self.sim}__{self.entry}__t{self.train_seed}"

    @property
    def key(self) -> str:
        return f"{self.suite}/{self.sim}/{self.entry}/t{self.train_seed}"


def plan_cells(suite: str, sims: list[str], seeds_of: dict[str, int],
               seeds: list[int] | None, entries: dict[str, dict[str, Any]]) -> list[Cell]:
    """The cells in the order they run: the reference first (every learned run's matched
    reference is then found, not re-run), then training seed by training seed, so that a
    benchmark stopped halfway has every entry at its first seed."""
    out = []
    for sim in sims:
        learned = []
        for entry, count in seeds_of.items():
            spec = entries[entry]
            trains = spec["method"] not in ("reference", "expert")
            wanted = (seeds if seeds is not None and trains else range(count if trains else 1))
            for s in wanted:
                cell = Cell(suite, sim, entry, spec["method"], int(s),
                            tuple(spec.get("overrides", [])))
                (learned if trains else out).append(cell)
        out += sorted(learned, key=lambda c: (c.train_seed, list(seeds_of).index(c.entry)))
    return out


@dataclass
class BenchmarkState:
    """benchmark.json, rewritten atomically after every change."""

    path: Path
    name: str
    commit: str
    started: str
    cells: dict[str, dict[str, Any]] = field(default_factory=dict)  # key: cell + outcome
    history: list[dict[str, Any]] = field(default_factory=list)  # each session: commit, when

    @staticmethod
    def open(folder: Path, name: str, commit: str, allow_mixed: bool) -> "BenchmarkState":
        path = folder / STATE
        if path.exists():
            data = json.loads(path.read_text())
            if data["commit"] != commit and not allow_mixed:
                raise ConfigError(
                    f"benchmark {name!r} was started at commit {data['commit']}, this tree is "
                    f"at {commit}: its runs must come from one commit. Finish it there (git "
                    f"worktree add <dir> {data['commit'].removesuffix('-dirty')}), start "
                    f"another with name=..., or join commits with allow_mixed=true")
            state = BenchmarkState(path, name, data["commit"], data["started"],
                                   data.get("cells", {}), data.get("history", []))
        else:
            if commit.endswith("-dirty") and not allow_mixed:
                raise ConfigError(
                    f"the tree has uncommitted changes (commit {commit}): a benchmark's runs "
                    f"must be reproducible from a commit. Commit them, or run with "
                    f"allow_mixed=true")
            state = BenchmarkState(path, name, commit, _now())
        state.history.append({"commit": commit, "at": _now()})
        state.save()
        return state

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        data = {k: v for k, v in asdict(self).items() if k != "path"}
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True))
        tmp.replace(self.path)

    def record(self, cell: Cell, run_name: str, **outcome: Any) -> None:
        entry = self.cells.setdefault(cell.key, {"cell": asdict(cell), "run": run_name,
                                                 "attempts": 0})
        entry.update(outcome)
        self.save()


def _now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def run_status(run_dir: Path) -> str:
    """"finished", "unfinished" (a run.json, not finished: resume it) or "missing"."""
    state = run_dir / "run.json"
    if not state.is_file():
        return "missing"
    finished = json.loads(state.read_text()).get("status") == "finished"
    return "finished" if finished and (run_dir / "summary.json").is_file() else "unfinished"


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """The child's parent-death signal: a killed benchmark does not leave its run going
    (a second benchmark would otherwise resume a run that still writes)."""
    die_with_parent(signal.SIGTERM)


def harness_run(overrides: list[str], log: Path, env: dict[str, str]) -> int:
    """`harness run` in a child process, its output appended to `log`; its exit status."""
    return child(["harness", "run", *overrides], log, env)


def child(command: list[str], log: Path, env: dict[str, str]) -> int:
    """A command in a child process (`harness ...` and `python ...` in this interpreter),
    its output appended to `log`; its exit status."""
    argv = ([sys.executable, "-m", "harness", *command[1:]] if command[0] == "harness" else
            [sys.executable, *command[1:]] if command[0] == "python" else command)
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("a") as out:
        out.write(f"\n# {_now()}: {' '.join(command)}\n")
        out.flush()
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env,
                                preexec_fn=_die_with_parent if os.name == "posix" else None)
        try:
            return proc.wait()
        except BaseException:
            proc.terminate()
            proc.wait(timeout=60)
            raise


def time_left(state: BenchmarkState, cells: list[Cell]) -> tuple[float, int]:
    """(the seconds `cells` should take, by the mean time of each one's entry's finished
    runs in this simulator; how many have no such run yet and are not counted)."""
    seconds: dict[tuple[str, str], list[float]] = {}
    for record in state.cells.values():
        if record.get("status") == "finished" and "cell" in record and "seconds" in record:
            c = record["cell"]
            seconds.setdefault((c["sim"], c["entry"]), []).append(record["seconds"])
    known = [seconds.get((c.sim, c.entry)) for c in cells]
    return (sum(sum(s) / len(s) for s in known if s), sum(1 for s in known if not s))


def run_cells(state: BenchmarkState, cells: list[Cell], output_dir: Path, common: list[str],
              env: dict[str, str], echo) -> list[dict[str, Any]]:
    """Each cell's run, kept, resumed or started; the outcomes in cell order. `env` is the
    runs' environment (HARNESS_PORTABLE in it: each run is made portable at that level)."""
    portable = f"portable={env.get(PORTABLE_VARIABLE, 'off')}"
    logs = state.path.parent / "logs"
    outcomes = []
    for i, cell in enumerate(cells, 1):
        name = cell.run_name(state.name)
        run_dir = output_dir / name
        status = run_status(run_dir)
        label = f"[{i}/{len(cells)}] {cell.key}"
        if status == "finished":
            echo(f"benchmark: {label}: finished earlier, kept ({run_dir})")
            state.record(cell, name, status="finished")
            outcomes.append(state.cells[cell.key])
            continue
        if status == "unfinished":
            overrides = [f"resume={name}", f"output_dir={output_dir}", "progress_bar=false",
                         portable]
        else:
            overrides = [f"suite={cell.suite}", f"sim={cell.sim}", f"method={cell.method}",
                         *cell.overrides, f"train_seed={cell.train_seed}",
                         f"run_name={name}", f"benchmark={state.name}",
                         f"output_dir={output_dir}", "progress_bar=false", portable,
                         *common]
        left, unknown = time_left(state, cells[i - 1:])
        echo(f"benchmark: {label}: {'resuming' if status == 'unfinished' else 'starting'} "
             f"{name}; the rest should take about {duration(left)} by each entry's finished "
             f"runs" + (f" ({unknown} run(s) of entries with none not counted)" if unknown
                        else ""))
        attempts = state.cells.get(cell.key, {}).get("attempts", 0) + 1
        state.record(cell, name, status="running", attempts=attempts)
        t0 = time.perf_counter()
        code = harness_run(overrides, logs / f"{name}.log", env)
        seconds = time.perf_counter() - t0
        done = code == 0 and run_status(run_dir) == "finished"
        state.record(cell, name, status="finished" if done else "failed", exit_code=code,
                     seconds=seconds + state.cells[cell.key].get("seconds", 0.0),
                     log=str(logs / f"{name}.log"))
        echo(f"benchmark: {label}: {'finished' if done else f'FAILED (exit {code})'} in "
             f"{seconds:.0f} s")
        outcomes.append(state.cells[cell.key])
    return outcomes


@dataclass(frozen=True)
class Page:
    """A page of docs/results/ made by a command of its own, after some tables (their
    benchmarks finished) or other pages."""

    name: str
    command: tuple[str, ...]
    after: tuple[str, ...] = ()

    @staticmethod
    def of(name: str, spec: dict[str, Any]) -> "Page":
        return Page(name, tuple(spec["command"]), tuple(spec.get("after", ())))


def table_finished(output_dir: Path, table: str) -> bool:
    """Whether the benchmark of that table has every run finished (its outcomes.json)."""
    outcomes = output_dir / "benchmarks" / table / "outcomes.json"
    return outcomes.exists() and all(o["status"] == "finished"
                                     for o in json.loads(outcomes.read_text()))


def run_pages(state: BenchmarkState, pages: list[Page], output_dir: Path,
              env: dict[str, str], echo) -> list[dict[str, Any]]:
    """Each page's command, once: a page that finished at this benchmark's commit is kept;
    one whose prerequisites have not finished waits (status "waiting")."""
    logs = state.path.parent / "logs"
    outcomes = []
    for page in pages:
        record = state.cells.setdefault(f"page/{page.name}", {"page": page.name,
                                                               "attempts": 0})
        if record.get("status") == "finished":
            echo(f"benchmark: page {page.name}: made earlier, kept")
            outcomes.append(record)
            continue
        missing = [a for a in page.after if not table_finished(output_dir, a)
                   and state.cells.get(f"page/{a}", {}).get("status") != "finished"]
        if missing:
            echo(f"benchmark: page {page.name}: waits for {', '.join(missing)}")
            record.update(status="waiting", waits_for=missing)
            state.save()
            outcomes.append(record)
            continue
        command = [part.replace("{output_dir}", str(output_dir)) for part in page.command]
        echo(f"benchmark: page {page.name}: {' '.join(command)}")
        record.update(status="running", attempts=record["attempts"] + 1, command=command)
        state.save()
        t0 = time.perf_counter()
        code = child(command, logs / f"page_{page.name}.log", env)
        record.update(status="finished" if code == 0 else "failed", exit_code=code,
                      seconds=time.perf_counter() - t0, log=str(logs / f"page_{page.name}.log"))
        state.save()
        echo(f"benchmark: page {page.name}: {record['status']} in {record['seconds']:.0f} s")
        outcomes.append(record)
    return outcomes
