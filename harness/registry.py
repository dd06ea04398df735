"""Name -> implementation registries, resolved lazily from "module:attribute" strings.

Lazy, so that a PyBullet user never imports SAPIEN or MuJoCo (LeRobot's factory, vla-eval's
registry). An unknown name raises UnknownName, whose message lists what is valid.
"""

from __future__ import annotations

import importlib
from typing import Any


class UnknownName(ValueError):
    def __init__(self, kind: str, name: Any, valid: list[str]) -> None:
        self.kind, self.name, self.valid = kind, name, valid
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(valid)}")


class Registry:
    def __init__(self, kind: str, entries: dict[str, str] | None = None) -> None:
        self.kind = kind
        self._entries: dict[str, str] = {}
        for name, target in (entries or {}).items():
            self.register(name, target)

    def register(self, name: str, target: str) -> None:
        if ":" not in target:
            raise ValueError(f"{self.kind} {name!r}: target must be 'module:attribute', "
                             f"got {target!r}")
        if name in self._entries and self._entries[name] != target:
            raise ValueError(f"{self.kind} {name!r} is already registered to "
                             f"{self._entries[name]!r}")
        self._entries[name] = target

    def names(self) -> list[str]:
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def check(self, name: str) -> str:
        if name not in self._entries:
            raise UnknownName(self.kind, name, self.names())
        return name

    def get(self, name: str) -> Any:
        module, attr = self._entries[self.check(name)].split(":")
        return getattr(importlib.import_module(module), attr)
