"""Anisotropic regularised Coulomb friction (MODEL.md §4, the paper's eqs. 8–9).

Force per unit stretched length in the local frame (dimensionless, ``m g μ_n = κ2``)::

    F_τ = -κ2 κ1(V_τ) V_τ / S,   F_n = -κ2 V_n / S,   S = sqrt(V_τ² + V_n² + ε_v²).

With distinct forward and backward ratios, ``κ1(V_τ) = κ_b + (κ_f - κ_b)(1 + tanh(V_τ/ε_v))/2``
selects them smoothly by the sign of ``V_τ`` (Hu et al. 2009). In 3D the contact normal is
the in-plane ``n = k × τ / |k × τ|`` (:func:`in_plane_normal`).
"""
from __future__ import annotations

import numba
import numpy as np


def friction_local(v_t, v_n, kappa2, ratio_forward, ratio_backward, eps_v):
    """Local friction components ``(F_τ, F_n)`` for local velocities (numpy arrays)."""
    v_t = np.asarray(v_t, dtype=float)
    v_n = np.asarray(v_n, dtype=float)
    speed = np.sqrt(v_t * v_t + v_n * v_n + eps_v * eps_v)
    ratio = ratio_backward + (ratio_forward - ratio_backward) * 0.5 * (1.0 + np.tanh(v_t / eps_v))
    return -kappa2 * ratio * v_t / speed, -kappa2 * v_n / speed


@numba.njit(cache=True)
def friction_and_slopes(v_t, v_n, kappa2, ratio_forward, ratio_backward, eps_v):
    """Scalar ``(F_τ, F_n, ∂F_τ/∂V_τ, ∂F_τ/∂V_n, ∂F_n/∂V_τ, ∂F_n/∂V_n)`` for the Newton solvers."""
    speed = np.sqrt(v_t * v_t + v_n * v_n + eps_v * eps_v)
    ratio = ratio_forward
    ratio_slope = 0.0
    if ratio_forward != ratio_backward:
        th = np.tanh(v_t / eps_v)
        ratio = ratio_backward + (ratio_forward - ratio_backward) * 0.5 * (1.0 + th)
        ratio_slope = (ratio_forward - ratio_backward) * 0.5 * (1.0 - th * th) / eps_v
    s3 = speed * speed * speed
    f_t = -kappa2 * ratio * v_t / speed
    f_n = -kappa2 * v_n / speed
    dft_dvt = -kappa2 * (ratio_slope * v_t / speed + ratio * (1.0 / speed - v_t * v_t / s3))
    dft_dvn = kappa2 * ratio * v_t * v_n / s3
    dfn_dvt = kappa2 * v_n * v_t / s3
    dfn_dvn = -kappa2 * (1.0 / speed - v_n * v_n / s3)
    return f_t, f_n, dft_dvt, dft_dvn, dfn_dvt, dfn_dvn


def in_plane_normal(tangent: np.ndarray) -> np.ndarray:
    """k × τ / |k × τ| (the ground-contact normal of MODEL.md §4), per node: tangents (N, 3)."""
    normal = np.cross([0.0, 0.0, 1.0], tangent)
    return normal / np.linalg.norm(normal, axis=1, keepdims=True)
