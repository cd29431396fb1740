"""An independent quasi-static oracle for a body of prescribed shape (Hu et al. 2009 style).

The body is inextensible, of unit length and uniform mass, and its curvature is prescribed,
``κ(s, t) = A r(t) cos(2π n_w (s - t) + φ)`` (a wave travelling tail to head; ``r`` the smooth
start ``(1 - cos(π t/T_r))/2`` over ``T_r``, then 1). The shape in the body frame (centre of
mass at the origin, mean tangent angle zero) is

    ψ_b(s) = ∫_0^s κ - mean,     X(s) = ∫_0^s (cos ψ_b, sin ψ_b) - mean,

and the world position is ``r = x_c + R(Θ) X``. Without inertia the rigid motion
``(ẋ_c, Θ̇)`` makes the net force and the net torque about the centre vanish:

    ∫ f(w) ds = 0,   ∫ X × f(w) ds = 0,    w = U + Θ̇ k × X + Ẋ    (body-frame components, U = Rᵀ ẋ_c),

with ``f`` the ground force per length of the velocity ``w`` (split along the tangent
``(cos ψ_b, sin ψ_b)`` and the normal):

* regularised Coulomb friction (docs/theory/environment.md#theory-friction, with ``κ2 = 1``, which scales out):
  ``f = -(κ1(w_t) w_t τ + w_n n)/sqrt(w_t² + w_n² + ε_v²)``, ``κ1 = κ_b + (κ_f - κ_b)(1 + tanh(w_t/ε_v))/2``;
* resistive-force drag: ``f = -(C_t w_t τ + C_n w_n n)``.

The three equations are solved with ``scipy.optimize.root`` (a linear solve for the drag),
the integrals with the trapezoidal rule on a fine uniform grid, and the motion with
``scipy.integrate.solve_ivp``. Nothing here comes from fem_rod: it is the reference the
stiff full model (box method, preferred-curvature actuation) must reach in the limit
``EI, κ2 → ∞``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np
from scipy.integrate import cumulative_trapezoid, solve_ivp, trapezoid
from scipy.optimize import root


@dataclass(frozen=True)
class CurvatureWave:
    """κ(s, t) = A r(t) cos(2π n_w (s - t) + φ), r the smooth start over ``ramp_periods`` periods."""

    amplitude: float
    n_w: float = 1.0
    phase: float = 0.0
    ramp_periods: float = 0.0

    def _ramp(self, t: float) -> tuple[float, float]:
        ramp_time = self.ramp_periods / self.n_w
        if ramp_time <= 0.0 or t >= ramp_time:
            return 1.0, 0.0
        if t <= 0.0:
            return 0.0, 0.0
        return 0.5 * (1.0 - np.cos(np.pi * t / ramp_time)), 0.5 * np.pi / ramp_time * np.sin(np.pi * t / ramp_time)

    def curvature_and_rate(self, s: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        r, r_dot = self._ramp(t)
        argument = 2.0 * np.pi * self.n_w * (s - t) + self.phase
        wave = self.amplitude * np.cos(argument)
        wave_rate = self.amplitude * 2.0 * np.pi * self.n_w * np.sin(argument)
        return r * wave, r_dot * wave + r * wave_rate


@dataclass(frozen=True)
class Coulomb:
    """Regularised anisotropic Coulomb friction (``κ2 = 1``): forward/backward tangential ratios, ε_v."""

    kappa_forward: float
    kappa_backward: float
    eps_v: float = 1e-3

    def force(self, w_t: np.ndarray, w_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        speed = np.sqrt(w_t ** 2 + w_n ** 2 + self.eps_v ** 2)
        ratio = self.kappa_backward + (self.kappa_forward - self.kappa_backward) * 0.5 * (
            1.0 + np.tanh(np.clip(w_t / self.eps_v, -20.0, 20.0)))
        return -ratio * w_t / speed, -w_n / speed


@dataclass(frozen=True)
class Drag:
    """Resistive-force drag per length, tangential C_t and normal C_n."""

    C_t: float
    C_n: float

    def force(self, w_t: np.ndarray, w_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return -self.C_t * w_t, -self.C_n * w_n


Law = Union[Coulomb, Drag]


@dataclass(frozen=True)
class Shape:
    """The body-frame shape at one time: X, Ẋ (n, 2), tangent angle ψ_b and its rate (n,)."""

    s: np.ndarray
    X: np.ndarray
    X_dot: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray


def body_shape(wave: CurvatureWave, t: float, n_points: int = 2001) -> Shape:
    """The prescribed shape in the body frame (centre of mass at 0, mean tangent angle 0), and its rate."""
    s = np.linspace(0.0, 1.0, n_points)
    kappa, kappa_dot = wave.curvature_and_rate(s, t)
    psi = cumulative_trapezoid(kappa, s, initial=0.0)
    psi_dot = cumulative_trapezoid(kappa_dot, s, initial=0.0)
    psi -= trapezoid(psi, s)
    psi_dot -= trapezoid(psi_dot, s)
    tangent = np.column_stack([np.cos(psi), np.sin(psi)])
    tangent_dot = psi_dot[:, None] * np.column_stack([-np.sin(psi), np.cos(psi)])
    X = cumulative_trapezoid(tangent, s, axis=0, initial=0.0)
    X_dot = cumulative_trapezoid(tangent_dot, s, axis=0, initial=0.0)
    X -= trapezoid(X, s, axis=0)
    X_dot -= trapezoid(X_dot, s, axis=0)
    return Shape(s, X, X_dot, psi, psi_dot)


def net_load(law: Law, shape: Shape, U: np.ndarray, spin: float) -> np.ndarray:
    """(F_x, F_y, torque about the centre) of the ground force, body-frame components."""
    w = U[None, :] + spin * np.column_stack([-shape.X[:, 1], shape.X[:, 0]]) + shape.X_dot
    cos, sin = np.cos(shape.psi), np.sin(shape.psi)
    w_t = w[:, 0] * cos + w[:, 1] * sin
    w_n = -w[:, 0] * sin + w[:, 1] * cos
    f_t, f_n = law.force(w_t, w_n)
    f = np.column_stack([f_t * cos - f_n * sin, f_t * sin + f_n * cos])
    torque = shape.X[:, 0] * f[:, 1] - shape.X[:, 1] * f[:, 0]
    return np.array([trapezoid(f[:, 0], shape.s), trapezoid(f[:, 1], shape.s), trapezoid(torque, shape.s)])


def rigid_velocity(law: Law, shape: Shape, guess: np.ndarray | None = None) -> np.ndarray:
    """(U_x, U_y, Θ̇): the body-frame rigid velocity with zero net force and torque."""
    if isinstance(law, Drag):   # linear: the load is affine in (U, Θ̇)
        base = net_load(law, shape, np.zeros(2), 0.0)
        columns = [net_load(law, shape, np.eye(3)[i, :2], np.eye(3)[i, 2]) - base for i in range(3)]
        return np.linalg.solve(np.column_stack(columns), -base)
    start = np.zeros(3) if guess is None else guess
    solution = root(lambda x: net_load(law, shape, x[:2], x[2]), start, method="hybr", tol=1e-13)
    if not solution.success:
        solution = root(lambda x: net_load(law, shape, x[:2], x[2]), start, method="lm", tol=1e-13)
    if not solution.success or np.max(np.abs(net_load(law, shape, solution.x[:2], solution.x[2]))) > 1e-9:
        raise RuntimeError(f"no force-free rigid velocity at this shape: {solution.message}")
    return solution.x


@dataclass
class Motion:
    """The centre of mass (n, 2) and the body-frame angle Θ (n,) at the requested times."""

    times: np.ndarray
    centre: np.ndarray
    heading: np.ndarray


def rigid_motion(wave: CurvatureWave, law: Law, times, centre0=(0.5, 0.0), heading0: float = 0.0,
                 n_points: int = 2001, rtol: float = 1e-10) -> Motion:
    """Integrate ``ẋ_c = R(Θ) U``, ``Θ̇ = Θ̇`` from ``(centre0, heading0)`` at ``times[0]``."""
    times = np.asarray(times, dtype=float)
    last = {"x": np.zeros(3)}

    def rhs(t, state):
        velocity = rigid_velocity(law, body_shape(wave, t, n_points), last["x"])
        last["x"] = velocity
        cos, sin = np.cos(state[2]), np.sin(state[2])
        return [cos * velocity[0] - sin * velocity[1], sin * velocity[0] + cos * velocity[1], velocity[2]]

    solution = solve_ivp(rhs, (times[0], times[-1]), [centre0[0], centre0[1], heading0], t_eval=times,
                         method="DOP853", rtol=rtol, atol=1e-12)
    if not solution.success:
        raise RuntimeError(solution.message)
    return Motion(times, solution.y[:2].T, solution.y[2])


def body_frame_heading(tangent_angles: np.ndarray, s: np.ndarray) -> float:
    """Θ of a body whose tangent angles at ``s`` are given: their mean (the body frame's convention)."""
    return float(trapezoid(tangent_angles, s) / (s[-1] - s[0]))
