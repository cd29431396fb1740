"""The numba cache folder follows the kernels' sources (fem_rod/kernel_cache.py)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from fem_rod import kernel_cache

REPO = Path(__file__).resolve().parents[1]


def _package(tmp_path: Path) -> Path:
    package = tmp_path / "pkg"
    (package / "solvers").mkdir(parents=True)
    (package / "solvers" / "rows.py").write_text("import numba\n\n@numba.njit(cache=True)\ndef rows(x):\n    return law(x)\n")
    (package / "law.py").write_text("import numba\n\n@numba.njit(cache=True)\ndef law(x):\n    return 2 * x\n")
    (package / "report.py").write_text("def report():\n    return 'text'\n")
    return package


def test_a_change_to_any_kernel_module_and_only_to_one_gives_a_new_folder(tmp_path):
    package = _package(tmp_path)
    first = kernel_cache.fingerprint(package)
    assert [p.name for p in kernel_cache.kernel_sources(package)] == ["law.py", "rows.py"]
    (package / "report.py").write_text("def report():\n    return 'other text'\n")
    assert kernel_cache.fingerprint(package) == first            # no kernel changed
    (package / "law.py").write_text("import numba\n\n@numba.njit(cache=True)\ndef law(x):\n    return 3 * x\n")
    assert kernel_cache.fingerprint(package) != first            # a callee changed: the callers' cache too


def test_the_folder_is_under_the_users_cache_and_children_share_it(tmp_path):
    code = ("import os, subprocess, sys, fem_rod; print(os.environ['NUMBA_CACHE_DIR']); sys.stdout.flush(); "
            "subprocess.run([sys.executable, '-c', 'import os, fem_rod; print(os.environ[\"NUMBA_CACHE_DIR\"])'])")
    env = {key: value for key, value in os.environ.items() if key not in ("NUMBA_CACHE_DIR", kernel_cache.BASE_VARIABLE)}
    for extra, base in [({"XDG_CACHE_HOME": str(tmp_path)}, tmp_path / "fem_rod" / "numba"),
                        ({"NUMBA_CACHE_DIR": str(tmp_path / "mine")}, tmp_path / "mine")]:
        out = subprocess.run([sys.executable, "-c", code], env={**env, **extra}, cwd=REPO, capture_output=True,
                             text=True, check=True).stdout.split()
        assert out == [str(base / kernel_cache.fingerprint())] * 2
