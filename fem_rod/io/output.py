"""Where results go: output paths checked before any work, one run per folder, a fallback when writing fails.

* :func:`check_output_dir` / :func:`check_output_file` run **before** the solve and
  refuse (:class:`OutputPathError`, exit code 2) a folder that is a regular file,
  lies under a file, is a system path (``/dev``, ``/proc``, ``/sys``, so also
  ``/dev/null``), or cannot be written or created (tried with a probe file, so
  a read-only mount is caught even for root). Nothing is created by the check.
* :func:`claim_run_folder`: one output folder holds one run. A folder with the
  files of another run (``result.npz``, ``periods.csv``, ``checkpoint.npz``,
  ``vtk/``, figures) is refused, naming that run's scene and what differs,
  unless ``overwrite``, which deletes those files (and only those). The same
  scene and solver again is the same run: its checkpoint resumes it.
* :func:`rescue_path`: when writing the results fails at the end (disk full,
  permissions changed mid-run), a fallback file in the temporary directory, the
  home directory or the working directory, whichever can be written.
"""
from __future__ import annotations

import fcntl
import json
import os
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator, Optional

from fem_rod.io.files import InputFileError, real_path

SYSTEM_ROOTS = (Path("/dev"), Path("/proc"), Path("/sys"))
# What a run writes into its folder (fem-rod run, fem-rod animate); nothing else is ever deleted.
RUN_FILES = ("result.npz", "periods.csv", "checkpoint.npz", "gait.png", "body.gif", "body.mp4")
VTK_FOLDER = "vtk"
LOCK_NAME = ".fem-rod.lock"
NAME_MAX = 255   # bytes in one path component (Linux file systems)


class OutputPathError(InputFileError):
    """An output path that cannot take the results (checked before anything runs)."""


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """``path`` if it is, or can be made, a writable folder for results; :class:`OutputPathError` otherwise."""
    path = Path(path)
    _refuse_system_path(path, option)
    long = [part for part in path.parts if len(os.fsencode(part)) > NAME_MAX]
    if long:
        raise OutputPathError(path, f"{option} has a name longer than {NAME_MAX} bytes ({long[0][:40]}...)")
    if path.exists():
        if not path.is_dir():
            kind = "a regular file" if path.is_file() else "not a folder (a device, pipe or socket)"
            raise OutputPathError(path, f"{option} must be a folder, and this is {kind}; give a folder path")
        _probe(path, option, path)
        return path
    ancestor = _existing_ancestor(path)
    if not ancestor.is_dir():
        raise OutputPathError(path, f"{option} cannot be created: {ancestor} is a file, not a folder")
    _probe(ancestor, option, path)
    return path


def check_output_file(path: str | Path, option: str = "--out", suffixes: Iterable[str] = ()) -> Path:
    """``path`` if a file can be written there (its folder exists or can be made), with one of ``suffixes``."""
    path = Path(path)
    suffixes = tuple(suffixes)
    if suffixes and path.suffix not in suffixes:
        raise OutputPathError(path, f"{option} must end in {' or '.join(suffixes)} (got {path.suffix or 'no suffix'!r})")
    _refuse_system_path(path, option)
    if path.is_dir():
        raise OutputPathError(path, f"{option} names a folder; give a file name (e.g. {path / ('out' + (suffixes[0] if suffixes else ''))})")
    if path.exists() and not path.is_file():
        raise OutputPathError(path, f"{option} is not a regular file (a device, pipe or socket)")
    check_output_dir(path.parent if str(path.parent) else Path("."), f"the folder of {option}")
    return path


def claim_run_folder(folder: Path, scene_text: str, solver: str, overwrite: bool = False) -> list[str]:
    """Make ``folder`` the folder of this run (scene TOML ``scene_text``, ``solver``); the messages to print.

    Raises :class:`OutputPathError` when it holds another run's files and ``overwrite`` is false.
    """
    ours = run_files(folder)
    if not ours:
        return []
    names = ", ".join(p.name + ("/" if p.is_dir() else "") for p in ours)
    if overwrite:
        clear_run_files(ours)
        return [f"--overwrite: deleted the previous run's files in {folder}: {names}"]
    found = _identities(folder)
    wanted = {"scene": scene_text, "solver": solver}
    if found and all(identity == wanted for identity in found.values()):
        return []   # the same run: its checkpoint resumes it, its results are replaced
    from fem_rod.scene.text import scene_difference

    reasons = []
    for file_name, identity in found.items():
        if identity is None:
            reasons.append(f"{file_name} cannot be read")
            continue
        scene_name = _scene_name(identity["scene"])
        change = scene_difference(identity["scene"], scene_text)
        solver_change = "" if identity["solver"] == solver else f"solver {identity['solver']!r} -> {solver!r}"
        what = "; ".join(p for p in (change, solver_change) if p) or "another run"
        reasons.append(f"{file_name} is of scene {scene_name!r} ({what})")
    if not found:
        reasons.append("files of a run that cannot be identified (no result.npz or checkpoint.npz)")
    raise OutputPathError(folder, f"--out holds another run: {'; '.join(reasons)}. Files: {names}. Use another "
                                  "--out, or add --overwrite to delete that run's files (only those)")


@contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold ``FOLDER/.fem-rod.lock`` (on the real folder; freed even by kill -9) so that two runs never
    write one folder at once; :class:`OutputPathError` if another one holds it."""
    folder = real_path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK_NAME, "a") as lock:   # "a": never truncated, so its time stamp stays
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputPathError(folder, "another fem-rod run is writing this folder right now; wait for it, or "
                                          "give another --out") from None
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def run_files(folder: Path) -> list[Path]:
    """The files and folders of a run present in ``folder`` (see :data:`RUN_FILES`)."""
    if not folder.is_dir():
        return []
    found = [folder / name for name in RUN_FILES if (folder / name).exists()]
    vtk = folder / VTK_FOLDER
    if vtk.is_dir() and (any(vtk.glob("body*.vtp")) or (vtk / "body.pvd").exists()):
        found.append(vtk)
    return found


def clear_run_files(paths: Iterable[Path]) -> None:
    """Delete a run's files; in ``vtk/`` only the series it wrote (the folder goes if it is left empty)."""
    for path in paths:
        if path.is_dir():
            for item in list(path.glob("body*.vtp")) + [path / "body.pvd"]:
                item.unlink(missing_ok=True)
            if not any(path.iterdir()):
                path.rmdir()
        else:
            path.unlink(missing_ok=True)


def rescue_path(stem: str, suffix: str, avoid: Optional[Path] = None) -> Optional[Path]:
    """A writable fallback file name ``fem-rod-rescue-<stem>-<time>-<pid><suffix>`` (None if none can be made)."""
    name = f"fem-rod-rescue-{_safe(stem)}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}{suffix}"
    for folder in (Path(tempfile.gettempdir()), Path.home(), Path.cwd()):
        try:
            if avoid is not None and real_path(folder) == real_path(avoid):
                continue
            _probe(folder, "fallback", folder)
        except (OutputPathError, OSError):
            continue
        return folder / name
    return None


def _identities(folder: Path) -> dict[str, Optional[dict]]:
    """{file name: {"scene": TOML, "solver": name} or None if unreadable} of the result and checkpoint."""
    import numpy as np

    found: dict[str, Optional[dict]] = {}
    for name in ("checkpoint.npz", "result.npz"):
        path = folder / name
        if not path.is_file():
            continue
        try:
            with np.load(path, allow_pickle=False) as archive:
                if name == "checkpoint.npz":
                    identity = json.loads(str(archive["identity"]))
                else:
                    meta = json.loads(str(archive["meta"]))
                    identity = {"scene": meta["scene"], "solver": meta["solver"]}
            found[name] = {"scene": str(identity["scene"]), "solver": str(identity["solver"])}
        except Exception:  # noqa: BLE001 -- any damage means: cannot tell whose run it is
            found[name] = None
    return found


def _scene_name(scene_text: str) -> str:
    import tomllib

    try:
        return str(tomllib.loads(scene_text).get("name", "?"))
    except tomllib.TOMLDecodeError:
        return "?"


def _refuse_system_path(path: Path, option: str) -> None:
    resolved = real_path(path)
    for root in SYSTEM_ROOTS:
        if resolved == root or root in resolved.parents:
            raise OutputPathError(path, f"{option} is a system path under {root} (such as /dev/null or /proc), "
                                        "where results cannot be kept; give a path of your own")


def _existing_ancestor(path: Path) -> Path:
    for parent in Path(os.path.abspath(path)).parents:
        if parent.exists():
            return parent
    return Path("/")


def _probe(folder: Path, option: str, shown: Path) -> None:
    """Create and delete a small file in ``folder``: the only sure test of writing (root, read-only mounts)."""
    try:
        handle, name = tempfile.mkstemp(prefix=".fem-rod-probe-", dir=folder)
    except OSError as exc:
        why = exc.strerror or str(exc)
        where = "" if Path(folder) == Path(shown) else f" (in {folder})"
        raise OutputPathError(shown, f"{option} is not writable{where}: {why}") from None
    os.close(handle)
    os.unlink(name)


def _safe(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)[:40] or "run"


__all__ = ["OutputPathError", "check_output_dir", "check_output_file", "claim_run_folder", "run_files",
           "clear_run_files", "rescue_path", "folder_lock", "RUN_FILES"]
