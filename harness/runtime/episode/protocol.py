"""Suites, episode seeds and the protocols.

Seeds: training seeds are [0, EVAL_SEED_BASE); evaluation seeds start at EVAL_SEED_BASE, so
no method can train on a start it is evaluated on. Evaluation seeds depend on the run seed
(a cohort per run seed) but not on the method, so every method with the same run seed is
evaluated on the same, matched starts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from harness.kernel.realism import RealismProfile
from harness.kernel.registry import UnknownName
from harness.tasks import TASKS

EVAL_SEED_BASE = 1_000_000
COHORT_SIZE = 10_000  # evaluation seeds per run seed


def eval_seed(run_seed: int, index: int) -> int:
    if not 0 <= index < COHORT_SIZE:
        raise ValueError(f"episode index must be in [0, {COHORT_SIZE}), got {index}")
    if run_seed < 0:
        raise ValueError(f"run seed must be >= 0, got {run_seed}")
    return EVAL_SEED_BASE + COHORT_SIZE * int(run_seed) + int(index)


def train_seed(run_seed: int, index: int) -> int:
    """Training starts for methods that learn; disjoint from every evaluation seed."""
    s = int(run_seed) * COHORT_SIZE * 10 + int(index)
    if not 0 <= s < EVAL_SEED_BASE:
        raise ValueError(f"training seed {s} would overlap the evaluation seeds")
    return s


def is_eval_seed(seed: int) -> bool:
    return seed >= EVAL_SEED_BASE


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
