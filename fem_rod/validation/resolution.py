"""Does the discretisation resolve the forcing? Rules checked on every loaded scene, before any solve.

A dynamic run that is forced (a muscle wave of period ``T = 1/n_w``, or an end
oscillating at a frequency ``f``, period ``1/f``) must take at least
:data:`MIN_STEPS_PER_PERIOD` time steps per forcing period (the periods a gait
is measured over are whole multiples of it, so they get at least as many), and
a muscle wave needs :data:`MIN_CELLS_PER_WAVE` cells per wavelength along the
body. Recording fewer than :data:`MIN_SAMPLES_PER_PERIOD` samples per period
(``numerics.output_every``) is allowed, since a long run thinned to one sample
per period still measures its stride at the period boundaries, but the summary
notes that the shape ratio and curvature are then coarsely sampled
(:func:`samples_per_period`). The numbers come from the nominal crawler (box and FEM, BDF2, 8
periods): at T/8 the stride is within 2.5 % of its T/25 value (box -0.619 against
-0.604; FEM -0.604 against -0.605), while `dt = 5` (a fifth of a step per period)
returned a stride of the wrong sign with exit 0, and `n_w = 100` put two periods
in one step. With two cells per wave (N = 3 at n_w = 1, N = 5 at n_w = 2) the
discrete wave stands still and the stride is zero (1.5e-4 box, 1e-15 FEM, against
-0.33 converged); three cells per wave give the right sign. These are floors
against answers that are wrong, not accuracy targets: the convergence study
(``fem-rod convergence``) says how fine a run must be for 1 %.

Memory: the samples of a run are held in memory; :mod:`fem_rod.validation.resources` estimates
them with the obstacles and the reports, against one budget (``--set dt=1e-9`` asks for 2e10
steps: refused with the ``numerics.output_every`` that fits).

Adaptive runs: ``numerics.dt`` (the first step) and ``numerics.dt_max`` obey the
same floor; without ``dt_max`` the step is capped at ``min(4 dt, T/8)``
(:func:`largest_step`). Static solves (``run.mode = "static"``) have no time step.
Messages quote the scene's own units (seconds for an SI scene).
"""
from __future__ import annotations

import math
from typing import Optional

from fem_rod.scene.model import Scene

MIN_STEPS_PER_PERIOD = 8
MIN_SAMPLES_PER_PERIOD = 8
MIN_CELLS_PER_WAVE = 3


def forcing_period(scene: Scene) -> Optional[tuple[float, str]]:
    """(shortest forcing period, what forces) of a dynamic scene; None when nothing forces it."""
    if scene.run.mode == "static":
        return None
    periods = []
    if scene.actuation is not None:
        periods.append((scene.actuation.period, f"forcing period T = 1/n_w (n_w = {scene.actuation.n_w:g})"))
    for name in ("tail", "head"):
        end = getattr(scene.ends, name)
        if end.kind == "prescribed" and end.frequency > 0:
            periods.append((1.0 / end.frequency, f"period of the {name}'s oscillation "
                                                 f"(ends.{name}.frequency = {end.frequency:g})"))
    return min(periods) if periods else None


def largest_step(scene: Scene) -> float:
    """The largest step an adaptive run may take: ``dt_max``, else ``min(4 dt, T/8)``."""
    numerics = scene.numerics
    if numerics.dt_max is not None:
        return numerics.dt_max
    forcing = forcing_period(scene)
    cap = 4.0 * numerics.dt
    return cap if forcing is None else min(cap, forcing[0] / MIN_STEPS_PER_PERIOD)


def samples_per_period(scene: Scene) -> Optional[float]:
    """Recorded samples per forcing period (None for an unforced or static run)."""
    forcing = forcing_period(scene)
    if forcing is None:
        return None
    step = largest_step(scene) if scene.numerics.adaptive else scene.duration / scene.n_steps
    return forcing[0] / (scene.numerics.output_every * step)


def resolution_problems(scene: Scene) -> list[str]:
    """One line per rule of the module docstring that ``scene`` breaks (empty when it resolves its forcing)."""
    problems = []
    forcing = forcing_period(scene)
    numerics = scene.numerics
    if forcing is not None:
        period, what = forcing
        time = _time_text(scene)
        if numerics.adaptive:
            steps = [("numerics.dt", numerics.dt, numerics.dt, "the first adaptive step")]
            if numerics.dt_max is not None:
                steps.append(("numerics.dt_max", numerics.dt_max, numerics.dt_max, "the largest adaptive step"))
        else:
            used = scene.duration / scene.n_steps
            role = "the time step" if math.isclose(used, numerics.dt, rel_tol=1e-9) else \
                f"the step used, {time(used)} (a whole number of steps in the run),"
            steps = [("numerics.dt", numerics.dt, used, role)]
        for name, given, used, role in steps:
            per_period = period / used
            if per_period < MIN_STEPS_PER_PERIOD:
                problems.append(f"{name} = {time(given)}: {role} gives {per_period:.3g} steps per {what} = "
                                f"{time(period)}; at least {MIN_STEPS_PER_PERIOD} are needed "
                                f"({name} <= {time(period / MIN_STEPS_PER_PERIOD)})")
    if scene.actuation is not None and scene.run.mode != "static":
        n_w, cells = scene.actuation.max_waves, numerics.N - 1
        if cells / n_w < MIN_CELLS_PER_WAVE:
            needed = math.ceil(MIN_CELLS_PER_WAVE * n_w) + 1
            problems.append(f"numerics.N = {numerics.N}: {cells} cells along the body give {cells / n_w:.3g} cells per "
                            f"wave of the actuation (n_w = {n_w:g} waves on the body); at least {MIN_CELLS_PER_WAVE} are "
                            f"needed for a wave to travel (N >= {needed})")
    return problems


def _time_text(scene: Scene):
    """Format a dimensionless time in the scene's units: 's (= L/c)' for an SI scene, 'L/c'-free otherwise."""
    if scene.scales.units == "SI":
        unit = scene.scales.time
        return lambda t: f"{t * unit:.4g} s = {t:.4g} L/c"
    return lambda t: f"{t:.4g}"
