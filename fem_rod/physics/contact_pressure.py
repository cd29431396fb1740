"""The contact's normal pressure that cannot pull (docs/environment.md §2, docs/obstacles.md §2).

Both contact laws (the ground, the obstacles) have an elastic part ``E = k δ φ(-g/δ) ≥ 0`` and a
Kelvin–Voigt dashpot ``D = c σ(-g/δ) ḋ`` (``ḋ`` the gap rate, positive when the body leaves).
Their sum ``F = E - D`` pulls (``F < 0``) when the body leaves fast. The pressure is ``F`` made
non-negative by a softplus whose width scales with ``E``::

    N(E, D) = η E φ(x),   x = (E - D)/(η E),   φ(x) = ln(1 + eˣ),   η = NO_PULL_WIDTH = 0.02,

with ``φ`` clamped at ``±X_CUT`` as everywhere in the contact laws: ``N = E - D`` exactly for
``x ≥ X_CUT`` (``F ≥ 0.8 E``, i.e. ``D ≤ 0.2 E``), ``N = 0`` exactly for ``x ≤ -X_CUT`` (``D ≥ 1.8 E``)
and where there is no elastic part, ``E ≤ E_FLOOR = 1e-100`` (below it ``∂x/∂E = D/(η E²)`` could
overflow in the UFL Jacobian; the step this leaves in ``N`` is below 1e-100). So

* ``N ≥ 0`` always, and ``N ≤ max(F, 0) + η ln 2 E``; ``N ≈ F`` wherever ``F`` is clearly positive
  (``N - F = η E ln(1 + e^{-x})``: ``1e-6 E`` at ``F = 0.2 E``, exactly 0 from ``F = 0.8 E`` on);
* without damping (``D = 0``: ``x = 50``) ``N = E`` to the last bit;
* ``N`` is homogeneous of degree 1 in ``(E, D)``; in the laws both vanish like ``e^{-g/δ}`` together,
  so ``N`` is smooth (C^∞ up to the clamp's ``e^{-40}``) in the gap and its rate, also where ``E → 0``.

Slopes (:func:`contact_pressure_slopes`), with ``σ = φ'`` the logistic::

    ∂N/∂E = η φ(x) + σ(x) D/E = η φ(x) + σ(x) (1 - η x),     ∂N/∂D = -σ(x).

Implementations: :func:`contact_pressure` (numba, complex-step safe), :func:`contact_pressure_slopes`
(numba, the analytic partial derivatives) and the UFL twin
:func:`fem_rod.forms.contact_pressure.contact_pressure`; ``tests/test_laws.py`` checks them pointwise.
"""
from __future__ import annotations

import numba

from fem_rod.constants import E_FLOOR, NO_PULL_WIDTH, X_CUT
from fem_rod.physics.smooth import softplus, softplus_and_logistic


@numba.njit(cache=True)
def contact_pressure(elastic, damping_term):
    """N(E, D) ≥ 0 (module docstring) from ``elastic = E ≥ 0`` and ``damping_term = D = c σ ḋ``.

    Scalars, real or complex (complex step: the clamps read the real parts)."""
    zero = 0.0 * (elastic + damping_term)
    if elastic.real <= E_FLOOR:
        return zero
    width = NO_PULL_WIDTH * elastic
    x = (elastic - damping_term) / width
    if x.real >= X_CUT:   # E - D itself, not η E x: N = E to the bit without damping
        return elastic - damping_term
    return width * softplus(x)


@numba.njit(cache=True)
def contact_pressure_slopes(elastic, damping_term):
    """(N, ∂N/∂E, ∂N/∂D) at real ``elastic = E`` and ``damping_term = D`` (all 0 where ``E ≤ E_FLOOR``)."""
    if elastic <= E_FLOOR:
        return 0.0, 0.0, 0.0
    width = NO_PULL_WIDTH * elastic
    x = (elastic - damping_term) / width
    if x >= X_CUT:
        return elastic - damping_term, 1.0, -1.0
    phi, sigma = softplus_and_logistic(x)
    return width * phi, NO_PULL_WIDTH * phi + sigma * (1.0 - NO_PULL_WIDTH * x), -sigma
