"""The smooth functions of the laws in UFL: the FEM twins of :mod:`fem_rod.physics.smooth`.

The clamps are those of the numba kernels (:mod:`fem_rod.constants`). Every operand the generated
code may evaluate outside its branch stays finite (FFCx can hoist both branches of a conditional):
the exponent is clamped before ``exp``. Pure UFL: no mesh, no PETSc.
"""
from __future__ import annotations

import ufl

from fem_rod.constants import SWITCH_CLAMP, X_CUT


def tanh_step(x):
    """S(x) = (1 + tanh x̄)/2, x̄ = x clamped to [-SWITCH_CLAMP, SWITCH_CLAMP]."""
    return 0.5 * (1.0 + ufl.tanh(ufl.max_value(ufl.min_value(x, SWITCH_CLAMP), -SWITCH_CLAMP)))


def softplus_and_logistic(x):
    """(φ, σ): 0 below -X_CUT, (x, 1) above X_CUT, ln(1 + eˣ) and its slope between."""
    ex = ufl.exp(ufl.max_value(ufl.min_value(x, X_CUT), -X_CUT))
    phi = ufl.conditional(ufl.le(x, -X_CUT), 0.0, ufl.conditional(ufl.ge(x, X_CUT), x, ufl.ln(1.0 + ex)))
    sigma = ufl.conditional(ufl.le(x, -X_CUT), 0.0, ufl.conditional(ufl.ge(x, X_CUT), 1.0, ex / (1.0 + ex)))
    return phi, sigma
