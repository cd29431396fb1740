"""Free–free Euler–Bernoulli bending modes (docs/theory/rod.md#theory-reference-solutions).

``ω_k = (β_k L)² sqrt(EI/(m L⁴))`` with ``β_k L`` the roots of
``cos βL cosh βL = 1``; mode shapes
``φ(x) = cosh βx + cos βx - σ (sinh βx + sin βx)``,
``σ = (cosh βL - cos βL)/(sinh βL - sin βL)``, whose peak magnitude 2 is at the ends.
"""
from __future__ import annotations

import numpy as np

# Roots of cos(x) cosh(x) = 1, x = β_k L.
FREE_FREE_BETA_L = (4.730040744862704, 7.853204624095838, 10.995607838001671)


def free_free_frequency(mode: int, EI: float, mass_per_length: float = 1.0, length: float = 1.0) -> float:
    """Angular frequency ω_k of free–free bending mode ``mode`` (1, 2, 3)."""
    beta_l = FREE_FREE_BETA_L[mode - 1]
    return beta_l ** 2 * np.sqrt(EI / (mass_per_length * length ** 4))


def free_free_shape(mode: int, s: np.ndarray) -> np.ndarray:
    """Mode shape at ``s`` in [0, 1] (unit body length), scaled to peak magnitude 1."""
    beta = FREE_FREE_BETA_L[mode - 1]
    sigma = (np.cosh(beta) - np.cos(beta)) / (np.sinh(beta) - np.sin(beta))
    x = beta * np.asarray(s, dtype=float)
    return 0.5 * (np.cosh(x) + np.cos(x) - sigma * (np.sinh(x) + np.sin(x)))


def free_free_slope(mode: int, s: np.ndarray) -> np.ndarray:
    """d/ds of :func:`free_free_shape` (unit body length)."""
    beta = FREE_FREE_BETA_L[mode - 1]
    sigma = (np.cosh(beta) - np.cos(beta)) / (np.sinh(beta) - np.sin(beta))
    x = beta * np.asarray(s, dtype=float)
    return 0.5 * beta * (np.sinh(x) - np.sin(x) - sigma * (np.cosh(x) + np.cos(x)))
