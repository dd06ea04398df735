"""The layers' import contracts (pyproject.toml, [tool.importlinter]) hold, and would catch
an upward import: a copy of the tree with one planted fails them, naming it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("harness", "adapters", "methods", "analysis", "suites", "benchmarks")


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run([str(exe), "--no-cache"], cwd=root, capture_output=True, text=True,
                          env={"PYTHONPATH": str(root), "PATH": str(exe.parent)}, timeout=300)


def test_the_contracts_hold():
    res = lint_imports(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout


@pytest.fixture(scope="module")
def tree_copy(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("tree")
    for name in PACKAGES:
        shutil.copytree(ROOT / name, root / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.png"))
    shutil.copy(ROOT / "pyproject.toml", root / "pyproject.toml")
    return root


# (module planted in, what it imports, the broken chain lint-imports must name)
PLANTED = [
    ("harness/kernel/types.py", "harness.runtime.episode", "rollout",
     "harness.kernel.types -> harness.runtime.episode.rollout"),
    # between the runtime's rooms: the episode may not know where it runs or what is kept
    ("harness/runtime/episode/rollout.py", "harness.runtime.records", "journal",
     "harness.runtime.episode.rollout -> harness.runtime.records.journal"),
    ("harness/runtime/execution/pool.py", "harness.runtime.records", "tracking",
     "harness.runtime.execution.pool -> harness.runtime.records.tracking"),
    # the runtime may not name a base, and the pipeline no method
    ("harness/runtime/execution/worker.py", "harness.bases", "scripted",
     "harness.runtime.execution.worker -> harness.bases.scripted"),
    ("harness/pipeline/phases.py", "methods.vitar", "method",
     "harness.pipeline.phases -> methods.vitar.method"),
    # a command is found by name: one command may not import another
    ("harness/commands/nightly.py", "harness.commands", "compare",
     "harness.commands.nightly -> harness.commands.compare"),
]


@pytest.mark.parametrize("module,package,name,chain", PLANTED,
                         ids=[p[0].removesuffix(".py") for p in PLANTED])
def test_an_upward_import_breaks_them(tree_copy, module, package, name, chain):
    path = tree_copy / module
    original = path.read_text()
    path.write_text(original + f"\nfrom {package} import {name}  # noqa\n")
    try:
        res = lint_imports(tree_copy)
    finally:
        path.write_text(original)
    assert res.returncode != 0
    assert chain in res.stdout, res.stdout
