"""The `harness` command: `harness COMMAND [KEY=VALUE ...]`, one module per command, found
by name (harness.commandline.discovery); `harness --help` lists them.

Every command's arguments are Hydra overrides of its config. Any bad value exits with
status 2 and a message naming it and what is valid, before anything is written.
"""

from __future__ import annotations

import sys

from harness.commandline.compose import UsageError
from harness.commandline.discovery import command_modules, load
from harness.pipeline.plan import ConfigError

FOOTER = """Every command's arguments are Hydra overrides of its config. Any bad value exits with
status 2 and a message naming it and what is valid, before anything is written."""


def usage() -> str:
    """The help: each command with its summary (this imports every command's module)."""
    lines = ["usage: harness COMMAND [KEY=VALUE ...]", "", "commands:"]
    for name, module in command_modules().items():
        summary = load(module).COMMAND.summary.splitlines()
        lines += [f"  {name:<12}{summary[0]}", *(f"  {'':<12}{s}" for s in summary[1:])]
    return "\n".join([*lines, "", FOOTER])


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    name, args = argv[0], argv[1:]
    commands = command_modules()
    if name not in commands:
        print(f"harness: unknown command {name!r}; valid: {', '.join(commands)}",
              file=sys.stderr)
        return 2
    try:
        return load(commands[name]).COMMAND(name, args)
    except (UsageError, ConfigError) as exc:
        print(f"harness: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
