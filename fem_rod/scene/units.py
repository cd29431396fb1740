"""SI scene files and their dimensionless groups (MODEL.md §1).

An SI scene file (``units = "SI"``) is validated against the models below and
converted into the dimensionless :class:`~fem_rod.scene.model.Scene` with the
scales ``L`` (body length), ``m`` (mass per length) and ``c`` (torque-wave
speed, or ``scales.speed`` when nothing is actuated, else the bending speed
``sqrt(EI/(m L²))``):

    α~ = α c/L,  EI~ = EI/(m L² c²),  Q~ = Q_amp/(m c²),  κ1 = μ_τ/μ_n,
    κ2 = g L μ_n/c²,  EA~ = EA/(m c²),  GJ~ = GJ/(m L² c²),  ε_v~ = ε_v/c,
    I~ = ρI/(m L²),  J~ = ρJ/(m L²),  Ω0~ = Ω0 L,  Δt~ = Δt c/L.

Defaults: a value an SI file leaves out takes the *dimensionless* default
(``EA~ = 1e4``, ``Δt~ = 0.005``, ...), so an SI scene and its dimensionless twin
agree; ``fem-rod describe`` marks such values. A validation error is reported in
the units of the file: :func:`si_equivalent` maps a field of the dimensionless
scene back to the SI key the user wrote, with its conversion factor and unit.
"""
from __future__ import annotations

import math
from typing import Literal, Optional

from pydantic import Field, model_validator

from fem_rod.scene.environment_units import environment_si_equivalent, environment_to_dimensionless
from fem_rod.scene.model import (Actuation, Body, Ends, Ground, InitialState, Loads, Numerics, Run,
                                 Scales, Scene, StrictModel)
from fem_rod.scene.actuation_units import (ComponentSI, ControllerSI, actuation_si_equivalent, actuation_speed,
                                           amplitude_scale, composed_actuation_to_dimensionless)


class BodySI(StrictModel):
    length: float = Field(gt=0, le=1e4, description="body length L, m")
    mass_per_length: float = Field(gt=0, le=1e6, description="mass per unstretched length m, kg/m")
    EI: float = Field(gt=0, le=1e12, description="bending stiffness, N m²")
    EA: Optional[float] = Field(None, gt=0, le=1e15, description="axial stiffness, N (default EA~ = 1e4, "
                                                                 "i.e. 1e4 m c²)")
    inextensible: bool = False
    GJ: Optional[float] = Field(None, gt=0, le=1e12, description="torsional stiffness, N m²")
    alpha: float = Field(0.0, ge=0, le=1e6, description="Kelvin–Voigt damping time of bending, s")
    alpha_axial: float = Field(0.0, ge=0, le=1e6, description="Kelvin–Voigt damping time of the axial strain, s")
    moment_balance: Literal["tjavaras", "kirchhoff"] = "tjavaras"
    radius: Optional[float] = Field(None, gt=0, le=1e3, description="cross-section radius, m (drawing only)")
    natural_curvature: Optional[list[float]] = Field(
        None, description="stress-free Darboux vector [Ω_τ, Ω_n, Ω_b], 1/m (planar scenes: Ω_b only)")
    rotary_inertia: Optional[float] = Field(
        None, gt=0, le=1e9, description="3D: polar rotary inertia per unit length ρJ about τ, kg m")
    bending_inertia: float = Field(
        0.0, ge=0, le=1e9, description="rotary inertia of the sections about n and b per unit length ρI, kg m "
                                       "(a Rayleigh rod; FEM solvers only)")


class GroundSI(StrictModel):
    mu_n: float = Field(gt=0, le=1e3, description="normal (lateral) friction coefficient")
    mu_t: Optional[float] = Field(None, ge=0, le=1e3, description="tangential friction coefficient")
    mu_f: Optional[float] = Field(None, ge=0, le=1e3, description="forward (towards the head) coefficient")
    mu_b: Optional[float] = Field(None, ge=0, le=1e3, description="backward (towards the tail) coefficient")
    g: float = Field(9.81, gt=0, le=1e3, description="gravity, m/s²")
    eps_v: float = Field(1e-3, gt=0, le=1e3, description="friction regularisation speed, m/s")


class ActuationSI(StrictModel):
    mode: Literal["torque", "active_moment", "curvature", "damped_curvature"] = "torque"
    amplitude: Optional[float] = Field(None, ge=0, le=1e9, description="N m/m (torque), N m (active moment) or 1/m "
                                                                       "(curvature)")
    wave_speed: Optional[float] = Field(None, gt=0, le=1e4, description="wave speed c, m/s (with components: "
                                                                        "default the first wave's speed)")
    n_w: float = Field(1.0, gt=0, le=100.0)
    phase: float = Field(0.0, ge=-1e3, le=1e3)
    direction: Literal["tail_to_head", "head_to_tail"] = "tail_to_head"
    envelope: Optional[list[list[float]]] = None
    ramp_periods: float = Field(0.0, ge=0, le=1e4)
    out_of_plane: float = Field(0.0, ge=-1e3, le=1e3)
    # Composed actuation in SI units (fem_rod/scene/actuation_units.py, docs/actuation.md §9).
    components: Optional[list[ComponentSI]] = None
    controller: Optional[ControllerSI] = None

    @model_validator(mode="after")
    def _single_or_composed(self) -> "ActuationSI":
        composed = self.components is not None or self.controller is not None
        if not composed and self.amplitude is None:
            raise ValueError("amplitude: required for the single wave (or give [[actuation.components]])")
        if not composed and self.wave_speed is None:
            raise ValueError("wave_speed: required for the single wave, m/s")
        clash = [name for name in ("mode", "amplitude", "phase", "envelope", "ramp_periods", "out_of_plane")
                 if composed and name in self.model_fields_set]
        if clash:
            raise ValueError(f"actuation: {', '.join(clash)} belong to the single wave; with "
                             f"[[actuation.components]] or [actuation.controller] give them per component")
        return self


class InitialSI(StrictModel):
    heading: float = Field(0.0, ge=-360, le=360, description="degrees")
    velocity: list[float] = Field(default_factory=lambda: [0.0, 0.0], description="m/s")
    spin: float = Field(0.0, ge=-1e6, le=1e6, description="rad/s")
    mode: int = Field(0, ge=0, le=3)
    mode_velocity: float = Field(0.0, ge=-1e6, le=1e6, description="m/s")
    # Dimensionless already (a choice, directions, a mode number) or an angular rate; see InitialState.
    shape: Literal["straight", "natural"] = "straight"
    spin_axis: Optional[list[float]] = None
    mode_direction: Optional[list[float]] = None
    twist_mode: int = Field(0, ge=0, le=3)
    twist_velocity: float = Field(0.0, ge=-1e6, le=1e6, description="rad/s")


class NumericsSI(Numerics):
    dt: Optional[float] = Field(None, gt=0, le=1e4, description="time step, s (default Δt~ = 0.005 L/c)")
    dt_min: Optional[float] = Field(None, gt=0, le=1e4, description="adaptive: smallest step, s "
                                                                    "(default 1e-7 L/c)")
    dt_max: Optional[float] = Field(None, gt=0, le=1e4, description="adaptive: largest step, s (default 4 dt)")


class ScalesSI(StrictModel):
    speed: Optional[float] = Field(None, gt=0, le=1e6, description="reference speed when nothing is actuated, m/s")


class SceneSI(StrictModel):
    units: Literal["SI"]
    name: str = "scene"
    description: str = ""
    dim: Literal[2, 3] = 2
    body: BodySI
    ground: Optional[GroundSI] = None
    actuation: Optional[ActuationSI] = None
    initial: InitialSI = Field(default_factory=InitialSI)
    ends: Ends = Field(default_factory=Ends)
    loads: Loads = Field(default_factory=Loads)
    numerics: NumericsSI = Field(default_factory=NumericsSI)
    run: Run = Field(default_factory=Run)
    scales: ScalesSI = Field(default_factory=ScalesSI)
    environment: Optional[dict] = Field(None, description="the [environment] table in SI units "
                                                          "(fem_rod/scene/environment_units.py)")


def si_to_dimensionless(si: SceneSI) -> dict:
    """The canonical (dimensionless) scene as a plain dict, ready for :class:`Scene`."""
    b = si.body
    L, m = b.length, b.mass_per_length
    c = _speed(si)
    g = si.ground.g if si.ground is not None else 9.81
    stiffness = m * L ** 2 * c ** 2
    out: dict = {
        "name": si.name, "description": si.description, "dim": si.dim,
        "body": {
            "EI": b.EI / stiffness, "inextensible": b.inextensible,
            "alpha": b.alpha * c / L, "alpha_axial": b.alpha_axial * c / L,
            "moment_balance": b.moment_balance, "bending_inertia": b.bending_inertia / (m * L ** 2),
        },
        "initial": {
            "heading": si.initial.heading, "velocity": [v / c for v in si.initial.velocity],
            "spin": si.initial.spin * L / c, "mode": si.initial.mode,
            "mode_velocity": si.initial.mode_velocity / c, "shape": si.initial.shape,
            "spin_axis": si.initial.spin_axis, "mode_direction": si.initial.mode_direction,
            "twist_mode": si.initial.twist_mode, "twist_velocity": si.initial.twist_velocity * L / c,
        },
        "ends": {name: _end_to_dimensionless(getattr(si.ends, name), L, m, c) for name in ("tail", "head")},
        "loads": {} if si.loads.gravity is None else {"gravity": [g_i * L / c ** 2 for g_i in si.loads.gravity]},
        "numerics": {key: value if key not in ("dt", "dt_min", "dt_max") else value * c / L
                     for key, value in si.numerics.model_dump(exclude_none=True).items()},
        "run": si.run.model_dump(),
        "scales": {"length": L, "mass_per_length": m, "speed": c, "gravity": g, "units": "SI"},
    }
    if b.EA is not None:
        out["body"]["EA"] = b.EA / (m * c ** 2)
    if b.GJ is not None:
        out["body"]["GJ"] = b.GJ / stiffness
    if b.natural_curvature is not None:
        out["body"]["natural_curvature"] = [k * L for k in b.natural_curvature]
    if b.rotary_inertia is not None:
        out["body"]["rotary_inertia"] = b.rotary_inertia / (m * L ** 2)
    if b.radius is not None:
        out["body"]["radius"] = b.radius / L
    if si.ground is not None:
        gr = si.ground
        ground = {"kappa2": g * L * gr.mu_n / c ** 2, "eps_v": gr.eps_v / c}
        if gr.mu_t is not None:
            ground["kappa1"] = gr.mu_t / gr.mu_n
        if gr.mu_f is not None:
            ground["kappa1_forward"] = gr.mu_f / gr.mu_n
        if gr.mu_b is not None:
            ground["kappa1_backward"] = gr.mu_b / gr.mu_n
        out["ground"] = ground
    if si.environment is not None:
        out["environment"] = environment_to_dimensionless(si.environment, L, m, c, g)
    if si.actuation is not None and (si.actuation.components is not None or si.actuation.controller is not None):
        out["actuation"] = composed_actuation_to_dimensionless(si.actuation, L, m, c)
    elif si.actuation is not None:
        a = si.actuation
        amplitude_scale = _amplitude_scale(a.mode, L, m, c)[0]
        out["actuation"] = {
            "mode": a.mode, "amplitude": a.amplitude / amplitude_scale, "n_w": a.n_w, "phase": a.phase,
            "direction": a.direction,
            "envelope": a.envelope, "ramp_periods": a.ramp_periods, "out_of_plane": a.out_of_plane,
        }
    return out


def _end_to_dimensionless(end, L: float, m: float, c: float) -> dict:
    """SI end condition (m, m/s, Hz, N, N m) in units of L, c, L/c, m c², m L c²."""
    out = end.model_dump(exclude_none=True)
    scale = {"position": L, "velocity": c, "amplitude": L, "force": m * c ** 2, "moment": m * L * c ** 2}
    for key, unit in scale.items():
        if key in out:
            out[key] = [v / unit for v in out[key]]
    out["frequency"] = end.frequency * L / c
    return out


# The unit of each SI file key (for messages: an SI value is quoted with its unit).
SI_UNITS: dict[tuple[str, ...], str] = {
    ("body", "length"): "m", ("body", "mass_per_length"): "kg/m", ("body", "EI"): "N m^2", ("body", "EA"): "N",
    ("body", "GJ"): "N m^2", ("body", "alpha"): "s", ("body", "alpha_axial"): "s", ("body", "radius"): "m",
    ("body", "natural_curvature"): "1/m", ("body", "rotary_inertia"): "kg m", ("body", "bending_inertia"): "kg m",
    ("ground", "g"): "m/s^2", ("ground", "eps_v"): "m/s", ("actuation", "wave_speed"): "m/s",
    ("initial", "heading"): "degrees", ("initial", "velocity"): "m/s", ("initial", "spin"): "rad/s",
    ("initial", "mode_velocity"): "m/s", ("initial", "twist_velocity"): "rad/s", ("numerics", "dt"): "s", ("numerics", "dt_min"): "s",
    ("numerics", "dt_max"): "s", ("scales", "speed"): "m/s",
}


def si_equivalent(loc: tuple[str, ...], si: SceneSI) -> Optional[tuple[tuple[str, ...], float, str]]:
    """(SI key, factor, unit) of a field of the dimensionless scene made from ``si``: SI value = factor ×
    dimensionless value. None for a field that the SI file does not hold under another unit."""
    b = si.body
    L, m = b.length, b.mass_per_length
    c = _speed(si)
    g = si.ground.g if si.ground is not None else 9.81
    mu_n = si.ground.mu_n if si.ground is not None else 1.0
    time, stiffness = L / c, m * L ** 2 * c ** 2
    table: dict[tuple[str, ...], tuple[tuple[str, ...], float, str]] = {
        ("body", "EI"): (("body", "EI"), stiffness, "N m^2"),
        ("body", "EA"): (("body", "EA"), m * c ** 2, "N"),
        ("body", "GJ"): (("body", "GJ"), stiffness, "N m^2"),
        ("body", "alpha"): (("body", "alpha"), time, "s"),
        ("body", "alpha_axial"): (("body", "alpha_axial"), time, "s"),
        ("body", "radius"): (("body", "radius"), L, "m"),
        ("body", "natural_curvature"): (("body", "natural_curvature"), 1.0 / L, "1/m"),
        ("body", "rotary_inertia"): (("body", "rotary_inertia"), m * L ** 2, "kg m"),
        ("body", "bending_inertia"): (("body", "bending_inertia"), m * L ** 2, "kg m"),
        ("ground", "kappa2"): (("ground", "mu_n"), c ** 2 / (g * L), ""),
        ("ground", "kappa1"): (("ground", "mu_t"), mu_n, ""),
        ("ground", "kappa1_forward"): (("ground", "mu_f"), mu_n, ""),
        ("ground", "kappa1_backward"): (("ground", "mu_b"), mu_n, ""),
        ("ground", "eps_v"): (("ground", "eps_v"), c, "m/s"),
        ("numerics", "dt"): (("numerics", "dt"), time, "s"),
        ("numerics", "dt_min"): (("numerics", "dt_min"), time, "s"),
        ("numerics", "dt_max"): (("numerics", "dt_max"), time, "s"),
        ("initial", "velocity"): (("initial", "velocity"), c, "m/s"),
        ("initial", "spin"): (("initial", "spin"), c / L, "rad/s"),
        ("initial", "mode_velocity"): (("initial", "mode_velocity"), c, "m/s"),
        ("initial", "twist_velocity"): (("initial", "twist_velocity"), c / L, "rad/s"),
        ("loads", "gravity"): (("loads", "gravity"), c ** 2 / L, "m/s^2"),
    }
    if si.actuation is not None and si.actuation.amplitude is not None:
        scale, unit = _amplitude_scale(si.actuation.mode, L, m, c)
        table[("actuation", "amplitude")] = (("actuation", "amplitude"), scale, unit)
    if loc and loc[0] == "environment":
        return environment_si_equivalent(tuple(loc), L, m, c, g)
    composed = actuation_si_equivalent(tuple(loc), si.actuation, L, m, c)
    if composed is not None:
        return composed
    if len(loc) == 3 and loc[0] == "ends":
        end_units = {"position": (L, "m"), "velocity": (c, "m/s"), "amplitude": (L, "m"),
                     "force": (m * c ** 2, "N"), "moment": (m * L * c ** 2, "N m"), "frequency": (c / L, "Hz")}
        if loc[2] in end_units:
            return loc, *end_units[loc[2]]
    return table.get(tuple(loc))


def _speed(si: SceneSI) -> float:
    """The speed scale c: the wave speed, else scales.speed, else the bending speed sqrt(EI/(m L²))."""
    b = si.body
    if si.actuation is not None and actuation_speed(si.actuation) is not None:
        return actuation_speed(si.actuation)
    if si.scales.speed is not None:
        return si.scales.speed
    return math.sqrt(b.EI / (b.mass_per_length * b.length ** 2))


_amplitude_scale = amplitude_scale   # SI per dimensionless amplitude of each mode, and its unit


def dimensionless_groups(scene: Scene) -> dict[str, float]:
    """The groups of MODEL.md §1 for a scene (absent parts are left out)."""
    groups = {"alpha": scene.body.alpha, "EI": scene.body.EI,
              "EA": math.inf if scene.body.inextensible else scene.body.EA,
              "GJ": scene.body.torsion_stiffness}
    if scene.actuation is not None:
        if scene.actuation.components is None and scene.actuation.controller is None:   # the single wave's
            groups["Q"] = scene.actuation.amplitude
        groups["n_w"] = scene.actuation.n_w
    if scene.ground is not None:
        if scene.ground.kappa1_forward is not None:   # directional friction: forward and backward ratios
            groups["kappa1_forward"] = scene.ground.forward_ratio
            groups["kappa1_backward"] = scene.ground.backward_ratio
        else:
            groups["kappa1"] = scene.ground.forward_ratio
        groups["kappa2"] = scene.ground.kappa2
        groups["eps_v"] = scene.ground.eps_v
    return groups


def physical_values(scene: Scene) -> dict[str, tuple[float, str]]:
    """The scene back in SI units (value, unit) from its scales; the keys are the SI file's keys."""
    s: Scales = scene.scales
    L, m, c, g = s.length, s.mass_per_length, s.speed, s.gravity
    b = scene.body
    values = {
        "length": (L, "m"), "mass_per_length": (m, "kg/m"), "wave_speed": (c, "m/s"),
        "EI": (b.EI * m * L ** 2 * c ** 2, "N m^2"),
        "EA": (math.inf if b.inextensible else b.EA * m * c ** 2, "N"),
        "GJ": (b.torsion_stiffness * m * L ** 2 * c ** 2, "N m^2"),
        "alpha": (b.alpha * L / c, "s"),
        "dt": (scene.numerics.dt * L / c, "s"),
        "period": (scene.period * L / c, "s"),
    }
    if b.alpha_axial > 0:
        values["alpha_axial"] = (b.alpha_axial * L / c, "s")
    if b.bending_inertia > 0:
        values["bending_inertia"] = (b.bending_inertia * m * L ** 2, "kg m")
    if b.natural_curvature is not None:
        values["natural_curvature_b"] = (b.natural_curvature[2] / L, "1/m")
    if scene.ground is not None:
        mu_n = scene.ground.kappa2 * c ** 2 / (g * L)
        values["g"] = (g, "m/s^2")
        values["mu_n"] = (mu_n, "")
        if scene.ground.kappa1_forward is not None:   # directional: forward and backward coefficients
            values["mu_f"] = (scene.ground.forward_ratio * mu_n, "")
            values["mu_b"] = (scene.ground.backward_ratio * mu_n, "")
        else:
            values["mu_t"] = (scene.ground.forward_ratio * mu_n, "")
        values["eps_v"] = (scene.ground.eps_v * c, "m/s")
    if scene.actuation is not None and scene.actuation.components is None and scene.actuation.controller is None:
        scale, unit = _amplitude_scale(scene.actuation.mode, L, m, c)
        values["amplitude"] = (scene.actuation.amplitude * scale, unit)
    return values


__all__ = ["SceneSI", "si_to_dimensionless", "si_equivalent", "dimensionless_groups", "physical_values",
           "Body", "Ground", "Actuation", "InitialState", "Numerics", "Run"]
