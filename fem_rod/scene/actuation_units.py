"""SI scene files with composed actuation: components, tables and the controller (docs/actuation.md §9).

An SI file (``units = "SI"``) may hold the actuation features of docs/actuation.md in SI units; they
are converted to the dimensionless scene (MODEL.md §1, scales L, m, c) as the single SI wave is:

* a component (``[[actuation.components]]``): ``amplitude`` in the unit of its mode (N m/m, N m, 1/m),
  ``speed`` in m/s (÷ c), ``n_w`` in waves per body length (as the single SI wave), phase, envelope
  and ramp unchanged (they are dimensionless already);
* a table (``[actuation.components.table]``): ``units`` is the mode's SI unit (the amplitude is then a
  plain factor) or ``"1"`` (a dimensionless shape; the amplitude carries the mode's unit), and
  ``time_units`` is ``"s"`` (÷ L/c) or ``"periods"``;
* the controller (``[actuation.controller]``): ``amplitude`` in the mode's unit, ``field_offset``,
  ``field_length``, ``head_fraction`` in m (÷ L), ``threshold``, ``head_threshold`` in 1/m (the sensed
  curvature, × L), ``head_frequency`` in Hz (× L/c), ``muscle_time`` in s (× c/L).

The speed scale c of such a file is ``actuation.wave_speed`` if given, else the speed of the first
wave component, else ``scales.speed`` or the bending speed (:func:`actuation_speed`).
:func:`actuation_si_equivalent` maps a field of the dimensionless scene back to the SI key, factor and
unit, so that errors are told in the file's units.
"""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_validator

from fem_rod.scene.model import ActuationMode, StrictModel

AMPLITUDE_UNITS = {"torque": "N m/m", "active_moment": "N m", "curvature": "1/m", "damped_curvature": "1/m"}


def amplitude_scale(mode: str, L: float, m: float, c: float) -> tuple[float, str]:
    """SI per dimensionless amplitude of each actuation mode, and its unit."""
    return {"torque": m * c ** 2, "active_moment": m * L * c ** 2, "curvature": 1.0 / L,
            "damped_curvature": 1.0 / L}[mode], AMPLITUDE_UNITS[mode]


class TableSI(StrictModel):
    """An actuation table of an SI file; its file is checked when the dimensionless scene is built."""

    file: str = Field(description="CSV, NPZ or netCDF-3 file (a path relative to the scene file)")
    periodic: bool
    units: Literal["N m/m", "N m", "1/m", "1"] = Field(
        description="unit of the values: the component's mode's SI unit, or '1' (a shape; the amplitude has the unit)")
    time_units: Literal["s", "periods"] = Field(description="unit of the table's t: seconds or forcing periods")
    variable: str = "a"


class ComponentSI(StrictModel):
    shape: Literal["wave", "bias", "table"] = "wave"
    mode: ActuationMode = "torque"
    axis: Literal["b", "n"] = "b"
    amplitude: Optional[float] = Field(None, ge=-1e12, le=1e12, description="A in the mode's unit (N m/m, N m, 1/m); "
                                                                            "a table in the mode's unit: a factor")
    n_w: float = Field(1.0, gt=0, le=100.0, description="waves per body length")
    speed: Optional[float] = Field(None, ge=0, le=1e6, description="wave speed along the body, m/s (default c)")
    phase: float = Field(0.0, ge=-1e3, le=1e3)
    direction: Literal["tail_to_head", "head_to_tail"] = "tail_to_head"
    envelope: Optional[list[list[float]]] = None
    envelope_kind: Literal["linear", "spline"] = "linear"
    ramp_periods: float = Field(0.0, ge=0, le=1e4)
    ramp: Literal["smooth", "linear"] = "smooth"
    table: Optional[TableSI] = None

    @model_validator(mode="after")
    def _table_unit(self) -> "ComponentSI":
        if self.amplitude is None and (self.table is None or self.table.units == "1"):
            raise ValueError(f"amplitude: required, in the mode's unit ({AMPLITUDE_UNITS[self.mode]}), for a "
                             f"{self.shape}" + (" whose table is a shape (units = '1')" if self.table else ""))
        if self.table is not None and self.table.units not in ("1", AMPLITUDE_UNITS[self.mode]):
            raise ValueError(f"table.units = {self.table.units!r} does not fit mode = {self.mode!r}: give "
                             f"{AMPLITUDE_UNITS[self.mode]!r} (the mode's unit) or '1' (a shape)")
        return self


class ControllerSI(StrictModel):
    mode: ActuationMode = "curvature"
    axis: Literal["b", "n"] = "b"
    amplitude: float = Field(ge=-1e12, le=1e12, description="activation of a switched unit, in the mode's unit")
    segments: int = Field(12, ge=2, le=1000)
    field_offset: float = Field(0.0, ge=-1e4, le=1e4, description="δ, m (> 0 ahead, towards the head)")
    field_length: float = Field(gt=0, le=1e4, description="ℓ, m")
    threshold: float = Field(gt=0, le=1e9, description="θ, sensed curvature, 1/m")
    switch: Literal["hysteresis", "sigmoid"] = "hysteresis"
    head: Literal["pacemaker", "self"] = "self"
    head_fraction: Optional[float] = Field(None, ge=0, le=1e4, description="head region from the head, m "
                                                                           "(default 0.1 L)")
    head_frequency: Optional[float] = Field(None, gt=0, le=1e9, description="pacemaker frequency, Hz")
    head_threshold: Optional[float] = Field(None, gt=0, le=1e9, description="self-oscillating head, 1/m")
    muscle_time: float = Field(ge=0, le=1e6, description="τ_m, s")


# The SI file's key → (dimensionless key, kind): kind says how the value converts.
CONTROLLER_KEYS = {"field_offset": "length", "field_length": "length", "head_fraction": "length",
                   "threshold": "curvature", "head_threshold": "curvature", "head_frequency": "frequency",
                   "muscle_time": "time"}
CONTROLLER_UNITS = {"length": "m", "curvature": "1/m", "frequency": "Hz", "time": "s"}


def actuation_speed(actuation) -> Optional[float]:
    """c from an SI actuation: its wave_speed, else the first wave component's speed; None if neither."""
    if actuation.wave_speed is not None:
        return actuation.wave_speed
    for component in actuation.components or ():
        if component.shape == "wave" and component.speed:
            return component.speed
    return None


def _per_si(kind: str, L: float, c: float) -> float:
    """SI value per dimensionless value of a controller quantity of this kind."""
    return {"length": L, "curvature": 1.0 / L, "frequency": c / L, "time": L / c}[kind]


def composed_actuation_to_dimensionless(a, L: float, m: float, c: float) -> dict:
    """The dimensionless [actuation] of an SI file with components or a controller (n_w, direction kept)."""
    out: dict = {"direction": a.direction}
    if "n_w" in a.model_fields_set:
        out["n_w"] = a.n_w
    if a.components is not None:
        out["components"] = [_component(k, L, m, c) for k in a.components]
    if a.controller is not None:
        out["controller"] = _controller(a.controller, L, m, c)
    return out


def _component(k: ComponentSI, L: float, m: float, c: float) -> dict:
    out = k.model_dump(exclude_none=True, exclude={"amplitude", "speed", "table"})
    scale = amplitude_scale(k.mode, L, m, c)[0]
    if k.table is not None:
        table = {"file": k.table.file, "periodic": k.table.periodic, "units": "scene", "variable": k.table.variable}
        if k.table.time_units == "s":
            table.update(time_units="time", time_factor=c / L)
        else:
            table["time_units"] = "periods"
        out["table"] = table
        # values in the mode's SI unit: the amplitude is a factor (default 1) and takes the scale;
        # a shape ('1'): the amplitude is in the mode's unit
        out["amplitude"] = (1.0 if k.amplitude is None else k.amplitude) / scale
    elif k.amplitude is not None:
        out["amplitude"] = k.amplitude / scale
    if k.speed is not None:
        out["speed"] = k.speed / c
    return out


def _controller(k: ControllerSI, L: float, m: float, c: float) -> dict:
    out = k.model_dump(exclude_none=True)
    out["amplitude"] = k.amplitude / amplitude_scale(k.mode, L, m, c)[0]
    for key, kind in CONTROLLER_KEYS.items():
        if key in out:
            out[key] = out[key] / _per_si(kind, L, c)
    return out


def actuation_si_equivalent(loc: tuple[str, ...], actuation, L: float, m: float, c: float):
    """(SI key, factor, unit) of a dimensionless field under [actuation] with components or a controller;
    SI value = factor × dimensionless value. None for a field without another unit."""
    if actuation is None or len(loc) < 2 or loc[0] != "actuation":
        return None
    if loc[1] == "controller" and len(loc) == 3 and actuation.controller is not None:
        if loc[2] == "amplitude":
            return (loc, *amplitude_scale(actuation.controller.mode, L, m, c))
        kind = CONTROLLER_KEYS.get(loc[2])
        return None if kind is None else (loc, _per_si(kind, L, c), CONTROLLER_UNITS[kind])
    if loc[1] == "components" and len(loc) == 4 and actuation.components and loc[2].isdigit():
        index = int(loc[2])
        if index >= len(actuation.components):
            return None
        component = actuation.components[index]
        if loc[3] == "speed":
            return loc, c, "m/s"
        if loc[3] == "amplitude":   # a table in the mode's unit: the amplitude is a factor
            scale, unit = amplitude_scale(component.mode, L, m, c)
            return loc, scale, unit if component.table is None or component.table.units == "1" else ""
    return None
