"""User force laws in UFL (:mod:`fem_rod.physics.user_laws`, docs/theory/environment.md#theory-user-laws), pure UFL.

A law ``f(r, v, s, t, m[, tau])`` is traced once with the namespace :data:`UFL` (``r``, ``v``, ``tau``
UFL 3-vectors of the unknowns, ``s`` the material coordinate, ``t`` a constant the solver sets to the
time of the step being solved), and its force per unstretched length enters the residual as

    - ∫ f·δr dv,

integrated by the vertex rule ``dv``, at the nodes with the nodal frame, as the surroundings of an
``[environment]`` table (forms/environment.py); the Jacobian is ``ufl.derivative`` of the residual, so
the law is implicit with its exact derivative. Planar residuals take the x, y components.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import ufl

from fem_rod.forms import quaternion as quat


def _as_vector(a):
    return a if isinstance(a, ufl.core.expr.Expr) else ufl.as_vector(tuple(a))


def _vector(x, y, z):
    return ufl.as_vector((x, y, z))


def _cross(a, b):
    a, b = _as_vector(a), _as_vector(b)
    return ufl.cross(a, b)


def _dot(a, b):
    return ufl.dot(_as_vector(a), _as_vector(b))


UFL = SimpleNamespace(
    exp=ufl.exp, log=ufl.ln, sqrt=ufl.sqrt, sin=ufl.sin, cos=ufl.cos, tan=ufl.tan, sinh=ufl.sinh,
    cosh=ufl.cosh, tanh=ufl.tanh, atan=ufl.atan, atan2=getattr(ufl, "atan2", None) or ufl.atan_2, abs=abs, maximum=ufl.max_value,
    minimum=ufl.min_value, gt=ufl.gt, lt=ufl.lt, where=ufl.conditional, dot=_dot, cross=_cross,
    norm=lambda a: ufl.sqrt(_dot(a, a)), vector=_vector, pi=math.pi)
"""The UFL namespace of a law (the names of :data:`fem_rod.physics.user_laws.NAMES`)."""


@dataclass(frozen=True)
class UserLawCoefficients:
    """The run's laws (:class:`fem_rod.physics.user_laws.ForceLaw`), the material coordinate ``s`` and the
    time ``t`` of the step (a constant the solver sets)."""

    laws: tuple
    s: Any
    t: Any


def user_law_force(r, v, tau, c: UserLawCoefficients):
    """The laws' summed force per unstretched length (a UFL 3-vector) at ``r``, ``v``, ``tau`` (3-vectors)."""
    total = None
    for law in c.laws:
        try:
            force = _as_vector(law(r, v, c.s, c.t, UFL, tau))
        except Exception as exc:   # a user's function: say which law and why
            raise ValueError(f"the force law {law.name!r} cannot be traced into UFL for the fem solver "
                             f"({type(exc).__name__}: {exc}); write it with the namespace m alone (m.exp, m.dot, "
                             "m.vector, m.where, ...; no Python if on values)") from None
        if ufl.shape(force) != (3,):
            raise ValueError(f"the force law {law.name!r} returned a UFL expression of shape {ufl.shape(force)}; "
                             "it must return a force per unit length of shape (3,)")
        total = force if total is None else total + force
    return total


def planar_user_law_term(x, v, c: UserLawCoefficients, position: int, m):
    """- ∫ (f_x δr_x + f_y δr_y) dv of the planar rod (``x`` a PlanarState, ``v`` its split tests)."""
    in_space = lambda a, third=0.0: ufl.as_vector((a[0], a[1], third))  # noqa: E731
    f = user_law_force(in_space(x.r), in_space(x.velocity), in_space(x.tangent), c)
    return -(f[0] * v[position][0] + f[1] * v[position][1]) * m.dv


def spatial_user_law_term(x, v, c: UserLawCoefficients, m):
    """- ∫ f·δr dv of the 3D rod (``x`` a SpatialState, ``v`` its SpatialTests), with the nodal tangent."""
    tangent = quat.rotation_matrix(x.q)[:, 0]
    return -ufl.dot(user_law_force(x.r, x.velocity, tangent, c), v.r) * m.dv
