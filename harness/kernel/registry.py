"""Name -> implementation registries, resolved lazily from "module:attribute" strings.

Lazy, so that a PyBullet user never imports SAPIEN or MuJoCo (LeRobot's factory, vla-eval's
registry), and so that a lower layer can name an implementation in a higher one without
importing it. A registry may be filled by *discovery*: on first use it imports every module
of a package (light modules: an adapter package's `__init__` registers its adapter as a
string and its settings dataclass, never the engine), and those modules register
themselves; a package's `HELPERS` names its modules that are shared code, not entries.
Adding a simulator, a method or a task is then one package or file, with no central list
to edit.

An entry may carry its settings dataclass: the single source of its defaults, from which the
commands build the Hydra config group of that kind. An unknown name raises UnknownName,
whose message lists what is valid.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import warnings
from dataclasses import dataclass
from typing import Any


class UnknownName(ValueError):
    def __init__(self, kind: str, name: Any, valid: list[str]) -> None:
        self.kind, self.name, self.valid = kind, name, valid
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(valid)}")


def resolve(target: str | Any) -> Any:
    """A "module:attribute" string imported and looked up; anything else as it is."""
    if not isinstance(target, str):
        return target
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class Entry:
    name: str
    target: str | Any  # "module:attribute", or the object itself
    settings: str | type | None = None  # the dataclass of its settings (defaults live there)


class Registry:
    """Entries of one kind ("sim", "task", "method", ...). `discover` names a package whose
    modules are imported (once, on first use) so that they register themselves."""

    def __init__(self, kind: str, entries: dict[str, str] | None = None,
                 discover: str | None = None) -> None:
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._discover = discover
        self._discovered = discover is None
        for name, target in (entries or {}).items():
            self.register(name, target)

    # ------------------------------------------------------------------ filling
    def register(self, name: str, target: str | Any, settings: str | type | None = None) -> None:
        if isinstance(target, str) and ":" not in target:
            raise ValueError(f"{self.kind} {name!r}: target must be 'module:attribute', "
                             f"got {target!r}")
        if not isinstance(settings, (str, type(None))) and not dataclasses.is_dataclass(settings):
            raise TypeError(f"{self.kind} {name!r}: settings must be a dataclass, got "
                            f"{settings!r}")
        entry = Entry(name, target, settings)
        old = self._entries.get(name)
        if old is not None and old != entry:
            raise ValueError(f"{self.kind} {name!r} is already registered to {old.target!r}")
        self._entries[name] = entry

    def register_class(self, cls: type) -> type:
        """Class decorator: register `cls` under its `name` attribute."""
        name = getattr(cls, "name", None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"{cls.__qualname__} needs a non-empty class attribute `name` to "
                            f"be registered as a {self.kind}")
        self.register(name, cls, getattr(cls, "settings", None))
        return cls

    def _ensure_discovered(self) -> None:
        if self._discovered:
            return
        self._discovered = True
        package = importlib.import_module(self._discover)
        helpers = set(getattr(package, "HELPERS", ()))  # shared code, not entries
        for info in pkgutil.iter_modules(package.__path__):
            if info.name.startswith("_") or info.name in helpers:
                continue
            try:
                importlib.import_module(f"{self._discover}.{info.name}")
            except ImportError as exc:  # one broken plugin must not hide the others
                warnings.warn(f"{self.kind} discovery: {self._discover}.{info.name} did not "
                              f"import ({exc}); its entries are missing", stacklevel=2)

    # ------------------------------------------------------------------ reading
    def names(self) -> list[str]:
        self._ensure_discovered()
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        self._ensure_discovered()
        return name in self._entries

    def check(self, name: str) -> str:
        if name not in self:
            raise UnknownName(self.kind, name, self.names())
        return name

    def entry(self, name: str) -> Entry:
        return self._entries[self.check(name)]

    def get(self, name: str) -> Any:
        """The registered implementation (imported now, if it was a string)."""
        return resolve(self.entry(name).target)

    def settings(self, name: str) -> type | None:
        """The entry's settings dataclass, or None if it takes no settings."""
        return resolve(self.entry(name).settings)
