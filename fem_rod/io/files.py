"""Every file the package reads or writes goes through here: one guarded read, one atomic write.

Reading (scenes, sweep specs, result files, sweep files, checkpoints): :func:`check_readable`
refuses, with the path and the reason, what is missing, a directory, a device or
a pipe (``/dev/zero``, ``/dev/stdin``), unreadable (permissions) or larger than
any input of its kind; :func:`read_text` then decodes strict UTF-8 and refuses
binary data (NUL bytes), a UTF-8 byte-order mark (TOML files are BOM-less UTF-8;
the message says how to save it) and undecodable bytes (naming line and column);
:func:`read_json` parses strict JSON and validates its structure (the place that is wrong named);
:func:`decode_file` runs any decoder (numpy, xarray) and turns whatever it
raises on a damaged file into an :class:`InputFileError`. The CLI exits with
code 2 on these errors.

Writing: :func:`atomic_write` writes to a temporary file beside the *real*
target (symlinks resolved, so the link keeps pointing at the file it names),
flushes it and renames it over the target; a killed writer never leaves a torn
file under the final name.
"""
from __future__ import annotations

import codecs
import os
import stat
from pathlib import Path
from contextlib import contextmanager
from typing import Callable, Iterator, TypeVar

T = TypeVar("T")

# Larger than any scene or spec a person writes; stops `fem-rod run /dev/zero`-like mistakes early.
MAX_TEXT_BYTES = 16 * 1024 * 1024


class InputFileError(ValueError):
    """A file that cannot be used as input: missing, unreadable, undecodable, damaged or of another kind."""

    def __init__(self, path: str | Path, reason: str | None = None):
        if reason is None:   # one ready-made message ("<path>: <reason>")
            self.path, self.reason = None, str(path)
            super().__init__(str(path))
        else:
            self.path, self.reason = Path(path), reason
            super().__init__(f"{path}: {reason}")


def real_path(path: str | Path) -> Path:
    """``path`` with every symlink resolved (the file that a write or a lock must act on)."""
    return Path(os.path.realpath(os.fspath(path)))


def check_readable(path: str | Path, what: str, max_bytes: int | None = None) -> Path:
    """``path`` as a :class:`Path` if it is a readable regular file; else :class:`InputFileError`."""
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        parent = next((p for p in path.parents if p.exists()), None)
        if parent is not None and not parent.is_dir():
            raise InputFileError(path, f"no such {what}: {parent} is a file, not a folder") from None
        raise InputFileError(path, f"no such {what} (file not found)") from None
    except PermissionError:
        raise InputFileError(path, f"cannot read the {what}: permission denied") from None
    except OSError as exc:
        raise InputFileError(path, f"cannot read the {what}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(path, f"is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(path, f"is not a regular file (a device, pipe or socket), so it cannot be a {what}")
    if max_bytes is not None and info.st_size > max_bytes:
        raise InputFileError(path, f"is {info.st_size} bytes, too large for a {what} (at most {max_bytes})")
    if not os.access(path, os.R_OK):
        raise InputFileError(path, f"cannot read the {what}: permission denied")
    return path


def read_text(path: str | Path, what: str = "file") -> str:
    """The text of a small UTF-8 file (a scene, a sweep spec), checked as the module docstring says."""
    path = check_readable(path, what, MAX_TEXT_BYTES)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, f"cannot read the {what}: {exc.strerror or exc}") from None
    if data.startswith(codecs.BOM_UTF8):
        raise InputFileError(path, f"the {what} starts with a UTF-8 byte-order mark (BOM), which TOML does not "
                                   "allow; save it as UTF-8 without BOM")
    nul = data.find(b"\x00")
    if nul >= 0:
        raise InputFileError(path, f"holds binary data (a NUL byte at byte {nul}), not a TOML {what}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputFileError(path, f"is not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line}, column "
                                   f"{column} (save the {what} as UTF-8)") from None


def read_json(path: str | Path, what: str, shape=None):
    """The JSON value of a small file, read by :func:`read_text`, its structure checked against ``shape``
    (a type or a pydantic model, validated by ``pydantic.TypeAdapter``; None: any JSON).

    Strict JSON (no NaN or Infinity); a syntax error names line and column, a structure error the
    first wrong place (``evaluations.0.index``) and what was expected there."""
    import json

    text = read_text(path, what)

    def refuse(constant):
        raise ValueError(f"{constant} is not JSON (strict JSON has no NaN or infinity)")

    try:
        data = json.loads(text, parse_constant=refuse)
    except json.JSONDecodeError as exc:
        raise InputFileError(path, f"not a {what}: invalid JSON at line {exc.lineno}, column {exc.colno} "
                                   f"({exc.msg})") from None
    except (ValueError, RecursionError) as exc:
        raise InputFileError(path, f"not a {what}: {exc}") from None
    if shape is None:
        return data
    return check_structure(path, what, data, shape)


def check_structure(path: str | Path, what: str, data, shape):
    """``data`` (parsed from ``path``) validated against ``shape`` (module :func:`read_json`)."""
    from pydantic import TypeAdapter, ValidationError

    try:
        return TypeAdapter(shape).validate_python(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "the top level"
        raise InputFileError(path, f"not a {what}: at {where}: {first['msg']} "
                                   f"({exc.error_count()} problem{'s' if exc.error_count() > 1 else ''})") from None


def decode_file(path: str | Path, what: str, decode: Callable[[Path], T]) -> T:
    """``decode(path)`` for a readable file; any error of the decoder becomes an :class:`InputFileError`.

    A decoder meeting a truncated or foreign file may raise nearly anything (``IndexError``,
    ``TypeError``, ``zipfile.BadZipFile``, ...); all of them mean "this is not a good <what>".
    """
    path = check_readable(path, what)
    try:
        return decode(path)
    except InputFileError:
        raise
    except MemoryError:
        raise InputFileError(path, f"damaged {what}: it asks for more memory than there is") from None
    except Exception as exc:  # noqa: BLE001 -- see the docstring
        detail = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise InputFileError(path, f"corrupted or truncated {what}, or not a {what} at all "
                                   f"({type(exc).__name__}: {detail})") from None


class FileBusyError(InputFileError):
    """Another process holds the lock of a file this one would write (nothing was run)."""


@contextmanager
def exclusive(path: str | Path, writer: str) -> Iterator[None]:
    """Hold a lock beside ``path`` (``.NAME.lock``, on the real file, freed even by kill -9) so that two
    processes never write one file; :class:`FileBusyError` ("another ``writer`` is writing this file")
    when one does. Temporary files of writers that were killed mid-save are removed."""
    import fcntl

    given = Path(path)
    target = real_path(given)   # two names of one file (a symlink) share one lock
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target.with_name(f".{target.name}.lock"), "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            shown = given if given == target else f"{given} (= {target})"
            raise FileBusyError(f"{shown}: another {writer} is writing this file") from None
        for stale in target.parent.glob(f".{target.name}.tmp-*"):
            stale.unlink(missing_ok=True)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(temporary_path)``, flush it to disk, then rename it over the real ``path``.

    Symlinks are resolved first: the rename replaces the file the link points to, and the
    link stays a link. Returns ``path`` as given.
    """
    given = Path(path)
    target = real_path(given)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, target)
        _fsync_directory(target.parent)
    finally:
        if tmp.exists():
            tmp.unlink()
    return given


def write_npz(path: str | Path, arrays: dict) -> None:
    """``numpy.savez`` to ``path``, but with every file closed on an error (a full disk mid-write would
    otherwise leave numpy's ZipFile to fail again, noisily, when it is garbage-collected)."""
    import zipfile

    import numpy as np

    with open(path, "wb") as handle, zipfile.ZipFile(handle, mode="w", compression=zipfile.ZIP_STORED,
                                                     allowZip64=True) as archive:
        for name, value in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def _fsync_directory(directory: Path) -> None:
    """Make a rename durable (a directory that cannot be opened for syncing is left as it is)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
