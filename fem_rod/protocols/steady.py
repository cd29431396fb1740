"""The periodic steady state (docs/theory/steady_states.md#theory-limit-cycle): the limit cycle itself, by shooting on the period map.

After a finite run from rest the crawler can still be far from its limit cycle:
at κ1 = 0 nothing resists a rigid drift along the body, and that mode relaxes
over hundreds of periods. Instead of stepping there, this module solves for
the fixed point of the period map

    X* = P(X*),   P = the solver's time steps over one forcing period T,

by Anderson acceleration of the fixed-point iteration ``X ← P(X)``
(``scipy.optimize.anderson``, ten iterates mixed). Plain iteration is brute-force
time stepping; Anderson mixing extrapolates along its slow directions, like
GMRES for a linear map. (Jacobian-free Newton–Krylov converged too, in fewer
evaluations, but only once close: from a 100-period transient at α~ = 1 its
line search stalled, where Anderson converged from 20 periods.) ``X`` is the frame-invariant discrete state: every nodal
unknown of the time levels the scheme keeps (two for BDF2), with the rigid
rotation removed (the mean tangent angle of the newest level is subtracted;
a rotated or translated crawler is the same state). The transient run from rest
(``run.periods``) gives the initial guess; the converged cycle is then stepped
over ``run.measure_periods`` more periods and measured. The periodicity residual
``max|P(X) - X| / max|X|`` is reported with the result.

A cold start from the transient can stall for highly damped crawlers (their
drift takes thousands of periods); :func:`periodic_steady_state` then follows the
cycle by continuation in α~ from α~ = 1 (each stage starts from the previous
cycle, typically 15–40 evaluations).

The solvers take part through a public interface (:class:`fem_rod.solvers.base.CycleState`):
``cycle_state()`` gives the state vector, ``set_cycle_state(x, t, dt)`` continues from one,
``cycle_state_scales()`` its field magnitudes; the period map steps them with the time
loop's own :func:`fem_rod.simulation.advance`. Supported: planar scenes with the box solver
(the sweep engine) or the FEM solver; 3D scenes are refused.

Converged means the periodicity residual of the returned state, ``max|P(X) - X| / max|X|``
re-evaluated by one more period map, is at most ``tol``; Anderson's own stopping test (in
its scaled norm) only ends the iteration.
"""
from __future__ import annotations

import time as wallclock
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import LinAlgWarning
from scipy.optimize import anderson

try:
    from scipy.optimize import NoConvergence
except ImportError:  # scipy < 1.11 keeps it in the nonlin module (and warns that it moves)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from scipy.optimize.nonlin import NoConvergence

from fem_rod.observables.gait import GaitMetrics, measure_gait
from fem_rod.observables.waves import scene_gravity
from fem_rod.physics.actuation import travel_sign
from fem_rod.scene.model import Scene
from fem_rod.simulation import Result, advance, check_sample, simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.base import CycleState, StepFailure, UnsupportedScene
from fem_rod.trajectory import Recorder
from fem_rod.validation.combinations import steady_problems


@dataclass
class SteadyState:
    result: Result                 # the recorded periods on the limit cycle
    gait: GaitMetrics | None
    residual: float                # max|P(X) - X| / max|X| at the returned state
    transient_residual: float      # the same at the end of the run from rest
    converged: bool
    map_evaluations: int
    message: str = ""
    history: list = field(default_factory=list)   # residual after each accelerated step
    state: np.ndarray | None = None                # the cycle's state vector: a start for a nearby scene
    start_time: float = 0.0                        # the time (phase of the forcing) at which ``state`` holds
    step: float = 0.0                              # the time step of the period map (T over whole steps)


class BudgetExhausted(RuntimeError):
    """The allowed number of period-map evaluations is used up."""


@contextmanager
def anderson_warnings_silenced():
    """The two warnings scipy's Anderson mixing itself raises near a fixed point, and no others: its
    least-squares history turns ill-conditioned (``LinAlgWarning`` from scipy.linalg, called by
    the mixing) and its step test divides 0 by 0 (``RuntimeWarning`` in scipy.optimize's nonlin
    module). Warnings from the solvers stepping the period map still show."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=LinAlgWarning, module=r"scipy\.optimize\._?nonlin")
        warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"scipy\.optimize\._?nonlin")
        yield


MAX_SOLVER_FAILURES = 5   # failed period maps tolerated (each restarts from the best iterate)
ANDERSON_MEMORY = 10   # iterates mixed per step
ANDERSON_RESTART = 60  # evaluations before the mixing history is cleared


def periodic_steady_state(scene: Scene, solver: str = "box", tol: float = 1e-8, max_evaluations: int = 300,
                          progress: bool = False, continuation_ratio: float = 1.5,
                          start: np.ndarray | None = None) -> SteadyState:
    """The limit cycle of ``scene``, by shooting from the transient, else by continuation in α~.

    Highly damped crawlers (α~ ≳ 3) drift towards their cycle over thousands of
    periods and a cold start can stall; then the cycle is followed from α~ = 1 up
    to the scene's α~ in steps of ``continuation_ratio``, each started from the
    previous cycle. ``start``: the ``state`` of a nearby scene's cycle to begin from
    (falls back to the cold start when it does not converge). Never raises on a
    solver failure.
    """
    started = wallclock.perf_counter()
    evaluations = 0
    warm_message = ""
    if start is not None:
        warm = shoot_cycle(scene, solver, tol, max_evaluations, progress, start=start)
        evaluations += warm.map_evaluations
        if warm.converged:
            return _totals(warm, evaluations, started)
        warm_message = f"warm start did not converge ({warm.message}); "
    cold = shoot_cycle(scene, solver, tol, max_evaluations, progress)
    evaluations += cold.map_evaluations
    if cold.converged or scene.body.alpha <= 1.0:
        cold.message = warm_message + cold.message if cold.message or warm_message else ""
        return _totals(cold, evaluations, started)
    path = list(np.geomspace(1.0, scene.body.alpha,
                             int(np.ceil(np.log(scene.body.alpha) / np.log(continuation_ratio))) + 1))
    stage_start = None
    for alpha in path:
        stage = scene.model_copy(update={"body": scene.body.model_copy(update={"alpha": float(alpha)})})
        result = shoot_cycle(stage, solver, tol, max_evaluations, progress, start=stage_start)
        evaluations += result.map_evaluations
        if not result.converged:
            # The stalled stage is another scene: report the scene's own best (cold) state.
            cold.message = (f"{warm_message}cold start stalled ({cold.message}); continuation in alpha "
                            f"stalled at alpha = {alpha:.4g} ({result.message})")
            return _totals(cold, evaluations, started)
        stage_start = result.state
    result.message = (f"{warm_message}cold start stalled ({cold.message}); followed the cycle from "
                      f"alpha = 1 in {len(path)} steps")
    return _totals(result, evaluations, started)


def _totals(steady: SteadyState, evaluations: int, started: float) -> SteadyState:
    """Count every stage's period-map evaluations and wall time in the returned result."""
    steady.map_evaluations = evaluations
    steady.result.stats.wall_time_s = wallclock.perf_counter() - started
    return steady


def steady_environment_problems(scene: Scene) -> list[str]:
    """The steady protocol's refusals that concern the ``[environment]`` (:func:`steady_problems`)."""
    return [p for p in steady_problems(scene) if "environment." in p]


def shoot_cycle(scene: Scene, solver: str = "box", tol: float = 1e-8, max_evaluations: int = 300,
                progress: bool = False, start: np.ndarray | None = None) -> SteadyState:
    """Shoot for the limit cycle of ``scene`` from its transient (or from ``start``).

    ``start``: the ``state`` of a converged cycle of a nearby scene (same N and scheme),
    to continue from; the transient is then one period from that state.
    """
    started = wallclock.perf_counter()
    problems = steady_problems(scene.model_copy(update={"run": scene.run.model_copy(update={"protocol": "steady"})}))
    if problems:
        raise UnsupportedScene(problems, "scene")
    rod = make_solver(solver, scene)
    if not isinstance(rod, CycleState):
        raise UnsupportedScene([f"run.protocol = 'steady': the {solver} solver offers no cycle state"], "scene")
    if start is not None:
        one_period = scene.run.model_copy(update={"periods": 1.0})
        transient = simulate(scene.model_copy(update={"run": one_period}), rod, progress=progress)
    else:
        transient = simulate(scene, rod, progress=progress)
    stats = transient.stats
    if not transient.completed:
        return SteadyState(transient, None, float("nan"), float("nan"), False, 0,
                           f"transient run failed: {transient.message}")
    period = scene.period
    steps = max(1, int(round(period / scene.numerics.dt)))
    dt = period / steps
    t0 = transient.trajectory.t[-1]
    evaluations = 0

    def period_map(x: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        rod.set_cycle_state(x, t0, dt)
        for n in range(1, steps + 1):
            advance(rod, t0 + (n - 1) * dt, t0 + n * dt, scene.numerics.max_halvings, stats)
        out = rod.cycle_state()
        rod.set_cycle_state(x, t0, dt)   # leave the solver at the input, not at t0 + T
        return out

    if start is not None:
        rod.set_cycle_state(start, t0, dt)
    x0 = rod.cycle_state()
    scale = rod.cycle_state_scales()
    history: list[float] = []
    best = {"x": x0, "residual": np.inf}

    def remember(z: np.ndarray, f: np.ndarray) -> None:
        value = float(np.max(np.abs(f)))
        history.append(value)
        if value < best["residual"]:
            best["x"], best["residual"] = z * scale, value

    def residual(z: np.ndarray) -> np.ndarray:
        if evaluations >= max_evaluations:
            raise BudgetExhausted(f"budget of {max_evaluations} period-map evaluations used")
        x = z * scale
        return (period_map(x) - x) / scale

    def relative(x: np.ndarray) -> float:
        return float(np.max(np.abs(period_map(x) - x)) / np.max(np.abs(x)))

    message = ""
    try:
        transient_residual = relative(x0)
    except StepFailure as exc:   # the solver cannot step one period from the transient's end
        return SteadyState(transient, None, float("nan"), float("nan"), False, evaluations,
                           f"the period map from the transient failed: {exc}")
    x_star = x0
    # Anderson's least-squares history grows ill-conditioned near convergence; restarting it
    # from the best iterate every ANDERSON_RESTART evaluations keeps it going.
    failures = 0
    finished = False
    while not finished:
        try:
            with anderson_warnings_silenced():
                solution = anderson(residual, best["x"] / scale, M=ANDERSON_MEMORY, w0=0.01, f_tol=tol,
                                    maxiter=ANDERSON_RESTART, callback=remember)
            finished, x_star = True, solution * scale
        except NoConvergence:
            continue
        except StepFailure as exc:   # an extrapolated iterate the solver cannot step: restart
            failures += 1
            if failures > MAX_SOLVER_FAILURES:
                finished, x_star, message = True, best["x"], f"not converged to {tol:g}: {exc}"
        except BudgetExhausted as exc:
            finished, x_star, message = True, best["x"], f"not converged to {tol:g}: {exc}"
    # Converged is decided here, on the relative residual of the returned state, whatever Anderson said.
    try:
        residual_at_star = relative(x_star)
    except StepFailure as exc:
        residual_at_star, message = float("nan"), f"not converged to {tol:g}: {exc}"
    converged = residual_at_star <= tol
    if converged:
        message = ""
    elif not message:
        message = f"not converged to {tol:g}: periodicity residual {residual_at_star:.3g} at the returned state"

    # Step the cycle over the measurement window and record it, after one period so that the
    # rates recorded at the window's start come from the scheme, not from set().
    rod.set_cycle_state(x_star, t0, dt)
    periods = scene.run.measure_periods
    recorder = Recorder(rod.s, periods * steps + 2)
    status = "completed"
    start = t0 + period
    try:
        for n in range(1, steps + 1):
            advance(rod, t0 + (n - 1) * dt, t0 + n * dt, scene.numerics.max_halvings, stats)
        recorder.record(rod.sample())
        check_sample(recorder, "t", rod.time)
        for n in range(1, periods * steps + 1):
            advance(rod, start + (n - 1) * dt, start + n * dt, scene.numerics.max_halvings, stats)
            recorder.record(rod.sample())
            check_sample(recorder, "t", rod.time)
    except StepFailure as exc:
        status, message = "failed", f"recording the cycle failed: {exc}"
    stats.newton_iterations = rod.newton_iterations
    stats.wall_time_s = wallclock.perf_counter() - started
    traj = recorder.trajectory()
    traj.t = traj.t - start                # the recorded cycle starts at its own t = 0
    result = Result(scene, rod.name, traj, stats, status, message,
                    extras={"transient_periods": scene.run.periods, "map_evaluations": evaluations})
    gait = None
    if status == "completed":
        gait = measure_gait(traj, period, periods, scene.run.steady_tol, wave_direction=travel_sign(scene.actuation),
                            gravity=scene_gravity(scene))
    return SteadyState(result, gait, residual_at_star, transient_residual, converged and status == "completed",
                       evaluations, message, history, x_star, t0, dt)


__all__ = ["periodic_steady_state", "shoot_cycle", "SteadyState"]
