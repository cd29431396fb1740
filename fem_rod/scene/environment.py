"""The ``[environment]`` table of a scene: slopes, contact, terrain, friction maps, a medium.

The equations are docs/environment.md; the laws are :mod:`fem_rod.physics.environment`.
Absent (``Scene.environment is None``): the flat, uniform plane of docs/theory/environment.md#theory-env-default. Units are
those of the scene (dimensionless, docs/theory/rod.md#theory-units): lengths in ``L``, speeds in ``c``,
forces per length in ``m c²/L``.

Sub-tables (each optional):

* ``gravity`` (``g~ = g L/c²``), ``slope`` (degrees), ``uphill`` (degrees) or ``normal``;
* ``[environment.contact]``: unilateral contact with the ground (3D), rolling with
  ``at_surface``;
* ``[environment.height]``: a terrain ``z = h(x, y)`` (3D, with contact);
* ``[environment.friction_map]``: patches, stripes or a grid of ``kappa2``, ``kappa1``
  (or ``kappa1_forward``/``kappa1_backward``);
* ``[environment.static_friction]``: ``ratio = μ_s/μ_k`` and ``stribeck_speed``;
* ``[environment.medium]``: resistive-force drag ``C_t``, ``C_n``, or a viscosity.

:func:`environment_problems` states, one line per fault, what the table asks that the
rest of the scene cannot give (a planar scene with contact, a slope without gravity, a
grid map that misses the body, a terrain above it); the loader and every solver call it.
"""
from __future__ import annotations

import math
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from fem_rod.scene.obstacles import Obstacles

# docs/environment.md §2.1: the default lever arm of the contact's roll friction (L). It holds the nominal
# gait's sections against the roll that the Kelvin–Voigt bending moment drives on a curved terrain
# (peaks α EI (Ω × ∂Ω/∂t)·τ ≈ 0.3 against μ_n N ℓ = 0.39; ℓ = 0.02 does not hold it).
DEFAULT_ROLL_ARM = 0.05


class StrictModel(BaseModel):
    """The scene sections' base (the configuration of :class:`fem_rod.scene.model.StrictModel`, which
    imports this module): unknown keys, NaN/inf and wrong types are errors."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_assignment=True,
                              frozen=False)


def _finite_list(values, name: str, length: Optional[int] = None) -> None:
    if values is None:
        return
    if length is not None and len(values) != length:
        raise ValueError(f"{name} must have {length} components")
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
        raise ValueError(f"{name} must hold finite numbers")


class Contact(StrictModel):
    """Unilateral contact with the ground surface (3D; docs/environment.md §2)."""

    stiffness: float = Field(1e4, gt=0, le=1e12, description="contact stiffness k per stretched length, "
                                                            "m c²/L² (the body sinks g~/k at rest)",
                             json_schema_extra={"unit": "N/m^2"})
    damping: Optional[float] = Field(None, ge=0, le=1e12, description="contact damping c per stretched length, "
                                                                     "m c/L² (default 2 sqrt(k), critical)",
                                     json_schema_extra={"unit": "N s/m^2"})
    smoothing: float = Field(1e-4, gt=0, le=1.0, description="width δ of the softplus penetration, L",
                             json_schema_extra={"unit": "m"})
    at_surface: bool = Field(False, description="friction acts at the contact point one radius below the axis "
                                                "(the body can roll); off: at the axis (the paper's model)")

    roll_friction: Optional[float] = Field(None, ge=0, le=1.0, description="lever arm ℓ of the friction couple "
                                           "that resists the section's spin about its axis (a belly), L (default "
                                           "0.05, 0 with at_surface; 0: the section rolls freely)",
                                           json_schema_extra={"unit": "m"})

    def roll_arm(self, radius: float) -> float:
        """ℓ of the roll friction (docs/environment.md §2.1)."""
        if self.roll_friction is not None:
            return self.roll_friction
        return 0.0 if self.at_surface else DEFAULT_ROLL_ARM

    @property
    def damping_value(self) -> float:
        return 2.0 * math.sqrt(self.stiffness) if self.damping is None else self.damping


class StaticFriction(StrictModel):
    """A static coefficient above the kinetic one, with a smooth Stribeck decay (§3.3)."""

    ratio: float = Field(ge=1.0, le=100.0, description="μ_s/μ_k, the static over the kinetic coefficient")
    stribeck_speed: float = Field(gt=0, le=10.0, description="speed v_s over which the static excess decays, c",
                                  json_schema_extra={"unit": "m/s"})


class Medium(StrictModel):
    """Resistive-force drag (§4): ``C_t`` and ``C_n`` given, or from a viscosity."""

    C_t: Optional[float] = Field(None, gt=0, le=1e6, description="tangential drag per unstretched length, m c/L",
                                 json_schema_extra={"unit": "N s/m^2"})
    C_n: Optional[float] = Field(None, gt=0, le=1e6, description="normal drag per unstretched length, m c/L",
                                 json_schema_extra={"unit": "N s/m^2"})
    viscosity: Optional[float] = Field(None, gt=0, le=1e6, description="viscosity μ~ = μ L/(m c) (then "
                                                                      "C_t, C_n from the formula)",
                                       json_schema_extra={"unit": "Pa s"})
    formula: Literal["lighthill", "gray_hancock"] = Field(
        "lighthill", description="slender-body coefficients from the viscosity: Lighthill (1976) or "
                                 "Gray & Hancock (1955)")
    wavelength: Optional[float] = Field(None, gt=0, le=1e3, description="wavelength λ of the formulas, L "
                                                                       "(default 1/n_w of the actuation, else 1)",
                                        json_schema_extra={"unit": "m"})

    @model_validator(mode="after")
    def _one_way(self) -> "Medium":
        direct = (self.C_t is not None, self.C_n is not None)
        if any(direct) and not all(direct):
            raise ValueError("give both C_t and C_n, or a viscosity")
        if all(direct) and self.viscosity is not None:
            raise ValueError("give either C_t and C_n or a viscosity, not both")
        if not any(direct) and self.viscosity is None:
            raise ValueError("give C_t and C_n, or a viscosity")
        return self

    def coefficients(self, radius: float, wavelength: float) -> tuple[float, float]:
        """(C_t, C_n): given, or by the formula (docs/environment.md §4)."""
        if self.C_t is not None:
            return self.C_t, self.C_n
        wavelength = self.wavelength if self.wavelength is not None else wavelength
        mu = self.viscosity
        if self.formula == "lighthill":
            log = math.log(2.0 * 0.09 * wavelength / radius)
            return 2.0 * math.pi * mu / log, 4.0 * math.pi * mu / (log + 0.5)
        log = math.log(2.0 * wavelength / radius)
        return 2.0 * math.pi * mu / (log - 0.5), 4.0 * math.pi * mu / (log + 0.5)


class FrictionValues(StrictModel):
    """Friction values of a region: ``kappa2`` and the tangential ratio(s); absent values are the ground's."""

    kappa2: Optional[float] = Field(None, ge=0, le=1e6, description="κ2 = g L μ_n/c² in this region",
                                    json_schema_extra={"si_key": "mu_n", "unit": "friction"})
    kappa1: Optional[float] = Field(None, ge=0, le=1e3, description="κ1 = μ_τ/μ_n in this region (both ways)")
    kappa1_forward: Optional[float] = Field(None, ge=0, le=1e3, description="μ_f/μ_n in this region")
    kappa1_backward: Optional[float] = Field(None, ge=0, le=1e3, description="μ_b/μ_n in this region")

    @model_validator(mode="after")
    def _one_ratio(self) -> "FrictionValues":
        directional = (self.kappa1_forward is not None, self.kappa1_backward is not None)
        if any(directional) and not all(directional):
            raise ValueError("give both kappa1_forward and kappa1_backward, or neither")
        if all(directional) and self.kappa1 is not None:
            raise ValueError("give either kappa1 or kappa1_forward/kappa1_backward, not both")
        return self

    def value(self, name: str) -> Optional[float]:
        """kappa2, kappa1_forward or kappa1_backward of this region (None: not given)."""
        if name == "kappa2":
            return self.kappa2
        own = getattr(self, name)
        return own if own is not None else self.kappa1

    @property
    def empty(self) -> bool:
        return self.kappa2 is None and self.kappa1 is None and self.kappa1_forward is None


class Patch(FrictionValues):
    """A rectangle ``x = [x0, x1]``, ``y = [y0, y1]`` or a disc (``centre``, ``radius``) of other friction."""

    shape: Literal["rectangle", "disc"] = "rectangle"
    x: Optional[list[float]] = Field(None, description="rectangle: [x0, x1], L", json_schema_extra={"unit": "m"})
    y: Optional[list[float]] = Field(None, description="rectangle: [y0, y1], L", json_schema_extra={"unit": "m"})
    centre: Optional[list[float]] = Field(None, description="disc: [cx, cy], L", json_schema_extra={"unit": "m"})
    radius: Optional[float] = Field(None, gt=0, le=1e6, description="disc: radius, L", json_schema_extra={"unit": "m"})

    @model_validator(mode="after")
    def _geometry(self) -> "Patch":
        if self.shape == "rectangle":
            if self.x is None or self.y is None or self.centre is not None or self.radius is not None:
                raise ValueError("a rectangle needs x = [x0, x1] and y = [y0, y1] (and no centre or radius)")
            for name in ("x", "y"):
                bounds = getattr(self, name)
                _finite_list(bounds, name, 2)
                if not bounds[0] < bounds[1]:
                    raise ValueError(f"{name} = {bounds}: needs {name}0 < {name}1")
        else:
            if self.centre is None or self.radius is None or self.x is not None or self.y is not None:
                raise ValueError("a disc needs centre = [cx, cy] and radius (and no x or y)")
            _finite_list(self.centre, "centre", 2)
        if self.empty:
            raise ValueError("a patch needs at least one value (kappa2, kappa1 or kappa1_forward/backward)")
        return self


class Stripes(StrictModel):
    """Parallel stripes across ``direction``: a ``fraction`` of every ``period`` has the stripe values."""

    direction: float = Field(0.0, ge=-360, le=360, description="the stripes repeat along this direction, degrees")
    period: float = Field(gt=0, le=1e6, description="period P of the stripes, L", json_schema_extra={"unit": "m"})
    fraction: float = Field(0.5, gt=0, lt=1, description="part of each period covered by a stripe")
    values: FrictionValues = Field(description="friction values on the stripes")

    @model_validator(mode="after")
    def _has_values(self) -> "Stripes":
        if self.values.empty:
            raise ValueError("values: the stripes need at least one value")
        return self


class Grid(StrictModel):
    """A rectilinear table ``[y_j][x_i]`` (rows along y): friction by the monotone cubic, heights by the bicubic spline."""

    x: list[float] = Field(description="grid x coordinates, strictly increasing, at least 4, L",
                           json_schema_extra={"unit": "m"})
    y: list[float] = Field(description="grid y coordinates, strictly increasing, at least 4, L",
                           json_schema_extra={"unit": "m"})

    def check_axes(self) -> None:
        for name in ("x", "y"):
            axis = getattr(self, name)
            _finite_list(axis, name)
            if len(axis) < 4:
                raise ValueError(f"{name}: a grid needs at least 4 points along each axis (got {len(axis)})")
            if any(b <= a for a, b in zip(axis, axis[1:])):
                raise ValueError(f"{name}: grid coordinates must increase strictly")

    def check_table(self, name: str, table, low: Optional[float] = None) -> None:
        if table is None:
            return
        if len(table) != len(self.y) or any(len(row) != len(self.x) for row in table):
            raise ValueError(f"{name}: the table must have len(y) = {len(self.y)} rows of len(x) = {len(self.x)} "
                             f"values (a finite grid)")
        for row in table:
            _finite_list(row, name)
            if low is not None and any(v < low for v in row):
                raise ValueError(f"{name}: values must be >= {low:g}")


class FrictionGrid(Grid):
    kappa2: Optional[list[list[float]]] = Field(None, description="κ2 at the grid points [y_j][x_i]",
                                                json_schema_extra={"si_key": "mu_n", "unit": "friction"})
    kappa1: Optional[list[list[float]]] = Field(None, description="κ1 at the grid points")
    kappa1_forward: Optional[list[list[float]]] = Field(None, description="μ_f/μ_n at the grid points")
    kappa1_backward: Optional[list[list[float]]] = Field(None, description="μ_b/μ_n at the grid points")

    @model_validator(mode="after")
    def _check(self) -> "FrictionGrid":
        self.check_axes()
        for name in ("kappa2", "kappa1", "kappa1_forward", "kappa1_backward"):
            self.check_table(name, getattr(self, name), low=0.0)
        if (self.kappa1_forward is None) != (self.kappa1_backward is None):
            raise ValueError("give both kappa1_forward and kappa1_backward, or neither")
        if self.kappa1 is not None and self.kappa1_forward is not None:
            raise ValueError("give either kappa1 or kappa1_forward/kappa1_backward, not both")
        if self.kappa2 is None and self.kappa1 is None and self.kappa1_forward is None:
            raise ValueError("a friction grid needs at least one table (kappa2, kappa1 or kappa1_forward/backward)")
        return self

    def table(self, name: str):
        if name == "kappa2":
            return self.kappa2
        own = getattr(self, name)
        return own if own is not None else self.kappa1


class FrictionMap(StrictModel):
    """Friction that varies over the ground: one of ``patches``, ``stripes`` or ``grid`` (§3.2)."""

    edge: float = Field(0.02, gt=0, le=1e3, description="width of the smooth transition at a boundary, L",
                        json_schema_extra={"unit": "m"})
    patches: Optional[list[Patch]] = None
    stripes: Optional[Stripes] = None
    grid: Optional[FrictionGrid] = None

    @model_validator(mode="after")
    def _one_kind(self) -> "FrictionMap":
        given = [name for name in ("patches", "stripes", "grid") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"give one of patches, stripes or grid (got {', '.join(given) or 'none'})")
        if self.patches is not None and not self.patches:
            raise ValueError("patches: give at least one patch")
        return self


class HeightComponent(StrictModel):
    """One analytic part of a terrain: a ``sine`` wave, a Gaussian ``bump`` or a ``plane``."""

    kind: Literal["sine", "bump", "plane"]
    amplitude: float = Field(0.0, ge=-1e3, le=1e3, description="sine, bump: amplitude, L",
                             json_schema_extra={"unit": "m"})
    wavelength: Optional[float] = Field(None, gt=0, le=1e6, description="sine: wavelength, L",
                                        json_schema_extra={"unit": "m"})
    direction: float = Field(0.0, ge=-360, le=360, description="sine: direction of the wave vector, degrees")
    phase: float = Field(0.0, ge=-1e3, le=1e3, description="sine: phase, radians")
    centre: Optional[list[float]] = Field(None, description="bump: [cx, cy], L", json_schema_extra={"unit": "m"})
    width: Optional[float] = Field(None, gt=0, le=1e6, description="bump: standard deviation σ, L",
                                   json_schema_extra={"unit": "m"})
    gradient: Optional[list[float]] = Field(None, description="plane: [∂h/∂x, ∂h/∂y]")

    @model_validator(mode="after")
    def _parameters(self) -> "HeightComponent":
        needed = {"sine": ("wavelength",), "bump": ("centre", "width"), "plane": ("gradient",)}[self.kind]
        missing = [name for name in needed if getattr(self, name) is None]
        if missing:
            raise ValueError(f"a {self.kind} needs {', '.join(missing)}")
        _finite_list(self.centre, "centre", 2)
        _finite_list(self.gradient, "gradient", 2)
        return self


class HeightGrid(Grid):
    z: list[list[float]] = Field(description="heights at the grid points [y_j][x_i], L",
                                 json_schema_extra={"unit": "m"})

    @model_validator(mode="after")
    def _check(self) -> "HeightGrid":
        self.check_axes()
        self.check_table("z", self.z)
        return self


class HeightField(StrictModel):
    """A terrain z = h(x, y) (3D, with contact): analytic ``components`` summed, or a ``grid``."""

    components: Optional[list[HeightComponent]] = None
    grid: Optional[HeightGrid] = None

    @model_validator(mode="after")
    def _one_kind(self) -> "HeightField":
        if (self.components is None) == (self.grid is None):
            raise ValueError("give either components or grid")
        if self.components is not None and not self.components:
            raise ValueError("components: give at least one")
        return self


class Environment(StrictModel):
    """What surrounds the body besides the paper's flat ground (docs/environment.md)."""

    gravity: Optional[float] = Field(None, gt=0, le=1e6, description="gravity g~ = g L/c² (needed by a slope "
                                                                    "and by contact; μ_n = κ2/g~)",
                                     json_schema_extra={"unit": "m/s^2"})
    slope: float = Field(0.0, gt=-90.0, lt=90.0, description="tilt of the ground, degrees (the body faces "
                                                             "uphill for slope > 0)")
    uphill: Optional[float] = Field(None, ge=-360, le=360, description="uphill direction in the ground plane, "
                                                                      "degrees from x (default: the initial heading)")
    normal: Optional[list[float]] = Field(None, description="the ground's normal [nx, ny, nz] in a world whose "
                                                            "gravity is -z (instead of slope and uphill)")
    contact: Optional[Contact] = None
    height: Optional[HeightField] = None
    friction_map: Optional[FrictionMap] = None
    static_friction: Optional[StaticFriction] = None
    medium: Optional[Medium] = None
    obstacles: Optional[Obstacles] = None     # pegs, lattices, walls (docs/obstacles.md)

    @model_validator(mode="after")
    def _check(self) -> "Environment":
        if self.normal is not None:
            _finite_list(self.normal, "normal", 3)
            if self.slope != 0.0 or self.uphill is not None:
                raise ValueError("give either normal or slope/uphill, not both")
            norm = math.sqrt(sum(v * v for v in self.normal))
            if norm == 0.0 or self.normal[2] / norm <= 1e-12:
                raise ValueError(f"normal = {self.normal}: the ground's normal must point up (nz > 0; a slope "
                                 f"of 90 degrees or more is not a ground)")
        return self

    def tilt(self, heading_degrees: float) -> tuple[float, np.ndarray]:
        """(slope angle φ in radians, unit uphill vector û in the ground plane (3 components))."""
        if self.normal is not None:
            normal = np.asarray(self.normal, float) / np.linalg.norm(self.normal)
            horizontal = np.array([normal[0], normal[1], 0.0])
            size = np.linalg.norm(horizontal)
            angle = math.acos(min(1.0, normal[2]))
            if size < 1e-15:
                return 0.0, np.array([1.0, 0.0, 0.0])
            return angle, -horizontal / size
        uphill = math.radians(heading_degrees if self.uphill is None else self.uphill)
        return math.radians(self.slope), np.array([math.cos(uphill), math.sin(uphill), 0.0])

    @property
    def tilted(self) -> bool:
        return self.slope != 0.0 or (self.normal is not None and (self.normal[0] != 0.0 or self.normal[1] != 0.0))

    @property
    def rolling(self) -> bool:
        return self.contact is not None and self.contact.at_surface
