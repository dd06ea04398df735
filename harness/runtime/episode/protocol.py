"""Suites, episode seeds and the protocols.

Seeds come in three disjoint ranges, one per use:

    training     [0, 1,000,000)          train_seed(run_seed, i): what methods learn from
    evaluation   [1,000,000, 2,000,000)  eval_seed(run_seed, i): what the tables are read from
    calibration  [2,000,000, 3,000,000)  calibration_seed(k, i): where choices about tasks
                                         and methods are made (difficulty, error sizes,
                                         decision events, hyperparameters)

No method trains on a start it is evaluated on, and no choice is made while looking at the
evaluation cohort: work that is not an evaluation runs under `seed_use("training")` or
`seed_use("calibration")`, and every episode start (`admit`, called by the rollout) refuses
an evaluation seed there. Evaluation seeds depend on the run seed (a cohort per run seed)
but not on the method, so every method with the same run seed is evaluated on the same,
matched starts.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from harness.kernel.realism import RealismProfile
from harness.kernel.registry import UnknownName
from harness.tasks import TASKS

EVAL_SEED_BASE = 1_000_000
CALIBRATION_SEED_BASE = 2_000_000
SEED_RANGE_END = 3_000_000
COHORT_SIZE = 10_000  # evaluation (or calibration) seeds per run seed
COHORTS = (CALIBRATION_SEED_BASE - EVAL_SEED_BASE) // COHORT_SIZE  # 100 cohorts per range
SEED_USES = ("evaluation", "training", "calibration")


class SeedLeak(ValueError):
    """Work that is not an evaluation reached an evaluation seed."""


def _cohort_seed(base: int, cohort: int, index: int, what: str) -> int:
    if not 0 <= index < COHORT_SIZE:
        raise ValueError(f"episode index must be in [0, {COHORT_SIZE}), got {index}")
    if not 0 <= cohort < COHORTS:
        raise ValueError(f"{what} must be in [0, {COHORTS}), got {cohort}")
    return base + COHORT_SIZE * int(cohort) + int(index)


def eval_seed(run_seed: int, index: int) -> int:
    return _cohort_seed(EVAL_SEED_BASE, run_seed, index, "run seed")


def calibration_seed(cohort: int, index: int) -> int:
    """Starts for choices about tasks and methods, disjoint from training and evaluation."""
    return _cohort_seed(CALIBRATION_SEED_BASE, cohort, index, "calibration cohort")


def train_seed(run_seed: int, index: int) -> int:
    """Training starts for methods that learn; disjoint from every evaluation seed."""
    s = int(run_seed) * COHORT_SIZE * 10 + int(index)
    if not 0 <= s < EVAL_SEED_BASE:
        raise ValueError(f"training seed {s} would overlap the evaluation seeds")
    return s


def is_eval_seed(seed: int) -> bool:
    return EVAL_SEED_BASE <= seed < CALIBRATION_SEED_BASE


def seed_range(seed: int) -> str:
    """"training", "evaluation" or "calibration": the range a seed belongs to."""
    if 0 <= seed < EVAL_SEED_BASE:
        return "training"
    if is_eval_seed(seed):
        return "evaluation"
    if CALIBRATION_SEED_BASE <= seed < SEED_RANGE_END:
        return "calibration"
    raise ValueError(f"seed {seed} is in no range: training [0, {EVAL_SEED_BASE}), "
                     f"evaluation [{EVAL_SEED_BASE}, {CALIBRATION_SEED_BASE}), calibration "
                     f"[{CALIBRATION_SEED_BASE}, {SEED_RANGE_END})")


_USE: ContextVar[str] = ContextVar("seed_use", default="evaluation")


@contextmanager
def seed_use(use: str) -> Iterator[None]:
    """Within the block, episodes start for `use`: "training" and "calibration" refuse
    evaluation seeds (`admit`); "evaluation" (the default) admits any seed."""
    if use not in SEED_USES:
        raise ValueError(f"seed use {use!r} is not one of: {', '.join(SEED_USES)}")
    token = _USE.set(use)
    try:
        yield
    finally:
        _USE.reset(token)


def admit(seed: int) -> None:
    """Raise SeedLeak if the current work (seed_use) may not start an episode on `seed`."""
    use = _USE.get()
    if use != "evaluation" and is_eval_seed(int(seed)):
        raise SeedLeak(f"{use} reached evaluation seed {seed}: only an evaluation may start "
                       f"an episode on seeds [{EVAL_SEED_BASE}, {CALIBRATION_SEED_BASE}) "
                       f"(harness.runtime.episode.protocol)")


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    kind: str  # "simulated" | "physical"
    episodes_per_task: int
    tasks: tuple[str, ...]
    realism: str = "nominal"  # the realism profile its runs use (suites/realism/)

    @staticmethod
    def from_dict(raw: dict[str, Any]) -> "Suite":
        suite = Suite(raw["name"], raw.get("description", ""), raw.get("kind", "simulated"),
                      int(raw["episodes_per_task"]), tuple(raw["tasks"]),
                      raw.get("realism", "nominal"))
        for task in suite.tasks:
            TASKS.check(task)
        return suite


def suites_dir() -> Path:
    return Path(str(resources.files("suites")))


def realism_names() -> list[str]:
    return sorted(p.stem for p in (suites_dir() / "realism").glob("*.yaml"))


def load_realism(name: str) -> dict[str, Any]:
    """A realism profile from suites/realism/<name>.yaml, validated, as plain data."""
    path = suites_dir() / "realism" / f"{name}.yaml"
    if not path.is_file():
        raise UnknownName("realism profile", name, realism_names())
    return asdict(RealismProfile.from_dict(yaml.safe_load(path.read_text())))


def suite_names() -> list[str]:
    return sorted(p.stem for p in suites_dir().glob("*.yaml"))


def realism_of_task(task: str) -> str:
    """The realism profile a task runs under: that of the (first) suite listing it, so the
    physical suite's tasks are checked the way that suite runs them."""
    for name in suite_names():
        suite = load_suite(name)
        if task in suite.tasks:
            return suite.realism
    return "nominal"


def load_suite(name: str) -> Suite:
    path = suites_dir() / f"{name}.yaml"
    if not path.is_file():
        raise UnknownName("suite", name, suite_names())
    return Suite.from_dict(yaml.safe_load(path.read_text()))
