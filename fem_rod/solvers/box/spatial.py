"""The paper's box method in 3D (docs/theory/rod.md#theory-balance-laws with Euler parameters; docs/theory/box_method.md#theory-box-3d).

The box equations are in :mod:`fem_rod.solvers.box.spatial_equations`; this
module holds the time levels, applies the actuation (torque about ``b``, plus
``out_of_plane`` times the wave about ``n``) and the time scheme, calls the
banded Newton solve and recovers the position from ``∂r/∂s = (1+ε) τ`` plus the
tail node advanced with ``∂r/∂t = R V`` by the same BDF rule. The sample is in
global components; its ``normal`` is the in-plane normal ``k×τ/|k×τ|`` (the
planar solver's ``n``), so observables see the same numbers for planar states.

End conditions (:mod:`fem_rod.physics.ends`) set each end's six boundary rows as
in the planar solver: force and moment (dead loads turned into the end's frame by
``C(β)``, follower loads as given), or velocity (dynamic) / position (static) and,
when clamped, the held orientation. Natural curvature enters as the constant
moment ``K Ω0``. A static solve takes the step's "time" as the load factor λ, with
no rates (``c0 = 0``, no history, ``ω = 0``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fem_rod.physics.initial import (initial_positions, initial_quaternions, initial_twist_rate, initial_velocity,
                             is_natural, natural_curvature)
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.actuation import muscle_loads
from fem_rod.physics.material import moment_component, strain_from_tension
from fem_rod.physics.rotations import C_matrices, quat_about_z
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import StepReport
from fem_rod.trajectory import Sample
from fem_rod.solvers.box.obstacles import MISSED_OBSTACLE
from fem_rod.solvers.box import spatial_equations as eq
from fem_rod.solvers.box.levels import BoxLevels
from fem_rod.solvers.box.newton_step import solve_step
from fem_rod.solvers.newton import step_report
from fem_rod.solvers.sampling import PrimalFields, complete_sample
from fem_rod.solvers.state import predictor_change


@dataclass
class Level:
    """One accepted time level: unknowns, strain, rates, nodal angular velocity, tail position."""

    t: float
    y: np.ndarray
    eps: np.ndarray
    y_rate: np.ndarray
    eps_rate: np.ndarray
    omega: np.ndarray   # (N, 3) local
    r_tail: np.ndarray


def frames(beta: np.ndarray) -> np.ndarray:
    """C(β/|β|) for every row of ``beta`` (n, 4): shape (n, 3, 3), rows τ, n, b (global)."""
    return C_matrices(np.ascontiguousarray(beta))


def to_global(C: np.ndarray, local: np.ndarray) -> np.ndarray:
    """R v = Cᵀ v for every node."""
    return np.einsum("nji,nj->ni", C, local)


class SpatialBoxSolver(BoxLevels):
    """Box-method solver of a 3D scene (``scene.dim == 3``)."""

    name = "box"
    level_type = Level
    dim = 3
    equations = eq

    def __init__(self, scene: Scene):
        self._set_up_grid(scene)
        body = scene.body
        self._natural_moment = np.array([body.torsion_stiffness, body.EI, body.EI]) * natural_curvature(scene)
        self._levels = [self._initial_level(scene)]
        self._end_frames = {"tail": self._levels[0].y[0, eq.BETA].copy(),
                            "head": self._levels[0].y[-1, eq.BETA].copy()}

    # -- setup ---------------------------------------------------------
    def _model_parameters(self, scene: Scene, par: np.ndarray) -> None:
        par[eq.P_GJ] = scene.body.torsion_stiffness
        par[eq.P_ROTARY] = scene.body.polar_inertia

    def _initial_level(self, scene: Scene) -> Level:
        n = self.s.size
        if is_natural(scene):
            beta = initial_quaternions(scene, self.s)
        else:
            beta = np.tile(quat_about_z(np.deg2rad(scene.initial.heading)), (n, 1))
        C = frames(beta)
        y = np.zeros((n, eq.N_FIELDS))
        y[:, eq.VELOCITY] = np.einsum("nij,nj->ni", C, initial_velocity(scene, self.s))
        y[:, eq.BETA] = beta
        if is_natural(scene):
            y[:, eq.CURVATURE] = natural_curvature(scene)
        if self.static:   # the velocity slots hold the position (spatial_equations)
            y[:, eq.VELOCITY] = np.einsum("nij,nj->ni", C, initial_positions(scene, self.s))
        omega = np.zeros((n, 3))
        omega[:, 0] = initial_twist_rate(scene, self.s)
        zeros = np.zeros(n)
        return Level(0.0, y, zeros.copy(), np.zeros_like(y), zeros.copy(), omega,
                     initial_positions(scene, self.s)[0].copy())

    # -- actuation -----------------------------------------------------
    def _actuation(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(M_act at nodes (N, 3), Q at cell midpoints (N-1, 3)), local components
        (:func:`fem_rod.physics.actuation.muscle_loads`)."""
        act, body = self.scene.actuation, self.scene.body
        active, torque = muscle_loads(act, body, self.s, t)[0], muscle_loads(act, body, self.s_mid, t)[1]
        if self.hooks is not None:   # Python hooks and controllers: once per step, from the accepted level
            hook_active, hook_torque = self._hook_muscles(t, prepare=True)
            active, torque = active + hook_active, torque + hook_torque
        return active, torque

    # -- end conditions and loads ---------------------------------------
    def _set_ends_and_loads(self, par: np.ndarray, t: float) -> None:
        """Boundary-row parameters of both ends and the gravity vector at time (or load factor) ``t``."""
        factor = end_conditions.load_factor(self.scene, t)
        if self.scene.loads.gravity is not None:
            par[eq.P_GX:eq.P_GZ + 1] = factor * np.asarray(self.scene.loads.gravity)
        for (name, end), base in zip(end_conditions.ends_of(self.scene), (eq.P_TAIL, eq.P_HEAD)):
            spec = par[base:base + eq.N_END]
            spec[:] = 0.0
            sign = end_conditions.END_SIGN[name]
            force, moment = end_conditions.end_loads(end, factor)
            dead = end.load == "dead"
            vector = slice(eq.E_VECTOR, eq.E_VECTOR + 3)
            if end_conditions.holds_position(end):
                spec[eq.E_KINEMATIC] = 1.0
                spec[eq.E_GLOBAL] = 1.0
                spec[vector] = (end_conditions.end_position(end, self._end_starts[name], t, True) if self.static
                                else end_conditions.end_velocity(end, t, False))
            else:
                spec[eq.E_GLOBAL] = 1.0 if (dead and end.force is not None) else 0.0
                spec[vector] = sign * force
            if end_conditions.holds_orientation(end):
                spec[eq.E_HOLD] = 1.0
                spec[eq.E_BETA:eq.E_BETA + 4] = self._end_frames[name]
            else:
                spec[eq.E_MOMENT_GLOBAL] = 1.0 if (dead and end.moment is not None) else 0.0
                spec[eq.E_MOMENT:eq.E_MOMENT + 3] = sign * moment

    # -- stepping ------------------------------------------------------
    def try_step(self, t_new: float) -> StepReport:
        current = self._levels[0]
        dt = t_new - current.t
        previous = self._levels[1] if len(self._levels) > 1 else None
        if self.static:   # no rates: c0 = 0, no history, ω = 0
            a0, a1, a2 = 0.0, 0.0, 0.0
        else:
            a0, a1, a2 = self.scheme.coefficients(dt, self._dt_previous if previous is not None else None)
        history = a1 * current.y
        strain_history = a1 * current.eps
        twist_history = a1 * current.omega[:, 0]
        r_history = a1 * current.r_tail
        beta_past = np.zeros((2, self.s.size, 4))
        beta_past[0] = current.y[:, eq.BETA]
        beta_past[1] = current.y[:, eq.BETA]
        if a2 != 0.0:
            history = history + a2 * previous.y
            strain_history = strain_history + a2 * previous.eps
            twist_history = twist_history + a2 * previous.omega[:, 0]
            r_history = r_history + a2 * previous.r_tail
            beta_past[1] = previous.y[:, eq.BETA]
        history /= dt
        strain_history /= dt
        twist_history /= dt
        omega_coef = np.array([a1, a2]) / dt
        c0 = a0 / dt
        active, torque = self._actuation(t_new)
        if np.any(self._natural_moment != 0.0):
            active = active + self._natural_moment
        par = self._par.copy()
        par[eq.P_C0] = c0
        if self._ends_or_loads:
            self._set_ends_and_loads(par, t_new)

        guess = self._predictor(dt)
        numerics = self.scene.numerics
        environment = self._environment_arguments((a1, a2), dt, current, previous)
        inputs = (history, strain_history, beta_past, omega_coef, twist_history, active, torque, par,
                  *self._row_extras(environment, t_new, (a1, a2), dt, current, previous))
        y_new, status, iterations, residual, newton_step = solve_step(
            guess, None, inputs, *eq.BANDS, numerics.newton_tol, numerics.residual_tol, numerics.newton_max_iter,
            1.0 / 64.0)
        report = step_report(status, iterations, residual, newton_step, numerics.newton_max_iter)
        self.newton_iterations += report.iterations
        if not report.converged:
            return report
        eps = strain_from_tension(y_new[:, eq.T_TAN], strain_history, par[eq.P_COMPLIANCE], par[eq.P_ALPHA_AXIAL],
                                  c0)
        y_rate = c0 * y_new + history
        eps_rate = c0 * eps + strain_history
        omega = eq.nodal_angular_velocities(y_new, beta_past, omega_coef)
        level = Level(t_new, y_new, eps, y_rate, eps_rate, omega, current.r_tail)
        level.r_tail = self._tail_position(level, dt, a0, r_history)
        if self._obstacles_missed(level):   # refused: taken again, shorter, with fresh candidate lists
            return StepReport(False, report.iterations, MISSED_OBSTACLE)
        self._levels = [level, current]
        self._dt_previous = dt
        self.time = t_new
        # Velocities, Euler parameters and curvatures carry the time derivatives; tensions are algebraic.
        report.error = predictor_change(y_new[:, 3:], guess[:, 3:])
        return report

    def _tail_velocity(self, level: Level) -> np.ndarray:
        return to_global(frames(level.y[:1, eq.BETA]), level.y[:1, eq.VELOCITY])[0]

    # -- output --------------------------------------------------------
    def _static_positions(self, level: Level) -> np.ndarray:
        """r = R p at every node (the velocity slots of a static solve)."""
        return to_global(frames(level.y[:, eq.BETA]), level.y[:, eq.VELOCITY])

    def _chain(self, level: Level) -> np.ndarray:
        """Nodes from the tail: each cell adds Δs (1+ε̄) τ̄, τ̄ of the normalised mean frame."""
        beta = level.y[:, eq.BETA]
        tangent_mid = frames(0.5 * (beta[1:] + beta[:-1]))[:, 0, :]
        stretch_mid = 1.0 + 0.5 * (level.eps[1:] + level.eps[:-1])
        steps = self.ds * stretch_mid[:, None] * tangent_mid
        r = np.empty((self.s.size, 3))
        r[0] = level.r_tail
        r[1:] = level.r_tail + np.cumsum(steps, axis=0)
        return r

    def sample(self) -> Sample:
        level = self._levels[0]
        y, rate = level.y, level.y_rate
        C = frames(y[:, eq.BETA])
        glob = lambda local: to_global(C, local)  # noqa: E731
        par = self._par
        muscles = muscle_loads(self.scene.actuation, self.scene.body, self.s, level.t)
        if self.hooks is not None:
            muscles = self._sampled_muscles(muscles, level.t)
        active = muscles[0] + self._natural_moment
        stiff = np.array([par[eq.P_GJ], par[eq.P_EI], par[eq.P_EI]])
        curvature, curvature_rate = y[:, eq.CURVATURE], rate[:, eq.CURVATURE]
        moment = moment_component(stiff, curvature, curvature_rate, par[eq.P_ALPHA], active)
        r, velocity = self.positions(level), np.zeros((self.s.size, 3)) if self.static else glob(y[:, eq.VELOCITY])
        primal = PrimalFields(
            t=level.t, s=self.s, r=r, frames=C, V=velocity, T=glob(y[:, eq.TENSION]),
            M=glob(moment), Omega=glob(curvature), Omega_dot=glob(curvature_rate), omega=glob(level.omega),
            eps=level.eps.copy(), at_cells=True, law_force=self._sampled_law_force(level, r, velocity, C[:, 0]))
        return complete_sample(primal, self.scene, self.static, muscles if self.hooks is not None else None,
                               self._surroundings)
