"""The layers' import contracts (pyproject.toml, [tool.importlinter]) hold, and would catch
an upward import: a copy of the tree with one planted in the kernel fails them."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("harness", "adapters", "methods", "results", "suites", "benchmarks")


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run([str(exe), "--no-cache"], cwd=root, capture_output=True, text=True,
                          env={"PYTHONPATH": str(root), "PATH": str(exe.parent)}, timeout=300)


def test_the_contracts_hold():
    res = lint_imports(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout


def test_an_upward_import_breaks_them(tmp_path):
    for name in PACKAGES:
        shutil.copytree(ROOT / name, tmp_path / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.png"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    types = tmp_path / "harness" / "kernel" / "types.py"
    types.write_text(types.read_text() + "\nfrom harness.runtime import rollout  # noqa\n")
    res = lint_imports(tmp_path)
    assert res.returncode != 0
    assert "harness.kernel.types -> harness.runtime.rollout" in res.stdout, res.stdout
