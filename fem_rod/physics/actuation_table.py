"""Actuation tables a(s, t) from data: reading, validation, spline interpolation (docs/actuation.md §4).

A table is a grid ``s_j`` (material points), ``t_i`` (times) and values ``a_ij = a(s_j, t_i)``:

* CSV: the first row is a label cell and the ``s_j``; every other row is ``t_i`` and its values;
* NPZ: arrays ``s``, ``t`` and the value array (``variable``, default ``a``) of shape (len(t), len(s));
* netCDF-3 (classic, as scipy and xarray's scipy engine write it): variables ``s``, ``t`` and the
  value variable with dimensions (t, s).

It is interpolated by cubic splines, first in t (scipy ``CubicSpline`` along the time axis:
periodic end conditions for a periodic table, not-a-knot otherwise; C² in t, so BDF2 keeps its
order), then in s (not-a-knot cubic through the values at that time). The derivative in t
(the damped preferred curvature needs ∂a/∂t) is the derivative of the same splines.

Validation (before any solve, :func:`table_problems`): the file reads, the grids are finite
and strictly increasing, s covers [0, 1], the values are finite; a periodic table's last row
repeats its first. :func:`scene_actuation_problems` adds what needs the whole scene: a
non-periodic table covers the run's time, an axis ``n`` needs ``dim = 3``.
"""
from __future__ import annotations

import csv
import functools
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fem_rod.scene.model import ActuationTable, Scene

# Relative tolerance of a periodic table's repeated row, and of the grid covering [0, 1].
PERIODIC_ROW_TOL = 1e-9
COVER_TOL = 1e-12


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
def _read(path: str, variable: str, modified: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def read_table(table: "ActuationTable") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, t, a) of a table's file, a of shape (len(t), len(s)); :class:`TableError` if it cannot be read."""
    path = Path(table.file)
    if not path.is_file():
        raise TableError("no such file (a relative path is taken from the scene file's folder)")
    return _read(str(path.resolve()), table.variable, os.stat(path).st_mtime_ns)


def _grid_problems(name: str, grid: np.ndarray) -> list[str]:
    if grid.ndim != 1 or grid.size < 2:
        return [f"the {name} grid needs at least two values in one row"]
    if not np.all(np.isfinite(grid)):
        return [f"the {name} grid has NaN or infinite values"]
    if np.any(np.diff(grid) <= 0):
        return [f"the {name} grid must increase strictly (it is not monotone)"]
    return []


def table_problems(table: "ActuationTable") -> list[str]:
    """What is wrong with a table on its own (file, grids, values, periodicity); [] if nothing."""
    where = f"actuation table {table.file}"
    try:
        s, t, a = read_table(table)
    except (TableError, OSError, ValueError) as exc:
        return [f"{where}: {exc}"]
    problems = [f"{where}: {p}" for p in _grid_problems("s", s) + _grid_problems("t", t)]
    if problems:
        return problems
    if a.shape != (t.size, s.size):
        return [f"{where}: the values have shape {a.shape}, the grids need (len(t), len(s)) = ({t.size}, {s.size})"]
    if not np.all(np.isfinite(a)):
        rows, cols = np.nonzero(~np.isfinite(a))
        problems.append(f"{where}: the values have NaN or infinite entries (first at t = {t[rows[0]]:g}, "
                        f"s = {s[cols[0]]:g})")
    if s[0] > COVER_TOL or s[-1] < 1.0 - COVER_TOL:
        problems.append(f"{where}: the s grid [{s[0]:g}, {s[-1]:g}] must cover the body, s in [0, 1]")
    if table.periodic and not problems:
        scale = max(float(np.max(np.abs(a))), 1e-300)
        if np.max(np.abs(a[-1] - a[0])) > PERIODIC_ROW_TOL * scale:
            problems.append(f"{where}: a periodic table's last row (t = {t[-1]:g}) must repeat its first "
                            f"(t = {t[0]:g}): one whole period")
    if t.size < 4 and not problems:
        problems.append(f"{where}: the t grid needs at least four times for a cubic spline")
    return problems


def scene_actuation_problems(scene: "Scene") -> list[str]:
    """Checks of the actuation components that need the scene: axes against dim, tables against the run."""
    act = scene.actuation
    if act is None:
        return []
    problems = []
    if act.controller is not None and act.controller.axis == "n" and scene.dim == 2:
        problems.append("actuation.controller.axis = 'n' (out of the plane) needs dim = 3")
    for k, component in enumerate(act.components or ()):
        where = f"actuation.components[{k}]"
        if component.axis == "n" and scene.dim == 2:
            problems.append(f"{where}.axis = 'n' (out of the plane) needs dim = 3")
        table = component.table
        if table is None or table.periodic:
            continue
        _, t, _ = read_table(table)
        scale = scene.period if table.time_units == "periods" else 1.0
        start, end = t[0] * scale, t[-1] * scale
        if start > COVER_TOL or end < scene.duration * (1.0 - COVER_TOL):
            problems.append(f"{where}.table: its t grid covers [{start:g}, {end:g}] (time units L/c), the run needs "
                            f"[0, {scene.duration:g}]; extend it or declare it periodic")
    return problems


class TableInterpolant:
    """The splines of one table: ``values(s, t)`` and ``rate(s, t)`` (∂a/∂t), in scene time."""

    def __init__(self, table: "ActuationTable", period: float):
        from scipy.interpolate import CubicSpline

        s, t, a = read_table(table)
        self.s_grid = s
        self.time_scale = period if table.time_units == "periods" else 1.0
        a = np.array(a)
        if table.periodic:
            a[-1] = a[0]
        self.in_time = CubicSpline(t, a, axis=0, bc_type="periodic" if table.periodic else "not-a-knot",
                                   extrapolate="periodic" if table.periodic else True)
        self.rate_in_time = self.in_time.derivative()
        self._along_matrices: dict[bytes, np.ndarray] = {}
        self._recent: list[tuple[float, np.ndarray]] = []

    def _along(self, row: np.ndarray, s: np.ndarray) -> np.ndarray:
        """The not-a-knot spline in s through ``row``, at ``s``: linear in the row, so one matrix per
        set of points (cached: a solver asks at the same points every step)."""
        key = s.tobytes()
        matrix = self._along_matrices.get(key)
        if matrix is None:
            from scipy.interpolate import CubicSpline

            matrix = CubicSpline(self.s_grid, np.eye(self.s_grid.size))(s)
            if len(self._along_matrices) < 16:
                self._along_matrices[key] = matrix
        return matrix @ row

    def _row_at(self, t: float) -> np.ndarray:
        """The spline in t at ``t`` over the s grid (the last two times kept: a step asks at its time
        for the nodes and the midpoints, the sample at the accepted level's)."""
        for when, row in self._recent:
            if when == t:
                return row
        row = self.in_time(t / self.time_scale)
        self._recent = [(t, row)] + self._recent[:1]
        return row

    def values(self, s: np.ndarray, t: float) -> np.ndarray:
        return self._along(self._row_at(t), s)

    def rate(self, s: np.ndarray, t: float) -> np.ndarray:
        return self._along(self.rate_in_time(t / self.time_scale), s) / self.time_scale


@functools.lru_cache(maxsize=32)
def _interpolant(path: str, variable: str, periodic: bool, time_units: str, period: float,
                 modified: int) -> TableInterpolant:
    from fem_rod.scene.model import ActuationTable

    table = ActuationTable.model_construct(file=path, periodic=periodic, units="scene", time_units=time_units,
                                           variable=variable)
    return TableInterpolant(table, period)


_BY_TABLE: dict[tuple[int, float], tuple["ActuationTable", TableInterpolant]] = {}


def interpolant(table: "ActuationTable", period: float) -> TableInterpolant:
    """The (cached) splines of a table for a scene of forcing period ``period`` (the file is read once
    per table object; a new scene reads it again if it changed)."""
    known = _BY_TABLE.get((id(table), period))
    if known is not None and known[0] is table:
        return known[1]
    path = Path(table.file).resolve()
    spline = _interpolant(str(path), table.variable, table.periodic, table.time_units, float(period),
                          os.stat(path).st_mtime_ns)
    if len(_BY_TABLE) > 64:
        _BY_TABLE.clear()
    _BY_TABLE[(id(table), period)] = (table, spline)
    return spline
