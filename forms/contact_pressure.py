"""The contact's normal pressure that cannot pull, in UFL: the FEM twin of
:func:`fem_rod.physics.contact_pressure.contact_pressure` (docs/environment.md §2, docs/obstacles.md §2)::

    N(E, D) = η E φ(x),   x = (E - D)/(η E),   φ(x) = ln(1 + eˣ),

``N = E - D`` for ``x ≥ X_CUT``, ``N = 0`` for ``x ≤ -X_CUT`` and for ``E ≤ E_FLOOR``. Every operand that the
generated code may evaluate outside its branch stays finite (the compiler can hoist both branches of a
conditional): the divisor is ``E`` only where ``E > E_FLOOR`` (else 1; so ``∂x/∂E = D/(η E²)`` cannot overflow), and the exponent is clamped to
``[-X_CUT, X_CUT]``, so value and derivatives are finite for every argument. Pure UFL: no mesh, no PETSc.
"""
from __future__ import annotations

import ufl

from fem_rod.constants import E_FLOOR, NO_PULL_WIDTH, X_CUT
from fem_rod.forms.smooth import softplus_and_logistic


def contact_pressure(elastic, damping_term):
    """N(E, D) ≥ 0 from the elastic part ``E ≥ 0`` and the dashpot term ``D = c σ ḋ`` (UFL scalars)."""
    touching = ufl.gt(elastic, E_FLOOR)
    width = NO_PULL_WIDTH * ufl.conditional(touching, elastic, 1.0)
    x = (elastic - damping_term) / width
    inside = ufl.conditional(ufl.ge(x, X_CUT), elastic - damping_term, width * softplus_and_logistic(x)[0])
    return ufl.conditional(touching, inside, 0.0)
