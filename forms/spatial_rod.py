"""Mixed weak form of the 3D visco-elastic Kirchhoff rod (docs/theory/rod.md, docs/theory/environment.md, docs/theory/fem.md#theory-fem-3d), pure UFL.

Fields on the material line ``s ∈ [0, 1]`` (global components unless said otherwise,
the standard Kirchhoff form): position ``r`` (3), the Euler parameters ``q`` (4, a
quaternion at every node), the multiplier ``λ`` of its unit norm, the internal force
``N`` (3; the multiplier of ``r' = (1+ε) τ``), the moment ``m`` in *local* components
``(M_τ, M_n, M_b)`` and, for an extensible rod, the axial strain ``ε``. With
``e = 1 + ε``, ``R`` the frame (columns ``τ, n, b``) and test functions ``δ·``, the
residual is the sum of the terms below, each one function of this module::

    inertia               ∫ m a·δr
    rotary_inertia        ∫ (I ω̇ + ω × I ω)·Rᵀδψ  (vertex rule)     I = diag(J, I_b, I_b), local
    internal_force        ∫ N·δr'
    kirchhoff_constraint  ∫ (r' - e τ)·δN
    axial_law             ∫ (ε + α_a ε̇ - N·τ / EA) δε                 (extensible rods)
    moment_law            ∫ (m - K (Ω - Ω0 + α Ω̇) + M_act)·δm        K = diag(GJ, EI, EI), local
    moment_balance        ∫ (R m)·δψ' - e^pT (τ × N)·δψ
    muscle_torque         - ∫ e^pQ Q·δψ
    unit_norm             ∫ (q·q - 1) δλ + λ q·δq   (vertex rule)
    gravity               - ∫ m g·δr
    end_loads             - Σ_ends (F·δr + M_e·δφ)                       (point terms at the end vertices)
    external_loads        - ∫ f_ext·δr + q_ext·δψ
    environment           - ∫ (f·δr + q·δψ)                            (the ground, a medium, obstacles)
    user_laws             - ∫ f_user·δr                                (force laws from Python, vertex rule)

``(pT, pQ) = (1, 0)`` (Kirchhoff) or ``(3, 2)`` (Tjavaras). The muscles' active moment
``M_act`` and torque density ``Q_loc`` are fields of local components
(:func:`fem_rod.physics.actuation.muscle_loads`), ``Q = R Q_loc``. The polar inertia ``J``
fixes the torsion gauge (``docs/box_method.md``); ``I_b = body.bending_inertia`` (0 by
default, the paper's rod) makes a Rayleigh rod. ``(f, q)`` is the load of the surroundings
(:mod:`fem_rod.forms.environment`). Free ends are natural (``N = 0``, ``m = 0``); end
loads are point terms (dead: global components; follower: the end's local frame).

Rotations between the nodes are the geodesics of :mod:`fem_rod.forms.quaternion`, so the
Darboux vector ``Ω`` is constant on a cell and a planar state (all ``q`` rotations about
``k`` by ``θ``) is exactly the planar form of ``forms/planar_rod.py``. The test functions
of the rotation equation (a Petrov–Galerkin choice) are ``δψ``, the linear interpolant
of the nodal virtual rotations ``2 vec(δq ⊗ q*)/|q|²`` (``= 2 E(q) δq`` for a unit
quaternion, docs/theory/fem.md#theory-fem-virtual-rotations): they hold the rigid virtual rotations, so the semi-discrete
form balances angular momentum exactly (Kirchhoff powers). The unit norm and the rotary
term use the vertex rule ``dv``: the norm is imposed node by node and the spin lives at
the nodes, ``ω = Σ_j c_j log(q* ⊗ q_{n-j})`` (local, the BDF rule on rotation vectors),
as in the 3D box solver.

Time: ``ẏ = a0 y + h_y`` with the history part ``h`` of previous levels, for the position
(velocity ``v``), the velocity (acceleration), ``ε``, the local curvature
(``Ω̇ = a0 Ω + h_Ω``) and the nodal angular velocity. A family a scene does not name is
``None`` in the coefficients and its term is not built (:class:`SpatialRodModel` holds the
structural choices: the strain field, the spin of a dynamic run); damping, powers, natural
curvature, rotary inertia and end loads are coefficient values. No mesh and no PETSc; the Jacobian is ``ufl.derivative``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ufl

from fem_rod.forms import quaternion as quat
from fem_rod.forms.coefficients import HEAD, TAIL, Measures, RodCoefficients
from fem_rod.forms.environment import spatial_environment_term
from fem_rod.forms.laws import elastic_moment, strain_law
from fem_rod.forms.user_laws import spatial_user_law_term

# Order of the fields in the mixed space.
POSITION, QUATERNION, NORM_MULTIPLIER, FORCE, MOMENT, STRAIN = range(6)


@dataclass(frozen=True)
class SpatialRodModel:
    """The structural choices of a 3D residual (the rest are coefficient values)."""

    extensible: bool = True
    rotary_inertia: bool = True     # dynamic runs; a static solve has no spin


@dataclass(frozen=True)
class History:
    """History parts of the BDF rates: of the unknown and its rate (mixed), of the local curvature
    (cell-wise) and of the nodal spin (local); ``quaternions``: q of the previous levels."""

    history: Any
    rate_history: Any
    curvature_history: Any
    spin_history: Any
    quaternions: tuple


@dataclass(frozen=True)
class SpatialState:
    """The unknowns and the kinematics the terms read (docs/theory/rod.md#theory-kinematics)."""

    r: Any
    q: Any
    multiplier: Any
    force: Any
    moment: Any
    strain: Any
    velocity: Any
    acceleration: Any
    strain_rate: Any
    stretch: Any
    frame: Any
    tangent: Any
    curvature: Any
    curvature_rate: Any
    past: History

    @classmethod
    def of(cls, u, past: History, c: RodCoefficients, model: SpatialRodModel, geometry) -> "SpatialState":
        fields, history, rate_history = ufl.split(u), ufl.split(past.history), ufl.split(past.rate_history)
        r, q, multiplier, force, moment = fields[:5]
        a0 = c.scheme.a0
        velocity = a0 * r + history[POSITION]
        strain = fields[STRAIN] if model.extensible else 0.0
        strain_rate = a0 * strain + history[STRAIN] if model.extensible else 0.0
        rotation = quat.cell_rotation(q, geometry)
        frame = quat.rotation_matrix(rotation.quaternion)
        curvature = rotation.darboux
        return cls(r, q, multiplier, force, moment, strain, velocity, a0 * velocity + rate_history[POSITION],
                   strain_rate, 1.0 + strain if model.extensible else 1.0, frame, frame[:, 0], curvature,
                   a0 * curvature + past.curvature_history, past)


@dataclass(frozen=True)
class SpatialTests:
    r: Any
    q: Any
    multiplier: Any
    force: Any
    moment: Any
    strain: Any
    rotation: Any         # δψ (global)
    rotation_slope: Any   # δψ'

    @classmethod
    def of(cls, v, q, model: SpatialRodModel, geometry) -> "SpatialTests":
        tests = ufl.split(v)
        rotation, slope = quat.interpolated_virtual_rotation(q, tests[QUATERNION], geometry)
        return cls(*tests[:5], tests[STRAIN] if model.extensible else None, rotation, slope)


# -- the terms (each: state, tests, coefficients, model, measures -> form, or 0 when absent) --------

def inertia(x: SpatialState, v: SpatialTests, c: RodCoefficients, model, m: Measures):
    """∫ m a·δr: linear momentum (docs/theory/rod.md#theory-linear-momentum)."""
    return c.inertia.mass * ufl.dot(x.acceleration, v.r) * m.dx


def rotary_inertia(x: SpatialState, v: SpatialTests, c: RodCoefficients, model: SpatialRodModel, m: Measures):
    """∫ (I ω̇ + ω × I ω)·Rᵀδψ at the nodes: Euler's equations of the sections, I = diag(J, I_b, I_b).

    With I_b = 0 it is J (ω̇_τ τ + ω_τ ω × τ), the polar inertia that fixes the torsion gauge."""
    if not model.rotary_inertia:
        return 0
    omega = quat.nodal_angular_velocity(x.q, x.past.quaternions, c.scheme.omega_coefficients)
    omega_rate = c.scheme.a0 * omega + x.past.spin_history
    inertia_tensor = ufl.as_vector((c.inertia.polar, c.inertia.bending, c.inertia.bending))
    inertial = ufl.elem_mult(inertia_tensor, omega_rate) + ufl.cross(omega, ufl.elem_mult(inertia_tensor, omega))
    return ufl.dot(inertial, quat.local_virtual_rotation(x.q, v.q)) * m.dv


def internal_force(x: SpatialState, v: SpatialTests, c, model, m: Measures):
    """∫ N·δr': the internal force, integrated by parts (free ends are natural)."""
    return ufl.dot(x.force, v.r.dx(0)) * m.dx


def kirchhoff_constraint(x: SpatialState, v: SpatialTests, c, model, m: Measures):
    """∫ (r' - (1+ε) τ)·δN: the unshearable rod, N its multiplier."""
    return ufl.dot(x.r.dx(0) - x.stretch * x.tangent, v.force) * m.dx


def axial_law(x: SpatialState, v: SpatialTests, c: RodCoefficients, model: SpatialRodModel, m: Measures):
    """∫ (ε + α_a ε̇ - N·τ/EA) δε: the axial Kelvin–Voigt law (docs/theory/rod.md#theory-axial); none if inextensible."""
    if not model.extensible:
        return 0
    return strain_law(x.strain, x.strain_rate, ufl.dot(x.force, x.tangent), c.material) * v.strain * m.dx


def moment_law(x: SpatialState, v: SpatialTests, c: RodCoefficients, model: SpatialRodModel, m: Measures):
    """∫ (m - K (Ω - Ω0 + α Ω̇) + M_act)·δm: bending and torsion (local components)."""
    material = c.material
    stiffness = ufl.as_vector((material.GJ, material.EI, material.EI))
    law = x.moment - elastic_moment(stiffness, x.curvature, x.curvature_rate, material.natural_curvature,
                                    material.alpha)
    if c.muscles is not None:
        law += c.muscles.active
    return ufl.dot(law, v.moment) * m.dx


def moment_balance(x: SpatialState, v: SpatialTests, c: RodCoefficients, model: SpatialRodModel, m: Measures):
    """∫ (R m)·δψ' - e^pT (τ × N)·δψ: the moment balance (Tjavaras' or Kirchhoff's powers, docs/theory/rod.md#theory-moment-balance)."""
    couple = x.stretch ** c.material.moment_powers[0] * ufl.cross(x.tangent, x.force)
    return (ufl.dot(ufl.dot(x.frame, x.moment), v.rotation_slope) - ufl.dot(couple, v.rotation)) * m.dx


def muscle_torque(x: SpatialState, v: SpatialTests, c: RodCoefficients, model: SpatialRodModel, m: Measures):
    """- ∫ e^pQ Q·δψ, Q = R Q_loc: the muscles' torque density (docs/theory/actuation.md#theory-torque-wave)."""
    if c.muscles is None:
        return 0
    torque = ufl.dot(x.frame, c.muscles.torque)
    return -x.stretch ** c.material.moment_powers[1] * ufl.dot(torque, v.rotation) * m.dx


def unit_norm(x: SpatialState, v: SpatialTests, c, model, m: Measures):
    """∫ (q·q - 1) δλ + λ q·δq at the nodes: the unit quaternion, λ its multiplier."""
    return ((ufl.dot(x.q, x.q) - 1.0) * v.multiplier + x.multiplier * ufl.dot(x.q, v.q)) * m.dv


def gravity(x: SpatialState, v: SpatialTests, c: RodCoefficients, model, m: Measures):
    """- ∫ m g·δr: a uniform body force per unit mass."""
    return -c.inertia.mass * ufl.dot(c.gravity, v.r) * m.dx


def end_loads(x: SpatialState, v: SpatialTests, c: RodCoefficients, model, m: Measures):
    """- Σ_ends (F·δr + M_e·δφ) at the end vertices: dead parts global, follower parts in the end's
    frame, F = F_dead + R F_fol and M_e·δφ = M_dead·δφ + M_fol·Rᵀδφ."""
    if c.ends is None:
        return 0
    frame = quat.rotation_matrix(x.q)
    rotation, local_rotation = quat.virtual_rotation(x.q, v.q), quat.local_virtual_rotation(x.q, v.q)
    form = 0
    for tag, load in zip((TAIL, HEAD), c.ends):
        work = (ufl.dot(load.dead_force + ufl.dot(frame, load.follower_force), v.r)
                + ufl.dot(load.dead_moment, rotation) + ufl.dot(load.follower_moment, local_rotation))
        form -= work * m.ds(tag)
    return form


def external_loads(x: SpatialState, v: SpatialTests, c: RodCoefficients, model, m: Measures):
    """- ∫ f_ext·δr + q_ext·δψ: extra distributed loads per unstretched length (hooks, manufactured solutions)."""
    if c.external is None:
        return 0
    return -(ufl.dot(c.external.force, v.r) + ufl.dot(c.external.couple, v.rotation)) * m.dx


def environment(x: SpatialState, v: SpatialTests, c: RodCoefficients, model, m: Measures):
    """- ∫ (f·δr + q·δψ): the load of the surroundings (forms/environment.py); none without any."""
    if c.environment is None:
        return 0
    return spatial_environment_term(x, v, c, m)


def user_laws(x: SpatialState, v: SpatialTests, c: RodCoefficients, model, m: Measures):
    """- ∫ f_user·δr: the force laws written in Python, traced into UFL (forms/user_laws.py); none without any."""
    if c.user_laws is None:
        return 0
    return spatial_user_law_term(x, v, c.user_laws, m)


TERMS = (inertia, rotary_inertia, internal_force, kirchhoff_constraint, axial_law, moment_law, moment_balance,
         muscle_torque, unit_norm, gravity, end_loads, external_loads, environment, user_laws)


def spatial_rod_residual(u, v, past: History, c: RodCoefficients, model: SpatialRodModel, measures: Measures):
    """The residual form ``F(u; δu)``: the sum of :data:`TERMS`.

    ``u``, ``v``: the mixed unknown and test function (fields in the order ``POSITION … STRAIN``);
    ``past``: the BDF history parts; ``c``: the coefficients; ``measures``: ``dx``, ``dv``
    (vertex rule), ``ds`` (end vertices) and ``geometry`` (X, dx/dX) of the geodesic rotation.
    """
    state = SpatialState.of(u, past, c, model, measures.geometry)
    tests = SpatialTests.of(v, ufl.split(u)[QUATERNION], model, measures.geometry)
    return sum(term(state, tests, c, model, measures) for term in TERMS)
