"""The constitutive and forcing laws of the rod in UFL: the FEM twins of :mod:`fem_rod.physics`.

Each function here writes one equation whose numba/numpy implementation lives in
:mod:`fem_rod.physics` (box rows, sampled fields); ``tests/test_laws.py`` checks each
pair pointwise.

* :func:`coulomb_friction`: docs/theory/environment.md#theory-friction, :mod:`fem_rod.physics.friction` (the forward/backward
  switch ``H(x) = (1 + tanh x̄)/2`` with ``x̄`` clamped to ±``SWITCH_CLAMP``, whose value and
  derivative stay finite for every argument);
* :func:`in_plane_normal`: the 3D contact normal ``k × τ/|k × τ|``;
* :func:`strain_law`, :func:`elastic_moment`: docs/theory/rod.md#theory-constitutive, :mod:`fem_rod.physics.material`;

Pure UFL: no mesh, no PETSc.
"""
from __future__ import annotations

import ufl

from fem_rod.forms.smooth import tanh_step


def coulomb_friction(v_t, v_n, kappa2, kappa_forward, kappa_backward, eps_v):
    """(F_τ, F_n) for the local velocity components and the normal load ``kappa2`` (:mod:`fem_rod.physics.friction`)."""
    speed = ufl.sqrt(v_t ** 2 + v_n ** 2 + eps_v ** 2)
    ratio = kappa_backward + (kappa_forward - kappa_backward) * tanh_step(v_t / eps_v)
    return -kappa2 * ratio * v_t / speed, -kappa2 * v_n / speed


def in_plane_normal(tangent):
    """k × τ / |k × τ| (docs/theory/environment.md#theory-friction): the ground-contact normal of a 3D centreline."""
    horizontal = ufl.sqrt(tangent[0] ** 2 + tangent[1] ** 2)
    return ufl.as_vector((-tangent[1], tangent[0], 0.0)) / horizontal


def strain_law(strain, strain_rate, axial_force, material):
    """Residual of T_τ = EA (ε + α_a ∂ε/∂t), written ε + α_a ε̇ - T_τ / EA (0 for the exact strain)."""
    return strain + material.alpha_axial * strain_rate - material.compliance * axial_force


def elastic_moment(stiffness, curvature, curvature_rate, natural_curvature, alpha=None):
    """K (Ω - Ω0 + α ∂Ω/∂t): one component, or a vector with ``stiffness`` a vector (``ufl.elem_mult``)."""
    measure = curvature - natural_curvature
    if alpha is not None:
        measure = measure + alpha * curvature_rate
    if ufl.rank(measure) == 0:
        return stiffness * measure
    return ufl.elem_mult(stiffness, measure)
