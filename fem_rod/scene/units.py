"""SI scene files: converting them into the dimensionless scene, and the scene back into SI values.

An SI file (``units = "SI"``) holds the sections and keys of the dimensionless scene
(:mod:`fem_rod.scene.model`, :mod:`fem_rod.scene.environment`, :mod:`fem_rod.scene.obstacles`)
with values in SI units. Every field that has a unit says so in its metadata,
``json_schema_extra={"unit": "N m^2"}``, and ``"si_key"`` where the SI file names it otherwise
(``ground.mu_n`` for ``kappa2``). :class:`SIFile` walks the models and divides each such value by
its scale, the SI value of one dimensionless unit (:func:`unit_scales`), made of

* ``L = body.length``, ``m = body.mass_per_length`` and ``g = ground.g`` (default 9.81 m/s²);
* ``c = actuation.wave_speed``, else the first wave component's ``speed``, else ``scales.speed``,
  else the bending speed ``sqrt(EI/(m L²))``.

Three units are not symbols: ``friction``, a coefficient μ_n whose group is ``κ2 = g L μ_n/c²``;
``per mu_n``, a coefficient over the ground's μ_n (``κ1 = μ_t/μ_n``); ``mode``, the unit of the
actuation's mode (N m/m, N m or 1/m). An actuation table says ``units`` in the mode's SI unit or
``"1"``, and ``time_units`` in ``"s"`` or ``"periods"``. The keys that only an SI file has, and the
rules only it obeys, are :class:`SIKeys`.

A value the file leaves out takes the dimensionless default, but for ``ground.eps_v`` (1e-3 m/s,
:data:`SI_DEFAULTS`). :meth:`SIFile.equivalent` maps a field of the dimensionless scene back to the
file's key, factor and unit, so that a validation error quotes the value and unit the user wrote;
:func:`physical_values` is a scene in SI units.
"""
from __future__ import annotations

import math
from functools import cache
from typing import Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

from fem_rod.scene.model import Actuation, ActuationComponent, ActuationMode, ActuationTable, Body, Ground, Scales, Scene

MODE_UNITS = {"torque": "N m/m", "active_moment": "N m", "curvature": "1/m", "damped_curvature": "1/m"}
COEFFICIENTS = ("friction", "per mu_n")   # units of friction coefficients: shown without a symbol
# Keys that only an SI file has: they give the scales, and "units" says the file is SI.
SI_ONLY = {Scene: ("units",), Body: ("length", "mass_per_length"), Ground: ("g",), Actuation: ("wave_speed",)}
# Fields that the conversion sets: an SI file does not write them.
DERIVED = {Scales: ("length", "mass_per_length", "gravity", "units"), ActuationTable: ("time_factor",)}
# The one default of an SI file that is not the scene's: a ground's eps_v is 1e-3 m/s (not 1e-3 c).
SI_DEFAULTS = {("ground", "eps_v"): 1e-3}
MISSING = object()


def unit_scales(scales: Scales, mu_n: float = 1.0) -> dict[str, float]:
    """The SI value of one dimensionless unit of each unit a field may have (``mu_n``: the ground's)."""
    L, m, c, g = scales.length, scales.mass_per_length, scales.speed, scales.gravity
    return {"m": L, "1/m": 1.0 / L, "s": L / c, "Hz": c / L, "rad/s": c / L, "m/s": c, "m/s^2": c ** 2 / L,
            "degrees": 1.0, "N": m * c ** 2, "N m/m": m * c ** 2, "N m": m * L * c ** 2,
            "N m^2": m * L ** 2 * c ** 2, "kg m": m * L ** 2, "N/m^2": m * c ** 2 / L ** 2, "N s/m^2": m * c / L,
            "Pa s": m * c / L, "friction": c ** 2 / (g * L), "per mu_n": mu_n}


class _Keys(BaseModel):
    """A section's keys that only an SI file has; its other keys are the scene's and left to it."""

    model_config = ConfigDict(extra="ignore", strict=True, allow_inf_nan=False)


class BodySI(_Keys):
    length: float = Field(gt=0, le=1e4, description="body length L", json_schema_extra={"unit": "m"})
    mass_per_length: float = Field(gt=0, le=1e6, description="mass per unstretched length m",
                                   json_schema_extra={"unit": "kg/m"})
    EI: float = Field(gt=0, le=1e12, description="required: c is the bending speed when nothing is actuated",
                      json_schema_extra={"unit": "N m^2"})


class GroundSI(_Keys):
    mu_n: float = Field(gt=0, le=1e3, description="normal friction coefficient (required: mu_t, mu_f, mu_b are "
                                                   "ratios to it)")
    g: float = Field(9.81, gt=0, le=1e3, description="gravity", json_schema_extra={"unit": "m/s^2"})


class TableSI(_Keys):
    units: Literal["N m/m", "N m", "1/m", "1"] = Field(
        description="unit of the values: the component's mode's SI unit, or '1' (a shape; the amplitude has the unit)")
    time_units: Literal["s", "periods"] = Field(description="unit of the table's t: seconds or forcing periods")


class ComponentSI(_Keys):
    shape: str = "wave"
    mode: ActuationMode = "torque"
    amplitude: Optional[float] = None
    speed: Optional[float] = Field(None, ge=0, le=1e6, description="wave speed along the body (the first wave's is c "
                                                                   "without actuation.wave_speed)",
                                   json_schema_extra={"unit": "m/s"})
    table: Optional[TableSI] = None

    @model_validator(mode="after")
    def _amplitude_and_table_unit(self) -> "ComponentSI":
        unit = MODE_UNITS[self.mode]
        if self.amplitude is None and (self.table is None or self.table.units == "1"):
            raise ValueError(f"amplitude: required, in the mode's unit ({unit}), for a {self.shape}"
                             + (" whose table is a shape (units = '1')" if self.table else ""))
        if self.table is not None and self.table.units not in ("1", unit):
            raise ValueError(f"table.units = {self.table.units!r} does not fit mode = {self.mode!r}: give "
                             f"{unit!r} (the mode's unit) or '1' (a shape)")
        return self


class ControllerSI(_Keys):
    amplitude: float = Field(description="activation of a switched unit, in the mode's unit")


class ActuationSI(_Keys):
    amplitude: Optional[float] = None
    wave_speed: Optional[float] = Field(None, gt=0, le=1e4, description="wave speed c (with components: default the "
                                                                        "first wave's speed)",
                                        json_schema_extra={"unit": "m/s"})
    components: Optional[list[ComponentSI]] = None
    controller: Optional[ControllerSI] = None

    @model_validator(mode="after")
    def _single_wave(self) -> "ActuationSI":
        if self.components is None and self.controller is None:
            if self.amplitude is None:
                raise ValueError("amplitude: required for the single wave (or give [[actuation.components]])")
            if self.wave_speed is None:
                raise ValueError("wave_speed: required for the single wave, m/s")
        return self


class ScalesSI(_Keys):
    speed: Optional[float] = Field(None, gt=0, le=1e6, description="reference speed when nothing is actuated",
                                   json_schema_extra={"unit": "m/s"})


class SIKeys(_Keys):
    """The keys of an SI file that give its scales, and the rules that only an SI file obeys."""

    body: BodySI
    ground: Optional[GroundSI] = None
    actuation: Optional[ActuationSI] = None
    scales: ScalesSI = Field(default_factory=ScalesSI)


class SIFile:
    """An SI scene file: its table as written, its scales and the dimensionless scene (a dict) made from it."""

    def __init__(self, table: dict, keys: SIKeys):
        self.table = table
        gravity = keys.ground.g if keys.ground is not None else 9.81
        self.scales = Scales(length=keys.body.length, mass_per_length=keys.body.mass_per_length, speed=_speed(keys),
                             gravity=gravity, units="SI")
        self.factors = unit_scales(self.scales, keys.ground.mu_n if keys.ground is not None else 1.0)
        for (name, key), value in SI_DEFAULTS.items():
            section = table.get(name)
            if isinstance(section, dict) and key not in section:
                table = {**table, name: {**section, key: value}}
        self.scene = _to_scene(Scene, table, (), [], self.factors)
        self.scene["scales"] = self.scales.model_dump()

    def written(self, loc: tuple[str, ...]) -> Any:
        """The value at the file's key ``loc`` (list items by index), or :data:`MISSING`."""
        node: Any = self.table
        for key in loc:
            if isinstance(node, list) and key.isdigit() and int(key) < len(node):
                node = node[int(key)]
            elif isinstance(node, dict) and key in node:
                node = node[key]
            else:
                return MISSING
        return node

    def equivalent(self, loc: tuple[str, ...]) -> Optional[tuple[tuple[str, ...], float, str]]:
        """(the file's key, SI value of one dimensionless unit, SI unit) of the field at ``loc`` of the
        dimensionless scene; the rest of ``loc`` indexes into the field's value. None for a field without a unit."""
        model, si_loc = Scene, ()
        for part in loc:
            if not part.isdigit():
                info = model.model_fields.get(part) if model not in DERIVED else None
                if info is None:
                    return None
                unit = _meta(info).get("unit")
                if unit is not None:
                    section = self.written(si_loc)
                    found = _unit(unit, section if isinstance(section, dict) else {}, model, self.factors)
                    return None if found is None else (si_loc + (_meta(info).get("si_key", part),), *found)
                model = _section_model(info.annotation)
                if model is None:
                    return None
            si_loc += (part,)
        return None


def unknown_keys(table: dict) -> list[tuple[tuple[str, ...], list[str]]]:
    """(key, the keys allowed there) of each key of an SI file that no section has."""
    unknown: list = []
    _to_scene(Scene, table, (), unknown, None)
    return unknown


def si_keys(model: type[BaseModel]) -> list[str]:
    """The keys that an SI file may give in a section whose dimensionless model is ``model``."""
    return [*SI_ONLY.get(model, ()), *_si_names(model)]


def scene_path(keys: tuple[str, ...]) -> tuple[str, ...]:
    """The field of the dimensionless scene that an SI file's key sets (``ground.mu_n``: ``ground.kappa2``)."""
    model, path = Scene, ()
    for key in keys:
        if model is not None and not key.isdigit():   # a list index keeps the section
            key = _si_names(model).get(key, key)
            info = model.model_fields.get(key)
            model = _section_model(info.annotation) if info is not None else None
        path += (key,)
    return path


def _to_scene(model: type[BaseModel], table: dict, loc: tuple[str, ...], unknown: list,
              factors: Optional[dict[str, float]]) -> dict:
    """The section ``table`` of an SI file in dimensionless units (``factors`` None: only collect ``unknown``)."""
    names = _si_names(model)
    out: dict = {}
    for key, value in table.items():
        if key in SI_ONLY.get(model, ()):
            continue
        if key not in names:
            unknown.append((loc + (key,), si_keys(model)))
            continue
        name = names[key]
        info = model.model_fields[name]
        section, unit = _section_model(info.annotation), _meta(info).get("unit")
        if section is not None and isinstance(value, dict):
            out[name] = _to_scene(section, value, loc + (key,), unknown, factors)
        elif section is not None and isinstance(value, list):
            out[name] = [_to_scene(section, item, loc + (key, str(i)), unknown, factors) if isinstance(item, dict)
                         else item for i, item in enumerate(value)]
        elif unit is not None and factors is not None:
            found = _unit(unit, table, model, factors)
            out[name] = value if found is None else _divide(value, found[0])
        else:
            out[name] = value   # dimensionless already, or a wrong type that the scene's validation names
    if factors is not None and model is ActuationTable:
        out["units"] = "scene"   # the factor of the mode's SI unit went into the component's amplitude
        if table.get("time_units") == "s":
            out.update(time_units="time", time_factor=factors["Hz"])   # t in s times c/L is t in L/c
    if factors is not None and model is ActuationComponent and "amplitude" not in table:
        found = _unit("mode", table, model, factors)
        if found is not None and found[1] == "":   # a table in the mode's unit: the amplitude, a factor, is 1
            out["amplitude"] = 1.0 / found[0]
    return out


def _unit(unit: str, section: dict, model: type[BaseModel], factors: dict[str, float]) -> Optional[tuple[float, str]]:
    """(SI value of one dimensionless unit, unit to show) of a field with metadata ``unit`` in a ``section`` of the
    file; None when ``mode`` names no mode (the scene's validation says so)."""
    if unit != "mode":
        return factors[unit], "" if unit in COEFFICIENTS else unit
    mode = section.get("mode", model.model_fields["mode"].default)
    unit = MODE_UNITS.get(mode) if isinstance(mode, str) else None
    if unit is None:
        return None
    table = section.get("table")
    if isinstance(table, dict) and table.get("units") != "1":   # values in the mode's unit: the amplitude is a factor
        return factors[unit], ""
    return factors[unit], unit


def _divide(value: Any, scale: float) -> Any:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return value / scale
    if isinstance(value, list):
        return [_divide(v, scale) for v in value]
    return value   # a wrong type: the scene's validation names it


def _meta(info) -> dict:
    return info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}


@cache
def _si_names(model: type[BaseModel]) -> dict[str, str]:
    """The SI file's key of each field of ``model`` that an SI file writes -> the field's name."""
    return {_meta(info).get("si_key", name): name for name, info in model.model_fields.items()
            if name not in DERIVED.get(model, ())}


def _section_model(annotation) -> Optional[type[BaseModel]]:
    """The model of a section field (``Model``, ``Optional[Model]``, ``list[Model]``), else None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _section_model(arg)
        if found is not None:
            return found
    return None


def _speed(keys: SIKeys) -> float:
    """c: the wave speed, else the first wave component's speed, else scales.speed, else sqrt(EI/(m L²))."""
    actuation = keys.actuation
    if actuation is not None and actuation.wave_speed is not None:
        return actuation.wave_speed
    for component in (actuation.components or ()) if actuation is not None else ():
        if component.shape == "wave" and component.speed:
            return component.speed
    if keys.scales.speed is not None:
        return keys.scales.speed
    b = keys.body
    return math.sqrt(b.EI / (b.mass_per_length * b.length ** 2))


def dimensionless_groups(scene: Scene) -> dict[str, float]:
    """The dimensionless groups of a scene (absent parts are left out)."""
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
    s, b, ground = scene.scales, scene.body, scene.ground
    factors = unit_scales(s, 1.0 if ground is None else ground.kappa2 * unit_scales(s)["friction"])
    values = {"length": (s.length, "m"), "mass_per_length": (s.mass_per_length, "kg/m"), "wave_speed": (s.speed, "m/s")}

    def put(key: str, value: float, unit: str) -> None:
        values[key] = (value * factors[unit], "" if unit in COEFFICIENTS else unit)

    put("EI", b.EI, "N m^2")
    put("EA", math.inf if b.inextensible else b.EA, "N")
    put("GJ", b.torsion_stiffness, "N m^2")
    put("alpha", b.alpha, "s")
    put("dt", scene.numerics.dt, "s")
    put("period", scene.period, "s")
    if b.alpha_axial > 0:
        put("alpha_axial", b.alpha_axial, "s")
    if b.bending_inertia > 0:
        put("bending_inertia", b.bending_inertia, "kg m")
    if b.natural_curvature is not None:
        put("natural_curvature_b", b.natural_curvature[2], "1/m")
    if ground is not None:
        values["g"] = (s.gravity, "m/s^2")
        put("mu_n", ground.kappa2, "friction")
        if ground.kappa1_forward is not None:   # directional: forward and backward coefficients
            put("mu_f", ground.forward_ratio, "per mu_n")
            put("mu_b", ground.backward_ratio, "per mu_n")
        else:
            put("mu_t", ground.forward_ratio, "per mu_n")
        put("eps_v", ground.eps_v, "m/s")
    if scene.actuation is not None and scene.actuation.components is None and scene.actuation.controller is None:
        put("amplitude", scene.actuation.amplitude, MODE_UNITS[scene.actuation.mode])
    return values
