"""The commands, found without a list: every module of `harness.commands`, and of each
method package's `commands` sub-package (ViTaR's stability, multiscale and ablations live
with ViTaR), is the command of its name (`serve_base.py` is `harness serve-base`). Found
by name only, so `harness run` imports no other command's module."""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path
from types import ModuleType

CORE = "harness.commands"
METHODS = "methods"  # named, not imported: methods sit above the command line's plumbing


def method_command_packages() -> list[str]:
    """`methods.<name>.commands` for every method package that has one."""
    root = importlib.import_module(METHODS)
    return [f"{METHODS}.{info.name}.commands" for info in pkgutil.iter_modules(root.__path__)
            if info.ispkg and (Path(root.__path__[0]) / info.name / "commands"
                               / "__init__.py").is_file()]


def command_modules() -> dict[str, str]:
    """Command name -> its module, sorted by name; two modules of one name are an error."""
    found: dict[str, str] = {}
    for package in (CORE, *method_command_packages()):
        for info in pkgutil.iter_modules(importlib.import_module(package).__path__):
            if info.name.startswith("_"):
                continue
            name, module = info.name.replace("_", "-"), f"{package}.{info.name}"
            if name in found:
                raise ValueError(f"command {name!r} is declared twice: {found[name]} and "
                                 f"{module}")
            found[name] = module
    return dict(sorted(found.items()))


def load(module: str) -> ModuleType:
    """A command's module, which must define COMMAND."""
    mod = importlib.import_module(module)
    if not hasattr(mod, "COMMAND"):
        raise TypeError(f"{module} is in a commands package but defines no COMMAND")
    return mod
