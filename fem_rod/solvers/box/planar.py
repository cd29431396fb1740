"""The paper's box method for planar motion (docs/theory/rod.md#theory-planar-motion, docs/theory/rod.md#theory-boundary-conditions, docs/theory/box_method.md#theory-box-planar).

The box equations are in :mod:`fem_rod.solvers.box.planar_equations`; this
module holds the time levels, applies the actuation, the end conditions and the
time scheme, calls the banded Newton solve and recovers the position from
``∂r/∂s = (1+ε) τ`` plus one known point: the tail advanced with ``∂r/∂t = R V``
by the same BDF rule, or a held end where its condition puts it.

End conditions (:mod:`fem_rod.physics.ends`) set each end's three boundary rows:
a free end its force and moment (dead loads rotated into the end's frame by its
``θ``), a held end its velocity (dynamic) or its position (static), and its
angle when clamped. Natural curvature enters as the constant moment ``EI Ω0``
subtracted from the elastic one. A static solve (``run.mode = "static"``) takes
the step's "time" as the load factor λ, with no rates (``c0 = 0``, no history).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fem_rod.physics.initial import (initial_angles, initial_frame, initial_positions, initial_velocity, is_natural,
                             natural_curvature)
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.actuation import muscle_loads
from fem_rod.physics.material import moment_component, strain_from_tension
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import StepReport
from fem_rod.trajectory import Sample
from fem_rod.solvers.box.obstacles import MISSED_OBSTACLE
from fem_rod.solvers.box import planar_equations as eq
from fem_rod.solvers.box.levels import BoxLevels
from fem_rod.solvers.box.newton_step import solve_step
from fem_rod.solvers.box.planar_equations import CURV, T_NOR, T_TAN, THETA, V_NOR, V_TAN
from fem_rod.solvers.newton import step_report
from fem_rod.solvers.sampling import PrimalFields, complete_sample, planar_frames
from fem_rod.solvers.state import predictor_change


@dataclass
class Level:
    """One accepted time level: unknowns, strain, their rates and the tail position."""

    t: float
    y: np.ndarray
    eps: np.ndarray
    y_rate: np.ndarray
    eps_rate: np.ndarray
    r_tail: np.ndarray


@dataclass
class StepInputs:
    """The arguments of one step's box rows besides the new unknowns (``planar_equations.assemble``):
    BDF history parts ``∂y/∂t = c0 y + history`` (``c0 = par[P_C0] = a0/Δt``), the muscle moment at
    the nodes and torque at the midpoints, the parameters; and what the new level's tail needs."""

    t: float
    dt: float
    a0: float
    a1: float
    a2: float
    history: np.ndarray
    strain_history: np.ndarray
    active: np.ndarray
    torque: np.ndarray
    par: np.ndarray
    r_history: np.ndarray
    environment: tuple = (None, None, None, None, None)   # surroundings, hook loads, user laws (BoxLevels._row_extras)

    @property
    def rows(self) -> tuple:
        """The rows' inputs (:func:`~fem_rod.solvers.box.planar_equations.assemble`), in their order."""
        return self.history, self.strain_history, self.active, self.torque, self.par, *self.environment


class PlanarBoxSolver(BoxLevels):
    """Box-method solver of a planar scene (``scene.dim == 2``)."""

    name = "box"
    level_type = Level
    dim = 2
    equations = eq

    def __init__(self, scene: Scene):
        self._set_up_grid(scene)
        self._natural_moment = scene.body.EI * natural_curvature(scene)[2]
        self._levels = [self._initial_level(scene)]
        self._end_angles = {"tail": self._levels[0].y[0, THETA], "head": self._levels[0].y[-1, THETA]}

    # -- setup ---------------------------------------------------------
    def _initial_level(self, scene: Scene) -> Level:
        n = self.s.size
        if not is_natural(scene):
            tangent, normal = initial_frame(scene)
            velocity = initial_velocity(scene, self.s)
            y = np.zeros((n, eq.N_FIELDS))
            y[:, V_TAN] = velocity @ tangent
            y[:, V_NOR] = velocity @ normal
            y[:, THETA] = np.deg2rad(scene.initial.heading)
        else:
            y = np.zeros((n, eq.N_FIELDS))
            y[:, THETA] = initial_angles(scene, self.s)
            y[:, CURV] = natural_curvature(scene)[2]
            velocity = initial_velocity(scene, self.s)
            y[:, V_TAN], y[:, V_NOR] = self._to_local(y[:, THETA], velocity)
        if self.static:   # the velocity slots hold the position (planar_equations)
            y[:, V_TAN], y[:, V_NOR] = self._to_local(y[:, THETA], initial_positions(scene, self.s))
        zeros = np.zeros(n)
        return Level(0.0, y, zeros.copy(), np.zeros_like(y), zeros.copy(),
                     initial_positions(scene, self.s)[0].copy())

    @staticmethod
    def _to_local(theta: np.ndarray, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v·τ, v·n) of global vectors (n, 3) at angles θ."""
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        return vectors[:, 0] * cos_t + vectors[:, 1] * sin_t, -vectors[:, 0] * sin_t + vectors[:, 1] * cos_t

    # -- end conditions and loads ---------------------------------------
    def _set_ends_and_loads(self, par: np.ndarray, t: float) -> None:
        """Boundary-row parameters of both ends and the gravity vector at time (or load factor) ``t``."""
        factor = end_conditions.load_factor(self.scene, t)
        if self.scene.loads.gravity is not None:
            par[eq.P_GX], par[eq.P_GY] = factor * np.asarray(self.scene.loads.gravity[:2])
        for (name, end), base in zip(end_conditions.ends_of(self.scene), (eq.P_TAIL, eq.P_HEAD)):
            spec = par[base:base + eq.N_END]
            spec[:] = 0.0
            sign = end_conditions.END_SIGN[name]
            force, moment = end_conditions.end_loads(end, factor)
            if end_conditions.holds_position(end):
                if self.static:
                    target = end_conditions.end_position(end, self._end_starts[name], t, True)
                else:
                    target = end_conditions.end_velocity(end, t, False)
                spec[eq.E_KINEMATIC] = 1.0
                spec[eq.E_GLOBAL] = 1.0
                spec[eq.E_X], spec[eq.E_Y] = target[:2]
            else:
                spec[eq.E_GLOBAL] = 1.0 if (end.load == "dead" and end.force is not None) else 0.0
                spec[eq.E_X], spec[eq.E_Y] = sign * force[:2]
            if end_conditions.holds_orientation(end):
                spec[eq.E_HOLD_ANGLE] = 1.0
                spec[eq.E_VALUE] = self._end_angles[name]
            else:
                spec[eq.E_VALUE] = sign * moment[2]

    # -- actuation -----------------------------------------------------
    def _actuation(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(M_act,b at nodes, Q_b at cell midpoints) at time ``t`` (:func:`fem_rod.physics.actuation.muscle_loads`)."""
        act, body = self.scene.actuation, self.scene.body
        active, torque = muscle_loads(act, body, self.s, t)[0][:, 2], muscle_loads(act, body, self.s_mid, t)[1][:, 2]
        if self.hooks is not None:   # Python hooks and controllers: once per step, from the accepted level
            hook_active, hook_torque = self._hook_muscles(t, prepare=True)
            active, torque = active + hook_active[:, 2], torque + hook_torque[:, 2]
        return active, torque

    # -- stepping ------------------------------------------------------
    def step_inputs(self, t_new: float) -> StepInputs:
        """What the box rows of the step to ``t_new`` read besides the new unknowns: the BDF history
        parts of the current levels, the actuation and the parameters (with ``c0 = a0/Δt``)."""
        current = self._levels[0]
        dt = t_new - current.t
        previous = self._levels[1] if len(self._levels) > 1 else None
        if self.static:   # no rates: c0 = 0 and no history
            a0, a1, a2 = 0.0, 0.0, 0.0
        else:
            a0, a1, a2 = self.scheme.coefficients(dt, self._dt_previous if previous is not None else None)
        history = a1 * current.y
        strain_history = a1 * current.eps
        r_history = a1 * current.r_tail
        if a2 != 0.0:
            history = history + a2 * previous.y
            strain_history = strain_history + a2 * previous.eps
            r_history = r_history + a2 * previous.r_tail
        history /= dt
        strain_history /= dt
        c0 = a0 / dt
        active, torque = self._actuation(t_new)
        if self._natural_moment != 0.0:
            active = active + self._natural_moment
        par = self._par.copy()
        par[eq.P_C0] = c0
        if self._ends_or_loads:
            self._set_ends_and_loads(par, t_new)
        environment = self._row_extras(self._environment_arguments((a1, a2), dt, current, previous), t_new,
                                       (a1, a2), dt, current, previous)
        return StepInputs(t_new, dt, a0, a1, a2, history, strain_history, active, torque, par, r_history,
                          environment)

    def try_step(self, t_new: float) -> StepReport:
        inputs = self.step_inputs(t_new)
        guess = self._predictor(inputs.dt)
        numerics = self.scene.numerics
        y_new, status, iterations, residual, newton_step = solve_step(
            guess, inputs.rows, None, *eq.BANDS, numerics.newton_tol, numerics.residual_tol,
            numerics.newton_max_iter, 1.0 / 64.0)
        report = step_report(status, iterations, residual, newton_step, numerics.newton_max_iter)
        self.newton_iterations += report.iterations
        if not report.converged:
            return report
        if not self.accept_step(y_new, inputs):   # refused: taken again, shorter, with fresh candidate lists
            return StepReport(False, report.iterations, MISSED_OBSTACLE)
        # Velocities, angle and curvature carry the time derivatives; tensions are algebraic.
        report.error = predictor_change(y_new[:, V_TAN:], guess[:, V_TAN:])
        return report

    def accept_step(self, y_new: np.ndarray, inputs: StepInputs) -> bool:
        """Make ``y_new`` (the unknowns at ``inputs.t``) the newest level: its strain, rates and tail.
        False (nothing changed) when the new level reaches an obstacle missing from the candidate lists."""
        current = self._levels[0]
        par, c0, dt = inputs.par, inputs.par[eq.P_C0], inputs.dt
        eps = strain_from_tension(y_new[:, T_TAN], inputs.strain_history, par[eq.P_COMPLIANCE],
                                  par[eq.P_ALPHA_AXIAL], c0)
        y_rate = c0 * y_new + inputs.history
        eps_rate = c0 * eps + inputs.strain_history
        level = Level(inputs.t, y_new, eps, y_rate, eps_rate, current.r_tail)
        level.r_tail = self._tail_position(level, dt, inputs.a0, inputs.r_history)
        if self._obstacles_missed(level):
            return False
        self._levels = [level, current]
        self._dt_previous = dt
        self.time = inputs.t
        return True

    # -- the periodic steady state (fem_rod.protocols.steady) ------------
    def cycle_state(self) -> np.ndarray:
        """Both time levels (unknowns and strain) as one vector, rigid rotation removed: the newest
        level's mean angle is subtracted from every θ, so a turned crawler has the same state."""
        shift = np.mean(self._levels[0].y[:, THETA])
        parts = []
        for level in self._levels:
            y = level.y.copy()
            y[:, THETA] -= shift
            parts += [y.ravel(), level.eps]
        return np.concatenate(parts)

    def cycle_state_scales(self) -> np.ndarray:
        """Per-field magnitudes in the layout of :meth:`cycle_state` (the shooting measures residuals in them)."""
        parts = []
        for level in self._levels:
            field_scale = np.max(np.abs(level.y), axis=0) + 1e-6
            parts += [np.tile(field_scale, level.y.shape[0]), np.full(level.eps.size, np.max(np.abs(level.eps)) + 1e-9)]
        return np.concatenate(parts)

    def set_cycle_state(self, x: np.ndarray, t: float, dt: float) -> None:
        """Continue from :meth:`cycle_state` ``x``: levels at ``t`` and ``t - dt`` (the tail stays where it is)."""
        n, k = self._levels[0].y.shape
        size = n * k + n
        levels = []
        for index, when in enumerate((t, t - dt)):
            chunk = x[index * size:(index + 1) * size]
            y = chunk[: n * k].reshape(n, k).copy()
            levels.append(Level(when, y, chunk[n * k:].copy(), np.zeros_like(y), np.zeros(n),
                                self._levels[0].r_tail.copy()))
        self._levels = levels
        self._dt_previous = dt
        self.time = t

    def _tail_velocity(self, level: Level) -> np.ndarray:
        theta = level.y[0, THETA]
        return level.y[0, V_TAN] * np.array([np.cos(theta), np.sin(theta), 0.0]) + \
            level.y[0, V_NOR] * np.array([-np.sin(theta), np.cos(theta), 0.0])

    # -- output --------------------------------------------------------
    def _static_positions(self, level: Level) -> np.ndarray:
        """r = p_τ τ + p_n n at every node (the velocity slots of a static solve)."""
        theta = level.y[:, THETA]
        r = np.zeros((self.s.size, 3))
        p_t, p_n = level.y[:, V_TAN], level.y[:, V_NOR]
        r[:, 0] = p_t * np.cos(theta) - p_n * np.sin(theta)
        r[:, 1] = p_t * np.sin(theta) + p_n * np.cos(theta)
        return r

    def _chain(self, level: Level) -> np.ndarray:
        """∂r/∂s = (1+ε) τ by the midpoint rule from ``level.r_tail``."""
        theta_mid = 0.5 * (level.y[1:, THETA] + level.y[:-1, THETA])
        stretch_mid = 1.0 + 0.5 * (level.eps[1:] + level.eps[:-1])
        steps = np.zeros((self.s.size - 1, 3))
        steps[:, 0] = self.ds * stretch_mid * np.cos(theta_mid)
        steps[:, 1] = self.ds * stretch_mid * np.sin(theta_mid)
        r = np.empty((self.s.size, 3))
        r[0] = level.r_tail
        r[1:] = level.r_tail + np.cumsum(steps, axis=0)
        return r

    def sample(self) -> Sample:
        level = self._levels[0]
        y, rate = level.y, level.y_rate
        frames = planar_frames(y[:, THETA])
        tangent, normal, binormal = frames[:, 0], frames[:, 1], frames[:, 2]
        par = self._par
        muscles = muscle_loads(self.scene.actuation, self.scene.body, self.s, level.t)
        if self.hooks is not None:
            muscles = self._sampled_muscles(muscles, level.t)
        active = muscles[0][:, 2] + self._natural_moment
        moment = moment_component(par[eq.P_EI], y[:, CURV], rate[:, CURV], par[eq.P_ALPHA], active)
        velocity = np.zeros_like(tangent) if self.static else y[:, V_TAN, None] * tangent + y[:, V_NOR, None] * normal
        r = self.positions(level)
        primal = PrimalFields(
            t=level.t, s=self.s, r=r, frames=frames, V=velocity,
            T=y[:, T_TAN, None] * tangent + y[:, T_NOR, None] * normal, M=moment[:, None] * binormal,
            Omega=y[:, CURV, None] * binormal, Omega_dot=rate[:, CURV, None] * binormal,
            omega=rate[:, THETA, None] * binormal, eps=level.eps.copy(), at_cells=True,
            obstacle_force=self._sampled_obstacle_force(level, velocity),
            law_force=self._sampled_law_force(level, r, velocity, tangent))
        return complete_sample(primal, self.scene, self.static, muscles if self.hooks is not None else None,
                               self._surroundings)
