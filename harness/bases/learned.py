"""`base=policy`: a learned method's trained models as the frozen base, per task.

The paper adapts a frozen *learned* policy. Any method that acts without a base
(`Method.standalone`: ACT, the Tactile-VLA-style policy) can stand there, loaded from the
MLflow store its run logged to:

    base.model=runs:/RUN_ID                       # every task's model of that run
    base.model=models:/act.default.{task}/3       # Model Registry versions ({task} per task)
    base.model=models:/act.default.{task}/latest  # ... the newest version, or @ALIAS
    base.model=latest:method=act                  # the newest finished run with these tags
    base.model=RUN_NAME                           # or a run by its name or id

`prepare` finds each task's model in the run's process and fetches the run's `<task>`
file into the store's `bases/` cache; the workers get the resolved settings and never talk
to MLflow. A fork shares the loaded networks and copies the rest of the policy's episode
state (ACT's temporal-ensembling buffer, a tactile history), so a restored-state branch
continues the base exactly as the run would have.
"""

from __future__ import annotations

import copy
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.kernel.catalog import BASES, METHODS
from harness.kernel.types import ACTION_DIM, Observation
from harness.runtime.episode.base_api import BaseContext, BasePolicy
from harness.runtime.episode.method_api import EpisodeInfo, Method, Privileged

FORMS = ("runs:/RUN_ID", "models:/NAME/VERSION (NAME may hold {task}; VERSION a number, "
         "latest or @ALIAS)", "latest[:tag=value,...]", "a run id or run name")
MODEL_FILES = (".pt", ".zip")  # what a learned method saves per task (torch; SB3)


@dataclass(frozen=True)
class PolicyBaseSettings:
    model: str = ""  # which trained models (FORMS)
    # Filled in by prepare, for the workers: per task, the run it came from, the method and
    # its settings, and the folder holding the task's model file.
    resolved: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or not self.model.strip():
            raise ValueError(f"base=policy needs base.model, one of: {'; '.join(FORMS)}; "
                             f"got {self.model!r}")
        if not isinstance(self.resolved, dict):
            raise ValueError(f"base.resolved is filled in by the run, got {self.resolved!r}")


class LearnedBase(BasePolicy):
    """A standalone method's trained policy, frozen: it is asked for each chunk with no
    base of its own (an all-zero chunk stands for one; it reads only its length)."""

    name = "policy"
    settings = PolicyBaseSettings

    def __init__(self, **config: Any) -> None:
        super().__init__(**config)
        self.policy_settings = PolicyBaseSettings(**config)
        self._policies: dict[str, Method] = {}
        self._policy: Method | None = None
        self._chunk_size = 0

    # ------------------------------------------------------------------ finding models
    @classmethod
    def prepare(cls, config: dict[str, Any], ctx: BaseContext) -> dict[str, Any]:
        settings = PolicyBaseSettings(**config)
        os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # a log
        model = settings.model
        # only a registry name with {task} names a run per task; the other forms, one run
        one_run = None if model.startswith("models:/") else _named_run(model, ctx)
        runs: dict[str, _Run] = {}  # run id -> its facts, looked up once for all its tasks
        resolved = {}
        for task in ctx.tasks:
            run_id = one_run or _registered_run(ctx.client, model, task)
            if run_id not in runs:
                runs[run_id] = _run_facts(settings.model, run_id, ctx)
            resolved[task] = runs[run_id].fetch(settings.model, task, ctx)
        return {"model": settings.model, "resolved": resolved}

    # ------------------------------------------------------------------ the base
    def _for(self, task: str) -> Method:
        if task not in self._policies:
            entry = self.policy_settings.resolved.get(task)
            if entry is None:
                raise RuntimeError(f"base=policy has no model for task {task!r} (resolved: "
                                   f"{sorted(self.policy_settings.resolved) or 'none'}); a "
                                   f"run resolves base.model before its workers start")
            self._policies[task] = METHODS.get(entry["method"])(
                model_dir=entry["model_dir"], **entry["method_config"])
        return self._policies[task]

    def begin_episode(self, info: EpisodeInfo, privileged: Privileged | None,
                      chunk_size: int) -> None:
        self._policy, self._chunk_size = self._for(info.task), chunk_size
        self._policy.begin_episode(info, None)  # a learned policy sees what a robot gives

    def act(self, obs: Observation) -> np.ndarray:
        if self._policy is None:
            raise RuntimeError("base=policy was asked to act before begin_episode")
        chunk = self._policy.act(obs, np.zeros((self._chunk_size, ACTION_DIM)))
        return np.asarray(chunk, dtype=float)[:self._chunk_size]

    def fork(self, memo: dict[int, Any] | None = None) -> "LearnedBase":
        memo = {} if memo is None else memo
        for policy in self._policies.values():
            for part in policy.frozen_parts():  # shared, not copied: nothing changes them
                memo[id(part)] = part
        return copy.deepcopy(self, memo)


# ---------------------------------------------------------------------- resolution
def _named_run(model: str, ctx: BaseContext) -> str:
    """The run of runs:/RUN_ID, latest:..., a run id or a run name."""
    if model.startswith("runs:/"):
        run_id = model.removeprefix("runs:/").strip("/").split("/")[0]
        if not run_id:
            raise ValueError(f"base.model {model!r}: runs:/ needs a run id")
        return run_id
    return ctx.find_run(model).info.run_id


@dataclass(frozen=True)
class _Run:
    """What a run's tasks share: the method, its settings, the models it logged."""

    run_id: str
    method: str
    method_config: dict[str, Any]
    trained_in: str | None
    files: frozenset[str]

    def fetch(self, model: str, task: str, ctx: BaseContext) -> dict[str, Any]:
        """This task's entry of the resolved settings, its model file fetched."""
        name = next((f"{task}{ext}" for ext in MODEL_FILES if f"{task}{ext}" in self.files),
                    None)
        if name is None:
            trained = sorted(Path(f).stem for f in self.files if f.endswith(MODEL_FILES))
            raise ValueError(f"base.model {model!r}: run {self.run_id} ({self.method}) has no "
                             f"model for task {task!r}; it trained "
                             f"{', '.join(trained) or 'none'}")
        folder = _mkdir(ctx.cache_dir / self.run_id / "models")
        if not (folder / name).exists():
            ctx.client.download_artifacts(self.run_id, f"models/{name}", str(folder))
        return {"run_id": self.run_id, "method": self.method,
                "method_config": self.method_config,
                # a policy trained in one engine may stand in another: this says which
                "model_dir": str(folder), "trained_in": self.trained_in}


def _run_facts(model: str, run_id: str, ctx: BaseContext) -> _Run:
    client = ctx.client
    try:
        run = client.get_run(run_id)
    except Exception as exc:  # MLflow's own error names the store
        raise ValueError(f"base.model {model!r}: no run {run_id} in {client.tracking_uri} "
                         f"({exc})") from exc
    method = run.data.tags.get("method", "")
    standalone = sorted(n for n in METHODS.names() if METHODS.get(n).standalone)
    if method not in standalone:
        raise ValueError(f"base.model {model!r} is a run of method {method or '(none)'!r}, "
                         f"which needs a base itself; a base can be a run of "
                         f"{', '.join(standalone)}")
    config = json.loads(Path(client.download_artifacts(
        run_id, "config.json", str(_mkdir(ctx.cache_dir / run_id)))).read_text())
    files = frozenset(Path(a.path).name for a in client.list_artifacts(run_id, "models"))
    return _Run(run_id, method, {k: v for k, v in config["method"].items() if k != "name"},
                config.get("sim", {}).get("name"), files)


VERSION = re.compile(r"^models:/(?P<name>[^/@]+)(?:/(?P<version>[^/]+)|@(?P<alias>[^/]+))$")


def _registered_run(client, model: str, task: str) -> str:
    """The run behind models:/NAME/VERSION (or /latest, or @ALIAS) for this task."""
    match = VERSION.match(model)
    if not match:
        raise ValueError(f"base.model {model!r} is not models:/NAME/VERSION or "
                         f"models:/NAME@ALIAS")
    name = match["name"].replace("{task}", task)
    try:
        if match["alias"]:
            version = client.get_model_version_by_alias(name, match["alias"])
        elif match["version"] == "latest":
            versions = client.search_model_versions(f"name = '{name}'")
            if not versions:
                raise ValueError(f"no versions of {name}")
            version = max(versions, key=lambda v: int(v.version))
        elif match["version"].isdigit():
            version = client.get_model_version(name, match["version"])
        else:
            raise ValueError(f"version {match['version']!r} is not a number or latest")
    except Exception as exc:
        raise ValueError(f"base.model {model!r}: registered model {name!r} for task "
                         f"{task!r} not found in {client.tracking_uri} ({exc})") from exc
    if version.tags.get("task", task) != task:
        raise ValueError(f"base.model {model!r}: {name} version {version.version} is the "
                         f"model of task {version.tags['task']!r}, not {task!r} (name it "
                         f"with {{task}})")
    return version.run_id


def _mkdir(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


BASES.register("policy", LearnedBase, PolicyBaseSettings)
