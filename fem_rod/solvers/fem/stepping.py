"""Time levels, BDF histories, the predictor and the SNES callbacks shared by the FEM solvers.

The BDF rule of :mod:`fem_rod.time_schemes` (MODEL.md §7's time discretisation, as in
the box method): ``ẏ_n = a0 y_n + h``, ``h = (a1 y_{n-1} + a2 y_{n-2})/Δt``, applied to the
mixed unknown ``u`` (so the velocity is the rate of the position) and to its rate ``v``
(so the acceleration is the rate of the velocity). A static solve (``run.mode =
"static"``) takes the step's "time" as the load factor λ: ``a0 = 0`` and no history.
Held ends are Dirichlet rows: residual ``u - u_held`` and identity Jacobian rows.

A solver using :class:`FemStepping` calls ``_set_up(scene)`` and provides ``_terms``,
``_build_spaces`` (with ``W`` and the Functions ``u, u_now, u_old, rate_now, rate_old,
history, rate_history``, ``wave``/``_wave_points``, ``_kinematic_dofs``), ``_build_forms``
(``c["a0"]``, the compiled forms), ``_set_initial_state``, ``_find_held_dofs``
(``_held_rows``/``_held_values``), ``_step`` and ``_sample``; the mixin does the rest.
"""
from __future__ import annotations

import time as wallclock
from collections import defaultdict

import numpy as np

from fem_rod.physics import ends as end_conditions
from fem_rod.physics.actuation import wave as actuation_wave
from fem_rod.solvers.base import Sample, StepReport
from fem_rod.solvers.fem import compat, snes as newton
from fem_rod.time_schemes import get_scheme

PETSc = compat.PETSc


class FemStepping:
    # Functions whose arrays are the solver's state (a checkpoint); solvers add theirs.
    LEVELS: tuple[str, ...] = ("u_now", "u_old", "rate_now", "rate_old")

    # -- set-up --------------------------------------------------------
    def _set_up(self, scene) -> None:
        """Mesh of the material line (``N - 1`` cells), the solver's spaces, forms and SNES, the start."""
        self.scene = scene
        self.static = end_conditions.is_static(scene)
        self.scheme = get_scheme(scene.numerics.scheme)
        n_nodes = scene.numerics.N
        self.s = np.linspace(0.0, 1.0, n_nodes)
        self.mesh = compat.create_interval(n_nodes - 1)
        self.terms = self._terms(scene)
        self._build_spaces()
        self._build_forms()
        self._build_snes()
        self._set_initial_state()
        self._find_held_dofs()
        if self._held_rows.size:
            compat.allow_identity_rows(self._A)
        self.time = 0.0
        self._dt_previous: float | None = None
        self._have_previous = False
        self.newton_iterations = 0
        self.timers: dict[str, float] = defaultdict(float)   # seconds: residual, jacobian, snes, step, sample

    # -- SNES ----------------------------------------------------------
    def _build_snes(self) -> None:
        self.linear_solver = self.scene.numerics.linear_solver
        self._x = compat.petsc_vector(self.u)
        self._iterate = self._x.duplicate()     # SNES must not iterate on u's own vector
        self._b = compat.create_vector(self._residual_form, self.W)
        self._A = compat.create_matrix(self._jacobian_form)
        self.snes = self._new_snes(self.linear_solver)

    def _new_snes(self, linear_solver: str):
        return newton.build_snes(newton.newton_settings(self.scene.numerics, linear_solver),
                                 self._assemble_residual, self._assemble_jacobian, self._b, self._A)

    def _load(self, x) -> None:
        x.copy(self._x)
        self._x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _assemble_residual(self, snes, x, b) -> None:
        started = wallclock.perf_counter()
        self._load(x)
        compat.assemble_vector_into(b, self._residual_form)
        if self._held_rows.size:
            compat.replace_rows(b, self._held_rows, x.getValues(self._held_rows) - self._held_values)
        self.timers["residual"] += wallclock.perf_counter() - started

    def _assemble_jacobian(self, snes, x, A, P) -> None:
        started = wallclock.perf_counter()
        self._load(x)
        compat.assemble_matrix_into(A, self._jacobian_form)
        compat.identity_rows(A, self._held_rows)
        self.timers["jacobian"] += wallclock.perf_counter() - started

    def _solve(self, snes) -> tuple[int, int, float]:
        """Newton from the predictor in ``u``: (converged reason, iterations, residual norm)."""
        self._x.copy(self._iterate)
        started = wallclock.perf_counter()
        snes.solve(None, self._iterate)
        self.timers["snes"] += wallclock.perf_counter() - started
        iterations = snes.getIterationNumber()
        self.newton_iterations += iterations
        return snes.getConvergedReason(), iterations, snes.getFunctionNorm()

    def _take_solution(self, iterations: int, residual: float):
        """Copy SNES's iterate into ``u``; a failed report if it is not finite, else None."""
        self._iterate.copy(self._x)
        self.u.x.scatter_forward()
        if not np.all(np.isfinite(self.u.x.array)):
            return StepReport(False, iterations, "SNES returned a non-finite state", residual)
        return None

    # -- stepping ------------------------------------------------------
    def try_step(self, t_new: float) -> StepReport:
        started = wallclock.perf_counter()
        try:
            return self._step(t_new)
        finally:
            self.timers["step"] += wallclock.perf_counter() - started

    def _update_wave(self, t: float) -> None:
        act = self.scene.actuation
        if act is not None:
            self.wave.x.array[:] = actuation_wave(act, self._wave_points, t)

    def _coefficients(self, dt: float) -> tuple[float, float, float]:
        """(a0, a1, a2) of this step (zero in a static solve); sets ``c["a0"] = a0/Δt``."""
        previous = self._dt_previous if self._have_previous else None
        if self.static:   # no inertia, no damping: a0 = 0 and no history
            a0, a1, a2 = 0.0, 0.0, 0.0
        else:
            a0, a1, a2 = self.scheme.coefficients(dt, previous)
        self.c["a0"].value = a0 / dt
        return a0, a1, a2

    @staticmethod
    def _history(now, old, a1: float, a2: float, dt: float) -> np.ndarray:
        """The history part ``(a1 y_{n-1} + a2 y_{n-2})/Δt`` of two accepted levels."""
        return (a1 * now.x.array + (a2 * old.x.array if a2 else 0.0)) / dt

    def _set_histories(self, a1: float, a2: float, dt: float) -> None:
        self.history.x.array[:] = self._history(self.u_now, self.u_old, a1, a2, dt)
        self.rate_history.x.array[:] = self._history(self.rate_now, self.rate_old, a1, a2, dt)

    def _predict(self, dt: float) -> np.ndarray:
        """Put the predictor in ``u`` (linear in λ for static solves, else ``u + Δt v``); returns a copy."""
        if self.static and self._have_previous:
            self.u.x.array[:] = self.u_now.x.array + (dt / self._dt_previous) * (
                self.u_now.x.array - self.u_old.x.array)
        else:
            self.u.x.array[:] = self.u_now.x.array + dt * self.rate_now.x.array
        self.u.x.array[self._held_rows] = self._held_values
        return self.u.x.array.copy()

    def _shift_levels(self, t_new: float, dt: float, a0: float) -> None:
        """Accept ``u``: its BDF rate becomes the new rate level; the previous levels move down."""
        rate = (a0 / dt) * self.u.x.array + self.history.x.array
        self.u_old.x.array[:] = self.u_now.x.array
        self.rate_old.x.array[:] = self.rate_now.x.array
        self.u_now.x.array[:] = self.u.x.array
        self.rate_now.x.array[:] = rate
        self._have_previous = True
        self._dt_previous = dt
        self.time = t_new

    # -- state ---------------------------------------------------------
    def get_state(self) -> dict:
        state = {name: getattr(self, name).x.array.copy() for name in self.LEVELS}
        state.update({"time": np.array(self.time), "newton_iterations": np.array(self.newton_iterations),
                      "dt_previous": np.array(np.nan if self._dt_previous is None else self._dt_previous),
                      "have_previous": np.array(self._have_previous)})
        return state

    def set_state(self, state: dict) -> None:
        for name in self.LEVELS:
            getattr(self, name).x.array[:] = state[name]
        self.u.x.array[:] = state["u_now"]
        self.time = float(state["time"])
        self.newton_iterations = int(state["newton_iterations"])
        dt_previous = float(state["dt_previous"])
        self._dt_previous = None if np.isnan(dt_previous) else dt_previous
        self._have_previous = bool(state["have_previous"])

    # -- output --------------------------------------------------------
    def sample(self) -> Sample:
        started = wallclock.perf_counter()
        try:
            return self._sample()
        finally:
            self.timers["sample"] += wallclock.perf_counter() - started
