"""Anisotropic regularised Coulomb friction of the ground (docs/theory/environment.md#theory-friction, the paper's eqs. 8–9).

The one equation. Force per unit stretched length in the local frame (dimensionless,
``m g μ_n = κ2``)::

    F_τ = -κ2 κ1(V_τ) V_τ / S,    F_n = -κ2 V_n / S,    S = sqrt(V_τ² + V_n² + ε_v²),
    κ1(V_τ) = κ_b + (κ_f - κ_b) H(V_τ / ε_v),            H(x) = (1 + tanh x̄) / 2,

with ``x̄`` = ``x`` clamped where ``tanh`` is ±1 to the last bit (:func:`fem_rod.physics.smooth.tanh_step`):
the smooth forward/backward switch of Hu et al. (2009). In 3D the contact normal ``n`` is the in-plane ``k × τ / |k × τ|``
(:func:`in_plane_normal`).

Implementations of this equation: :func:`friction_and_slopes` (numba: value and exact
slopes; the law of the ground in :mod:`fem_rod.physics.environment`, which the box rows and
every solver's sampled force evaluate) and the UFL twin :func:`fem_rod.forms.laws.coulomb_friction`
(the FEM residual). ``tests/test_laws.py`` checks them against each other pointwise.
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.physics.smooth import tanh_step


@numba.njit(cache=True)
def friction_and_slopes(v_t, v_n, kappa2, ratio_forward, ratio_backward, eps_v):
    """``(F_τ, F_n, ∂F_τ/∂V_τ, ∂F_τ/∂V_n, ∂F_n/∂V_τ, ∂F_n/∂V_n)`` at one point (scalars)."""
    speed = np.sqrt(v_t * v_t + v_n * v_n + eps_v * eps_v)
    ratio = ratio_forward
    ratio_slope = 0.0
    if ratio_forward != ratio_backward:
        switch, switch_slope = tanh_step(v_t / eps_v)
        ratio = ratio_backward + (ratio_forward - ratio_backward) * switch
        ratio_slope = (ratio_forward - ratio_backward) * switch_slope / eps_v
    s3 = speed * speed * speed
    f_t = -kappa2 * ratio * v_t / speed
    f_n = -kappa2 * v_n / speed
    dft_dvt = -kappa2 * (ratio_slope * v_t / speed + ratio * (1.0 / speed - v_t * v_t / s3))
    dft_dvn = kappa2 * ratio * v_t * v_n / s3
    dfn_dvt = kappa2 * v_n * v_t / s3
    dfn_dvn = -kappa2 * (1.0 / speed - v_n * v_n / s3)
    return f_t, f_n, dft_dvt, dft_dvn, dfn_dvt, dfn_dvn


def in_plane_normal(tangent: np.ndarray) -> np.ndarray:
    """k × τ / |k × τ| (the ground-contact normal of docs/theory/environment.md#theory-friction), per node: tangents (N, 3) → (N, 3)."""
    normal = np.cross([0.0, 0.0, 1.0], tangent)
    return normal / np.linalg.norm(normal, axis=1, keepdims=True)
