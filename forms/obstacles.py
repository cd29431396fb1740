"""The obstacles' force in UFL: the FEM twin of :func:`fem_rod.physics.obstacles.contact_force` (docs/obstacles.md).

The obstacles near each node sit in ``K`` slots of one vector P1 function (``slots``, 9 values
a slot in the record layout of :mod:`fem_rod.constants`: kind, point, normal, radius,
μ), refreshed from the cKDTree before every assembly (:mod:`fem_rod.solvers.fem.obstacles`);
unused slots hold a peg ``FAR_AWAY`` from the body (exactly no force: beyond the clamp). With the
vertex rule of the environment term the slot values are exact at the nodes. ``K`` is fixed
(``OBSTACLE_SLOTS``), so one compiled form serves every obstacle scene of a dimension.

:func:`obstacle_force` is ``e Σ_slots (p ν + f)``, term by term as the numba kernel, the
softplus and logistic clamped at ``±X_CUT`` the same way, the pressure made non-negative by
:func:`fem_rod.forms.contact_pressure.contact_pressure`. Pure UFL: no mesh, no PETSc.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ufl

from fem_rod.constants import N_RECORD, OBSTACLE_SLOTS, R_FRICTION, R_KIND, R_NX, R_NY, R_NZ, R_RADIUS, R_X, R_Y, R_Z
from fem_rod.forms.contact_pressure import contact_pressure
from fem_rod.forms.smooth import softplus_and_logistic


@dataclass(frozen=True)
class ObstacleCoefficients:
    """The law's constants and the slot function (``N_RECORD * OBSTACLE_SLOTS`` components a node)."""

    stiffness: Any
    damping: Any
    smoothing: Any
    eps_v: Any
    rod_radius: Any
    slots: Any


def slot_force(r, v, c: ObstacleCoefficients, slot: int):
    """F_o of the obstacle in one slot (force per stretched length, a 3-vector)."""
    base = N_RECORD * slot
    field = lambda i: c.slots[base + i]  # noqa: E731
    point = ufl.as_vector((field(R_X), field(R_Y), field(R_Z)))
    offset = r - point
    horizontal = ufl.as_vector((offset[0], offset[1], 0.0))
    rho = ufl.sqrt(ufl.dot(horizontal, horizontal))
    wall = ufl.gt(field(R_KIND), 0.5)
    wall_normal = ufl.as_vector((field(R_NX), field(R_NY), field(R_NZ)))
    normal = ufl.as_vector([ufl.conditional(wall, wall_normal[i], horizontal[i] / rho) for i in range(3)])
    gap = ufl.conditional(wall, ufl.dot(offset, wall_normal), rho - field(R_RADIUS)) - c.rod_radius
    phi, sigma = softplus_and_logistic(-gap / c.smoothing)
    elastic = c.stiffness * c.smoothing * phi
    approach = ufl.dot(normal, v)
    pressure = contact_pressure(elastic, c.damping * approach * sigma)
    slip = v - approach * normal
    drag = field(R_FRICTION) * elastic / ufl.sqrt(ufl.dot(slip, slip) + c.eps_v ** 2)
    return pressure * normal - drag * slip


def obstacle_force(r, v, e, c: ObstacleCoefficients):
    """e Σ_j F_o,j per unstretched length (a 3-vector, global components)."""
    total = slot_force(r, v, c, 0)
    for slot in range(1, OBSTACLE_SLOTS):
        total = total + slot_force(r, v, c, slot)
    return e * total
