"""Implicit time schemes, by their literature names (backward Euler, BDF2).

Each scheme approximates ``dy/dt`` at the new level ``n`` by

    y'_n ≈ (a0 y_n + a1 y_{n-1} + a2 y_{n-2}) / Δt_n,

with variable-step BDF2 coefficients (``ω = Δt_n / Δt_{n-1}``):
``a0 = (1 + 2ω)/(1 + ω)``, ``a1 = -(1 + ω)``, ``a2 = ω²/(1 + ω)``. BDF2 starts
with one backward-Euler step. Both are L-stable, so they damp the odd–even box
modes that a time-centred scheme keeps (docs/theory/box_method.md#theory-box-time).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class BDFScheme:
    name: str
    order: int

    def coefficients(self, dt: float, dt_previous: Optional[float]) -> tuple[float, float, float]:
        """(a0, a1, a2); ``dt_previous`` is None when there is no older level."""
        if self.order == 1 or dt_previous is None:
            return 1.0, -1.0, 0.0
        ratio = dt / dt_previous
        return (1.0 + 2.0 * ratio) / (1.0 + ratio), -(1.0 + ratio), ratio * ratio / (1.0 + ratio)


SCHEMES: dict[str, BDFScheme] = {
    "backward_euler": BDFScheme("backward_euler", 1),
    "bdf2": BDFScheme("bdf2", 2),
}


def get_scheme(name: str) -> BDFScheme:
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown time scheme {name!r}; allowed: {', '.join(SCHEMES)}") from None
