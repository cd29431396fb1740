"""The package's layers hold (pyproject.toml, [tool.importlinter]): lint-imports keeps every contract, and
breaks one when a module imports from a layer above it.

import-linter finds the modules on disk under the package's folder, so it reads a copy of the tree in
which ``forms/`` sits where it is installed, as ``fem_rod/forms``.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

LINT = Path(sys.executable).with_name("lint-imports")


def package_copy(folder: Path) -> Path:
    """The package as it is installed (fem_rod with fem_rod/forms) under ``folder``."""
    shutil.copytree(REPO / "fem_rod", folder / "fem_rod", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "forms", folder / "fem_rod" / "forms", ignore=shutil.ignore_patterns("__pycache__"))
    return folder


def lint(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT), "--no-cache", str(REPO / "pyproject.toml")], cwd=folder, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(folder)}, timeout=300)


pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (pip install -e .[test])")


def test_every_layer_contract_is_kept(tmp_path):
    result = lint(package_copy(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


@pytest.mark.parametrize("module,forbidden", [
    ("fem_rod/scene/model.py", "fem_rod.physics.initial"),         # data importing the laws
    ("fem_rod/forms/laws.py", "fem_rod.physics.friction"),         # the UFL twins importing the numba kernels
    ("fem_rod/solvers/base.py", "fem_rod.simulation"),             # a solver importing the time loop above it
])
def test_an_upward_import_breaks_a_contract(tmp_path, module, forbidden):
    folder = package_copy(tmp_path)
    with open(folder / module, "a") as handle:
        handle.write(f"\nimport {forbidden}  # noqa: E402,F401\n")
    result = lint(folder)
    assert result.returncode != 0, result.stdout
    dotted = module[:-3].replace("/", ".")
    assert "BROKEN" in result.stdout and dotted in result.stdout and forbidden in result.stdout, result.stdout
