"""`method=expert`: the task's privileged scripted expert in place of the base's chunk, the
one method declared privileged. Its class is harness.runtime.episode.expert.ScriptedExpert, below
the methods layer, because the demonstrations for methods that imitate record through it."""

from __future__ import annotations

from harness.kernel.catalog import METHODS

METHODS.register("expert", "harness.runtime.episode.expert:ScriptedExpert")
