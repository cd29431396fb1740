"""The rod's Kelvin–Voigt material laws (docs/theory/rod.md#theory-constitutive): axial strain from tension, moment from curvature.

The one pair of equations (dimensionless, local components)::

    T_τ = EA (ε + α_a ∂ε/∂t)                          axial (α_a = body.alpha_axial, off by default)
    M   = K (Ω - Ω0 + α ∂Ω/∂t) - M_act,  K = diag(GJ, EI, EI)     bending and torsion

With a BDF rate ``∂y/∂t = c0 y + h`` (``h`` the history part of the previous levels,
:mod:`fem_rod.time_schemes`) the axial law solved for the strain is
``ε = (T_τ / EA - α_a h_ε) / (1 + α_a c0)``: :func:`strain_from_tension`, used by both box
solvers inside their rows and after each step. The moment law is :func:`moment_component`
(box rows, sampled moments). The FEM writes the same laws as residuals in UFL
(:mod:`fem_rod.forms.laws`); ``tests/test_laws.py`` checks the two pointwise.
"""
from __future__ import annotations

import numba


@numba.njit(cache=True)
def strain_from_tension(tension, strain_history, compliance, alpha_axial, c0):
    """ε from T_τ = EA (ε + α_a ∂ε/∂t), ∂ε/∂t = c0 ε + h_ε; ``compliance = 1/EA`` (0: inextensible)."""
    return (tension * compliance - alpha_axial * strain_history) / (1.0 + alpha_axial * c0)


@numba.njit(cache=True)
def strain_slope(compliance, alpha_axial, c0):
    """∂ε/∂T_τ of :func:`strain_from_tension`."""
    return compliance / (1.0 + alpha_axial * c0)


@numba.njit(cache=True)
def moment_component(stiffness, curvature, curvature_rate, alpha, active):
    """One component of M = K (Ω + α ∂Ω/∂t) - M_act (natural curvature enters through ``active``)."""
    return stiffness * (curvature + alpha * curvature_rate) - active
