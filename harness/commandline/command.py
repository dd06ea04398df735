"""How a command is declared. Each command is one module, found by its name
(harness.commandline.discovery): `harness/commands/<name>.py`, or a method's own under
`methods/<method>/commands/<name>.py`; the module defines COMMAND, a `Command`.

A command configured by one dataclass (the reports, compare, merge, ...) names it as
`settings`: its KEY=VALUE arguments are composed over the dataclass's defaults and checked
(`validate()`) before `run(settings)` is called. A command without one (run, config, ...)
gets its arguments as they are.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from harness.commandline.compose import UsageError, compose_command


@dataclass(frozen=True)
class Command:
    summary: str  # the lines `harness --help` shows under the command's name
    run: Callable[[Any], Any]  # its exit status, or what it wrote (status 0)
    settings: type | None = None  # a dataclass with validate(), or None: run(arguments)
    positional: tuple[str, ...] = ()  # settings that may be given as bare arguments, in order

    def __call__(self, name: str, args: list[str]) -> int:
        if self.settings is None:
            status = self.run(args)
        else:
            settings = self.settings(**compose_command(self.settings,
                                                       self.named(name, args), name))
            settings.validate()
            status = self.run(settings)
        return status if isinstance(status, int) else 0

    def named(self, name: str, args: list[str]) -> list[str]:
        """Bare arguments as KEY=VALUE settings, by `positional` (compare's runs a, b). An
        argument is a setting only when its KEY is one of the settings: a run's name may
        itself hold '=' (tactile=True, latest:method=...)."""
        if not self.positional:
            return args
        keys = {f.name for f in dataclasses.fields(self.settings)}
        is_setting = ["=" in a and a.partition("=")[0] in keys for a in args]
        bare = [a for a, s in zip(args, is_setting) if not s]
        if len(bare) > len(self.positional):
            raise UsageError(f"{name} takes {len(self.positional)} positional arguments "
                             f"({', '.join(self.positional)}), got {len(bare)}: {bare}")
        return [f"{k}={v}" for k, v in zip(self.positional, bare)] + [
            a for a, s in zip(args, is_setting) if s]
