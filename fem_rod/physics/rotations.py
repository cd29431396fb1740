"""Euler parameters (unit quaternions) and the rotation kinematics of docs/theory/rod.md#theory-kinematics.

Conventions (docs/theory/rod.md#theory-euler-parameters; the paper's eq. 2): ``β = (β0, β1, β2, β3)``,
``[τ; n; b] = C(β) [i; j; k]``, and ``R = Cᵀ`` maps local components to global
ones (``τ = R e1``). With the Hamilton product ``p ⊗ q`` one has
``R(p ⊗ q) = R(p) R(q)`` and::

    G(β) = [[-β1,  β0,  β3, -β2],
            [-β2, -β3,  β0,  β1],
            [-β3,  β2, -β1,  β0]],      G Gᵀ = |β|² I,   G β = 0,
    β ⊗ (0, w) = Gᵀ(β) w,

so that (local components, ``'`` = ∂/∂s, ``˙`` = ∂/∂t)::

    Ω = 2 G(β) β'   ⇔   β' = ½ Gᵀ(β) Ω = ½ β ⊗ (0, Ω),      ω = 2 G(β) β̇,
    C' = -[Ω]× C,   Ċ = -[ω]× C.

The exponential and logarithm (rotation vector ``φ`` ⇄ quaternion) are written
through ``tan x / x`` and ``atan x / x`` as functions of ``x²`` so that they are
analytic at ``φ = 0``: the box kernels differentiate them by complex step, so
every function here also accepts complex arrays (no ``abs``, no ``**``).

Names follow cardillo: ``C_beta`` is ``∂C/∂β`` (shape (3, 3, 4), last index
the β component).
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.constants import ATAN_OVER_X, SERIES_LIMIT, TAN_OVER_X


@numba.njit(cache=True)
def _series(x2, coefficients):
    """Horner's rule over a coefficient tuple: the numba twin of :func:`fem_rod.forms.quaternion.horner`."""
    result = coefficients[-1] + 0.0 * x2   # complex when x2 is (complex step)
    for k in range(len(coefficients) - 2, -1, -1):
        result = coefficients[k] + x2 * result
    return result


@numba.njit(cache=True)
def C_matrix(beta):
    """C(β) of the paper's eq. (2): rows are τ, n, b in global components (|β| = 1)."""
    C = np.empty((3, 3), beta.dtype)
    C_matrix_into(beta, C)
    return C


@numba.njit(cache=True)
def C_matrix_into(beta, C):
    """:func:`C_matrix` written into ``C`` (3, 3) (no allocation: the rows' inner loops)."""
    b0, b1, b2, b3 = beta[0], beta[1], beta[2], beta[3]
    C[0, 0] = b0 * b0 + b1 * b1 - b2 * b2 - b3 * b3
    C[0, 1] = 2.0 * (b1 * b2 + b0 * b3)
    C[0, 2] = 2.0 * (b1 * b3 - b0 * b2)
    C[1, 0] = 2.0 * (b1 * b2 - b0 * b3)
    C[1, 1] = b0 * b0 - b1 * b1 + b2 * b2 - b3 * b3
    C[1, 2] = 2.0 * (b2 * b3 + b0 * b1)
    C[2, 0] = 2.0 * (b1 * b3 + b0 * b2)
    C[2, 1] = 2.0 * (b2 * b3 - b0 * b1)
    C[2, 2] = b0 * b0 - b1 * b1 - b2 * b2 + b3 * b3


@numba.njit(cache=True)
def C_matrices(betas):
    """C(β/|β|) for every row of ``betas`` (n, 4): shape (n, 3, 3), rows τ, n, b of each frame."""
    out = np.empty((betas.shape[0], 3, 3))
    for k in range(betas.shape[0]):
        beta = betas[k] / np.sqrt(np.sum(betas[k] * betas[k]))
        out[k] = C_matrix(beta)
    return out


@numba.njit(cache=True)
def C_matrix_beta(beta):
    """∂C/∂β, shape (3, 3, 4): ``C_beta[i, j, k] = ∂C[i, j]/∂β_k``."""
    b0, b1, b2, b3 = beta[0], beta[1], beta[2], beta[3]
    d = np.zeros((3, 3, 4), beta.dtype)
    d[0, 0, 0], d[0, 0, 1], d[0, 0, 2], d[0, 0, 3] = 2 * b0, 2 * b1, -2 * b2, -2 * b3
    d[0, 1, 0], d[0, 1, 1], d[0, 1, 2], d[0, 1, 3] = 2 * b3, 2 * b2, 2 * b1, 2 * b0
    d[0, 2, 0], d[0, 2, 1], d[0, 2, 2], d[0, 2, 3] = -2 * b2, 2 * b3, -2 * b0, 2 * b1
    d[1, 0, 0], d[1, 0, 1], d[1, 0, 2], d[1, 0, 3] = -2 * b3, 2 * b2, 2 * b1, -2 * b0
    d[1, 1, 0], d[1, 1, 1], d[1, 1, 2], d[1, 1, 3] = 2 * b0, -2 * b1, 2 * b2, -2 * b3
    d[1, 2, 0], d[1, 2, 1], d[1, 2, 2], d[1, 2, 3] = 2 * b1, 2 * b0, 2 * b3, 2 * b2
    d[2, 0, 0], d[2, 0, 1], d[2, 0, 2], d[2, 0, 3] = 2 * b2, 2 * b3, 2 * b0, 2 * b1
    d[2, 1, 0], d[2, 1, 1], d[2, 1, 2], d[2, 1, 3] = -2 * b1, -2 * b0, 2 * b3, 2 * b2
    d[2, 2, 0], d[2, 2, 1], d[2, 2, 2], d[2, 2, 3] = 2 * b0, -2 * b1, -2 * b2, 2 * b3
    return d


@numba.njit(cache=True)
def R_matrix(beta):
    """R = Cᵀ: local components to global ones (columns τ, n, b)."""
    return C_matrix(beta).T.copy()


@numba.njit(cache=True)
def G_matrix(beta):
    """G(β) of docs/theory/rod.md#theory-euler-parameters, shape (3, 4)."""
    b0, b1, b2, b3 = beta[0], beta[1], beta[2], beta[3]
    G = np.empty((3, 4), beta.dtype)
    G[0, 0], G[0, 1], G[0, 2], G[0, 3] = -b1, b0, b3, -b2
    G[1, 0], G[1, 1], G[1, 2], G[1, 3] = -b2, -b3, b0, b1
    G[2, 0], G[2, 1], G[2, 2], G[2, 3] = -b3, b2, -b1, b0
    return G


@numba.njit(cache=True)
def darboux(beta, beta_s):
    """Ω = 2 G(β) ∂β/∂s (local components)."""
    return 2.0 * (G_matrix(beta) @ beta_s)


@numba.njit(cache=True)
def angular_velocity(beta, beta_t):
    """ω = 2 G(β) ∂β/∂t (local components)."""
    return 2.0 * (G_matrix(beta) @ beta_t)


@numba.njit(cache=True)
def beta_s_from_darboux(beta, Omega):
    """∂β/∂s = ½ Gᵀ(β) Ω."""
    return 0.5 * (G_matrix(beta).T @ Omega)


@numba.njit(cache=True)
def quat_product(p, q):
    """Hamilton product p ⊗ q (so that R(p ⊗ q) = R(p) R(q))."""
    return np.array([p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
                     p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
                     p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
                     p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]])


@numba.njit(cache=True)
def tan_over_x(x2):
    """tan(x)/x as a function of x² (analytic at 0; complex arguments allowed)."""
    if x2.real < SERIES_LIMIT:
        return _series(x2, TAN_OVER_X)
    x = np.sqrt(x2)
    return np.tan(x) / x


@numba.njit(cache=True)
def atan_over_x(x2):
    """atan(x)/x as a function of x² (analytic at 0; complex arguments allowed)."""
    if x2.real < SERIES_LIMIT:
        return _series(x2, ATAN_OVER_X)
    x = np.sqrt(x2)
    return np.arctan(x) / x


@numba.njit(cache=True)
def quat_exp(phi):
    """Unit quaternion of the rotation vector φ: (cos |φ|/2, sin(|φ|/2) φ/|φ|).

    Written as ``(1, t φ/2)/sqrt(1 + t² |φ|²/4)`` with ``t = tan(|φ|/2)/(|φ|/2)``,
    analytic in φ (valid for |φ| < π).
    """
    half2 = 0.25 * (phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    t = tan_over_x(half2)
    scale = 1.0 / np.sqrt(1.0 + t * t * half2)
    out = np.empty(4, phi.dtype)
    out[0] = scale
    for i in range(3):
        out[i + 1] = scale * 0.5 * t * phi[i]
    return out


@numba.njit(cache=True)
def quat_log(q):
    """Rotation vector φ of the (not necessarily unit) quaternion q, |φ| < π.

    ``φ = 2 atan(|v|/w) v/|v|`` written as ``2 (v/w) atan(x)/x``, ``x² = |v|²/w²``:
    scale-invariant in q, and q, -q give the same φ.
    """
    sign = 1.0 if q[0].real >= 0.0 else -1.0
    w = sign * q[0]
    v1, v2, v3 = sign * q[1], sign * q[2], sign * q[3]
    x2 = (v1 * v1 + v2 * v2 + v3 * v3) / (w * w)
    factor = 2.0 * atan_over_x(x2) / w
    out = np.empty(3, q.dtype)
    out[0] = factor * v1
    out[1] = factor * v2
    out[2] = factor * v3
    return out


@numba.njit(cache=True)
def relative_rotation_vector(beta, beta_other):
    """Rotation vector, in the frame of β, that takes the frame of β to that of ``beta_other``.

    ``log(β* ⊗ β_other)``; for frames on one planar family (angles θ, θ_o about the
    same axis b) it is exactly ``(θ_o - θ) b``.
    """
    out = np.empty(3, beta.dtype)
    relative_rotation_vector_into(beta, beta_other, out)
    return out


@numba.njit(cache=True)
def relative_rotation_vector_into(beta, beta_other, out):
    """:func:`relative_rotation_vector` written into ``out`` without temporaries (for the kernels)."""
    p0, p1, p2, p3 = beta[0], -beta[1], -beta[2], -beta[3]   # β*
    q0, q1, q2, q3 = beta_other[0], beta_other[1], beta_other[2], beta_other[3]
    w = p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3
    v1 = p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2
    v2 = p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1
    v3 = p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0
    if w.real < 0.0:   # q and -q are the same rotation
        w, v1, v2, v3 = -w, -v1, -v2, -v3
    factor = 2.0 * atan_over_x((v1 * v1 + v2 * v2 + v3 * v3) / (w * w)) / w
    out[0] = factor * v1
    out[1] = factor * v2
    out[2] = factor * v3


def quat_about_z(angle: float) -> np.ndarray:
    """β of a rotation by ``angle`` about k: the planar frame of docs/theory/rod.md#theory-planar-motion, τ = (cos, sin, 0)."""
    return np.array([np.cos(0.5 * angle), 0.0, 0.0, np.sin(0.5 * angle)])


def skew(w: np.ndarray) -> np.ndarray:
    """[w]×, the matrix of w × ·."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
