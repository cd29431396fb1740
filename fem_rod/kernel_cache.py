"""Where numba keeps the compiled kernels: one folder per version of the kernels' sources.

numba's own cache (``cache=True``) checks only the file of the function it loads, not the
files of the functions it calls: after an update that changes, say, the environment law in
``physics/`` but not the box rows in ``solvers/box/``, it would load box rows that still call
the old law, silently. So the cache folder is named by a fingerprint of every module that
uses numba: ``$NUMBA_CACHE_DIR/<fingerprint>`` when the user set ``NUMBA_CACHE_DIR``, else
``$XDG_CACHE_HOME/fem_rod/numba/<fingerprint>`` (``~/.cache/fem_rod/numba/...``). Any change to
any kernel source starts a new folder; folders of older sources stay until deleted.

:func:`configure` runs when :mod:`fem_rod` is imported, before any kernel module is.
"""
from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
BASE_VARIABLE = "FEM_ROD_NUMBA_CACHE_BASE"   # the base folder, handed to child processes (whose
                                             # NUMBA_CACHE_DIR already names the fingerprint folder)


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """The package's modules that use numba, in a fixed order."""
    return [path for path in sorted(package.rglob("*.py")) if b"numba" in path.read_bytes()]


def fingerprint(package: Path = PACKAGE) -> str:
    """A short hash of the kernel modules' paths (relative to ``package``) and contents."""
    digest = hashlib.sha256()
    for path in kernel_sources(package):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """The folder that holds one sub-folder per fingerprint."""
    for variable in (BASE_VARIABLE, "NUMBA_CACHE_DIR"):
        if os.environ.get(variable):
            return Path(os.environ[variable])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "fem_rod" / "numba"


def cache_dir(package: Path = PACKAGE) -> Path:
    """The folder for kernels compiled from the sources as they are now."""
    return cache_base() / fingerprint(package)


def configure() -> Path:
    """Point numba's cache at :func:`cache_dir` (the environment variable for numba and its child
    processes, and numba's config if numba is already imported). Returns the folder."""
    base = cache_base()
    folder = base / fingerprint()
    os.environ[BASE_VARIABLE] = str(base)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    return folder
