"""Rigid obstacles of a scene: pegs, peg lattices and walls, and their contact law (docs/obstacles.md).

The ``[environment.obstacles]`` table (dimensionless units of MODEL.md §1: lengths in L,
stiffness in m c²/L², damping in m c/L, speeds in c)::

    [environment.obstacles]
    stiffness = 1e5          # k: penalty force per length per unit penetration
    damping = 0.0            # c_o: contact dashpot per length
    smoothing = 1e-4         # δ: the penalty's smoothing length
    friction = 0.3           # μ at the contact, unless an obstacle gives its own
    contact_eps_v = 1e-3     # ε_o: regularisation speed of the contact friction
    pegs = [{center = [0.5, 0.1], radius = 0.05}]
    lattices = [{kind = "hex", spacing = 0.25, radius = 0.04, region = [[-2, -1], [3, 1]]}]
    walls = [{point = [0, -0.3], normal = [0, 1]}]

:func:`expand` turns the lattices into pegs (:class:`ObstacleSet`: one record per
obstacle, with readable names). The model validators refuse overlapping obstacles
(:func:`overlap_problems`); :func:`penetration_problems` refuses an initial state that
penetrates an obstacle, naming the obstacle and the node. Both run before any solve.
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

# Record layout of one obstacle (a row of ObstacleSet.records): the numba kernels read it.
R_KIND, R_X, R_Y, R_Z, R_NX, R_NY, R_NZ, R_RADIUS, R_FRICTION = range(9)
N_RECORD = 9
PEG, WALL = 0.0, 1.0
MAX_PEGS = 1_000_000   # a lattice that would generate more is refused (memory, and surely a typo)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_assignment=True)


def _finite_vector(value, name: str, sizes=(2,)) -> None:
    if len(value) not in sizes or not all(math.isfinite(v) for v in value):
        allowed = " or ".join(str(n) for n in sizes)
        raise ValueError(f"{name} must have {allowed} finite components")


class Peg(_Strict):
    """A vertical cylinder (a disc in a planar scene) of centre [x, y] and radius R."""

    center: list[float] = Field(description="centre [x, y], in L", json_schema_extra={"unit": "m"})
    radius: float = Field(gt=0, le=1e3, description="peg radius, in L", json_schema_extra={"unit": "m"})
    friction: Optional[float] = Field(None, ge=0, le=100.0, description="Coulomb coefficient μ at this peg "
                                                                        "(default: obstacles.friction)")

    @model_validator(mode="after")
    def _check(self) -> "Peg":
        _finite_vector(self.center, "center")
        return self


class Lattice(_Strict):
    """Pegs on a square or hexagonal lattice filling the rectangle ``region``."""

    kind: Literal["square", "hex"] = Field("square", description="square: o + a(i, j); hex: o + a(i + j/2, j√3/2) "
                                                               "(e1, e2 the two lattice vectors)")
    spacing: float = Field(gt=0, le=1e3, description="distance a between neighbouring centres, in L",
                           json_schema_extra={"unit": "m"})
    radius: float = Field(gt=0, le=1e3, description="peg radius, in L", json_schema_extra={"unit": "m"})
    offset: list[float] = Field(default_factory=lambda: [0.0, 0.0], description="a lattice point o [x, y], in L",
                                json_schema_extra={"unit": "m"})
    cell_offset: list[float] = Field(default_factory=lambda: [0.0, 0.0],
                                     description="[u, v]: shifts the lattice by u e1 + v e2 (in lattice vectors, "
                                                 "so the shift scales with the spacing; [0, 0.5] puts the x axis "
                                                 "midway between two rows)")
    region: list[list[float]] = Field(description="[[x0, y0], [x1, y1]]: the rectangle the centres fill, in L "
                                                    "(y0 = y1: one row)", json_schema_extra={"unit": "m"})
    friction: Optional[float] = Field(None, ge=0, le=100.0, description="Coulomb coefficient μ at these pegs "
                                                                        "(default: obstacles.friction)")

    @model_validator(mode="after")
    def _check(self) -> "Lattice":
        _finite_vector(self.offset, "offset")
        _finite_vector(self.cell_offset, "cell_offset")
        if len(self.region) != 2:
            raise ValueError("region must be [[x0, y0], [x1, y1]]")
        for corner in self.region:
            _finite_vector(corner, "region corner")
        (x0, y0), (x1, y1) = self.region
        if not (x1 >= x0 and y1 >= y0):
            raise ValueError(f"region [[{x0}, {y0}], [{x1}, {y1}]] must have x1 >= x0 and y1 >= y0 "
                             "(equal for a single row or column)")
        if self.spacing <= 2.0 * self.radius:
            raise ValueError(f"spacing = {self.spacing} must be > 2 radius = {2 * self.radius}: "
                             "neighbouring pegs would overlap")
        rows = (y1 - y0) / (self.spacing * (math.sqrt(3) / 2 if self.kind == "hex" else 1.0)) + 2
        count = ((x1 - x0) / self.spacing + 2) * rows
        if count > MAX_PEGS:
            raise ValueError(f"the lattice would hold about {count:.3g} pegs (at most {MAX_PEGS}): "
                             "a larger spacing or a smaller region")
        return self

    def centres(self) -> np.ndarray:
        """Peg centres (n, 2) inside the region, in lattice order (row j, then i)."""
        (x0, y0), (x1, y1) = self.region
        ox, oy = self.offset
        a = self.spacing
        if self.kind == "square":
            e1, e2 = np.array([a, 0.0]), np.array([0.0, a])
        else:
            e1, e2 = np.array([a, 0.0]), np.array([0.5 * a, 0.5 * math.sqrt(3) * a])
        ox += self.cell_offset[0] * e1[0] + self.cell_offset[1] * e2[0]
        oy += self.cell_offset[0] * e1[1] + self.cell_offset[1] * e2[1]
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


class Wall(_Strict):
    """A half-space: the solid lies behind the plane through ``point`` with unit ``normal`` (towards the free side)."""

    point: list[float] = Field(description="a point of the wall's face [x, y] or [x, y, z], in L",
                               json_schema_extra={"unit": "m"})
    normal: list[float] = Field(description="normal [nx, ny] or [nx, ny, nz] pointing into the free side "
                                            "(normalised on loading)")
    friction: Optional[float] = Field(None, ge=0, le=100.0, description="Coulomb coefficient μ at this wall "
                                                                        "(default: obstacles.friction)")

    @model_validator(mode="after")
    def _check(self) -> "Wall":
        _finite_vector(self.point, "point", (2, 3))
        _finite_vector(self.normal, "normal", (2, 3))
        if math.sqrt(sum(v * v for v in self.normal)) == 0.0:
            raise ValueError("normal must not be the zero vector")
        return self

    def unit_normal(self) -> np.ndarray:
        normal = np.zeros(3)
        normal[:len(self.normal)] = self.normal
        return normal / np.linalg.norm(normal)

    def point3(self) -> np.ndarray:
        point = np.zeros(3)
        point[:len(self.point)] = self.point
        return point


class Obstacles(_Strict):
    """Rigid obstacles and the smooth penalty contact with the rod's tube (docs/obstacles.md §2–§3)."""

    stiffness: float = Field(1e5, gt=0, le=1e12, description="contact stiffness k~ = k L²/(m c²): force per "
                                                             "length per unit penetration",
                             json_schema_extra={"unit": "N/m^2"})
    damping: float = Field(0.0, ge=0, le=1e9, description="contact damping c~ = c_o L/(m c): dashpot force per "
                                                          "length per unit approach speed",
                           json_schema_extra={"unit": "N s/m^2"})
    smoothing: float = Field(1e-4, gt=0, le=0.1, description="smoothing length δ of the penalty, in L",
                             json_schema_extra={"unit": "m"})
    friction: float = Field(0.0, ge=0, le=100.0, description="Coulomb coefficient μ at the contacts (obstacles "
                                                             "may give their own)")
    contact_eps_v: float = Field(1e-3, gt=0, le=10.0, description="regularisation speed ε_o of the contact "
                                                                  "friction, in c", json_schema_extra={"unit": "m/s"})
    pegs: list[Peg] = Field(default_factory=list, description="single pegs")
    lattices: list[Lattice] = Field(default_factory=list, description="peg lattices")
    walls: list[Wall] = Field(default_factory=list, description="walls (half-spaces)")

    @model_validator(mode="after")
    def _check(self) -> "Obstacles":
        if not (self.pegs or self.lattices or self.walls):
            raise ValueError("give at least one of pegs, lattices, walls (or leave the obstacles table out)")
        problems = overlap_problems(expand(self))
        if problems:
            raise ValueError("; ".join(problems))
        return self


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
        centres = lattice.centres()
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


def overlap_problems(obstacle_set: ObstacleSet) -> list[str]:
    """Pegs whose discs overlap each other, or that reach behind a wall (at most 5 reported)."""
    from scipy.spatial import cKDTree

    problems = []
    pegs = obstacle_set.records[:obstacle_set.n_pegs]
    if len(pegs) > 1:
        tree = cKDTree(pegs[:, R_X:R_Y + 1])
        largest = pegs[:, R_RADIUS].max()
        for i, j in sorted(tree.query_pairs(2.0 * largest)):
            distance = float(np.hypot(*(pegs[i, R_X:R_Y + 1] - pegs[j, R_X:R_Y + 1])))
            if distance < pegs[i, R_RADIUS] + pegs[j, R_RADIUS]:
                problems.append(f"{obstacle_set.name(i)} and {obstacle_set.name(j)} overlap "
                                f"(centres {distance:.4g} apart, radii {pegs[i, R_RADIUS]:g} + "
                                f"{pegs[j, R_RADIUS]:g}): pegs must be disjoint")
                if len(problems) >= 5:
                    return problems
    for w, wall in enumerate(obstacle_set.walls):
        wall_index = obstacle_set.n_pegs + w
        normal = wall[R_NX:R_NZ + 1]
        horizontal = math.hypot(normal[0], normal[1])
        if horizontal == 0.0:
            continue     # a floor or ceiling: pegs are vertical, they stand on it
        # distance of the peg's axis from the wall plane, measured in the horizontal plane
        reach = ((pegs[:, R_X] - wall[R_X]) * normal[0] + (pegs[:, R_Y] - wall[R_Y]) * normal[1]) / horizontal
        for i in np.flatnonzero(reach < pegs[:, R_RADIUS])[:5]:
            problems.append(f"{obstacle_set.name(i)} and {obstacle_set.name(wall_index)} overlap "
                            f"(the peg's surface reaches {pegs[i, R_RADIUS] - reach[i]:.4g} L behind the wall)")
    return problems


def penetration_problems(obstacle_set: ObstacleSet, positions: np.ndarray, s: np.ndarray, rod_radius: float,
                         limit: int = 5) -> list[str]:
    """Nodes of the initial state whose tube penetrates an obstacle (gap < 0), obstacle and node named."""
    from fem_rod.physics.obstacles import gaps_near

    problems = []
    nodes, obstacles, gaps = gaps_near(obstacle_set, positions, rod_radius, 0.0)
    order = np.argsort(gaps)
    for pair in order[gaps[order] < 0.0][:limit]:
        node, obstacle = int(nodes[pair]), int(obstacles[pair])
        problems.append(f"the initial state penetrates obstacle {obstacle_set.name(obstacle)} at node {node} "
                        f"(s = {s[node]:.4g}): gap {gaps[pair]:.3g} L with body.radius = {rod_radius:g}; the "
                        f"initial state may not penetrate an obstacle (move the obstacle or the body)")
    return problems


def obstacle_problems(scene) -> list[str]:
    """Checks before the solve of a scene with obstacles: initial penetration (node and obstacle named),
    and walls of a planar scene that are not vertical. Empty without obstacles."""
    environment = getattr(scene, "environment", None)
    obstacles = getattr(environment, "obstacles", None) if environment is not None else None
    if obstacles is None:
        return []
    from fem_rod.initial import initial_positions

    problems = []
    if scene.dim == 2:
        for index, wall in enumerate(obstacles.walls):
            if len(wall.normal) == 3 and wall.normal[2] != 0.0:
                problems.append(f"environment.obstacles.walls[{index}].normal: a planar scene (dim = 2) needs "
                                f"a wall normal in the x–y plane (nz = 0), got {wall.normal}")
    s = np.linspace(0.0, 1.0, scene.numerics.N)
    problems += [f"environment.obstacles: {p}" for p in
                 penetration_problems(expand(obstacles), initial_positions(scene, s), s, scene.body.radius)]
    return problems


def obstacle_summary(obstacles: Obstacles, rod_radius: float) -> list[str]:
    """Lines for ``fem-rod describe``: the obstacles and their contact law (docs/obstacles.md)."""
    obstacle_set = expand(obstacles)
    walls = len(obstacle_set.records) - obstacle_set.n_pegs
    lattices = ", ".join(f"{lattice.kind} spacing {lattice.spacing:g} radius {lattice.radius:g} "
                         f"({len(lattice.centres())} pegs)"
                         for lattice in obstacles.lattices)
    contact_range = 40.0 * obstacles.smoothing   # fem_rod.physics.obstacles.X_CUT δ
    return [f"  obstacles (docs/obstacles.md): {obstacle_set.n_pegs} pegs ({len(obstacles.pegs)} single"
            + (f"; lattices: {lattices}" if lattices else "") + f"), {walls} wall(s)",
            f"    contact with the tube of radius {rod_radius:g}: k = {obstacles.stiffness:g}, "
            f"c = {obstacles.damping:g}, smoothing δ = {obstacles.smoothing:g} (no force beyond a gap of "
            f"{contact_range:.3g}), friction μ = {obstacles.friction:g} (ε = {obstacles.contact_eps_v:g})"]
