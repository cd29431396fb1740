"""One sweep point: simulate a scene, measure its gait, keep the chosen observables.

Workers run :func:`run_point` (with :func:`measure_point`, or another evaluator
of the same signature). It never raises an ``Exception``: a solver
failure comes back with ``status = "failed"`` and the solver's message (from
:attr:`fem_rod.simulation.Result.message`), any Python exception with
``status = "error"`` and ``"Type: text (at file:line)"``. ``KeyboardInterrupt``
and other ``BaseException`` pass through, so an interrupted point is left to be
computed again, never recorded as a failure.

Values are the numeric entries of :func:`fem_rod.report.summary` (docs/theory/rod.md#theory-observables
observables and run statistics) as floats: ``None`` (undefined, e.g. the
efficiency without muscle power) becomes NaN, ``True``/``False`` become 1/0.
For a point that did not complete only the run statistics are kept; gait
observables of a run cut short would measure a transient (docs/theory/steady_states.md#theory-finite-run).
"""
from __future__ import annotations

import math
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from fem_rod.protocols import measure_run
from fem_rod.scene.model import Scene

# Numeric outputs of report.summary(); the default observables of a sweep.
OUTPUT_OBSERVABLES = (
    "stride", "efficiency", "shape_ratio", "max_curvature", "curvature_amplitude", "amplitude_to_wavelength",
    "curvature_wave_direction", "speed", "thrust", "drag", "muscle_power", "periodic", "steady",
    "periodicity_residual", "periods_measured", "t_end", "wall_time_s", "setup_time_s", "n_steps", "substeps",
    "rejected_steps", "newton_iterations",
)
# Numeric inputs echoed by summary(); kept only when asked for by name.
INPUT_OBSERVABLES = ("dim", "N", "dt", "period")
# Kept only when asked for by name (files written before they existed keep resuming).
OPTIONAL_OBSERVABLES = ("drift_estimate", "stride_noise_floor",
                        "wavelength", "frequency", "wave_speed_body", "slip", "cost_of_transport")   # issue 13 §5
OBSERVABLES = OUTPUT_OBSERVABLES + INPUT_OBSERVABLES + OPTIONAL_OBSERVABLES
# What still means something when a run stopped early.
RUN_STATISTICS = frozenset({"t_end", "wall_time_s", "setup_time_s", "n_steps", "substeps", "rejected_steps",
                            "newton_iterations", *INPUT_OBSERVABLES})

STATUSES = ("pending", "completed", "failed", "error")


@dataclass
class PointOutcome:
    """What one point produced: its status, the reason if it did not complete, and its values."""

    status: str
    message: str = ""
    values: dict[str, float] = field(default_factory=dict)
    finished_at: str = ""


Evaluator = Callable[[Scene, str, tuple[str, ...]], PointOutcome]


def measure_point(scene: Scene, solver: str, observables: tuple[str, ...]) -> PointOutcome:
    """Run ``scene`` with ``solver`` under its protocol and keep ``observables`` (the default evaluator)."""
    return _outcome(measure_run(scene, solver), observables)


def _outcome(measured, observables: tuple[str, ...]) -> PointOutcome:
    result, data = measured.result, measured.data
    kept = observables if result.completed else [name for name in observables if name in RUN_STATISTICS]
    values = {name: as_float(data[name], name) for name in kept}
    return PointOutcome(result.status, data.get("message", result.message), values)


def measure_chain(scenes: tuple[Scene, ...], solver: str, observables: tuple[str, ...]) -> list[PointOutcome]:
    """Steady cycles along a continuation chain, each started from the previous converged cycle."""
    outcomes, cycle = [], None
    for scene in scenes:
        try:
            measured = measure_run(scene, solver, start=cycle)
            outcome = _outcome(measured, observables)
            cycle = measured.cycle if measured.cycle is not None else cycle
        except Exception as exc:  # noqa: BLE001 -- a failed point is data; the chain goes on
            outcome = PointOutcome("error", _describe_exception(exc))
        outcome.finished_at = utc_now()
        outcomes.append(outcome)
    return outcomes


def run_task(evaluate: Evaluator, scenes: tuple[Scene, ...], solver: str,
             observables: tuple[str, ...]) -> list[PointOutcome]:
    """One unit of work: a single point (``evaluate``), or a continuation chain (:func:`measure_chain`)."""
    if len(scenes) == 1:
        return [run_point(evaluate, scenes[0], solver, observables)]
    return measure_chain(scenes, solver, observables)


def run_point(evaluate: Evaluator, scene: Scene, solver: str, observables: tuple[str, ...]) -> PointOutcome:
    """``evaluate`` one point, any ``Exception`` turned into an ``error`` outcome with its reason."""
    try:
        outcome = evaluate(scene, solver, observables)
    except Exception as exc:  # noqa: BLE001 -- a failed point is data; the sweep goes on
        outcome = PointOutcome("error", _describe_exception(exc))
    outcome.finished_at = utc_now()
    return outcome


def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def as_float(value, name: str = "value") -> float:
    """A summary value as a float: None -> NaN, bool -> 0/1; anything else non-numeric is an error."""
    if value is None:
        return math.nan
    if isinstance(value, (bool, int, float)):
        return float(value)
    raise TypeError(f"summary value {name!r} = {value!r} is not a number")


def _describe_exception(exc: Exception) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"
