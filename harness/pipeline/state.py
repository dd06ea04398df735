"""A run's folder and its run.json: the resolved config, the MLflow ids and what is done,
rewritten atomically, so that a killed run resumes from it."""

from __future__ import annotations

import json
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from harness.pipeline.plan import ConfigError


def default_run_name(cfg: dict[str, Any], shard: tuple[int, int] | None = None) -> str:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
    base = cfg.get("base", {}).get("name", "scripted")
    # a variant names its settings 'a=1,b=2'; in a folder name a comma would split the
    # name wherever it is passed in a list (runs=[...]) or alone (Hydra reads a sweep)
    variant = str(cfg["variant"]).replace(",", "+")
    return (f"{cfg['suite']['name']}__{cfg['method']['name']}__{variant}__"
            f"{cfg['sim']['name']}__{cfg['seed']}__"
            + ("" if base == "scripted" else f"over-{base}__") + stamp
            + (f"__shard{shard[0]}of{shard[1]}" if shard else ""))


class RunState:
    """run.json: the resolved config and the MLflow ids, rewritten atomically."""

    def __init__(self, path: Path, data: dict[str, Any]) -> None:
        self.path, self.data = path, data

    @staticmethod
    def create(path: Path, cfg: dict[str, Any], run_name: str) -> "RunState":
        if path.exists():
            raise ConfigError(f"run {run_name!r} already exists at {path.parent}; "
                              f"continue it with resume={run_name}")
        state = RunState(path, {"run_name": run_name, "config": cfg, "status": "running",
                                "parent_run_id": None, "children": {}})
        state.save()
        return state

    @staticmethod
    def load(path: Path) -> "RunState":
        return RunState(path, json.loads(path.read_text()))

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.data, indent=2, sort_keys=True))
        os.replace(tmp, self.path)


def resolve_resume(output_dir: Path, resume: str) -> Path:
    candidates = [Path(resume), output_dir / resume]
    for c in candidates:
        if (c / "run.json").is_file():
            return c
    known = sorted(p.parent.name for p in output_dir.glob("*/run.json"))
    raise ConfigError(f"resume={resume!r}: no run.json there; runs under {output_dir}: "
                      f"{', '.join(known) or 'none'}")
