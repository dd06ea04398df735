"""KEY=VALUE overrides onto a plain dataclass config (the `parity` and `tactile` commands;
`harness run` composes with Hydra instead). Values are parsed as YAML, so lists and
numbers read as they are written: sims=[pybullet,maniskill] episodes=20."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import yaml


def check_names(registry: Any, names: list[str]) -> None:
    """Every name known to the registry, or ValueError naming the bad one and the valid
    ones (what a report command's validation raises)."""
    from harness.registry import UnknownName

    try:
        for name in names:
            registry.check(name)
    except UnknownName as exc:
        raise ValueError(str(exc)) from exc


def apply_overrides(cfg: Any, overrides: list[str], what: str) -> Any:
    """Set each KEY=VALUE on cfg; an unknown key or a malformed override raises
    ValueError naming it and the valid keys."""
    valid = [f.name for f in fields(cfg)]
    for ov in overrides:
        key, sep, raw = ov.partition("=")
        if not sep:
            raise ValueError(f"override {ov!r} is not KEY=VALUE")
        if key not in valid:
            raise ValueError(f"unknown {what} setting {key!r}; valid: {', '.join(valid)}")
        setattr(cfg, key, yaml.safe_load(raw))
    return cfg
