"""The ``[environment]`` table of a scene: slopes, contact, terrain, friction maps, a medium.

The equations are docs/environment.md; the laws are :mod:`fem_rod.physics.environment`.
Absent (``Scene.environment is None``): the flat, uniform plane of MODEL.md §4. Units are
those of the scene (dimensionless, MODEL.md §1): lengths in ``L``, speeds in ``c``,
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

# docs/environment.md §3.3: the Stribeck speed must exceed this many ε_v, so that the
# regularised curve reaches (within 6 %) the static coefficient.
MIN_STRIBECK_OVER_EPS = 3.0
# Terrain may not rise above the initial body by more than this (lengths in L).
PENETRATION_TOLERANCE = 1e-9
# A gridded map must reach this far beyond the initial body (in L).
GRID_MARGIN = 0.0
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
    """A rectilinear table ``[y_j][x_i]`` (rows along y), interpolated by the bicubic spline."""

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


def environment_problems(scene) -> list[str]:
    """One line per thing the ``[environment]`` asks that the rest of ``scene`` cannot give (before any solve)."""
    env = scene.environment
    if env is None:
        return []
    problems = []
    planar = scene.dim == 2
    for name in ("contact", "height"):
        if planar and getattr(env, name) is not None:
            problems.append(f"environment.{name}: a planar scene (dim = 2) has no normal direction; "
                            f"contact and terrain need dim = 3")
    if env.height is not None and env.contact is None:
        problems.append("environment.height: a terrain needs environment.contact (unilateral contact carries "
                        "the body over it)")
    if env.gravity is None and (env.tilted or env.contact is not None):
        what = "a slope" if env.tilted else "contact"
        problems.append(f"environment.gravity: {what} needs the gravity g~ = g L/c² (allowed: 0 < gravity; the "
                        f"ground's friction coefficient is then μ_n = κ2/g~)")
    ground = scene.ground
    for name in ("friction_map", "static_friction"):
        if getattr(env, name) is not None and ground is None:
            problems.append(f"environment.{name}: needs a [ground] (its friction is what the map or the static "
                            f"coefficient modifies)")
    if env.static_friction is not None and ground is not None:
        needed = MIN_STRIBECK_OVER_EPS * ground.eps_v
        if env.static_friction.stribeck_speed < needed:
            problems.append(f"environment.static_friction.stribeck_speed = {env.static_friction.stribeck_speed:g}: "
                            f"must be >= {MIN_STRIBECK_OVER_EPS:g} ground.eps_v = {needed:g} (the regularised "
                            f"friction must reach the static value; allowed: {needed:g} <= value <= 10)")
    if env.medium is not None and env.medium.viscosity is not None:
        problems += _formula_problems(env.medium, scene)
    if scene.run.mode == "static":
        problems.append("environment: not allowed in a static solve (run.mode = 'static'): its terms need "
                        "the motion")
    if scene.numerics.fem_elements != "P1-DG0":
        problems.append(f"environment: numerics.fem_elements = {scene.numerics.fem_elements!r}: the FEM's "
                        f"environment terms need 'P1-DG0' (the vertex rule)")
    problems += _coverage_problems(scene)
    if env.obstacles is not None:
        from fem_rod.scene.obstacles import obstacle_problems

        problems += obstacle_problems(scene)
    return problems


def _formula_problems(medium: Medium, scene) -> list[str]:
    radius = scene.body.radius
    wavelength = medium.wavelength or (scene.actuation.period if scene.actuation is not None else 1.0)
    ratio = 2.0 * (0.09 if medium.formula == "lighthill" else 1.0) * wavelength / radius
    low = 1.0 if medium.formula == "lighthill" else math.exp(0.5)
    if ratio <= low * 1.0001:
        return [f"environment.medium: the {medium.formula} formula needs a slender body "
                f"(2{'q' if medium.formula == 'lighthill' else 'λ'}/a = {ratio:.3g} must exceed {low:.3g}; "
                f"body.radius = {radius:g}, wavelength = {wavelength:g}); give C_t and C_n instead"]
    return []


def _coverage_problems(scene) -> list[str]:
    """A gridded map must cover the initial body; a terrain may not rise above it."""
    from fem_rod.initial import initial_positions

    env = scene.environment
    s = np.linspace(0.0, 1.0, max(scene.numerics.N, 2))
    positions = initial_positions(scene, s)
    problems = []
    grid = env.friction_map.grid if env.friction_map is not None else None
    if grid is not None:
        outside = [k for k, (x, y) in enumerate(positions[:, :2])
                   if not (grid.x[0] - GRID_MARGIN <= x <= grid.x[-1] + GRID_MARGIN
                           and grid.y[0] - GRID_MARGIN <= y <= grid.y[-1] + GRID_MARGIN)]
        if outside:
            k = outside[0]
            problems.append(f"environment.friction_map.grid: does not cover the region of the body: node {k} "
                            f"(s = {s[k]:.4g}) starts at ({positions[k, 0]:.4g}, {positions[k, 1]:.4g}), outside "
                            f"x = [{grid.x[0]:g}, {grid.x[-1]:g}], y = [{grid.y[0]:g}, {grid.y[-1]:g}] "
                            f"({len(outside)} nodes outside)")
    if env.height is not None and scene.dim == 3:
        from fem_rod.physics.environment import height_program

        from fem_rod.physics.fields import evaluate_field

        heights = evaluate_field(np.asarray(height_program(env), float), 0, positions)[0]
        above = np.flatnonzero(heights > positions[:, 2] + PENETRATION_TOLERANCE)
        if above.size:
            k = int(above[np.argmax(heights[above] - positions[above, 2])])
            problems.append(f"environment.height: the terrain rises above the initial body (an initial "
                            f"penetration): at node {k} (s = {s[k]:.4g}, x = {positions[k, 0]:.4g}, "
                            f"y = {positions[k, 1]:.4g}) h = {heights[k]:.4g} > z = {positions[k, 2]:.4g} "
                            f"({above.size} nodes); lower the terrain under the start (allowed: h <= z)")
    return problems


def environment_summary(scene) -> list[str]:
    """Lines for ``fem-rod describe``: what the ``[environment]`` adds (docs/environment.md), in scene units."""
    env = scene.environment
    if env is None:
        return ["environment: the flat, uniform ground of MODEL.md §4" if scene.ground is not None
                else "environment: none (no ground, no medium)"]
    from fem_rod.physics import environment as law

    lines = ["environment (docs/environment.md):"]
    gravity = law.gravity_value(scene)
    if env.gravity is not None:
        mu = f", ground friction μ_n = κ2/g~ = {scene.ground.kappa2 / gravity:.4g}" if scene.ground else ""
        lines.append(f"  gravity g~ = {gravity:g}{mu}")
    angle, uphill = law.tilt(scene)
    if angle != 0.0:
        heading = math.degrees(math.atan2(uphill[1], uphill[0]))
        lines.append(f"  slope {math.degrees(angle):.4g} deg, uphill towards {heading:.4g} deg from x "
                     f"(in-plane gravity {gravity * math.sin(angle):.4g} per length)")
    if env.contact is not None:
        c = env.contact
        lines.append(f"  unilateral contact: k = {c.stiffness:g}, c = {c.damping_value:g}, smoothing {c.smoothing:g} "
                     f"(sinks {gravity * math.cos(angle) / c.stiffness:.3g} at rest); friction from the actual normal "
                     f"force; at the surface (rolling): {'yes' if c.at_surface else 'no'}; roll friction arm "
                     f"{c.roll_arm(scene.body.radius):g}")
    elif scene.ground is not None:
        lines.append("  the ground carries the weight (normal load κ2 (1+ε) cos φ)"
                     + (f", 3D support -{scene.ground.support_damping:g} V_z" if scene.dim == 3 else ""))
    if env.height is not None:
        kind = (f"gridded {len(env.height.grid.x)} x {len(env.height.grid.y)} (bicubic spline)"
                if env.height.grid is not None else
                " + ".join(part.kind for part in env.height.components))
        lines.append(f"  terrain z = h(x, y): {kind}")
    if env.friction_map is not None:
        fm = env.friction_map
        if fm.patches is not None:
            kind = f"{len(fm.patches)} patch(es)"
        elif fm.stripes is not None:
            kind = f"stripes, period {fm.stripes.period:g}, fraction {fm.stripes.fraction:g}"
        else:
            kind = f"grid {len(fm.grid.x)} x {len(fm.grid.y)} (bicubic spline)"
        lines.append(f"  friction map: {kind}, edge width {fm.edge:g}")
    if env.static_friction is not None and scene.ground is not None:
        sf = env.static_friction
        effective = law.effective_static_ratio(sf.ratio, sf.stribeck_speed, scene.ground.eps_v)
        lines.append(f"  static friction: μ_s/μ_k = {sf.ratio:g} over the Stribeck speed {sf.stribeck_speed:g} "
                     f"(the regularised law reaches {effective:.4g})")
    if env.medium is not None:
        c_t, c_n = law.medium_coefficients(scene)
        source = "given" if env.medium.C_t is not None else f"{env.medium.formula} formula, viscosity {env.medium.viscosity:g}"
        lines.append(f"  resistive-force medium: C_t = {c_t:.4g}, C_n = {c_n:.4g} ({source})")
    if env.obstacles is not None:
        from fem_rod.scene.obstacles import obstacle_summary

        lines += obstacle_summary(env.obstacles, scene.body.radius)
    return lines
