"""Derivatives of limit-cycle observables with respect to scene parameters (docs/sensitivities.md).

The limit cycle is the fixed point ``x* = N(Φ(x*; p))`` of the period map ``Φ`` (the solver's
steps over one forcing period, :mod:`fem_rod.protocols.steady`) followed by the normalisation
``N`` (the rigid motion removed; ``P = N'``: linear for the box state, a rotation for the FEM's).
The implicit function theorem gives

    (I - P Φ_x) dx*/dp = P Φ_p,

and an observable ``f`` (a functional of the trajectory over ``1 + run.measure_periods``
periods from ``x*``, :func:`fem_rod.observables.gait.measure_gait`) has

    df/dp = ∂f/∂x · dx*/dp + ∂f/∂p,

which is the derivative of ``f`` along the trajectory's tangent started at ``dx*/dp``.

How each piece is computed (per solver family: :class:`fem_rod.solvers.box.tangent.PlanarBoxLinearisation`,
:class:`fem_rod.solvers.fem.tangent.FemPlanarLinearisation`):

* ``P Φ_x`` (the monodromy matrix): tangent-linear through one period of converged steps,
  every column at once, with each step's Jacobian factorised once (exact up to round-off).
* ``P Φ_p`` and the observables' tangent: for each parameter two *shadow* solvers (the scene
  at ``p ± σ``, the levels at ``x ± σ δx``) step beside the base solver; each step's tangent
  is ``-J⁻¹`` times the central difference of the base step's rows under the shadows' inputs
  (no Newton solve of the shadows, so no Newton noise), and the shadows take ``y_n ± σ δy_n``
  as their level. The shadows' observables, differenced centrally, are ``df/dp`` to
  ``O(σ²)`` (``σ = 1e-6`` relative).
* A family whose rows are nonlinear in the history (the FEM: the friction reads the velocity
  ``a0 u + h``) sets ``mirror_parameters``: its shadows then hold the base's own levels each
  step, their rows' difference is ``F_p`` alone (and their accepted levels give the levels'
  explicit ``∂/∂p``), and the history's part goes through the exact ``K`` of the monodromy
  (``step.propagate(..., source=F_p)``); along the observables' window the shadows are set to
  the base levels ``± σ δx`` at each recorded step and sampled. Letting the shadows
  carry ``σ δx`` there instead costs ``O(σ² |δx|³ / ε_v²)`` — 5e-6 at σ = 1e-6 for κ1, which
  ``(I - PΦ_x)⁻¹`` amplifies along the slow drift at κ1 = 0 to 6e-4 in the stride's derivative.

Time is rescaled for a parameter that changes the period (``n_w``): a shadow runs on its own
clock ``t' = t T'/T``, so it keeps the base's phase of the forcing.
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass, field

import numpy as np

from fem_rod.observables.gait import measure_gait
from fem_rod.physics.actuation import travel_sign
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import UnsupportedScene
from fem_rod.studies.parameters import SceneParameter, resolve_parameters
from fem_rod.protocols.steady import SteadyState, periodic_steady_state
from fem_rod.trajectory import Recorder

# Observables of ``fem-rod run --json`` that are differentiated (GaitMetrics fields).
OBSERVABLES = ("stride", "speed", "efficiency", "thrust", "drag", "muscle_power", "shape_ratio",
               "max_curvature", "curvature_amplitude", "amplitude_to_wavelength")
RELATIVE_STEP = 1e-6      # σ of the shadows, relative to max(|p|, 1) (a family may set its own period_step)
SENSITIVITY_TOL = 1e-11   # periodicity residual of the cycle the derivatives are taken at
MAX_POLISH = 4            # Newton iterations on the period map after the shooting
MAX_CHORD = 12            # chord iterations of refine_cycle with a given monodromy


class SensitivityError(RuntimeError):
    """The derivatives could not be computed (the cycle did not converge, a step failed)."""


@dataclass
class Sensitivities:
    """``derivatives[name][observable]`` = d(observable)/d(parameter) at the limit cycle."""

    parameters: dict[str, float]                 # name -> value at the cycle
    values: dict[str, float | None]              # observable -> value at the cycle
    derivatives: dict[str, dict[str, float | None]]
    cycle_residual: float
    steady_evaluations: int
    wall_time_s: dict[str, float] = field(default_factory=dict)
    state: np.ndarray | None = field(default=None, repr=False)       # the polished cycle (at ``start_time``)
    start_time: float = 0.0
    step: float = 0.0
    monodromy: np.ndarray | None = field(default=None, repr=False)   # P Φ_x there

    def elasticity(self, name: str, observable: str) -> float | None:
        """``p/f · df/dp`` (None where ``f`` is 0 or undefined)."""
        value, derivative = self.values.get(observable), self.derivatives[name].get(observable)
        if value is None or derivative is None or value == 0.0:
            return None
        return self.parameters[name] / value * derivative

    def to_dict(self) -> dict:
        """The ``sensitivities`` object of ``fem-rod run --json``: per parameter, ``value``, ``d<obs>``
        for every observable and ``elasticity_<obs>``."""
        out = {}
        for name, value in self.parameters.items():
            entry = {"value": value}
            for observable in OBSERVABLES:
                entry["d" + observable] = _finite(self.derivatives[name].get(observable))
            for observable in OBSERVABLES:
                entry["elasticity_" + observable] = _finite(self.elasticity(name, observable))
            out[name] = entry
        return out


def _finite(value):
    return None if value is None or not math.isfinite(value) else float(value)


def linearisation_of(solver: str, scene: Scene):
    """The solver family's linearisation (docs/sensitivities.md §3)."""
    if scene.dim != 2:
        raise UnsupportedScene([f"sensitivities need the periodic steady state, which is implemented for planar "
                                f"scenes only (dim = {scene.dim})"], "scene")
    if getattr(scene, "environment", None) is not None:
        raise UnsupportedScene(["sensitivities: scenes with an [environment] table are not linearised yet (the "
                                "environment reads the cells' position history, which the tangent does not carry)"],
                               "scene")
    if solver == "box":
        from fem_rod.solvers.box.tangent import PlanarBoxLinearisation

        return PlanarBoxLinearisation
    if solver == "fem":
        from fem_rod.solvers.fem.tangent import FemPlanarLinearisation

        return FemPlanarLinearisation
    raise UnsupportedScene([f"sensitivities: unknown solver {solver!r} (box or fem)"], "solver")


def cycle_sensitivities(scene: Scene, names, solver: str = "box", steady: SteadyState | None = None,
                        relative_step: float = RELATIVE_STEP, tol: float = SENSITIVITY_TOL) -> Sensitivities:
    """d(observable)/d(parameter) at the limit cycle of ``scene`` for the parameters ``names``
    (:mod:`fem_rod.studies.parameters`). ``steady``: a converged cycle of ``scene`` (else solved
    here to ``tol``)."""
    parameters = resolve_parameters(names, scene)
    family = linearisation_of(solver, scene)
    started = wallclock.perf_counter()
    if steady is None:
        steady = periodic_steady_state(scene, solver)
    if not steady.converged or steady.state is None:
        raise SensitivityError(f"the limit cycle did not converge: {steady.message}")
    steady_time = wallclock.perf_counter() - started
    period = scene.period
    steps = max(1, int(round(period / steady.step)))
    t0, dt = steady.start_time, steady.step
    x_star = steady.state
    period_step = getattr(family, "period_step", relative_step)
    sigmas = [period_step * max(abs(p.value(scene)), 1.0) for p in parameters]

    started = wallclock.perf_counter()
    solvers = _solvers(family, scene, parameters, sigmas)
    x_star, monodromy, map_by_parameter, residual = _polished(family, solvers, x_star, t0, dt, steps, tol)
    identity = np.eye(monodromy.shape[0])
    # (I - P Φ_x) dx*/dp = P Φ_p
    state_tangents = np.linalg.solve(identity - monodromy, map_by_parameter)
    linear_time = wallclock.perf_counter() - started

    started = wallclock.perf_counter()
    for pair, parameter in zip(solvers[1], parameters):
        pair.set_step(relative_step * max(abs(parameter.value(scene)), 1.0))
    values, derivatives = _observable_tangents(family, scene, parameters, solvers, x_star, state_tangents, t0, dt,
                                               steps)
    observe_time = wallclock.perf_counter() - started
    return Sensitivities({p.name: p.value(scene) for p in parameters}, values, derivatives, residual,
                         steady.map_evaluations,
                         {"steady": steady_time, "period_linearisation": linear_time, "observables": observe_time},
                         x_star, t0, dt, monodromy)


def refine_cycle(scene: Scene, steady, solver: str = "box", tol: float = SENSITIVITY_TOL,
                 monodromy: np.ndarray | None = None):
    """The cycle of a converged ``steady`` (anything with ``state``, ``start_time``, ``step``) polished by
    Newton to the periodicity residual ``tol``: ``(state, residual)`` at ``steady.start_time``.
    ``monodromy``: a nearby cycle's ``I - PΦ_x`` matrix's ``PΦ_x`` to iterate with (a chord method: only
    period maps are stepped; the root is the real period map's all the same)."""
    family = linearisation_of(solver, scene)
    steps = max(1, int(round(scene.period / steady.step)))
    if monodromy is None:
        x, _, _, residual = _polished(family, _solvers(family, scene, [], []), steady.state, steady.start_time,
                                      steady.step, steps, tol)
        return x, residual
    x = steady.state
    matrix = np.eye(x.size) - monodromy
    rod = family.make(scene)
    for _ in range(MAX_CHORD):
        correction = _period_image(rod, x, steady.start_time, steady.step, steps) - x
        residual = float(np.max(np.abs(correction)) / np.max(np.abs(x)))
        if residual <= tol:
            return x, residual
        x = x + np.linalg.solve(matrix, correction)
    raise SensitivityError(f"the chord iteration on the period map did not reach {tol:g} ({residual:.3g} after "
                           f"{MAX_CHORD} iterations)")


def cycle_monodromy(scene: Scene, steady, solver: str = "box") -> np.ndarray:
    """``P Φ_x`` at the cycle ``steady.state`` (dense)."""
    family = linearisation_of(solver, scene)
    steps = max(1, int(round(scene.period / steady.step)))
    return _linearised_period(family, _solvers(family, scene, [], []), steady.state, steady.start_time, steady.step,
                              steps)[0]


def _period_image(rod, x, t0, dt, steps) -> np.ndarray:
    """``N(Φ(x))`` by the solver's full steps."""
    rod.set_cycle_state(x, t0, dt)
    for n in range(1, steps + 1):
        report = rod.try_step(t0 + n * dt)
        if not report.converged:
            raise SensitivityError(f"the step to t = {t0 + n * dt:.6g} did not converge ({report.reason})")
    return rod.cycle_state()


def cycle_observables(scene: Scene, state: np.ndarray, start_time: float, step: float,
                      solver: str = "box") -> dict[str, float | None]:
    """The observables (:data:`OBSERVABLES`) of the cycle through ``state`` at ``start_time``, measured as
    :func:`fem_rod.protocols.steady.shoot_cycle` measures them."""
    family = linearisation_of(solver, scene)
    steps = max(1, int(round(scene.period / step)))
    values, _ = _observable_tangents(family, scene, [], _solvers(family, scene, [], []), state,
                                     np.zeros((state.size, 0)), start_time, step, steps)
    return values


# -- the pieces ---------------------------------------------------------------
def _solvers(family, scene, parameters, sigmas):
    """The base solver and the shadow pairs, built once (a FEM solver builds its forms)."""
    return family.make(scene), [_Shadows(family, scene, p, s) for p, s in zip(parameters, sigmas)]


def _polished(family, solvers, x, t0, dt, steps, tol):
    """Newton on ``x = N(Φ(x))`` with the exact monodromy, from the shooting's cycle to the residual ``tol``
    (quadratic: one or two iterations from 1e-8); the linearisation returned is at the returned ``x``."""
    for _ in range(MAX_POLISH + 1):
        monodromy, map_by_parameter, image = _linearised_period(family, solvers, x, t0, dt, steps)
        correction = image - x
        residual = float(np.max(np.abs(correction)) / np.max(np.abs(x)))
        if residual <= tol:
            return x, monodromy, map_by_parameter, residual
        x = x + np.linalg.solve(np.eye(x.size) - monodromy, correction)
    raise SensitivityError(f"Newton on the period map did not reach the periodicity residual {tol:g} "
                           f"({residual:.3g} after {MAX_POLISH} iterations)")


class _Shadows:
    """The pair of shadow solvers of one parameter (module docstring)."""

    def __init__(self, family, scene: Scene, parameter: SceneParameter, sigma: float):
        value = parameter.value(scene)
        self.family, self.scene, self.parameter, self.sigma = family, scene, parameter, sigma
        self.scenes = [parameter.set(scene, value + sign * sigma) for sign in (1.0, -1.0)]
        self.rods = [family.make(s) for s in self.scenes]
        self.time_scales = [s.period / scene.period for s in self.scenes]

    def set_step(self, sigma: float) -> None:
        """Rebuild the pair at ``p ± sigma``."""
        if sigma != self.sigma:
            self.__init__(self.family, self.scene, self.parameter, sigma)

    def start(self, family, x: np.ndarray, tangent: np.ndarray, t0: float, dt: float, reference) -> None:
        for rod, sign, scale in zip(self.rods, (1.0, -1.0), self.time_scales):
            family.set_levels(rod, x + sign * self.sigma * tangent, t0 * scale, dt * scale, reference)

    def step(self, family, step, t_base: float) -> None:
        """Take the base step's linearisation ``step`` (to base time ``t_base``) on both shadows."""
        inputs = [family.step_inputs(rod, t_base * scale) for rod, scale in zip(self.rods, self.time_scales)]
        difference = (family.residual(step, self.rods[0], inputs[0]) -
                      family.residual(step, self.rods[1], inputs[1])) / (2.0 * self.sigma)
        tangent = -step.solve(difference)
        base = family.unknowns(step)
        for rod, sign, rod_inputs in zip(self.rods, (1.0, -1.0), inputs):
            family.accept(rod, base + sign * self.sigma * tangent, rod_inputs)

    def parameter_rows(self, family, step, t_base: float) -> tuple[np.ndarray, np.ndarray]:
        """At the base step, with the shadows holding the base's levels: ``∂F/∂p`` (the central
        difference of the base rows under the shadows' inputs), and the explicit ``∂/∂p`` of the new
        levels at fixed unknowns (the shadows accept the base's ``u_n``: e.g. the BDF rate
        ``(a0/Δt) u_n + h`` through Δt = T/steps when ``p`` is n_w)."""
        inputs = [family.step_inputs(rod, t_base * scale) for rod, scale in zip(self.rods, self.time_scales)]
        rows = (family.residual(step, self.rods[0], inputs[0]) -
                family.residual(step, self.rods[1], inputs[1])) / (2.0 * self.sigma)
        for rod, rod_inputs in zip(self.rods, inputs):
            family.accept(rod, family.unknowns(step), rod_inputs)
        return rows, self.state_tangent(family)

    def state_tangent(self, family) -> np.ndarray:
        return (family.raw_state(self.rods[0]) - family.raw_state(self.rods[1])) / (2.0 * self.sigma)


def _mirrored_columns(family, step, shadows, columns, t_new):
    """The parameter columns of the levels' tangent after the step (mirror mode, module docstring)."""
    parts = [pair.parameter_rows(family, step, t_new) for pair in shadows]
    source = np.column_stack([rows for rows, _ in parts])
    explicit = np.column_stack([levels for _, levels in parts])
    return step.propagate(columns, source=source) + explicit


def _base_step(family, rod, t_new: float):
    """One converged full step of the base solver, linearised."""
    inputs = family.step_inputs(rod, t_new)
    report = rod.try_step(t_new)
    if not report.converged:
        raise SensitivityError(f"the step to t = {t_new:.6g} did not converge at full size ({report.reason}); "
                               "the cycle's derivatives need the period map's own steps")
    return family.linearise(rod, inputs)


def _linearised_period(family, solvers, x_star, t0, dt, steps):
    """``P Φ_x`` (dense), the columns ``P Φ_p`` and the image ``N(Φ(x))``, from ``x_star`` over one period."""
    rod, shadows = solvers
    rod.set_cycle_state(x_star, t0, dt)
    mirror = getattr(family, "mirror_parameters", False)
    zero = np.zeros_like(x_star)
    for pair in shadows:
        pair.start(family, x_star, zero, t0, dt, rod)
    tangent = np.eye(x_star.size)
    columns = np.zeros((x_star.size, len(shadows)))
    for n in range(1, steps + 1):
        t_new = t0 + n * dt
        if mirror:
            levels = family.raw_state(rod)
            for pair in shadows:
                pair.start(family, levels, zero, rod.time, dt, rod)
        step = _base_step(family, rod, t_new)
        tangent = step.propagate(tangent)
        if mirror and shadows:
            columns = _mirrored_columns(family, step, shadows, columns, t_new)
        else:
            for pair in shadows:
                pair.step(family, step, t_new)
    monodromy = family.normalise_tangent(rod, tangent)
    by_parameter = np.zeros((x_star.size, len(shadows)))
    for index, pair in enumerate(shadows):
        column = columns[:, index] if mirror else pair.state_tangent(family)
        by_parameter[:, index] = family.normalise_tangent(rod, column)
    return monodromy, by_parameter, rod.cycle_state()


def _observable_tangents(family, scene, parameters, solvers, x_star, state_tangents, t0, dt, steps):
    """The observables at the cycle and their derivatives along each parameter's tangent trajectory,
    over the window :func:`fem_rod.protocols.steady.shoot_cycle` measures (one period, then
    ``run.measure_periods``)."""
    rod, shadows = solvers
    rod.set_cycle_state(x_star, t0, dt)
    for index, pair in enumerate(shadows):
        pair.start(family, x_star, state_tangents[:, index], t0, dt, rod)
    periods = scene.run.measure_periods
    capacity = periods * steps + 2
    base_recorder = Recorder(rod.s, capacity)
    recorders = [[Recorder(rod.s, capacity) for _ in pair.rods] for pair in shadows]
    mirror = getattr(family, "mirror_parameters", False)
    columns = state_tangents.copy()
    zero = np.zeros_like(x_star)
    for n in range(1, (periods + 1) * steps + 1):
        t_new = t0 + n * dt
        if mirror:   # exact tangents; the shadows only sample the base levels ± σ δx
            levels = family.raw_state(rod)
            for pair in shadows:
                pair.start(family, levels, zero, rod.time, dt, rod)
        step = _base_step(family, rod, t_new)
        if mirror and shadows:
            columns = _mirrored_columns(family, step, shadows, columns, t_new)
        else:
            for pair in shadows:
                pair.step(family, step, t_new)
        if n >= steps:
            base_recorder.record(rod.sample())
            levels = family.raw_state(rod) if mirror else None
            for index, (pair, pair_recorders) in enumerate(zip(shadows, recorders)):
                if mirror:
                    pair.start(family, levels, columns[:, index], t_new, dt, rod)
                for shadow, recorder in zip(pair.rods, pair_recorders):
                    recorder.record(shadow.sample())

    def measure(recorder, measured_scene, scale):
        traj = recorder.trajectory()
        traj.t = traj.t - (t0 * scale + measured_scene.period)
        gait = measure_gait(traj, measured_scene.period, periods, measured_scene.run.steady_tol,
                            wave_direction=travel_sign(measured_scene.actuation))
        return {name: getattr(gait, name) for name in OBSERVABLES}

    values = measure(base_recorder, scene, 1.0)
    derivatives = {}
    for parameter, pair, pair_recorders in zip(parameters, shadows, recorders):
        plus, minus = (measure(r, s, scale) for r, s, scale in zip(pair_recorders, pair.scenes, pair.time_scales))
        derivatives[parameter.name] = {
            name: (None if plus[name] is None or minus[name] is None else (plus[name] - minus[name]) / (2 * pair.sigma))
            for name in OBSERVABLES}
    return values, derivatives


__all__ = ["cycle_sensitivities", "refine_cycle", "cycle_observables", "cycle_monodromy", "Sensitivities",
           "SensitivityError", "OBSERVABLES", "RELATIVE_STEP", "SENSITIVITY_TOL"]
