"""Adding a frozen base or a command is adding one module: a module dropped into the package
(here: a temporary folder appended to the package's path) is found by name, with no list
edited anywhere; and two commands of one name are refused."""

from __future__ import annotations

import sys
import textwrap

import pytest

import harness.bases
import harness.commands
from harness import cli
from harness.commandline import discovery
from harness.kernel.catalog import BASES
from harness.kernel.registry import Registry

BASE_MODULE = '''
import numpy as np

from harness.kernel.catalog import BASES
from harness.runtime.episode.base_api import BasePolicy


class StandStill(BasePolicy):
    """Holds the hand where it is: the smallest base there is."""

    name = "stand_still"

    def begin_episode(self, info, privileged, chunk_size):
        self.chunk_size = chunk_size

    def act(self, obs):
        return np.zeros((self.chunk_size, 7))


BASES.register("stand_still", StandStill)
'''

COMMAND_MODULE = '''
from dataclasses import dataclass

from harness.commandline.command import Command
from harness.commandline.settings import CommandSettings


@dataclass
class HelloSettings(CommandSettings):
    who: str = "world"
    times: int = 1

    def validate(self) -> None:
        super().validate()
        self.check_int("times")


def hello(settings: HelloSettings) -> int:
    print(" ".join([f"hello {settings.who}"] * settings.times))
    return 0


COMMAND = Command("greet (who= times=)", hello, HelloSettings, positional=("who",))
'''


def test_the_shipped_bases_and_commands_are_found():
    assert BASES.names() == ["openpi", "policy", "remote", "scripted"]
    commands = discovery.command_modules()
    assert commands["stability"] == "methods.vitar.commands.stability"  # a method's own
    assert commands["serve-base"] == "harness.commands.serve_base"
    assert list(commands) == sorted(commands)


def test_a_new_base_is_one_module(tmp_path, monkeypatch):
    (tmp_path / "stand_still.py").write_text(textwrap.dedent(BASE_MODULE))
    monkeypatch.setattr(harness.bases, "__path__", [*harness.bases.__path__, str(tmp_path)])
    monkeypatch.delitem(sys.modules, "harness.bases.stand_still", raising=False)
    fresh = Registry("base", discover="harness.bases")  # as the catalog's, discovered anew
    monkeypatch.setattr("harness.kernel.catalog.BASES", fresh)
    assert "stand_still" in fresh.names()
    assert fresh.get("stand_still")().act  # builds by name, as a worker does


def test_a_new_command_is_one_module(tmp_path, monkeypatch, capsys):
    (tmp_path / "hello.py").write_text(textwrap.dedent(COMMAND_MODULE))
    monkeypatch.setattr(harness.commands, "__path__",
                        [*harness.commands.__path__, str(tmp_path)])
    monkeypatch.delitem(sys.modules, "harness.commands.hello", raising=False)
    assert cli.main(["hello", "robots", "times=2"]) == 0
    assert capsys.readouterr().out.strip() == "hello robots hello robots"
    assert "hello       greet (who= times=)" in cli.usage()
    assert cli.main(["hello", "times=0"]) == 2  # its settings' checks, exit 2
    assert "times must be a positive integer, got 0" in capsys.readouterr().err
    assert cli.main(["hello", "times=many"]) == 2  # composed over its dataclass's types
    assert "bad hello setting 'times'" in capsys.readouterr().err


def test_two_commands_of_one_name_are_refused(tmp_path, monkeypatch):
    import methods.vitar.commands as vitar_commands

    (tmp_path / "sync.py").write_text(textwrap.dedent(COMMAND_MODULE))  # a method's `sync`
    monkeypatch.setattr(vitar_commands, "__path__", [*vitar_commands.__path__, str(tmp_path)])
    with pytest.raises(ValueError, match="command 'sync' is declared twice"):
        discovery.command_modules()


def test_listing_what_can_be_named_imports_no_engine_and_no_torch():
    """`harness list` (and so every command's start) discovers sims, methods, bases and
    commands without importing an engine, torch or MLflow: shared helpers are not entries
    (a package's HELPERS)."""
    import subprocess

    code = ("import contextlib, io, sys; from harness.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['list'])\n"
            "print(sorted(m for m in ('pybullet', 'sapien', 'mujoco', 'robosuite', 'torch', "
            "'mlflow', 'numba') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
