"""One config system for every command: Hydra.

The config groups of a run are built from what is registered, so that nothing is written
twice: `sim/<name>` from the adapter's engine settings dataclass, `method/<name>` and
`base/<name>` from their settings dataclasses (the single source of their defaults; Hydra
checks the types of every override against them), `suite/<name>` from suites/*.yaml (a
suite also chooses its realism profile) and `realism/<name>` from suites/realism/*.yaml
over the RealismProfile dataclass. `protocol/` and `executor/` are plain YAML in
harness/conf/, beside `run`'s primary config (config.yaml); a report command's config is its own
dataclass, merged with its overrides by OmegaConf (`compose_command`).

`compose` turns KEY=VALUE overrides into plain data. Anything bad - an unknown group
option, an unknown key, a value of the wrong type - raises UsageError naming the bad value
and the valid ones, before anything is run or written.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from harness.kernel.catalog import BASES, METHODS, SIMS
from harness.kernel.realism import RealismProfile
from harness.kernel.registry import Registry, UnknownName
from harness.runtime.episode.protocol import load_realism, load_suite, realism_names, suite_names

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
GROUPS = ("realism", "suite", "sim", "method", "base", "protocol", "executor")
DEFAULT_CONTROL_HZ = 20.0


class UsageError(ValueError):
    """A bad command line (exit code 2, nothing written)."""


def _writable(node):
    """A structured config from a frozen dataclass is read-only at every level: open it so
    that overrides can be merged (the dataclass still checks their types)."""
    from omegaconf import DictConfig, OmegaConf

    OmegaConf.set_readonly(node, False)
    for key in node:
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            _writable(child)
    return node


def settings_node(name: str, settings: type | None, **extra: Any):
    """A group option: `name`, the settings dataclass's fields with their defaults, and any
    extra keys."""
    from omegaconf import OmegaConf

    node = _writable(OmegaConf.structured(settings)) if settings else OmegaConf.create({})
    OmegaConf.set_struct(node, False)
    node.name = name
    for key, value in extra.items():
        setattr(node, key, value)
    OmegaConf.set_struct(node, True)
    return node


_REGISTERED = False


def register_groups() -> None:
    """Put every registered sim, method, base and suite into Hydra's ConfigStore (once)."""
    global _REGISTERED
    if _REGISTERED:
        return
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    cs = ConfigStore.instance()
    for name in SIMS.names():
        engine = _writable(OmegaConf.structured(SIMS.settings(name)))
        cs.store(group="sim", name=name,
                 node=settings_node(name, None, control_hz=DEFAULT_CONTROL_HZ, engine=engine))
    for group, registry in (("method", METHODS), ("base", BASES)):
        for name in registry.names():
            cs.store(group=group, name=name, node=settings_node(name, registry.settings(name)))
    for name in realism_names():
        node = settings_node(name, RealismProfile)
        cs.store(group="realism", name=name, node=OmegaConf.merge(node, load_realism(name)))
    for name in suite_names():
        suite = load_suite(name)
        cs.store(group="suite", name=name, package="_global_",
                 node={"defaults": [{"override /realism": suite.realism}, "_self_"],
                       "suite": dataclasses.asdict(suite)})
    _REGISTERED = True


def group_options(group: str) -> list[str]:
    register_groups()
    from hydra.core.config_store import ConfigStore

    stored = ConfigStore.instance().repo.get(group, {})
    files = [p.stem for p in (CONF_DIR / group).glob("*.yaml")]
    return sorted({n.removesuffix(".yaml") for n in stored} | set(files))


def check_names(registry: Registry, names: list[str]) -> None:
    """Every name known to the registry, or UsageError naming the bad one and the valid
    ones (what a report command's validation raises)."""
    for name in names:
        if name not in registry:
            raise UsageError(str(UnknownName(registry.kind, name, registry.names())))


def _hydra_compose(config_name: str, overrides: list[str]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            return hydra_compose(config_name=config_name, overrides=overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        cause = exc.__cause__ or exc
        lines = [ln.strip() for ln in str(cause).strip().splitlines() if ln.strip()]
        head = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()][:1]
        detail = next((ln for ln in lines if not ln.startswith(("full_key", "object_type",
                                                               "reference_type"))), "")
        raise UsageError(" ".join(dict.fromkeys(head + [detail]))) from exc


def _check_key(defaults: dict[str, Any], key: str, what: str) -> None:
    """`key` (dotted) must name a setting that exists in the composed defaults."""
    node, path, owner = defaults, [], None
    for part in key.split("."):
        if not isinstance(node, dict):
            return  # inside a list or a value: Hydra judges it
        owner = node.get("name", owner) if path else None  # the group option it is in
        if part not in node:
            where = ".".join(path)
            label = (f"{where} ({owner}) setting" if owner else f"{where} setting") if where \
                else f"{what} setting"
            raise UsageError(f"unknown {label} {key!r}; valid: "
                             f"{', '.join(sorted(k for k in node if k != 'name'))}")
        node, path = node[part], path + [part]


def compose(overrides: list[str]) -> dict[str, Any]:
    """The resolved run config (harness/conf/config.yaml) as plain data; bad groups,
    options, keys or values raise UsageError naming them."""
    from omegaconf import OmegaConf

    register_groups()
    choices, settings = [], []
    for ov in overrides:
        key, sep, value = ov.partition("=")
        if not sep:
            raise UsageError(f"override {ov!r} is not KEY=VALUE")
        key = key.lstrip("+~")
        if key in GROUPS:
            valid = group_options(key)
            if value not in valid:
                raise UsageError(f"unknown {key} {value!r}; valid: {', '.join(valid)}")
            choices.append(ov)
        else:
            settings.append((key, ov))
    defaults = OmegaConf.to_container(_hydra_compose("config", choices), resolve=False)
    for key, _ in settings:
        _check_key(defaults, key, "run")  # type: ignore[arg-type]
    cfg = _hydra_compose("config", overrides)
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def explicit_keys(overrides: list[str]) -> set[str]:
    return {ov.split("=", 1)[0].lstrip("+~") for ov in overrides if "=" in ov}


def compose_command(settings: type, overrides: list[str], what: str) -> dict[str, Any]:
    """A report command's config: its dataclass with KEY=VALUE overrides merged by
    OmegaConf (Hydra's config library), with the same checks and messages as `compose`.
    Not through Hydra's defaults list: a report's `sim=` is a value, not the run's group."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    node = OmegaConf.structured(settings)
    defaults = OmegaConf.to_container(node)
    for ov in overrides:
        key, sep, _ = ov.partition("=")
        if not sep:
            raise UsageError(f"override {ov!r} is not KEY=VALUE")
        _check_key(defaults, key, what)  # type: ignore[arg-type]
    import yaml

    try:
        merged = OmegaConf.merge(node, OmegaConf.from_dotlist(overrides))
    except yaml.YAMLError as exc:  # a value OmegaConf parses as YAML and cannot
        raise UsageError(f"bad {what} setting: a value is not valid YAML in "
                         f"{overrides}: {str(exc).splitlines()[0]}") from exc
    except OmegaConfBaseException as exc:
        detail = str(exc).strip().splitlines()[0]
        key = getattr(exc, "full_key", None)
        raise UsageError(f"bad {what} setting {key!r}: {detail}" if key else
                         f"bad {what} setting: {detail}") from exc
    return OmegaConf.to_container(merged)  # type: ignore[return-value]
