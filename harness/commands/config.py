"""`harness config [KEY=VALUE ...]`: the resolved run config, every default, as YAML,
without running anything."""

from __future__ import annotations

from harness.commandline.command import Command
from harness.commandline.compose import compose


def print_config(overrides: list[str]) -> int:
    import yaml

    print(yaml.safe_dump(compose(overrides), sort_keys=False), end="")
    return 0


COMMAND = Command("print the resolved run config without running anything", print_config)
