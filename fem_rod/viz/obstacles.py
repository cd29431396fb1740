"""The obstacles as surfaces: for ``--vtk`` (``obstacles.vtp``) and for ``fem-rod animate`` (docs/obstacles.md §8).

Pegs are cylinders of the given ``height`` standing on z = 0 (``resolution`` facets round), only
those whose disc meets ``bounds`` (the body's path and a margin: a lattice of 10⁴ pegs is not
all drawn); walls are rectangles over ``bounds`` along their face. One PolyData with the cell
data ``obstacle`` (index into the scene's obstacle list) and ``kind`` (0 peg, 1 wall).
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from fem_rod.constants import PEG, R_KIND, R_NX, R_NZ, R_RADIUS, R_X, R_Y, R_Z
from fem_rod.physics.obstacles import obstacle_index


def obstacle_mesh(scene, bounds: np.ndarray, height: float, resolution: int = 24):
    """One pyvista PolyData of the obstacles meeting ``bounds`` ((x0, y0), (x1, y1)), or None without any."""
    import pyvista as pv

    obstacles = scene.obstacles
    if obstacles is None:
        return None
    records = obstacle_index(obstacles).records   # the run's own (built once)
    (x0, y0), (x1, y1) = np.asarray(bounds, dtype=float)
    x, y, radius = records[:, R_X], records[:, R_Y], records[:, R_RADIUS]
    outside = (records[:, R_KIND] == PEG) & ((x + radius < x0) | (x - radius > x1) | (y + radius < y0)
                                            | (y - radius > y1))
    parts = []
    for j in np.flatnonzero(~outside):   # the pegs meeting the bounds and every wall: few, not 10⁶
        record = records[j]
        if record[R_KIND] == PEG:
            x, y, radius = record[R_X], record[R_Y], record[R_RADIUS]
            mesh = pv.Cylinder(center=(x, y, 0.5 * height), direction=(0, 0, 1), radius=radius, height=height,
                               resolution=resolution, capping=True).triangulate()
        else:
            mesh = _wall_quad(record[R_X:R_Z + 1], record[R_NX:R_NZ + 1], (x0, y0, x1, y1), height)
        mesh.cell_data["obstacle"] = np.full(mesh.n_cells, j, dtype=np.int64)
        mesh.cell_data["kind"] = np.full(mesh.n_cells, int(record[R_KIND]), dtype=np.int64)
        parts.append(mesh)
    if not parts:
        return None
    return pv.merge(parts) if len(parts) > 1 else parts[0]


def _wall_quad(point: np.ndarray, normal: np.ndarray, box, height: float):
    """The wall's face over the box (x0, y0, x1, y1): a rectangle through the point nearest the box's centre."""
    import pyvista as pv

    x0, y0, x1, y1 = box
    span = float(np.hypot(x1 - x0, y1 - y0))
    middle = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * height])
    centre = middle - np.dot(middle - point, normal) * normal
    first = np.cross([0.0, 0.0, 1.0], normal)
    if np.linalg.norm(first) < 1e-9:          # a floor or ceiling
        first, second, half = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), (span, span)
    else:
        first /= np.linalg.norm(first)
        second = np.cross(normal, first)
        half = (span, 0.5 * height / max(abs(second[2]), 1e-9))
    corners = [centre + a * half[0] * first + b * half[1] * second for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return pv.PolyData(np.array(corners), faces=np.array([4, 0, 1, 2, 3])).triangulate()


def trajectory_bounds(trajectory, margin: float = 0.25) -> np.ndarray:
    """((x0, y0), (x1, y1)) of every recorded node position, widened by ``margin`` (L)."""
    xy = trajectory["r"][..., :2].reshape(-1, 2)
    return np.array([xy.min(axis=0) - margin, xy.max(axis=0) + margin])


def write_obstacles(directory: str | Path, scene, trajectory, height: Optional[float] = None) -> Optional[Path]:
    """``obstacles.vtp`` in ``directory`` (pegs as cylinders of ``height``, default 0.1 L), or None without obstacles."""
    height = 0.1 if height is None else height
    mesh = obstacle_mesh(scene, trajectory_bounds(trajectory), height)
    if mesh is None:
        return None
    path = Path(directory) / "obstacles.vtp"
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.save(path)
    return path
