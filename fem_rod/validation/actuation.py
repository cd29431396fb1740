"""Checks of a scene's actuation before any solve (docs/actuation.md §4): tables and axes.

A table's file reads, its grids are finite and strictly increasing, s covers [0, 1], its values are
finite, and a periodic table's last row repeats its first (:func:`table_problems`); a non-periodic
table covers the run's time and an axis ``n`` needs ``dim = 3`` (:func:`actuation_problems`).
"""
from __future__ import annotations

import numpy as np

from fem_rod.io.tables import TableError, read_table

# Relative tolerance of a periodic table's repeated row, and of the grid covering [0, 1].
PERIODIC_ROW_TOL = 1e-9
COVER_TOL = 1e-12


def _grid_problems(name: str, grid: np.ndarray) -> list[str]:
    if grid.ndim != 1 or grid.size < 2:
        return [f"the {name} grid needs at least two values in one row"]
    if not np.all(np.isfinite(grid)):
        return [f"the {name} grid has NaN or infinite values"]
    if np.any(np.diff(grid) <= 0):
        return [f"the {name} grid must increase strictly (it is not monotone)"]
    return []


def table_problems(table) -> list[str]:
    """What is wrong with a table on its own (file, grids, values, periodicity); [] if nothing."""
    where = f"file {table.file}"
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


def actuation_problems(scene) -> list[str]:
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
        if table is None:
            continue
        own = table_problems(table)
        problems += [f"{where}.table: {p}" for p in own]
        if own or table.periodic:
            continue
        _, t, _ = read_table(table)
        scale = (scene.period if table.time_units == "periods" else 1.0) * table.time_factor
        start, end = t[0] * scale, t[-1] * scale
        if start > COVER_TOL or end < scene.duration * (1.0 - COVER_TOL):
            # an SI file's table is told in seconds (docs/actuation.md §9)
            unit, per = ("s", scene.scales.length / scene.scales.speed) if scene.scales.units == "SI" else ("L/c", 1.0)
            problems.append(f"{where}.table: its t grid covers [{start * per:g}, {end * per:g}] (time units {unit}), "
                            f"the run needs [0, {scene.duration * per:g}]; extend it or declare it periodic")
    return problems
