"""`harness trials`: the physical-robot protocol (the paper's 20-trial study), written so the
same session could drive a real robot.

    harness trials suite=physical methods=[reference,expert] sim=pybullet
    harness trials methods=[reference,vitar] verdict=operator     # a person judges each trial

- Every method under comparison gets the same trials: trial i of a task starts from the
  same seed for every method (matched starts).
- The trials of the methods are interleaved in a random order fixed by the session seed
  (per task, as a real setup is rebuilt per task), so drift in the setup over a session
  (a worn pad, a warming motor) cannot favour whichever method runs first.
- Each trial's record is written the moment it ends (trials.jsonl): outcome, who judged
  it, a failure note, and the simulator's own judgement next to an operator's. A killed
  session resumes from its record (`resume=<session>`) without repeating a trial.
- verdict=simulator takes the task's own success test and notes the stop reason;
  verdict=operator asks a person after every trial, showing only a blinded label (A, B, ...)
  for the method, so the verdict cannot lean towards a favourite.

Methods that learn are trained first, on training seeds, as `harness run` trains them.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from analysis.stats import matched_start, wilson_interval
from harness.commandline.command import Command
from harness.commandline.compose import UsageError, check_names, compose
from harness.commandline.settings import PublishSettings, StoreSettings
from harness.kernel.catalog import METHODS, SIMS
from harness.kernel.types import EpisodeRecord
from harness.pipeline.method_training import train_method
from harness.pipeline.phases import run_tags
from harness.pipeline.plan import plan_run
from harness.runtime.episode.protocol import eval_seed, load_suite, suite_names
from harness.runtime.execution.jobs import EpisodeJob
from harness.runtime.execution.worker import Worker
from harness.runtime.records.journal import Journal
from harness.runtime.records.tracking import Tracker, resolve_tracking_uri

VERDICTS = ("simulator", "operator")


@dataclass
class TrialsConfig(StoreSettings, PublishSettings):
    suite: str = "physical"
    methods: list[str] = field(default_factory=lambda: ["reference", "expert"])
    sim: str = "pybullet"
    trials: int | None = None  # None: the suite's count (20 for physical)
    tasks: list[str] | None = None  # None: the suite's tasks
    seed: int = 0
    verdict: str = "simulator"
    resume: str | None = None  # a session name under output_dir

    def validate(self) -> None:
        super().validate()
        self.check_choice("suite", suite_names())
        suite = load_suite(self.suite)
        check_names(SIMS, [self.sim])
        if not self.methods or len(set(self.methods)) != len(self.methods):
            raise UsageError(f"methods must be a non-empty list without repeats, got "
                             f"{self.methods!r}")
        check_names(METHODS, self.methods)
        for t in self.tasks or []:
            if t not in suite.tasks:
                raise UsageError(f"unknown task of suite {suite.name!r} {t!r}; valid: "
                                 f"{', '.join(suite.tasks)}")
        self.check_choice("verdict", VERDICTS)
        self.check_int("trials", optional=True)
        self.check_int("seed", at_least=0)


@dataclass(frozen=True)
class TrialSpec:
    order: int  # position in the session
    task: str
    method: str
    label: str  # the blinded name an operator sees
    trial: int  # index within (task, method); the same start for every method
    seed: int


@dataclass
class TrialRecord:
    order: int
    task: str
    method: str
    label: str
    trial: int
    seed: int
    success: bool
    verdict_by: str
    note: str  # why it failed ("" when it succeeded)
    simulator_success: bool  # the task's own judgement, kept next to an operator's
    stop_reason: str
    steps: int
    seconds: float


def schedule(tasks: list[str], methods: list[str], trials: int, seed: int) -> list[TrialSpec]:
    """Per task, every method's trials 0..trials-1, in one seeded random order; blinded
    labels are a seeded permutation of A, B, ... over the methods."""
    rng = np.random.default_rng([int(seed), zlib.crc32(b"trials")])
    letters = [chr(ord("A") + i) for i in range(len(methods))]
    labels = dict(zip(methods, [letters[i] for i in rng.permutation(len(methods))]))
    out: list[TrialSpec] = []
    for task in tasks:
        pairs = [(m, i) for i in range(trials) for m in methods]
        for k in rng.permutation(len(pairs)):
            m, i = pairs[k]
            out.append(TrialSpec(len(out), task, m, labels[m], i, eval_seed(seed, i)))
    return out


# ------------------------------------------------------------------ verdicts
Verdict = Callable[[TrialSpec, EpisodeRecord], tuple[bool, str]]


def simulator_verdict(spec: TrialSpec, rec: EpisodeRecord) -> tuple[bool, str]:
    if rec.success:
        return True, ""
    note = rec.stop_reason if not rec.error else f"error: {rec.error.splitlines()[0]}"
    return False, note


class OperatorVerdict:
    """A person enters each trial's outcome (y/n) and, for a failure, a note. Anything
    else is refused with the valid answers, and asked again: a typo loses nothing."""

    def __init__(self, read: Callable[[str], str] = input, write: Callable[[str], Any] = print
                 ) -> None:
        self.read, self.write = read, write

    def __call__(self, spec: TrialSpec, rec: EpisodeRecord) -> tuple[bool, str]:
        self.write(f"trial {spec.order + 1}: task {spec.task}, method {spec.label}, "
                   f"start {spec.trial + 1} (seed {spec.seed})")
        while True:
            answer = self.read("  success? [y/n] ").strip().lower()
            if answer in ("y", "yes", "n", "no"):
                break
            self.write(f"  answer {answer!r} not understood; valid: y, yes, n, no")
        if answer.startswith("y"):
            return True, ""
        note = self.read("  what went wrong? ").strip()
        return False, note or "no note given"


# ------------------------------------------------------------------ the session
def _method_workers(cfg: TrialsConfig, tasks: list[str], session: Path, echo
                    ) -> dict[str, Worker]:
    """One worker (simulator, base, method) per method, built the way `harness run`
    builds it; methods that learn are trained first (on training seeds), or reused on
    resume."""
    workers = {}
    for m in cfg.methods:
        # the default executor: a method that learns trains on every core, as in a run
        # (the trials themselves run one at a time, in this process)
        run_cfg = compose([f"suite={cfg.suite}", f"method={m}", f"sim={cfg.sim}",
                           f"seed={cfg.seed}", f"output_dir={cfg.output_dir}",
                           f"tasks=[{','.join(tasks)}]"])
        plan = plan_run(run_cfg)
        if METHODS.get(m).trains:
            out = Path(cfg.output_dir)
            tracker = Tracker(resolve_tracking_uri(cfg.tracking_uri, out), out)
            parent = tracker.start_parent(tracker.experiment(cfg.suite), f"{session.name}__"
                                          f"train_{m}", run_cfg, {"kind": "trials_training"})
            tags = {**run_tags(run_cfg, plan), "kind": "trials_training"}
            plan, *_ = train_method(plan, run_cfg, session / m, out, tracker, parent, tags,
                                    echo)
            tracker.client.set_terminated(parent, "FINISHED")
        workers[m] = Worker(plan.worker)
    return workers


def run_trials(cfg: TrialsConfig, echo=print, verdict: Verdict | None = None) -> Path:
    """Run (or resume) a session; return the path of its summary.json."""
    suite = load_suite(cfg.suite)
    tasks = list(cfg.tasks or suite.tasks)
    trials = cfg.trials or suite.episodes_per_task
    out = Path(cfg.output_dir)
    if cfg.resume:
        session = out / cfg.resume
        saved = session / "session.json"
        if not saved.is_file():
            known = sorted(p.parent.name for p in out.glob("*/session.json"))
            raise UsageError(f"resume={cfg.resume!r}: no session there; sessions under {out}: "
                             f"{', '.join(known) or 'none'}")
        cfg = TrialsConfig(**{**json.loads(saved.read_text()), "resume": cfg.resume,
                              "publish": cfg.publish})
        tasks, trials = list(cfg.tasks or suite.tasks), cfg.trials or suite.episodes_per_task
    else:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        session = out / f"trials__{cfg.suite}__{'_vs_'.join(cfg.methods)}__{cfg.sim}__{stamp}"
        session.mkdir(parents=True, exist_ok=False)
        (session / "session.json").write_text(json.dumps(asdict(cfg), indent=2))
    if verdict is None:
        verdict = OperatorVerdict() if cfg.verdict == "operator" else simulator_verdict
    plan = schedule(tasks, cfg.methods, trials, cfg.seed)
    (session / "schedule.json").write_text(json.dumps([asdict(s) for s in plan], indent=2))
    log = Journal(session / "trials.jsonl", decode=lambda d: TrialRecord(**d),
                  key=lambda r: r.order)
    todo = [s for s in plan if s.order not in log.records]
    if len(todo) < len(plan):
        echo(f"resuming {session.name}: {len(plan) - len(todo)} of {len(plan)} trials done")
    workers = _method_workers(cfg, tasks, session, echo) if todo else {}
    try:
        for spec in todo:
            rec = workers[spec.method](EpisodeJob(spec.task, spec.trial, spec.seed))
            ok, note = verdict(spec, rec)
            log.append(TrialRecord(spec.order, spec.task, spec.method, spec.label, spec.trial,
                                   spec.seed, bool(ok), cfg.verdict, note, bool(rec.success),
                                   rec.stop_reason, rec.steps, rec.seconds))
    except (KeyboardInterrupt, EOFError) as exc:  # ^C, or the operator's input ended
        echo(f"interrupted: {len(log.records)} trials are recorded; continue with\n"
             f"  harness trials resume={session.name} output_dir={cfg.output_dir}")
        raise KeyboardInterrupt from exc
    finally:
        log.close()
        for w in workers.values():
            w.close()
    summary = summarise_trials(cfg, tasks, list(log.records.values()))
    path = session / "summary.json"
    path.write_text(json.dumps(summary, indent=2, sort_keys=True))
    _write_csv(session / "trials.csv", sorted(log.records.values(), key=lambda r: r.order))
    _track(cfg, session, summary)
    echo(format_trials(summary))
    echo(f"trials: {session / 'trials.csv'}\nsummary: {path}")
    cfg.publish_page(f"{cfg.suite} trials", format_trials_markdown(summary),
                     f"Session `{session.name}` under `{cfg.output_dir}`.", echo)
    return path


def summarise_trials(cfg: TrialsConfig, tasks: list[str], records: list[TrialRecord]) -> dict:
    cells: dict[str, dict[str, dict]] = {}
    for task in tasks:
        cells[task] = {}
        for m in cfg.methods:
            recs = sorted((r for r in records if r.task == task and r.method == m),
                          key=lambda r: r.trial)
            k, n = sum(r.success for r in recs), len(recs)
            lo, hi = wilson_interval(k, n) if n else (0.0, 0.0)
            notes: dict[str, int] = {}
            for r in recs:
                if not r.success:
                    notes[r.note] = notes.get(r.note, 0) + 1
            cells[task][m] = {"successes": k, "trials": n, "success_rate": k / n if n else 0.0,
                              "ci_low": lo, "ci_high": hi, "failure_notes": notes,
                              "agreement_with_simulator": (sum(r.success == r.simulator_success
                                                               for r in recs) / n) if n else 1.0}
        base = cfg.methods[0]
        for m in cfg.methods[1:]:  # matched trials: the same starts, paired
            as_ep = [[_as_episode(r) for r in records if r.task == task and r.method == x]
                     for x in (m, base)]
            if as_ep[0] and len(as_ep[0]) == len(as_ep[1]):
                cells[task][m]["paired_vs_" + base] = matched_start(*as_ep)
    return {"suite": cfg.suite, "sim": cfg.sim, "seed": cfg.seed, "verdict": cfg.verdict,
            "methods": cfg.methods, "tasks": cells}


def _as_episode(r: TrialRecord) -> EpisodeRecord:
    return EpisodeRecord(r.task, r.trial, r.seed, r.success, unsafe=False,
                         stop_reason=r.stop_reason, steps=r.steps, progress=float(r.success),
                         seconds=r.seconds)


def _write_csv(path: Path, records: list[TrialRecord]) -> None:
    import csv

    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(asdict(records[0]).keys()) if records
                                else ["order"])
        writer.writeheader()
        for r in records:
            writer.writerow(asdict(r))


def _track(cfg: TrialsConfig, session: Path, summary: dict) -> None:
    metrics = {f"trials/{t}/{m}/success_rate": c["success_rate"]
               for t, per in summary["tasks"].items() for m, c in per.items()}
    cfg.log_report(cfg.suite, session.name, metrics,
                   [session / "trials.csv", session / "schedule.json"], session / "summary.json")


def format_trials(summary: dict) -> str:
    methods = summary["methods"]
    w = max(16, *(len(t) + 2 for t in summary["tasks"]))
    head = (f"{summary['suite']} trials on {summary['sim']}, seed {summary['seed']}, "
            f"verdicts by {summary['verdict']}")
    rows = [f"{'task':<{w}}" + "".join(f"{m:>16}" for m in methods) + "  main failure"]
    for t, per in summary["tasks"].items():
        cells = "".join(f"{per[m]['successes']:>11}/{per[m]['trials']:<4}" for m in methods)
        notes = {m: max(per[m]["failure_notes"], key=per[m]["failure_notes"].get)
                 for m in methods if per[m]["failure_notes"]}
        rows.append(f"{t:<{w}}{cells}  " + "; ".join(f"{m}: {n}" for m, n in notes.items()))
    return "\n".join([head, *rows])


def format_trials_markdown(summary: dict) -> str:
    """Markdown: per task each method's successes with the Wilson interval, and every later
    method's paired difference from the first on the same starts."""
    methods, base = summary["methods"], summary["methods"][0]
    head = ("| task | " + " | ".join(methods) + " | "
            + " | ".join(f"{m} - {base}, paired [95% CI]" for m in methods[1:]) + " |")
    rows = [head, "|" + "---|" * (2 * len(methods))]
    for t, per in summary["tasks"].items():
        cells = [f"{per[m]['successes']}/{per[m]['trials']} [{per[m]['ci_low']:.2f}, "
                 f"{per[m]['ci_high']:.2f}]" for m in methods]
        for m in methods[1:]:
            d = per[m].get("paired_vs_" + base)
            cells.append("-" if d is None else f"{d['paired_difference']:+.2f} "
                         f"[{d['paired_ci_low']:+.2f}, {d['paired_ci_high']:+.2f}]")
        rows.append(f"| {t} | " + " | ".join(cells) + " |")
    rates = {m: np.mean([per[m]["success_rate"] for per in summary["tasks"].values()])
             for m in methods}
    rows.append("| mean | " + " | ".join(f"{rates[m]:.3f}" for m in methods) + " | "
                + " | ".join(f"{rates[m] - rates[base]:+.3f}" for m in methods[1:]) + " |")
    return (f"{summary['suite']} trials on {summary['sim']}, seed {summary['seed']}, verdicts "
            f"by {summary['verdict']}.\n\n" + "\n".join(rows))


# `harness trials`: its config (validated before anything runs) and what runs it
COMMAND = Command("the physical protocol: methods interleaved trial by trial\n"
                  "(suite=physical methods=[reference,expert] sim=pybullet trials=20\n"
                  " verdict=simulator|operator resume=<session>)",
                  run_trials, TrialsConfig)
