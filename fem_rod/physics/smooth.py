"""The smooth functions of the laws, in numba: the tanh switch and the clamped softplus and logistic.

Every law that switches or cuts off smoothly calls these (docs/environment.md §3,
docs/obstacles.md §2); their UFL twins are :mod:`fem_rod.forms.smooth`. All are
complex-step safe: the clamps test the real part, and ``0 * x`` keeps the type of ``x``.
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.constants import SWITCH_CLAMP, X_CUT


@numba.njit(cache=True)
def tanh_step(x):
    """(S(x), S'(x)) with S(x) = (1 + tanh x)/2, and exactly 1 or 0 (slope 0) beyond ±SWITCH_CLAMP."""
    if x.real >= SWITCH_CLAMP:
        return 1.0 + 0.0 * x, 0.0 * x
    if x.real <= -SWITCH_CLAMP:
        return 0.0 * x, 0.0 * x
    th = np.tanh(x)
    return 0.5 * (1.0 + th), 0.5 * (1.0 - th * th)


@numba.njit(cache=True)
def softplus_and_logistic(x):
    """(φ(x), σ(x)) = (ln(1 + eˣ), 1/(1 + e⁻ˣ)), clamped at ±X_CUT: (0, 0) below, (x, 1) above."""
    if x.real <= -X_CUT:
        return 0.0 * x, 0.0 * x
    if x.real >= X_CUT:
        return x, 1.0 + 0.0 * x
    ex = np.exp(x)
    return np.log(1.0 + ex), ex / (1.0 + ex)


@numba.njit(cache=True)
def softplus(x):
    """φ(x) of :func:`softplus_and_logistic`."""
    return softplus_and_logistic(x)[0]


@numba.njit(cache=True)
def logistic(x):
    """σ(x) = φ'(x) of :func:`softplus_and_logistic`."""
    return softplus_and_logistic(x)[1]
