"""Mixed weak form of the 3D visco-elastic Kirchhoff rod (MODEL.md §2, §3, §4, §8), pure UFL.

Fields on the material line ``s ∈ [0, 1]`` (global components unless said
otherwise, standard Kirchhoff form): position ``r`` (3), the Euler parameters
``q`` (4, a quaternion at every node), the multiplier ``λ`` of its unit norm,
the internal force ``N`` (3; the multiplier of ``r' = (1+ε) τ``), the moment
``m`` in *local* components ``(M_τ, M_n, M_b)`` and, for an extensible rod, the
axial strain ``ε``. With test functions ``δ·``::

    ∫ m a·δr + N·δr' - e f·δr - g·δr                                    = 0   position
    ∫ (r' - e τ(q))·δN                                                  = 0   force
    ∫ (ε + α_a ε̇ - N·τ / EA) δε                                         = 0   strain
    ∫ (m - K (Ω - Ω0 + α Ω̇) + M_act)·δm                                 = 0   moment (local)
    ∫ (R m)·δψ' - (e^pT τ × N + e^pQ Q)·δψ + R (I ω̇ + ω × I ω)·δψ      = 0   rotation
    ∫ (q·q - 1) δλ + λ q·δq                                             = 0   unit norm

``e = 1 + ε``, ``K = diag(GJ, EI, EI)`` (Kelvin–Voigt damping of torsion and
bending, ``Ω̇`` the rate of the local components, ``Ω0`` the natural curvature),
``R`` the frame (columns ``τ, n, b``), ``f`` the regularised
friction per stretched length with ``n`` the in-plane normal ``k × τ/|k × τ|``
(§4) and, in 3D, the plane's support ``-c V_z k`` (the plane carries the body), ``g``
the gravity force per unit length, ``(pT, pQ) = (1, 0)`` (Kirchhoff)
or ``(3, 2)`` (Tjavaras). The actuation wave ``w(s, t)`` acts about ``b`` and,
times ``a = actuation.out_of_plane``, about the material ``n``: ``Q = w R (0, a, 1)``
(torque density), ``M_act = w (0, a, 1)`` (active moment) or ``EI w (0, a, 1)``
(preferred curvature). ``I = diag(J, I_b, I_b)`` is the sections' rotary inertia
(local): the polar ``J`` about ``τ`` fixes the torsion gauge (``docs/box_method.md``),
and ``I_b = body.bending_inertia`` (0 by default, the paper's rod) makes a Rayleigh rod;
with ``I_b = 0`` the term is ``J (ω̇_τ τ + ω_τ ω × τ)``. Free ends are natural (``N = 0``, ``m = 0``); end loads are point
terms ``- F·δr - M_e·δψ`` at the end vertices (dead: global components; follower:
components in the end's frame).

Rotations between the nodes (the choice that makes planar states exact). The
nodal values ``q_0, q_1`` of a cell are joined by the geodesic (slerp)
``q(X) = q_0 ⊗ exp(X φ)``, ``φ = log(q_0* ⊗ q_1)`` (``X`` the reference
coordinate), rather than by the linear interpolant. Then

* the Darboux vector ``Ω = 2 G(q) q' = φ / (ds/dX)`` (MODEL.md §2) is constant
  on a cell, and a planar state (all ``q`` rotations about ``k`` by ``θ``) has
  ``τ = (cos θ_h, sin θ_h, 0)`` with ``θ_h`` the linear interpolant, ``Ω = θ_h' b``
  and virtual rotations ``δθ_h k``: the planar form of ``forms/planar_rod.py``;
* the interpolation is objective (a rigid rotation of every node rotates the
  field) and invariant under ``q → -q`` and ``q → c q`` at any node, so the
  discrete equations see rotations only; the multiplier fixes the scale.

Test functions of the rotation equation (a Petrov–Galerkin choice): ``δψ`` is the
linear interpolant of the nodal virtual rotations ``2 vec(δq ⊗ q*)/|q|²`` (global;
``= 2 E(q) δq`` for a unit quaternion, MODEL.md §8), the classical test space of
geometrically exact rods. It holds the rigid virtual rotations, so the semi-discrete
form balances angular momentum exactly (Kirchhoff powers), and on planar states it is
``δθ_h k``. (Testing
with the variation of the geodesic instead needs its second derivatives in the
Jacobian, which made the forms three to seven times slower to compile.)
The unit norm and the rotary term are integrated by the vertex (trapezoidal)
rule ``dv``: the norm is then imposed node by node, and the spin lives at the
nodes, ``ω = Σ_j c_j log(q* ⊗ q_{n-j})`` (local, the BDF rule on rotation
vectors, ``c_j = a_j/Δt``), as in the 3D box solver.

Time: ``ẏ = a0 y + h_y`` with the history part ``h`` of previous levels, for the
position (velocity ``v``), the velocity (acceleration), ``ε``, the local
curvature (``Ω̇ = a0 Ω + h_Ω``) and the nodal angular velocity ``ω`` (local). Only the terms a scene
needs are built. No mesh and no PETSc are imported; the Jacobian is
``ufl.derivative`` of the residual.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import ufl

# Below this x², tan x/x and atan x/x are summed as series (error < 1e-16), as in
# fem_rod.physics.rotations: analytic at zero rotation, so derivatives exist there.
SERIES_LIMIT = 1e-2
TAN_SERIES = (1.0, 1.0 / 3.0, 2.0 / 15.0, 17.0 / 315.0, 62.0 / 2835.0, 1382.0 / 155925.0, 21844.0 / 6081075.0)
ATAN_SERIES = (1.0, -1.0 / 3.0, 1.0 / 5.0, -1.0 / 7.0, 1.0 / 9.0, -1.0 / 11.0, 1.0 / 13.0)

# Order of the fields in the mixed space.
POSITION, QUATERNION, NORM_MULTIPLIER, FORCE, MOMENT, STRAIN = range(6)


@dataclass(frozen=True)
class SpatialRodTerms:
    """Which terms the residual contains (a scene builds only what it needs)."""

    extensible: bool = True
    axial_damping: bool = False
    bending_damping: bool = True
    ground: bool = True
    directional_friction: bool = False
    ground_support: bool = False          # the plane's vertical force -c V_z k (no lift-off)
    actuation: Optional[str] = "torque"   # "torque", "active_moment", "curvature" or None
    rotary_inertia: bool = True           # the polar inertia J about τ (the torsion gauge)
    bending_inertia: bool = False         # and I about n and b (a Rayleigh rod)
    moment_powers: tuple[int, int] = (3, 2)
    natural_curvature: bool = False
    gravity: bool = False
    end_loads: tuple[Optional[str], Optional[str]] = (None, None)   # tail, head: "dead", "follower" or None


# Subdomain ids of the end vertices in the ``ds`` measure.
TAIL, HEAD = 1, 2


# -- quaternion algebra (MODEL.md §2; Hamilton product, R(p ⊗ q) = R(p) R(q)) --------------

def series(x2, coefficients):
    result = coefficients[-1]
    for coefficient in reversed(coefficients[:-1]):
        result = coefficient + x2 * result
    return result


def tan_over_x(x2):
    """tan(x)/x as a function of x²."""
    x = ufl.sqrt(x2)
    return ufl.conditional(ufl.lt(x2, SERIES_LIMIT), series(x2, TAN_SERIES), ufl.tan(x) / x)


def atan_over_x(x2):
    """atan(x)/x as a function of x²."""
    x = ufl.sqrt(x2)
    return ufl.conditional(ufl.lt(x2, SERIES_LIMIT), series(x2, ATAN_SERIES), ufl.atan(x) / x)


def vector_part(q):
    return ufl.as_vector((q[1], q[2], q[3]))


def quat_product(p, q):
    return ufl.as_vector((p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
                          p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
                          p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
                          p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]))


def conjugate(q):
    return ufl.as_vector((q[0], -q[1], -q[2], -q[3]))


def rotation_log(q):
    """Rotation vector of the (not necessarily unit) quaternion q: 2 (v/w) atan(|v/w|)/|v/w|.

    Invariant under q → c q for any real c ≠ 0 (so q and -q agree); |φ| < π.
    """
    v = vector_part(q) / q[0]
    return 2.0 * atan_over_x(ufl.dot(v, v)) * v


def rotation_exp(phi):
    """A quaternion (not normalised) of the rotation vector φ: (1, tan(|φ|/2) φ/|φ|), |φ| < π."""
    half2 = 0.25 * ufl.dot(phi, phi)
    t = 0.5 * tan_over_x(half2)
    return ufl.as_vector((1.0, t * phi[0], t * phi[1], t * phi[2]))


def rotation_matrix(q):
    """R(q/|q|) = Cᵀ: local components to global ones; its columns are τ, n, b (MODEL.md §2)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    norm2 = ufl.dot(q, q)
    return ufl.as_matrix((
        (q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2)),
        (2.0 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2.0 * (q2 * q3 - q0 * q1)),
        (2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3))) / norm2


def virtual_rotation(q, dq):
    """δφ = 2 vec(δq ⊗ q*)/|q|² (global): the rotation of the frame under the variation δq."""
    return 2.0 * vector_part(quat_product(dq, conjugate(q))) / ufl.dot(q, q)


def local_virtual_rotation(q, dq):
    """R^T δφ = 2 vec(q* ⊗ δq)/|q|²: the virtual rotation in local components."""
    return 2.0 * vector_part(quat_product(conjugate(q), dq)) / ufl.dot(q, q)


def in_plane_normal(tangent):
    """k × τ / |k × τ| (MODEL.md §4): the ground-contact normal of the centreline."""
    horizontal = ufl.sqrt(tangent[0] ** 2 + tangent[1] ** 2)
    return ufl.as_vector((-tangent[1], tangent[0], 0.0)) / horizontal


# -- the rotation field of a cell -----------------------------------------------------------

@dataclass(frozen=True)
class CellRotation:
    """The geodesic rotation field of a cell built from the P1 nodal quaternions (see the module docstring)."""

    quaternion: Any     # q(X) = q_0 ⊗ exp(X φ), not normalised
    darboux: Any        # Ω (local components), constant on the cell


def cell_rotation(q, geometry) -> CellRotation:
    """``q``: the P1 quaternion field; ``geometry``: (X, dx/dX) — reference coordinate and cell Jacobian."""
    X, jacobian = geometry
    dq_dX = q.dx(0) * jacobian
    q_start = q - X * dq_dX          # the value at reference vertex 0 (P1: exact)
    q_end = q_start + dq_dX
    phi = rotation_log(quat_product(conjugate(q_start), q_end))
    return CellRotation(quat_product(q_start, rotation_exp(X * phi)), phi / jacobian)


def interpolated_virtual_rotation(q, dq, geometry):
    """(δψ, δψ'): the P1 interpolant of the nodal virtual rotations 2 vec(δq ⊗ q*)/|q|² (global)."""
    X, jacobian = geometry
    dq_dX, test_dX = q.dx(0) * jacobian, dq.dx(0) * jacobian
    q_start, test_start = q - X * dq_dX, dq - X * test_dX
    start = virtual_rotation(q_start, test_start)
    end = virtual_rotation(q_start + dq_dX, test_start + test_dX)
    return start + X * (end - start), (end - start) / jacobian


def darboux_vector(q, geometry):
    """Ω (local) of the cell: the curvature and twist of MODEL.md §2."""
    return cell_rotation(q, geometry).darboux


def nodal_angular_velocity(q, past_quaternions, omega_coefficients):
    """ω = Σ_j c_j log(q* ⊗ q_{n-j}) (local), at the nodes (vertex rule only)."""
    omega = ufl.as_vector((0.0, 0.0, 0.0))
    for q_past, coefficient in zip(past_quaternions, omega_coefficients):
        omega = omega + coefficient * rotation_log(quat_product(conjugate(q), q_past))
    return omega


# -- loads ----------------------------------------------------------------------------------

def ground_force(velocity, tangent, c: dict[str, Any], terms: SpatialRodTerms):
    """Regularised anisotropic Coulomb force per stretched length, global components (MODEL.md §4),
    plus the plane's vertical support ``-c V_z k`` when the scene has it (``ground.support_damping``)."""
    normal = in_plane_normal(tangent)
    v_t, v_n = ufl.dot(velocity, tangent), ufl.dot(velocity, normal)
    speed = ufl.sqrt(v_t ** 2 + v_n ** 2 + c["eps_v"] ** 2)
    ratio = c["kappa1_forward"]
    if terms.directional_friction:
        ratio = c["kappa1_backward"] + (c["kappa1_forward"] - c["kappa1_backward"]) * 0.5 * (
            1.0 + ufl.tanh(v_t / c["eps_v"]))
    force = -c["kappa2"] * (ratio * v_t * tangent + v_n * normal) / speed
    if terms.ground_support:
        force -= c["support_damping"] * velocity[2] * ufl.as_vector((0.0, 0.0, 1.0))
    return force


def actuation_direction(c):
    """Local components (0, a, 1) of the axis the wave acts about (a = out_of_plane)."""
    return ufl.as_vector((0.0, c["out_of_plane"], 1.0))


def end_load_terms(q, dr, dq, c: dict[str, Any], terms: SpatialRodTerms, ds):
    """``- Σ_ends (F·δr + M_e·δφ)`` at the end vertices; ``c["force_tail"]`` etc. are the applied loads.

    Dead loads are global components; follower loads are components in the end's frame,
    ``F = R(q) F_loc`` and ``M_e·δφ = M_loc·Rᵀδφ``.
    """
    form = 0
    for (name, tag), kind in zip((("tail", TAIL), ("head", HEAD)), terms.end_loads):
        if kind is None:
            continue
        force, moment = c[f"force_{name}"], c[f"moment_{name}"]
        if kind == "follower":
            work = ufl.dot(ufl.dot(rotation_matrix(q), force), dr) + ufl.dot(moment, local_virtual_rotation(q, dq))
        else:
            work = ufl.dot(force, dr) + ufl.dot(moment, virtual_rotation(q, dq))
        form -= work * ds(tag)
    return form


# -- the residual ---------------------------------------------------------------------------

def spatial_rod_residual(u, v, past, c: dict[str, Any], terms: SpatialRodTerms, dx, dv, geometry, ds=None):
    """Residual form ``F(u; δu)``.

    ``u``/``v``: the mixed unknown and test function (fields in the order of
    ``POSITION … STRAIN``); ``past``: dict of UFL coefficients — ``history`` and
    ``rate_history`` (mixed, the history parts of the BDF rates of ``u`` and of
    its rate), ``curvature_history`` (local Ω, 3-vector), ``spin_history``
    (ω at the nodes, local), ``quaternions`` (q of the previous levels) and ``wave``;
    ``c``: UFL constants ``a0 omega_coefficients m EI GJ alpha J compliance
    alpha_axial kappa2 kappa1_forward kappa1_backward eps_v out_of_plane`` (and
    ``support_damping``, ``I``, ``kappa0``, ``gravity``, ``force_tail``, ``moment_tail``,
    ``force_head``, ``moment_head`` when the terms need them); ``dx``: the Gauss measure, ``dv`` the
    vertex (trapezoidal) measure, ``ds`` the end vertices (ids ``TAIL``, ``HEAD``);
    ``geometry``: (reference coordinate X, dx/dX).
    """
    fields, tests = ufl.split(u), ufl.split(v)
    history, rate_history = ufl.split(past["history"]), ufl.split(past["rate_history"])
    r, q, multiplier, force, moment = fields[:5]
    dr, dq, dmultiplier, dforce, dmoment = tests[:5]
    a0, wave = c["a0"], past["wave"]
    velocity = a0 * r + history[POSITION]
    acceleration = a0 * velocity + rate_history[POSITION]
    stretch = 1.0
    if terms.extensible:
        strain, dstrain = fields[STRAIN], tests[STRAIN]
        stretch = 1.0 + strain
    p_tension, p_torque = terms.moment_powers

    rotation = cell_rotation(q, geometry)
    frame = rotation_matrix(rotation.quaternion)
    tangent = frame[:, 0]
    curvature = rotation.darboux
    virtual, virtual_slope = interpolated_virtual_rotation(q, dq, geometry)

    form = c["m"] * ufl.dot(acceleration, dr) * dx + ufl.dot(force, dr.dx(0)) * dx
    if terms.ground:
        form -= stretch * ufl.dot(ground_force(velocity, tangent, c, terms), dr) * dx
    if terms.gravity:
        form -= c["m"] * ufl.dot(c["gravity"], dr) * dx
    form += ufl.dot(r.dx(0) - stretch * tangent, dforce) * dx
    if terms.extensible:
        strain_law = strain - c["compliance"] * ufl.dot(force, tangent)
        if terms.axial_damping:
            strain_law += c["alpha_axial"] * (a0 * strain + history[STRAIN])
        form += strain_law * dstrain * dx

    strain_measure = curvature
    if terms.natural_curvature:
        strain_measure = curvature - c["kappa0"]
    if terms.bending_damping:
        strain_measure = strain_measure + c["alpha"] * (a0 * curvature + past["curvature_history"])
    elastic = ufl.as_vector((c["GJ"] * strain_measure[0], c["EI"] * strain_measure[1], c["EI"] * strain_measure[2]))
    moment_law = moment - elastic
    if terms.actuation == "active_moment":
        moment_law += wave * actuation_direction(c)
    elif terms.actuation == "curvature":
        moment_law += c["EI"] * wave * actuation_direction(c)
    form += ufl.dot(moment_law, dmoment) * dx

    couple = stretch ** p_tension * ufl.cross(tangent, force)
    if terms.actuation == "torque":
        couple += stretch ** p_torque * wave * ufl.dot(frame, actuation_direction(c))
    form += (ufl.dot(ufl.dot(frame, moment), virtual_slope) - ufl.dot(couple, virtual)) * dx

    # Vertex terms: the nodal unit norm and the spin about τ.
    form += ((ufl.dot(q, q) - 1.0) * dmultiplier + multiplier * ufl.dot(q, dq)) * dv
    if terms.rotary_inertia:
        omega = nodal_angular_velocity(q, past["quaternions"], c["omega_coefficients"])
        omega_rate = a0 * omega + past["spin_history"]
        if terms.bending_inertia:   # Euler's equations of the section, inertia diag(J, I, I)
            inertia = ufl.as_vector((c["J"], c["I"], c["I"]))
            momentum = ufl.elem_mult(inertia, omega)
            inertial = ufl.elem_mult(inertia, omega_rate) + ufl.cross(omega, momentum)
        else:
            e1 = ufl.as_vector((1.0, 0.0, 0.0))
            inertial = c["J"] * (omega_rate[0] * e1 + omega[0] * ufl.cross(omega, e1))     # local components
        form += ufl.dot(inertial, local_virtual_rotation(q, dq)) * dv
    if any(kind is not None for kind in terms.end_loads):
        form += end_load_terms(q, dr, dq, c, terms, ds)
    return form
