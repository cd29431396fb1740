"""The splines of an actuation table a(s, t) (docs/actuation.md §4).

A table (read by :mod:`fem_rod.io.tables`) is interpolated by cubic splines, first in t (scipy
``CubicSpline`` along the time axis: periodic end conditions for a periodic table, not-a-knot
otherwise; C² in t, so BDF2 keeps its order), then in s (not-a-knot cubic through the values at
that time). The derivative in t (the damped preferred curvature needs ∂a/∂t) is the derivative of
the same splines.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fem_rod.io.tables import read_table

if TYPE_CHECKING:
    from fem_rod.scene.model import ActuationTable


class TableInterpolant:
    """The splines of one table: ``values(s, t)`` and ``rate(s, t)`` (∂a/∂t), in scene time."""

    def __init__(self, table: "ActuationTable", period: float):
        from scipy.interpolate import CubicSpline

        s, t, a = read_table(table)
        self.s_grid = s
        self.time_scale = (period if table.time_units == "periods" else 1.0) * table.time_factor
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
                 _modified: int, time_factor: float = 1.0) -> TableInterpolant:
    from fem_rod.scene.model import ActuationTable

    table = ActuationTable.model_construct(file=path, periodic=periodic, units="scene", time_units=time_units,
                                           variable=variable, time_factor=time_factor)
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
                          os.stat(path).st_mtime_ns, float(table.time_factor))
    if len(_BY_TABLE) > 64:
        _BY_TABLE.clear()
    _BY_TABLE[(id(table), period)] = (table, spline)
    return spline
