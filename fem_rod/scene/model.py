"""The scene: one typed description of a rod, its ground, actuation and run.

Every solver reads this object. It is held in the dimensionless units of
docs/theory/rod.md#theory-units (body length ``L = 1``, mass per unstretched length ``m = 1``,
torque-wave speed ``c = 1``, so time is in units of ``L/c`` and the forcing
period is ``T = 1/n_w``). A scene written in SI units is converted into this
form on loading (:mod:`fem_rod.scene.units`); the physical scales it came from
are kept in :attr:`Scene.scales` so that results can be reported in both.

Field names follow docs/theory/rod.md#theory-groups: ``EI`` is ``EI~ = EI/(m L^2 c^2)``, ``alpha`` is
``α~ = α c/L``, ``kappa1 = μ_τ/μ_n``, ``kappa2 = g L μ_n / c^2``.
"""
from __future__ import annotations

import math
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from fem_rod.scene.environment import Environment


# (1+ε) powers (pT, pQ) of the moment balance: Tjavaras' (1+ε)³ τ×T + (1+ε)² Q, or Kirchhoff's.
MOMENT_POWERS = {"tjavaras": (3, 2), "kirchhoff": (1, 0)}


class StrictModel(BaseModel):
    """Base of every scene section: unknown keys, NaN/inf and wrong types are errors."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False,
                              validate_assignment=True, frozen=False)


class Body(StrictModel):
    """Material of the rod (docs/theory/rod.md#theory-constitutive): stiffnesses and Kelvin–Voigt damping."""

    EI: float = Field(13.0, gt=0, le=1e9, description="bending stiffness EI~ = EI/(m L² c²)",
                      json_schema_extra={"unit": "N m^2"})
    EA: float = Field(1e4, gt=0, le=1e12, description="axial stiffness EA~ = EA/(m c²)",
                      json_schema_extra={"unit": "N"})
    inextensible: bool = Field(False, description="impose ε = 0 (the EA → ∞ limit); EA is then ignored")
    GJ: Optional[float] = Field(None, gt=0, le=1e9, description="torsional stiffness GJ~ (3D; default EI~)",
                                json_schema_extra={"unit": "N m^2"})
    alpha: float = Field(0.0, ge=0, le=1e6, description="Kelvin–Voigt damping time α~ = α c/L of bending",
                         json_schema_extra={"unit": "s"})
    alpha_axial: float = Field(0.0, ge=0, le=1e6, description="Kelvin–Voigt damping time of the axial strain (off by default)",
                               json_schema_extra={"unit": "s"})
    moment_balance: Literal["tjavaras", "kirchhoff"] = Field(
        "tjavaras", description="(1+ε) powers of the moment balance: Tjavaras' (1+ε)³ τ×T + (1+ε)² Q, "
                                "or the standard Kirchhoff (1+ε) τ×T + Q (docs/theory/rod.md#theory-moment-balance)")
    radius: float = Field(0.02, gt=0, le=1.0, description="cross-section radius in body lengths (drawing only)",
                          json_schema_extra={"unit": "m"})
    natural_curvature: Optional[list[float]] = Field(
        None, description="stress-free Darboux vector [Ω_τ, Ω_n, Ω_b] (local, constant along s), in 1/L: "
                          "M = EI (Ω - Ω0) in bending, GJ (Ω_τ - Ω0_τ) in torsion; planar scenes use Ω_b only",
        json_schema_extra={"unit": "1/m"})
    rotary_inertia: Optional[float] = Field(
        None, gt=0, le=1e6, description="3D: polar rotary inertia per unit length about τ, J~ = ρJ/(m L²); "
                                        "fixes the torsion gauge (default radius²/2, a solid circular section)",
        json_schema_extra={"unit": "kg m"})
    bending_inertia: float = Field(
        0.0, ge=0, le=1e6, description="rotary inertia of the sections about n and b per unit length, "
                                       "I~ = ρI/(m L²) (a Rayleigh rod; radius²/4 for a solid circle). 0, the "
                                       "default, is the paper's rod; FEM solvers only",
        json_schema_extra={"unit": "kg m"})

    @model_validator(mode="after")
    def _check_natural_curvature(self) -> "Body":
        if self.natural_curvature is not None and (
                len(self.natural_curvature) != 3 or not all(math.isfinite(v) for v in self.natural_curvature)):
            raise ValueError("natural_curvature must have 3 finite components [Ω_τ, Ω_n, Ω_b]")
        return self

    @property
    def torsion_stiffness(self) -> float:
        return self.EI if self.GJ is None else self.GJ

    @property
    def polar_inertia(self) -> float:
        """J~ about τ: ``rotary_inertia``, or radius²/2 of a solid circular section."""
        return 0.5 * self.radius ** 2 if self.rotary_inertia is None else self.rotary_inertia

    @property
    def moment_powers(self) -> tuple[int, int]:
        """(pT, pQ): the (1+ε) powers of τ × T and Q in the moment balance (docs/theory/rod.md#theory-moment-balance)."""
        return MOMENT_POWERS[self.moment_balance]

    @property
    def compliance(self) -> float:
        """1/EA~, exactly zero for an inextensible rod."""
        return 0.0 if self.inextensible else 1.0 / self.EA


class Ground(StrictModel):
    """Anisotropic regularised Coulomb friction on the plane z = 0 (docs/theory/environment.md#theory-friction)."""

    kappa2: float = Field(7.8, ge=0, le=1e6, description="normal friction κ2 = g L μ_n / c²",
                          json_schema_extra={"si_key": "mu_n", "unit": "friction"})
    kappa1: Optional[float] = Field(None, ge=0, le=1e3, description="friction ratio κ1 = μ_τ/μ_n (default 0)",
                                    json_schema_extra={"si_key": "mu_t", "unit": "per mu_n"})
    kappa1_forward: Optional[float] = Field(None, ge=0, le=1e3, description="μ_f/μ_n for sliding towards the head (V_τ > 0)",
                                            json_schema_extra={"si_key": "mu_f", "unit": "per mu_n"})
    kappa1_backward: Optional[float] = Field(None, ge=0, le=1e3, description="μ_b/μ_n for sliding towards the tail (V_τ < 0)",
                                             json_schema_extra={"si_key": "mu_b", "unit": "per mu_n"})
    # at least 1e-9: below, ε_v² underflows against the speeds' round-off and the law divides 0 by 0
    eps_v: float = Field(1e-3, ge=1e-9, le=10.0, description="friction regularisation speed ε_v, in units of c",
                         json_schema_extra={"unit": "m/s"})
    support_damping: float = Field(
        1000.0, ge=0, le=1e8, description="3D: the plane carries the body (docs/theory/environment.md#theory-normal-load, no lift-off) through a "
                                         "vertical force -c V_z per length, in m c/L units; 0 lets it leave",
        json_schema_extra={"unit": "N s/m^2"})

    @model_validator(mode="after")
    def _one_tangential_law(self) -> "Ground":
        directional = (self.kappa1_forward is not None, self.kappa1_backward is not None)
        if any(directional) and not all(directional):
            raise ValueError("give both kappa1_forward and kappa1_backward, or neither")
        if all(directional) and self.kappa1 is not None:
            raise ValueError("give either kappa1 or kappa1_forward/kappa1_backward, not both")
        return self

    @property
    def forward_ratio(self) -> float:
        if self.kappa1_forward is not None:
            return self.kappa1_forward
        return 0.0 if self.kappa1 is None else self.kappa1

    @property
    def backward_ratio(self) -> float:
        if self.kappa1_backward is not None:
            return self.kappa1_backward
        return 0.0 if self.kappa1 is None else self.kappa1


ActuationMode = Literal["torque", "active_moment", "curvature", "damped_curvature"]


def _envelope_problem(envelope: Optional[list[list[float]]]) -> Optional[str]:
    """Why a list of envelope knots [[s, a], ...] is not valid, or None."""
    if envelope is None:
        return None
    if len(envelope) < 2:
        return "envelope needs at least two knots [[s, a], ...]"
    for knot in envelope:
        if len(knot) != 2 or not all(math.isfinite(v) for v in knot):
            return f"envelope knot {knot!r} must be a finite pair [s, a]"
    positions = [k[0] for k in envelope]
    if positions[0] < 0 or positions[-1] > 1 or any(b <= a for a, b in zip(positions, positions[1:])):
        return "envelope knot positions s must increase strictly within [0, 1]"
    return None


class ActuationTable(StrictModel):
    """A table a(s, t) read from a file, interpolated by cubic splines (docs/actuation.md §4)."""

    file: str = Field(description="CSV, NPZ or netCDF-3 file of the table (a path relative to the scene file)")
    periodic: bool = Field(description="true: the table is one period in t (its last row repeats the first) and "
                                       "repeats; false: it must cover the whole run")
    units: Literal["scene"] = Field(description="unit of the values: 'scene', the dimensionless unit of the "
                                                "component's mode (Q~, M_a/(m L c²) or κ0 L)")
    time_units: Literal["time", "periods"] = Field(description="unit of the table's t: 'time' (L/c) or 'periods' "
                                                               "(forcing periods of the scene)")
    variable: str = Field("a", description="NPZ / netCDF: name of the value array (t by s); the grids are 's', 't'")
    time_factor: float = Field(1.0, gt=0, le=1e12, description="the table's t times this is in time_units (an SI "
                                                               "file's seconds become L/c with c/L)")


class ActuationComponent(StrictModel):
    """One term of a composed actuation (docs/actuation.md §1-§3); the components add up.

    ``shape`` is a travelling ``wave`` ``A e(s) r(t) cos[2π n_w (s ∓ v t) + φ]``, a constant
    ``bias`` ``A e(s) r(t)`` or a ``table`` ``A e(s) r(t) a(s, t)``; ``mode`` says what it drives
    (as :class:`Actuation`, plus ``damped_curvature``), ``axis`` about which local axis
    (``b``, in the plane; ``n``, out of it, 3D only).
    """

    shape: Literal["wave", "bias", "table"] = "wave"
    mode: ActuationMode = "torque"
    axis: Literal["b", "n"] = Field("b", description="local axis: b (bending in the plane) or n (out of the plane, 3D)")
    amplitude: float = Field(1.0, ge=-1e7, le=1e7, description="A, in the mode's unit (signed: a bias turns)",
                             json_schema_extra={"unit": "mode"})
    n_w: float = Field(1.0, gt=0, le=100.0, description="wave: number of waves on the body")
    speed: float = Field(1.0, ge=0, le=100.0, description="wave: its speed along the body, units of c",
                         json_schema_extra={"unit": "m/s"})
    phase: float = Field(0.0, ge=-1e3, le=1e3, description="wave: phase offset, radians")
    direction: Literal["tail_to_head", "head_to_tail"] = "tail_to_head"
    envelope: Optional[list[list[float]]] = Field(None, description="knots [[s, a], ...] of the envelope e(s)")
    envelope_kind: Literal["linear", "spline"] = Field(
        "linear", description="linear: piecewise linear between the knots; spline: the natural cubic spline "
                              "through them (C²)")
    ramp_periods: float = Field(0.0, ge=0, le=1e4, description="start: r(t) rises from 0 to 1 over this many "
                                                               "periods of the scene")
    ramp: Literal["smooth", "linear"] = Field("smooth", description="r(t): (1 - cos(π t/T_r))/2 or t/T_r")
    table: Optional[ActuationTable] = Field(None, description="shape = 'table': the table a(s, t)")

    @model_validator(mode="after")
    def _check_component(self) -> "ActuationComponent":
        problem = _envelope_problem(self.envelope)
        if problem:
            raise ValueError(problem)
        if (self.shape == "table") != (self.table is not None):
            raise ValueError("shape = 'table' needs a [actuation.components.table], and only it takes one")
        return self

    @property
    def frequency(self) -> float:
        """n_w v: waves per time unit passing a section (0 for a bias or a table)."""
        return self.n_w * self.speed if self.shape == "wave" else 0.0


class ProprioceptiveControl(StrictModel):
    """The built-in proprioceptive controller (docs/actuation.md §6, :mod:`fem_rod.physics.control`)."""

    mode: ActuationMode = Field("curvature", description="what the activation drives (as a component's mode)")
    axis: Literal["b", "n"] = "b"
    amplitude: float = Field(5.0, ge=-1e7, le=1e7, description="A: the activation of a switched unit, in the mode's unit",
                             json_schema_extra={"unit": "mode"})
    segments: int = Field(12, ge=2, le=1000, description="number of units along the body")
    field_offset: float = Field(0.0, ge=-1.0, le=1.0, description="δ: start of a unit's receptive field from its "
                                                                 "centre, body lengths (> 0 ahead, towards the head)",
                                json_schema_extra={"unit": "m"})
    field_length: float = Field(0.1, gt=0, le=1.0, description="ℓ: length of the receptive field, body lengths",
                                json_schema_extra={"unit": "m"})
    threshold: float = Field(1.0, gt=0, le=1e6, description="θ: sensed curvature (1/L) that switches a unit",
                             json_schema_extra={"unit": "1/m"})
    switch: Literal["hysteresis", "sigmoid"] = Field("hysteresis", description="bistable switch or tanh(K/θ)")
    head: Literal["pacemaker", "self"] = Field("self", description="the head units: a square-wave pacemaker of "
                                                                   "head_frequency, or a self-oscillator")
    head_fraction: float = Field(0.1, ge=0, le=0.5, description="the head region, body lengths from s = 1",
                                 json_schema_extra={"unit": "m"})
    head_frequency: float = Field(1.0, gt=0, le=1e3, description="pacemaker frequency, 1/time",
                                  json_schema_extra={"unit": "Hz"})
    head_threshold: float = Field(3.0, gt=0, le=1e6, description="self-oscillating head: the curvature (1/L) it bends "
                                                                 "to before it switches",
                                  json_schema_extra={"unit": "1/m"})
    muscle_time: float = Field(0.1, ge=0, le=1e3, description="τ_m: the activation relaxes to its switch in this time",
                               json_schema_extra={"unit": "s"})


# Fields of the single-wave [actuation] table that a list of components replaces.
SINGLE_WAVE_FIELDS = ("mode", "amplitude", "phase", "envelope", "ramp_periods", "out_of_plane")


class Actuation(StrictModel):
    """Travelling wave of muscle action, ``A(s) cos[2π n_w (s ∓ t) + phase]`` (docs/theory/actuation.md#theory-torque-wave).

    ``direction`` says which way the wave travels along the body: ``tail_to_head``
    (``s - t``, the paper's formula; the default) or ``head_to_tail`` (``s + t``).
    Strides and the curvature-wave direction are measured relative to it.

    ``mode`` says what the wave drives:

    * ``torque``: a distributed torque density ``Q b`` in the moment balance (the paper);
    * ``active_moment``: an internal muscle moment ``M_a`` between neighbouring sections,
      so ``M = EI (Ω_b + α ∂Ω_b/∂t) - M_a`` (PyElastica's muscle couples);
    * ``curvature``: a preferred curvature ``κ0``, ``M = EI (Ω_b - κ0 + α ∂Ω_b/∂t)``
      (Hu et al. 2009; Alben 2013).

    * ``damped_curvature``: ``M = EI (Ω_b - κ0) + α EI (∂Ω_b/∂t - ∂κ0/∂t)`` (docs/actuation.md §1).

    ``amplitude`` is then ``Q~``, ``M_a/(m L c²)`` or ``κ0 L`` respectively.

    ``components`` (``[[actuation.components]]``) and ``controller`` (``[actuation.controller]``)
    replace the single wave by a sum of components and a proprioceptive controller
    (docs/actuation.md); ``n_w`` and ``direction`` then set the period and the direction strides
    are measured in.
    """

    mode: ActuationMode = "torque"
    amplitude: float = Field(66.0, ge=0, le=1e7, description="wave amplitude (Q~ for the torque mode), a "
                                                              "magnitude: a sign change is a phase of π",
                             json_schema_extra={"unit": "mode"})
    n_w: float = Field(1.0, gt=0, le=100.0, description="number of waves on the body")
    phase: float = Field(0.0, ge=-1e3, le=1e3, description="phase offset of the wave, radians")
    direction: Literal["tail_to_head", "head_to_tail"] = Field(
        "tail_to_head", description="the way the wave travels: tail_to_head (s - t) or head_to_tail (s + t)")
    envelope: Optional[list[list[float]]] = Field(
        None, description="amplitude envelope as knots [[s, a], ...] with s in [0, 1], piecewise linear; before "
                          "the first knot and after the last it holds the end values; a factor a < 0 reverses "
                          "the wave there (a local phase of π), allowed on purpose")
    ramp_periods: float = Field(0.0, ge=0, le=1e4, description="smooth start: amplitude ramps up over this many periods")
    out_of_plane: float = Field(0.0, ge=-1e3, le=1e3, description="3D only: amplitude ratio of a torque about n")
    controller: Optional[ProprioceptiveControl] = Field(
        None, description="the built-in proprioceptive controller ([actuation.controller]); it replaces the "
                          "single wave and adds to the components")
    components: Optional[list[ActuationComponent]] = Field(
        None, description="a list of components that add up ([[actuation.components]], docs/actuation.md); "
                          "it replaces the single wave (n_w and direction then set the period and the "
                          "direction strides are measured in)")

    @model_validator(mode="before")
    @classmethod
    def _period_of_components(cls, data):
        """With components and no n_w (direction) of its own: those of the first wave (stored explicitly,
        so that a scene written back to TOML means the same)."""
        if isinstance(data, dict) and isinstance(data.get("components"), list):
            waves = [c for c in data["components"] if isinstance(c, dict) and c.get("shape", "wave") == "wave"]
            if waves and "n_w" not in data:
                n_w, speed = waves[0].get("n_w", 1.0), waves[0].get("speed", 1.0)
                if isinstance(n_w, (int, float)) and isinstance(speed, (int, float)) and n_w * speed > 0:
                    data = {**data, "n_w": float(n_w * speed)}
            if waves and "direction" not in data and waves[0].get("direction") in ("tail_to_head", "head_to_tail"):
                data = {**data, "direction": waves[0]["direction"]}
        return data

    @model_validator(mode="after")
    def _check_envelope(self) -> "Actuation":
        problem = _envelope_problem(self.envelope)
        if problem:
            raise ValueError(problem)
        if self.components is not None and not self.components:
            raise ValueError("actuation.components is empty: give at least one [[actuation.components]] "
                             "table, or leave the list out for the single wave")
        if self.components is not None or self.controller is not None:
            # the keys given, not their values: an explicit default (mode = "torque") would be dropped too
            clash = [name for name in SINGLE_WAVE_FIELDS if name in self.model_fields_set]
            if clash:
                raise ValueError(f"actuation: {', '.join(clash)} belong to the single wave; with "
                                 f"[[actuation.components]] or [actuation.controller] give them per component")
        return self

    @property
    def period(self) -> float:
        """1/n_w (with components, n_w defaults to n_w·speed of the first wave)."""
        return 1.0 / self.n_w

    @property
    def max_waves(self) -> float:
        """The most waves on the body of any component (the mesh must resolve them)."""
        if self.components is None:
            return self.n_w
        return max([c.n_w for c in self.components if c.shape == "wave"] + [1.0])



class InitialState(StrictModel):
    """Straight start (docs/theory/rod.md#theory-initial-state), at rest or with a rigid or modal velocity."""

    shape: Literal["straight", "natural"] = Field(
        "straight", description="start straight, or in the stress-free shape of body.natural_curvature")
    heading: float = Field(0.0, ge=-360, le=360, description="angle of the body axis (tail to head) from x, degrees",
                           json_schema_extra={"unit": "degrees"})
    velocity: list[float] = Field(default_factory=lambda: [0.0, 0.0],
                                  description="rigid translation velocity [vx, vy] or [vx, vy, vz], units of c",
                                  json_schema_extra={"unit": "m/s"})
    spin: float = Field(0.0, ge=-1e4, le=1e4, description="rigid angular velocity about the centre (about z or spin_axis), rad per L/c",
                        json_schema_extra={"unit": "rad/s"})
    mode: int = Field(0, ge=0, le=3, description="free–free bending mode (1..3) of a lateral velocity profile; 0 for none")
    mode_velocity: float = Field(0.0, ge=-1e3, le=1e3, description="peak lateral speed of that mode, units of c",
                                 json_schema_extra={"unit": "m/s"})
    spin_axis: Optional[list[float]] = Field(
        None, description="axis [x, y, z] of the rigid spin through the centre (default z, the ground normal; "
                          "any other axis needs dim = 3)")
    mode_direction: Optional[list[float]] = Field(
        None, description="direction [x, y, z] of the modal velocity; its part along the body axis is removed "
                          "(default the in-plane normal; out of the plane needs dim = 3)")
    twist_mode: int = Field(0, ge=0, le=3, description="3D: free–free torsion mode cos(kπ s/L) (1..3) of the "
                                                       "angular velocity about the body axis; 0 for none")
    twist_velocity: float = Field(0.0, ge=-1e4, le=1e4, description="peak angular velocity of that torsion mode, "
                                                                     "rad per L/c", json_schema_extra={"unit": "rad/s"})

    @model_validator(mode="after")
    def _check_velocity(self) -> "InitialState":
        if len(self.velocity) not in (2, 3):
            raise ValueError("velocity must have 2 or 3 components")
        if not all(math.isfinite(v) for v in self.velocity):
            raise ValueError("velocity components must be finite")
        if self.mode == 0 and self.mode_velocity != 0.0:
            raise ValueError("mode_velocity needs mode = 1, 2 or 3")
        if self.twist_mode == 0 and self.twist_velocity != 0.0:
            raise ValueError("twist_velocity needs twist_mode = 1, 2 or 3")
        heading = math.radians(self.heading)
        axis = (math.cos(heading), math.sin(heading), 0.0)
        for name in ("spin_axis", "mode_direction"):
            vector = getattr(self, name)
            if vector is None:
                continue
            if len(vector) != 3 or not all(math.isfinite(v) for v in vector):
                raise ValueError(f"{name} must have 3 finite components [x, y, z]")
            norm = math.sqrt(sum(v * v for v in vector))
            if norm == 0.0:
                raise ValueError(f"{name} must not be the zero vector")
            if name == "mode_direction":
                along = sum(v * a for v, a in zip(vector, axis))
                if math.sqrt(max(norm * norm - along * along, 0.0)) < 1e-6 * norm:
                    raise ValueError("mode_direction must not be parallel to the body axis (heading)")
        return self

    @property
    def is_planar(self) -> bool:
        """True when the initial state stays in the ground plane (spin about z, in-plane mode, no twist)."""
        spin_planar = self.spin_axis is None or self.spin == 0.0 or (
            self.spin_axis[0] == 0.0 and self.spin_axis[1] == 0.0)
        mode_planar = self.mode_direction is None or self.mode == 0 or self.mode_direction[2] == 0.0
        return spin_planar and mode_planar and self.twist_mode == 0


def _vector3(value: Optional[list[float]], name: str) -> None:
    if value is not None and (len(value) != 3 or not all(math.isfinite(v) for v in value)):
        raise ValueError(f"{name} must have 3 finite components [x, y, z]")


class EndCondition(StrictModel):
    """What holds one end of the rod (docs/theory/rod.md#theory-boundary-conditions).

    * ``free``: ``T = 0``, ``M = 0``, or the given end ``force``/``moment``;
    * ``pinned``: the end point is held at ``position`` (default: where it starts), ``M = 0`` (or ``moment``);
    * ``clamped``: position and orientation are held (the orientation it starts with);
    * ``prescribed``: the end point moves as ``position + velocity t + amplitude sin(2π frequency t)``,
      with its orientation held when ``hold_orientation`` (a moving clamp).

    End loads (free or pinned ends) are ``dead`` (global components) or ``follower``
    (components in the end's local frame τ, n, b), ramped up with the load factor of
    a static solve.
    """

    kind: Literal["free", "pinned", "clamped", "prescribed"] = "free"
    position: Optional[list[float]] = Field(None, description="held end position [x, y, z] (default: initial)",
                                            json_schema_extra={"unit": "m"})
    velocity: Optional[list[float]] = Field(None, description="prescribed: constant end velocity [vx, vy, vz]",
                                            json_schema_extra={"unit": "m/s"})
    amplitude: Optional[list[float]] = Field(None, description="prescribed: oscillation amplitude [ax, ay, az]",
                                             json_schema_extra={"unit": "m"})
    frequency: float = Field(0.0, ge=0, le=1e4, description="prescribed: oscillation frequency, per time unit",
                             json_schema_extra={"unit": "Hz"})
    hold_orientation: bool = Field(True, description="prescribed: keep the end's initial orientation")
    force: Optional[list[float]] = Field(None, description="end force [Fx, Fy, Fz] (free end)",
                                         json_schema_extra={"unit": "N"})
    moment: Optional[list[float]] = Field(None, description="end moment [Mx, My, Mz] (free or pinned end)",
                                          json_schema_extra={"unit": "N m"})
    load: Literal["dead", "follower"] = Field("dead", description="end loads fixed in space, or turning with the end")

    @model_validator(mode="after")
    def _check(self) -> "EndCondition":
        for name in ("position", "velocity", "amplitude", "force", "moment"):
            _vector3(getattr(self, name), name)
        if self.force is not None and self.kind != "free":
            raise ValueError(f"an end force needs kind = 'free' (this end is {self.kind!r})")
        if self.moment is not None and self.kind not in ("free", "pinned"):
            raise ValueError(f"an end moment needs kind = 'free' or 'pinned' (this end is {self.kind!r})")
        moving = self.velocity is not None or self.amplitude is not None or self.frequency != 0.0
        if moving and self.kind != "prescribed":
            raise ValueError("velocity, amplitude and frequency need kind = 'prescribed'")
        if (self.amplitude is None) != (self.frequency == 0.0) and self.kind == "prescribed":
            raise ValueError("give amplitude and frequency together for an oscillating end")
        return self

    @property
    def is_free(self) -> bool:
        return self.kind == "free" and self.force is None and self.moment is None


class Ends(StrictModel):
    """End conditions at the tail (s = 0) and head (s = L), docs/theory/rod.md#theory-boundary-conditions; a plain string is the kind."""

    tail: EndCondition = Field(default_factory=EndCondition)
    head: EndCondition = Field(default_factory=EndCondition)

    @field_validator("tail", "head", mode="before")
    @classmethod
    def _kind_shorthand(cls, value):
        return {"kind": value} if isinstance(value, str) else value

    @property
    def free(self) -> bool:
        return self.tail.is_free and self.head.is_free


class Loads(StrictModel):
    """Distributed loads besides ground friction and muscles."""

    gravity: Optional[list[float]] = Field(
        None, description="body force per unit mass [gx, gy, gz] in units of c²/L (e.g. [0, 0, -9.81 L/c²])",
        json_schema_extra={"unit": "m/s^2"})

    @model_validator(mode="after")
    def _check(self) -> "Loads":
        _vector3(self.gravity, "gravity")
        return self


class Numerics(StrictModel):
    """Discretisation: nodes along the body, time step and scheme, Newton controls."""

    N: int = Field(50, ge=2, le=20000, description="number of nodes along the body (the paper's N_p; each solver "
                                                    "needs at least 3, an actuated body 3 cells per wave)")
    dt: float = Field(0.005, gt=0, le=10.0, description="time step, units of L/c (the default suits unforced "
                                                         "reference cases; forced runs need T/8 or finer, and the "
                                                         "demo scenes use T/50 from the convergence study)",
                      json_schema_extra={"unit": "s"})
    scheme: Literal["backward_euler", "bdf2"] = Field("bdf2", description="time scheme (see fem_rod.time_schemes)")
    newton_tol: float = Field(1e-9, gt=0, le=1e-2, description="Newton tolerance on the scaled full (undamped) "
                                                                "Newton step, per unknown class")
    residual_tol: float = Field(1e-8, gt=0, le=1e-2, description="Newton tolerance on the scaled residual "
                                                                 "max_i |R_i| / Σ_j |J_ij| (|y_j| + 1); a step "
                                                                 "converges when both tests pass")
    newton_max_iter: int = Field(25, ge=1, le=500, description="Newton iterations before a step counts as failed")
    max_halvings: int = Field(10, ge=0, le=30, description="how often a failed step may be halved")
    output_every: int = Field(1, ge=1, le=100000, description="record every n-th step")
    adaptive: bool = Field(False, description="adapt the time step to numerics.step_tol (dt is the first step)")
    step_tol: float = Field(1e-2, gt=0, le=1.0, description="adaptive: largest scaled change of a step from its "
                                                             "predictor (the local error proxy)")
    dt_min: float = Field(1e-7, gt=0, le=1.0, description="adaptive: smallest step before the run fails",
                          json_schema_extra={"unit": "s"})
    dt_max: Optional[float] = Field(None, gt=0, le=10.0, description="adaptive: largest step (default 4 dt)",
                                    json_schema_extra={"unit": "s"})
    fem_elements: Literal["P1-DG0", "P2-DG1"] = Field(
        "P1-DG0", description="FEM element family: degree of position, angle and moment - force (docs/theory/fem.md#theory-fem-elements)")
    linear_solver: Literal["petsc", "mumps"] = Field(
        "petsc", description="FEM LU: PETSc's own LU (natural ordering, zero-pivot fix; falls back to "
                             "MUMPS if it fails) or MUMPS")


class Run(StrictModel):
    """How long to run and how to measure (docs/theory/rod.md#theory-observables, docs/theory/steady_states.md#theory-steady-states)."""

    periods: float = Field(20.0, gt=0, le=1e5, description="duration in forcing periods (time units if no actuation)")
    measure_periods: int = Field(4, ge=1, le=10000, description="periods at the end over which observables are measured")
    protocol: Literal["finite", "steady"] = Field("finite", description="finite run from rest, or periodic steady state")
    steady_tol: float = Field(1e-3, gt=0, le=1.0, description="relative periodicity residual that counts as steady")
    mode: Literal["dynamic", "static"] = Field(
        "dynamic", description="time integration, or a static solve by load stepping (no inertia, no damping)")
    load_steps: int = Field(20, ge=1, le=100000, description="static: equal steps of the load factor from 0 to 1")


class Scales(StrictModel):
    """The physical scales behind the dimensionless scene (all 1 for a dimensionless scene)."""

    length: float = Field(1.0, gt=0, description="body length L, m")
    mass_per_length: float = Field(1.0, gt=0, description="m, kg/m")
    speed: float = Field(1.0, gt=0, description="torque-wave speed c (or a reference speed), m/s")
    gravity: float = Field(1.0, gt=0, description="g, m/s²")
    units: Literal["SI", "dimensionless"] = "dimensionless"

    @property
    def time(self) -> float:
        return self.length / self.speed

    @property
    def force(self) -> float:
        return self.mass_per_length * self.speed ** 2


class Scene(StrictModel):
    """A complete scene; ``ground`` and ``actuation`` are ``None`` when absent."""

    name: str = "scene"
    description: str = ""
    dim: Literal[2, 3] = 2
    body: Body = Field(default_factory=Body)
    ground: Optional[Ground] = None
    environment: Optional[Environment] = None      # absent: the flat, uniform plane of docs/theory/environment.md#theory-env-default
    actuation: Optional[Actuation] = None
    initial: InitialState = Field(default_factory=InitialState)
    ends: Ends = Field(default_factory=Ends)
    loads: Loads = Field(default_factory=Loads)
    numerics: Numerics = Field(default_factory=Numerics)
    run: Run = Field(default_factory=Run)
    scales: Scales = Field(default_factory=Scales)

    @model_validator(mode="after")
    def _check_shape_and_plane(self) -> "Scene":
        kappa0 = self.body.natural_curvature
        if self.initial.shape == "natural" and kappa0 is None:
            raise ValueError("initial.shape = 'natural' needs body.natural_curvature")
        if self.dim == 2 and kappa0 is not None and (kappa0[0] != 0.0 or kappa0[1] != 0.0):
            raise ValueError("body.natural_curvature of a planar scene (dim = 2) has only the Ω_b component")
        return self

    @field_validator("initial")
    @classmethod
    def _planar_initial_state(cls, initial: InitialState, info: ValidationInfo) -> InitialState:
        if info.data.get("dim") == 2 and not initial.is_planar:
            raise ValueError("a spin axis other than z, an out-of-plane mode_direction or a twist mode needs dim = 3")
        return initial

    @property
    def obstacles(self):
        """The ``[environment.obstacles]`` table, or None."""
        return self.environment.obstacles if self.environment is not None else None

    @property
    def period(self) -> float:
        """Forcing period T = 1/n_w; one time unit when nothing forces the rod."""
        return self.actuation.period if self.actuation is not None else 1.0

    @property
    def duration(self) -> float:
        return self.run.periods * self.period

    @property
    def n_steps(self) -> int:
        """Number of time steps; the duration is rounded to a whole number of steps."""
        return max(1, int(round(self.duration / self.numerics.dt)))

    @property
    def time_step(self) -> float:
        """The fixed step a run takes: the duration over :attr:`n_steps` (``numerics.dt`` rounded to fit)."""
        return self.duration / self.n_steps
