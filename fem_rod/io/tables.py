"""Actuation tables a(s, t) read from files (docs/actuation.md §4): CSV, NPZ and netCDF-3.

A table is a grid ``s_j`` (material points), ``t_i`` (times) and values ``a_ij = a(s_j, t_i)``:

* CSV: the first row is a label cell and the ``s_j``; every other row is ``t_i`` and its values;
* NPZ: arrays ``s``, ``t`` and the value array (``variable``, default ``a``) of shape (len(t), len(s));
* netCDF-3 (classic, as scipy and xarray's scipy engine write it): variables ``s``, ``t`` and the
  value variable with dimensions (t, s).

:func:`read_table` reads one (cached per file and modification time); what the grids and values
must satisfy is checked by :mod:`fem_rod.validation.actuation`.
"""
from __future__ import annotations

import csv
import functools
import os
from pathlib import Path

import numpy as np


class TableError(ValueError):
    """A table that cannot be read or used; the message names the file and the fault."""


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    with path.open(newline="", encoding="utf-8") as handle:
        rows = [row for row in csv.reader(handle) if row and any(cell.strip() for cell in row)]
    if len(rows) < 3:
        raise TableError("a CSV table needs a header row (label, s values) and at least two rows of t and values")

    def number(text: str, where: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise TableError(f"{where}: {text!r} is not a number") from None

    s = np.array([number(c, f"row 1, column {j + 2}") for j, c in enumerate(rows[0][1:])])
    values = []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != s.size + 1:
            raise TableError(f"row {i} has {len(row)} cells, the header has {s.size + 1}")
        values.append([number(c, f"row {i}, column {j + 1}") for j, c in enumerate(row)])
    data = np.array(values)
    return s, data[:, 0].copy(), data[:, 1:].copy()


def _read_npz(path: Path, variable: str):
    with np.load(path, allow_pickle=False) as data:
        missing = [name for name in ("s", "t", variable) if name not in data.files]
        if missing:
            raise TableError(f"the NPZ file lacks the array(s) {', '.join(missing)} (it has {', '.join(data.files)})")
        return (np.asarray(data["s"], dtype=float), np.asarray(data["t"], dtype=float),
                np.asarray(data[variable], dtype=float))


def _read_netcdf(path: Path, variable: str):
    from scipy.io import netcdf_file

    try:
        handle = netcdf_file(path, "r", mmap=False)
    except (TypeError, ValueError, OSError) as exc:
        raise TableError(f"not a netCDF-3 file ({exc}); netCDF-4/HDF5 files are not read, write netCDF-3 "
                         f"(xarray: to_netcdf(..., format='NETCDF3_64BIT'))") from None
    with handle:
        missing = [name for name in ("s", "t", variable) if name not in handle.variables]
        if missing:
            raise TableError(f"the netCDF file lacks the variable(s) {', '.join(missing)}")
        values = handle.variables[variable]
        if tuple(values.dimensions) == (handle.variables["s"].dimensions[0], handle.variables["t"].dimensions[0]):
            data = np.array(values[:], dtype=float).T
        else:
            data = np.array(values[:], dtype=float)
        return np.array(handle.variables["s"][:], dtype=float), np.array(handle.variables["t"][:], dtype=float), data


@functools.lru_cache(maxsize=32)
def _read(path: str, variable: str, _modified: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arrays of a table file (cached by path, variable and the file's modification time ``_modified``)."""
    file = Path(path)
    suffix = file.suffix.lower()
    if suffix == ".csv":
        s, t, a = _read_csv(file)
    elif suffix == ".npz":
        s, t, a = _read_npz(file, variable)
    elif suffix in (".nc", ".cdf", ".netcdf"):
        s, t, a = _read_netcdf(file, variable)
    else:
        raise TableError(f"unknown table format {suffix!r}: use .csv, .npz or .nc (netCDF-3)")
    for array in (s, t, a):
        array.setflags(write=False)
    return s, t, a


def read_table(table) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, t, a) of a table's file (``table.file``, ``table.variable``), a of shape (len(t), len(s));
    :class:`TableError` if it cannot be read."""
    path = Path(table.file)
    if not path.is_file():
        raise TableError("no such file (a relative path is taken from the scene file's folder)")
    return _read(str(path.resolve()), table.variable, os.stat(path).st_mtime_ns)
