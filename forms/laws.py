"""The constitutive and forcing laws of the rod in UFL: the FEM twins of :mod:`fem_rod.physics`.

Each function here writes one equation whose numba/numpy implementation lives in
:mod:`fem_rod.physics` (box rows, sampled fields); ``tests/test_laws.py`` checks each
pair pointwise.

* :func:`coulomb_friction`: MODEL.md §4, :mod:`fem_rod.physics.friction` (the forward/backward
  switch ``H(x) = (1 + tanh x̄)/2`` with ``x̄`` clamped to ±``SWITCH_CLAMP``, whose value and
  derivative stay finite for every argument);
* :func:`in_plane_normal`: the 3D contact normal ``k × τ/|k × τ|``;
* :func:`strain_law`, :func:`elastic_moment`: MODEL.md §3, :mod:`fem_rod.physics.material`;
* :func:`muscle_couple`: MODEL.md §5, :func:`fem_rod.physics.actuation.muscle_loads`.

Pure UFL: no mesh, no PETSc.
"""
from __future__ import annotations

import ufl

from fem_rod.physics.friction import SWITCH_CLAMP


def forward_backward_switch(x):
    """H(x) = (1 + tanh x̄)/2, x̄ = x clamped to [-SWITCH_CLAMP, SWITCH_CLAMP]."""
    clamped = ufl.max_value(ufl.min_value(x, SWITCH_CLAMP), -SWITCH_CLAMP)
    return 0.5 * (1.0 + ufl.tanh(clamped))


def coulomb_friction(v_t, v_n, friction):
    """(F_τ, F_n) per stretched length for local velocity components (MODEL.md §4).

    ``friction``: a :class:`~fem_rod.forms.coefficients.Friction` (κ2, κ_f, κ_b, ε_v).
    """
    speed = ufl.sqrt(v_t ** 2 + v_n ** 2 + friction.eps_v ** 2)
    ratio = friction.kappa1_backward + (friction.kappa1_forward - friction.kappa1_backward) * \
        forward_backward_switch(v_t / friction.eps_v)
    return -friction.kappa2 * ratio * v_t / speed, -friction.kappa2 * v_n / speed


def in_plane_normal(tangent):
    """k × τ / |k × τ| (MODEL.md §4): the ground-contact normal of a 3D centreline."""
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


def muscle_couple(wave, muscles, axis):
    """(M_act, Q): the active moment and the torque density of the wave about ``axis`` (MODEL.md §5).

    ``muscles``: a :class:`~fem_rod.forms.coefficients.Muscles` whose ``moment_scale`` (1 for
    an active moment, EI for a preferred curvature, else 0) and ``torque_scale`` (1 for a
    torque, else 0) select the mode at run time.
    """
    active, torque = muscles.moment_scale * wave * axis, muscles.torque_scale * wave * axis
    if muscles.active is not None:   # composed actuation: the summed fields (docs/actuation.md §5)
        active, torque = active + muscles.active, torque + muscles.torque
    return active, torque
