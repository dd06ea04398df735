"""`harness list`: every name a command line can give: suites, tasks, methods, bases,
simulators, protocols, realism profiles, executors and the commands themselves."""

from __future__ import annotations

from harness.commandline.command import Command
from harness.commandline.compose import group_options
from harness.commandline.discovery import command_modules
from harness.runtime.execution.executors import EXECUTORS
from harness.tasks import TASKS


def list_names(_: list[str]) -> int:
    print("suites:    " + ", ".join(group_options("suite")))
    print("tasks:     " + ", ".join(TASKS.names()))
    print("methods:   " + ", ".join(group_options("method")))
    print("bases:     " + ", ".join(group_options("base")))
    print("sims:      " + ", ".join(group_options("sim")))
    print("protocols: " + ", ".join(group_options("protocol")))
    print("realism:   " + ", ".join(group_options("realism")))
    print("executors: " + ", ".join(EXECUTORS))
    print("commands:  " + ", ".join(command_modules()))
    return 0


COMMAND = Command("what can be named: suites, tasks, methods, bases, sims, ...", list_names)
