"""What every method's settings share: the variant name of settings that differ from the
defaults (the run's `variant` tag when the user gives none)."""

from __future__ import annotations

from typing import Any


def _differences(a: dict, b: dict, prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for key in a:
        if isinstance(a[key], dict):
            out += _differences(a[key], b[key], f"{prefix}{key}.")
        elif a[key] != b[key]:
            out.append((f"{prefix}{key}", a[key]))
    return out


def variant_name(settings: Any, config: dict[str, Any]) -> str | None:
    """e.g. 'ram=two_stage,use_z=False' (nested keys dotted, in field order); None for the
    defaults. `settings` is a settings dataclass with from_dict and to_dict; the deployment
    key model_dir is not a setting."""
    ours = settings.from_dict({k: v for k, v in config.items() if k != "model_dir"})
    diffs = _differences(ours.to_dict(), settings().to_dict())
    return ",".join(f"{k}={v}" for k, v in diffs) or None
