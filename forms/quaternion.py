"""Quaternion algebra in UFL: rotations, their logarithm and exponential, and the geodesic cell rotation.

Conventions of docs/theory/rod.md#theory-euler-parameters (the paper's eq. 2): ``q = (q0, q1, q2, q3)``, the Hamilton product
``p ⊗ q`` with ``R(p ⊗ q) = R(p) R(q)``, ``R = Cᵀ`` mapping local components to global ones
(its columns are ``τ, n, b``). The logarithm and exponential are written through
``tan x / x`` and ``atan x / x`` as functions of ``x²``, summed as the series of
:mod:`fem_rod.constants` below ``SERIES_LIMIT`` (the numba twins in
:mod:`fem_rod.physics.rotations` use the same constants), so they are analytic at zero
rotation and ``ufl.derivative`` exists there.

The rotation between two nodes is the geodesic ``q(X) = q_0 ⊗ exp(X φ)``,
``φ = log(q_0* ⊗ q_1)`` (``X`` the cell's reference coordinate): its Darboux vector is
constant on a cell, the interpolation is objective and invariant under ``q → ±c q`` at
any node, and planar states are exactly the planar angle field (``forms/spatial_rod.py``).
Pure UFL: no mesh, no PETSc.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ufl

from fem_rod.constants import ATAN_OVER_X, SERIES_LIMIT, TAN_OVER_X


def horner(x2, coefficients):
    """Σ coefficients[k] x2^k by Horner's rule, innermost term first (a UFL expression)."""
    result = coefficients[-1]
    for coefficient in reversed(coefficients[:-1]):
        result = coefficient + x2 * result
    return result


def tan_over_x(x2):
    """tan(x)/x as a function of x²."""
    x = ufl.sqrt(x2)
    return ufl.conditional(ufl.lt(x2, SERIES_LIMIT), horner(x2, TAN_OVER_X), ufl.tan(x) / x)


def atan_over_x(x2):
    """atan(x)/x as a function of x²."""
    x = ufl.sqrt(x2)
    return ufl.conditional(ufl.lt(x2, SERIES_LIMIT), horner(x2, ATAN_OVER_X), ufl.atan(x) / x)


def vector_part(q):
    return ufl.as_vector((q[1], q[2], q[3]))


def product(p, q):
    """The Hamilton product p ⊗ q."""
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
    t = 0.5 * tan_over_x(0.25 * ufl.dot(phi, phi))
    return ufl.as_vector((1.0, t * phi[0], t * phi[1], t * phi[2]))


def rotation_matrix(q):
    """R(q/|q|) = Cᵀ: local components to global ones; its columns are τ, n, b (docs/theory/rod.md#theory-euler-parameters)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    norm2 = ufl.dot(q, q)
    return ufl.as_matrix((
        (q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2)),
        (2.0 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2.0 * (q2 * q3 - q0 * q1)),
        (2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3))) / norm2


def virtual_rotation(q, dq):
    """δφ = 2 vec(δq ⊗ q*)/|q|² (global): the rotation of the frame under the variation δq."""
    return 2.0 * vector_part(product(dq, conjugate(q))) / ufl.dot(q, q)


def local_virtual_rotation(q, dq):
    """Rᵀ δφ = 2 vec(q* ⊗ δq)/|q|²: the virtual rotation in local components."""
    return 2.0 * vector_part(product(conjugate(q), dq)) / ufl.dot(q, q)


def relative_rotation(q, q_other):
    """log(q* ⊗ q_other): the rotation vector, in the frame of q, that takes it to q_other."""
    return rotation_log(product(conjugate(q), q_other))


@dataclass(frozen=True)
class CellRotation:
    """The geodesic rotation field of a cell from its two nodal quaternions."""

    quaternion: Any     # q(X) = q_0 ⊗ exp(X φ), not normalised
    darboux: Any        # Ω (local components), constant on the cell


def cell_rotation(q, geometry) -> CellRotation:
    """``q``: the P1 quaternion field; ``geometry``: (X, dx/dX), the reference coordinate and cell Jacobian."""
    X, jacobian = geometry
    dq_dX = q.dx(0) * jacobian
    q_start = q - X * dq_dX          # the value at reference vertex 0 (P1: exact)
    phi = relative_rotation(q_start, q_start + dq_dX)
    return CellRotation(product(q_start, rotation_exp(X * phi)), phi / jacobian)


def interpolated_virtual_rotation(q, dq, geometry):
    """(δψ, δψ'): the P1 interpolant of the nodal virtual rotations 2 vec(δq ⊗ q*)/|q|² (global)."""
    X, jacobian = geometry
    dq_dX, test_dX = q.dx(0) * jacobian, dq.dx(0) * jacobian
    q_start, test_start = q - X * dq_dX, dq - X * test_dX
    start = virtual_rotation(q_start, test_start)
    end = virtual_rotation(q_start + dq_dX, test_start + test_dX)
    return start + X * (end - start), (end - start) / jacobian


def nodal_angular_velocity(q, past_quaternions, omega_coefficients):
    """ω = Σ_j c_j log(q* ⊗ q_{n-j}) (local): the BDF rule on rotation vectors, at the nodes."""
    omega = ufl.as_vector((0.0, 0.0, 0.0))
    for q_past, coefficient in zip(past_quaternions, omega_coefficients):
        omega = omega + coefficient * relative_rotation(q, q_past)
    return omega
