"""Mixed weak form of the planar visco-elastic Kirchhoff rod (docs/theory/fem.md#theory-fem), pure UFL.

Fields on the material line ``s ∈ [0, 1]`` (global components, the standard
Kirchhoff form): position ``r`` (2), tangent angle ``θ``, internal force ``N`` (2; the
multiplier of ``r' = (1+ε) τ``), bending moment ``M`` and, for an extensible rod, the
axial strain ``ε``. With ``e = 1 + ε``, ``τ = (cos θ, sin θ)`` and test functions ``δ·``,
the residual is the sum of the terms below, each one function of this module::

    inertia               ∫ m a·δr                                   (+ ∫ I θ̈ δθ, rotary_inertia)
    internal_force        ∫ N·δr'
    kirchhoff_constraint  ∫ (r' - e τ)·δN
    axial_law             ∫ (ε + α_a ε̇ - N·τ / EA) δε                 (extensible rods)
    moment_law            ∫ (M - EI (θ' - κ0 + α θ̇') + M_act) δM      (α term: damped rods)
    moment_balance        ∫ M δθ' - e^pT (τ × N)·k δθ
    muscle_torque         - ∫ e^pQ Q δθ
    gravity               - ∫ m g·δr
    end_loads             - Σ_ends (F·δr + M_e δθ)                     (point terms at the end vertices)
    external_loads        - ∫ f_ext·δr + q_ext δθ
    environment           - ∫ (f·δr + q_z δθ)                         (the ground, a medium, obstacles)
    user_laws             - ∫ f_user·δr                               (force laws from Python, vertex rule)

``(pT, pQ) = (1, 0)`` (Kirchhoff) or ``(3, 2)`` (Tjavaras, the box method's default).
Free ends are natural (``N = M = 0``); an end load makes ``N(1) = F_head``,
``N(0) = -F_tail`` and likewise for ``M``. Dead loads have constant global components,
follower loads ``F_τ τ(θ) + F_n n(θ)`` turn with the end. The muscles' active moment ``M_act``
and torque density ``Q`` are fields (:func:`fem_rod.physics.actuation.muscle_loads`).
Held ends are Dirichlet conditions the solver imposes.

Time enters through the BDF rule ``ẏ = a0 y + h_y`` (``h_y`` the history part of the
previous levels, a coefficient) for the position, the velocity ``v = ṙ``
(acceleration ``a = a0 v + h_v``), the angle and the strain. A family a scene does not
name (surroundings, muscles, end loads, extra loads) is ``None`` in the coefficients and its
term is not built, and an inextensible rod has no strain field (:class:`PlanarRodModel`).
Everything else is a coefficient value, read at run time: the damping (``α = 0`` makes
its term vanish), the powers, the natural curvature, the rotary inertia, the end loads,
the actuation. One compiled form then serves many scenes.

No mesh and no PETSc are imported; the Jacobian is ``ufl.derivative`` of the residual.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ufl

from fem_rod.forms.coefficients import HEAD, TAIL, Measures, RodCoefficients
from fem_rod.forms.environment import planar_environment_term
from fem_rod.forms.laws import elastic_moment, strain_law
from fem_rod.forms.user_laws import planar_user_law_term

# Order of the fields in the mixed space.
POSITION, ANGLE, FORCE, MOMENT, STRAIN = range(5)


@dataclass(frozen=True)
class PlanarRodModel:
    """The structural choice of a planar residual: the strain field (the rest are coefficient values)."""

    extensible: bool = True


@dataclass(frozen=True)
class History:
    """History parts ``h`` of the BDF rates of the unknown (``history``) and of its rate (``rate_history``)."""

    history: Any
    rate_history: Any


def tangent(theta):
    return ufl.as_vector((ufl.cos(theta), ufl.sin(theta)))


def normal(theta):
    return ufl.as_vector((-ufl.sin(theta), ufl.cos(theta)))


def cross_z(a, b):
    """k-component of a × b for in-plane vectors."""
    return a[0] * b[1] - a[1] * b[0]


@dataclass(frozen=True)
class PlanarState:
    """The unknowns and the kinematics the terms read (docs/theory/rod.md#theory-kinematics, planar)."""

    r: Any
    theta: Any
    force: Any
    moment: Any
    strain: Any
    velocity: Any
    acceleration: Any
    angle_rate: Any
    strain_rate: Any
    angular_acceleration: Any
    tangent: Any
    stretch: Any

    @classmethod
    def of(cls, u, past: History, c: RodCoefficients, model: PlanarRodModel) -> "PlanarState":
        fields, history, rate_history = ufl.split(u), ufl.split(past.history), ufl.split(past.rate_history)
        r, theta, force, moment = fields[:4]
        a0 = c.scheme.a0
        velocity = a0 * r + history[POSITION]
        angle_rate = a0 * theta + history[ANGLE]
        strain = fields[STRAIN] if model.extensible else 0.0
        strain_rate = a0 * strain + history[STRAIN] if model.extensible else 0.0
        return cls(r, theta, force, moment, strain, velocity, a0 * velocity + rate_history[POSITION], angle_rate,
                   strain_rate, a0 * angle_rate + rate_history[ANGLE], tangent(theta),
                   1.0 + strain if model.extensible else 1.0)


# -- the terms (each: state, tests, coefficients, model, measures -> form, or 0 when absent) --------

def inertia(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """∫ m a·δr: linear momentum (docs/theory/rod.md#theory-linear-momentum)."""
    return c.inertia.mass * ufl.dot(x.acceleration, v[POSITION]) * m.dx


def rotary_inertia(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """∫ I θ̈ δθ: the sections' rotary inertia of bending (a Rayleigh rod; none in the paper's rod)."""
    if c.inertia.bending is None:
        return 0
    return c.inertia.bending * x.angular_acceleration * v[ANGLE] * m.dv


def internal_force(x: PlanarState, v, c, model, m: Measures):
    """∫ N·δr': the internal force, integrated by parts (free ends are natural)."""
    return ufl.dot(x.force, v[POSITION].dx(0)) * m.dx


def kirchhoff_constraint(x: PlanarState, v, c, model, m: Measures):
    """∫ (r' - (1+ε) τ)·δN: the unshearable rod, N its multiplier."""
    return ufl.dot(x.r.dx(0) - x.stretch * x.tangent, v[FORCE]) * m.dx


def axial_law(x: PlanarState, v, c: RodCoefficients, model: PlanarRodModel, m: Measures):
    """∫ (ε + α_a ε̇ - N·τ/EA) δε: the axial Kelvin–Voigt law (docs/theory/rod.md#theory-axial); none if inextensible."""
    if not model.extensible:
        return 0
    return strain_law(x.strain, x.strain_rate, ufl.dot(x.force, x.tangent), c.material) * v[STRAIN] * m.dx


def moment_law(x: PlanarState, v, c: RodCoefficients, model: PlanarRodModel, m: Measures):
    """∫ (M - EI (θ' - κ0 + α θ̇') + M_act) δM: the bending law with the muscles' active moment."""
    material = c.material
    elastic = elastic_moment(material.EI, x.theta.dx(0), x.angle_rate.dx(0), material.natural_curvature,
                             material.alpha)
    law = x.moment - elastic
    if c.muscles is not None:
        law += c.muscles.active
    return law * v[MOMENT] * m.dx


def moment_balance(x: PlanarState, v, c: RodCoefficients, model: PlanarRodModel, m: Measures):
    """∫ M δθ' - e^pT (τ × N)·k δθ: the moment balance (Tjavaras' or Kirchhoff's powers, docs/theory/rod.md#theory-moment-balance)."""
    p_tension = c.material.moment_powers[0]
    return (x.moment * v[ANGLE].dx(0) - x.stretch ** p_tension * cross_z(x.tangent, x.force) * v[ANGLE]) * m.dx


def muscle_torque(x: PlanarState, v, c: RodCoefficients, model: PlanarRodModel, m: Measures):
    """- ∫ e^pQ Q δθ: the muscles' torque density (docs/theory/actuation.md#theory-torque-wave)."""
    if c.muscles is None:
        return 0
    return -x.stretch ** c.material.moment_powers[1] * c.muscles.torque * v[ANGLE] * m.dx


def gravity(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """- ∫ m g·δr: a uniform body force per unit mass."""
    return -c.inertia.mass * ufl.dot(c.gravity, v[POSITION]) * m.dx


def end_loads(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """- Σ_ends (F·δr + M_e δθ) at the end vertices; F = F_dead + F_τ τ + F_n n (follower part)."""
    if c.ends is None:
        return 0
    form = 0
    for tag, load in zip((TAIL, HEAD), c.ends):
        follower = load.follower_force
        force = load.dead_force + follower[0] * x.tangent + follower[1] * normal(x.theta)
        form -= (ufl.dot(force, v[POSITION]) + (load.dead_moment + load.follower_moment) * v[ANGLE]) * m.ds(tag)
    return form


def external_loads(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """- ∫ f_ext·δr + q_ext δθ: extra distributed loads per unstretched length (hooks, manufactured solutions)."""
    if c.external is None:
        return 0
    return -(ufl.dot(c.external.force, v[POSITION]) + c.external.couple * v[ANGLE]) * m.dx


def environment(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """- ∫ (f·δr + q_z δθ): the load of the surroundings (forms/environment.py); none without any."""
    if c.environment is None:
        return 0
    return planar_environment_term(x, v, c, POSITION, ANGLE, m)


def user_laws(x: PlanarState, v, c: RodCoefficients, model, m: Measures):
    """- ∫ f_user·δr: the force laws written in Python, traced into UFL (forms/user_laws.py); none without any."""
    if c.user_laws is None:
        return 0
    return planar_user_law_term(x, v, c.user_laws, POSITION, m)


TERMS = (inertia, rotary_inertia, internal_force, kirchhoff_constraint, axial_law, moment_law, moment_balance,
         muscle_torque, gravity, end_loads, external_loads, environment, user_laws)


def planar_rod_residual(u, v, past: History, c: RodCoefficients, model: PlanarRodModel, measures: Measures):
    """The residual form ``F(u; δu)``: the sum of :data:`TERMS`.

    ``u``, ``v``: the mixed unknown and test function (fields in the order ``POSITION … STRAIN``);
    ``past``: the BDF history parts; ``c``: the coefficients; ``measures``: ``dx``, ``dv``
    (the rotary inertia's vertex rule) and ``ds`` (end vertices, for end loads).
    """
    state = PlanarState.of(u, past, c, model)
    tests = ufl.split(v)
    return sum(term(state, tests, c, model, measures) for term in TERMS)
