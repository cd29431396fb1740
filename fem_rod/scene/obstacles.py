"""Rigid obstacles of a scene: pegs, peg lattices and walls, and their contact law (docs/obstacles.md).

The ``[environment.obstacles]`` table (dimensionless units of docs/theory/rod.md#theory-units: lengths in L,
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

The models check each obstacle on its own; :mod:`fem_rod.physics.obstacle_set` expands the lattices
into pegs, and :mod:`fem_rod.validation.obstacles` refuses overlapping obstacles and an initial state
that penetrates one, before any solve.
"""
from __future__ import annotations

import math
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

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
    contact_eps_v: float = Field(1e-3, ge=1e-9, le=10.0, description="regularisation speed ε_o of the contact "
                                                                  "friction, in c", json_schema_extra={"unit": "m/s"})
    pegs: list[Peg] = Field(default_factory=list, description="single pegs")
    lattices: list[Lattice] = Field(default_factory=list, description="peg lattices")
    walls: list[Wall] = Field(default_factory=list, description="walls (half-spaces)")

    @model_validator(mode="after")
    def _check(self) -> "Obstacles":
        if not (self.pegs or self.lattices or self.walls):
            raise ValueError("give at least one of pegs, lattices, walls (or leave the obstacles table out)")
        return self
