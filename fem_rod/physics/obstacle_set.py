"""The obstacles of a scene as records (docs/obstacles.md §1): lattices expanded into pegs.

:func:`expand` turns the ``[environment.obstacles]`` table into an :class:`ObstacleSet`: one record
per obstacle (the layout ``R_*`` of :mod:`fem_rod.constants`: kind, point, normal, radius, μ), pegs
first, then walls, with readable names for messages and reports.
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fem_rod.constants import N_RECORD, PEG, R_FRICTION, R_KIND, R_NX, R_NZ, R_RADIUS, R_X, R_Y, R_Z, WALL
from fem_rod.scene.obstacles import Lattice, Obstacles


def lattice_centres(lattice: Lattice) -> np.ndarray:
    """Peg centres (n, 2) of a lattice inside its region, in lattice order (row j, then i)."""
    (x0, y0), (x1, y1) = lattice.region
    ox, oy = lattice.offset
    a = lattice.spacing
    if lattice.kind == "square":
        e1, e2 = np.array([a, 0.0]), np.array([0.0, a])
    else:
        e1, e2 = np.array([a, 0.0]), np.array([0.5 * a, 0.5 * math.sqrt(3) * a])
    ox += lattice.cell_offset[0] * e1[0] + lattice.cell_offset[1] * e2[0]
    oy += lattice.cell_offset[0] * e1[1] + lattice.cell_offset[1] * e2[1]
    j_range = np.arange(math.floor((y0 - oy) / e2[1]) - 1, math.ceil((y1 - oy) / e2[1]) + 2)
    centres = []
    for j in j_range:
        row_x = ox + j * e2[0]
        i_range = np.arange(math.floor((x0 - row_x) / a) - 1, math.ceil((x1 - row_x) / a) + 2)
        x = row_x + i_range * a
        y = np.full_like(x, oy + j * e2[1])
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        centres.append(np.column_stack([x[inside], y[inside]]))
    return np.concatenate(centres) if centres else np.zeros((0, 2))


class ObstacleNames(Sequence):
    """The obstacles' names, a lattice's formatted only when asked for (10⁴ pegs expand in a few ms)."""

    def __init__(self):
        self._starts: list[int] = []
        self._blocks: list[tuple] = []    # (name,) or (lattice index, centres)
        self._count = 0

    def append(self, name: str) -> None:
        self._starts.append(self._count)
        self._blocks.append((name,))
        self._count += 1

    def add_lattice(self, index: int, centres: np.ndarray) -> None:
        self._starts.append(self._count)
        self._blocks.append((index, centres))
        self._count += len(centres)

    def __len__(self) -> int:
        return self._count

    def __getitem__(self, item):
        if isinstance(item, slice):
            return [self[i] for i in range(*item.indices(self._count))]
        i = int(item) + (self._count if int(item) < 0 else 0)
        if not 0 <= i < self._count:
            raise IndexError(item)
        block = bisect.bisect_right(self._starts, i) - 1
        entry = self._blocks[block]
        if len(entry) == 1:
            return entry[0]
        x, y = entry[1][i - self._starts[block]]
        return f"lattices[{entry[0]}] peg at [{x:.6g}, {y:.6g}]"


@dataclass
class ObstacleSet:
    """Every obstacle of a scene as records (``records[j]``: kind, point, normal, radius, μ) and names.

    Pegs come first (``records[:n_pegs]``, their centres in ``centres``), then walls.
    """

    records: np.ndarray          # (n, N_RECORD)
    names: ObstacleNames
    n_pegs: int

    @property
    def centres(self) -> np.ndarray:
        return self.records[:self.n_pegs, R_X:R_Y + 1]

    @property
    def walls(self) -> np.ndarray:
        return self.records[self.n_pegs:]

    @property
    def max_peg_radius(self) -> float:
        return float(self.records[:self.n_pegs, R_RADIUS].max()) if self.n_pegs else 0.0

    def name(self, index: int) -> str:
        return self.names[index]


def expand(obstacles: Obstacles) -> ObstacleSet:
    """The :class:`ObstacleSet` of a scene's obstacles: lattices expanded into pegs."""
    default = obstacles.friction
    rows, names = [], ObstacleNames()

    def peg_rows(centres, radius, friction):
        block = np.zeros((len(centres), N_RECORD))
        block[:, R_KIND] = PEG
        block[:, R_X:R_Y + 1] = centres
        block[:, R_NZ] = 1.0
        block[:, R_RADIUS] = radius
        block[:, R_FRICTION] = default if friction is None else friction
        return block

    for index, peg in enumerate(obstacles.pegs):
        rows.append(peg_rows(np.asarray([peg.center]), peg.radius, peg.friction))
        names.append(f"pegs[{index}] at [{peg.center[0]:g}, {peg.center[1]:g}]")
    for index, lattice in enumerate(obstacles.lattices):
        centres = lattice_centres(lattice)
        rows.append(peg_rows(centres, lattice.radius, lattice.friction))
        names.add_lattice(index, centres)
    n_pegs = sum(len(block) for block in rows)
    for index, wall in enumerate(obstacles.walls):
        block = np.zeros((1, N_RECORD))
        block[0, R_KIND] = WALL
        block[0, R_X:R_Z + 1] = wall.point3()
        block[0, R_NX:R_NZ + 1] = wall.unit_normal()
        block[0, R_FRICTION] = default if wall.friction is None else wall.friction
        rows.append(block)
        names.append(f"walls[{index}] through [{', '.join(f'{v:g}' for v in wall.point)}]")
    records = np.concatenate(rows) if rows else np.zeros((0, N_RECORD))
    return ObstacleSet(records, names, n_pegs)
