"""The environment's load in UFL: the FEM twin of :mod:`fem_rod.physics.environment` (docs/environment.md).

:func:`environment_loads` writes ``(f, q) = E(r, V, ω, τ, e)``, the force and couple per
unstretched length (3-vectors, global) of the ground (normal load, contact, gravity,
friction with maps and the static factor, the plane's support, rolling) and the medium,
term by term as the numba kernel. Every feature is a coefficient *value* of
:class:`EnvironmentCoefficients` (a 0/1 switch for the ground and for contact, slope 0,
``r_s = 1``, ``a = 0``, ``C = 0``), so one compiled form serves every environment of a
dimension. Planar forms (``dim = 2``) leave out what only 3D has (contact, terrain, rolling).

Fields enter as Taylor expansions about ``r*``, the current Newton iterate at the nodes
(:class:`EnvironmentFields`, refreshed by the solver before each assembly): the height to
second order (the residual reads ``h`` and ``∇h``, the Jacobian ``∇²h`` too), the friction
values to first order. With the vertex rule ``dv`` the expansions are exact at ``r = r*``,
residual and Jacobian alike.

:func:`planar_environment_term`, :func:`spatial_environment_term`: the weak-form term
``- ∫ (f·δr + q·δψ) dv`` of each rod residual. Pure UFL: no mesh, no PETSc.

No product here has two constants as its operands (``c.stiffness * (c.smoothing * …)``, not
``c.stiffness * c.smoothing * …``): UFL orders the operands of a product of two terminals of one
type by their text, which holds the constants' global counts, so such a product would make the
form's signature (and FFCx's cache key) depend on how many constants the process created before
(a new compiled variant per solver built; measured).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import ufl

from fem_rod.forms import quaternion as quat
from fem_rod.forms.contact_pressure import contact_pressure
from fem_rod.forms.laws import forward_backward_switch
from fem_rod.forms.obstacles import obstacle_force

K_AXIS = ufl.as_vector((0.0, 0.0, 1.0))


@dataclass(frozen=True)
class EnvironmentFields:
    """Taylor coefficients of the fields at the nodes, about ``expansion_point`` (x, y): values,
    gradients (2) and, for the height, the Hessian (xx, xy, yy)."""

    expansion_point: Any
    height: Any
    height_gradient: Any
    height_hessian: Any
    kappa2: Any
    kappa2_gradient: Any
    kappa_forward: Any
    kappa_forward_gradient: Any
    kappa_backward: Any
    kappa_backward_gradient: Any


@dataclass(frozen=True)
class EnvironmentCoefficients:
    """The ``EP_*`` parameters of :mod:`fem_rod.physics.environment` as UFL constants (``uphill``: a
    3-vector; ``inverse_gravity`` 1/g~ or 0) and the fields."""

    ground: Any
    contact: Any
    inverse_gravity: Any
    gravity: Any
    slope_sin: Any
    slope_cos: Any
    uphill: Any
    stiffness: Any
    damping: Any
    smoothing: Any
    support: Any
    roll_radius: Any
    static_ratio: Any
    stribeck_speed: Any
    eps_v: Any
    C_t: Any
    C_n: Any
    fields: EnvironmentFields
    obstacles: Any = None      # forms/obstacles.py ObstacleCoefficients, only with obstacles (its own variant)
    roll_arm: Any = None       # the lever arm ℓ of the contact's roll friction (None: no such term)


def softplus(x):
    """ln(1 + e^x) without overflow (only the chosen branch of a conditional is evaluated)."""
    return ufl.conditional(ufl.gt(x, 0.0), x + ufl.ln(1.0 + ufl.exp(-x)), ufl.ln(1.0 + ufl.exp(x)))


def logistic(x):
    """1/(1 + e^-x) without overflow."""
    return ufl.conditional(ufl.gt(x, 0.0), 1.0 / (1.0 + ufl.exp(-x)), ufl.exp(x) / (1.0 + ufl.exp(x)))


def _linear(value, gradient, delta):
    return value + ufl.dot(gradient, delta)


def _height(fields: EnvironmentFields, delta):
    """(h, ∇h) of the quadratic expansion at the offset ``delta`` from the expansion point."""
    hxx, hxy, hyy = fields.height_hessian[0], fields.height_hessian[1], fields.height_hessian[2]
    hessian_delta = ufl.as_vector((hxx * delta[0] + hxy * delta[1], hxy * delta[0] + hyy * delta[1]))
    gradient = fields.height_gradient + hessian_delta
    value = fields.height + ufl.dot(fields.height_gradient, delta) + 0.5 * ufl.dot(delta, hessian_delta)
    return value, gradient


def ground_loads(r, v, omega, tau, e, c: EnvironmentCoefficients, dim: int):
    """(f, q) of the ground (3-vectors), as :func:`fem_rod.physics.environment.ground_loads`."""
    fields = c.fields
    delta = ufl.as_vector((r[0], r[1])) - fields.expansion_point
    kappa2 = _linear(fields.kappa2, fields.kappa2_gradient, delta)
    kf = _linear(fields.kappa_forward, fields.kappa_forward_gradient, delta)
    kb = _linear(fields.kappa_backward, fields.kappa_backward_gradient, delta)
    gravity_in_plane = -c.gravity * c.slope_sin * c.uphill
    carried_scale = kappa2 * e * c.slope_cos
    if dim == 2:
        nu = K_AXIS
        scale = carried_scale
        force = gravity_in_plane
        slip = v
    else:
        h, gradient = _height(fields, delta)
        root = ufl.sqrt(1.0 + ufl.dot(gradient, gradient))
        nu = ufl.as_vector((-gradient[0], -gradient[1], 1.0)) / root
        gap = (r[2] - h) / root
        depth = -gap / c.smoothing
        normal_force = e * contact_pressure(c.stiffness * (c.smoothing * softplus(depth)), c.damping * logistic(depth) * ufl.dot(v, nu))
        contact, carried = c.contact, 1.0 - c.contact
        scale = contact * kappa2 * normal_force * c.inverse_gravity + carried * carried_scale
        force = (gravity_in_plane + contact * (normal_force * nu - c.gravity * (c.slope_cos * K_AXIS))
                 - carried * e * c.support * v[2] * K_AXIS)
        slip = v - c.roll_radius * ufl.cross(omega, nu)
    along = ufl.dot(tau, nu)
    projected = tau - along * nu
    t_hat = projected / ufl.sqrt(ufl.dot(projected, projected))
    n_hat = ufl.cross(nu, t_hat)
    u_t, u_n = ufl.dot(slip, t_hat), ufl.dot(slip, n_hat)
    speed = ufl.sqrt(u_t ** 2 + u_n ** 2 + c.eps_v ** 2)
    ratio = kb + (kf - kb) * forward_backward_switch(u_t / c.eps_v)
    scale = scale * (1.0 + (c.static_ratio - 1.0) * ufl.exp(-(u_t ** 2 + u_n ** 2) / c.stribeck_speed ** 2))
    friction = -scale * (ratio * u_t * t_hat + u_n * n_hat) / speed
    couple = -c.roll_radius * ufl.cross(nu, friction) if dim == 3 else ufl.as_vector((0.0, 0.0, 0.0))
    if dim == 3 and c.roll_arm is not None:   # the belly resists the spin about the axis (docs/environment.md §2.1)
        spin = c.roll_arm * ufl.dot(omega, tau)
        couple = couple - (scale * c.roll_arm) * spin / ufl.sqrt(spin ** 2 + c.eps_v ** 2) * tau
    return c.ground * (force + friction), c.ground * couple


def medium_loads(v, tau, c: EnvironmentCoefficients):
    """-C_t (V·τ) τ - C_n (V - (V·τ) τ)."""
    along = ufl.dot(v, tau)
    return -c.C_t * along * tau - c.C_n * (v - along * tau)


def environment_loads(r, v, omega, tau, e, c: EnvironmentCoefficients, dim: int):
    """(f, q): the environment's force and couple per unstretched length (3-vectors, global)."""
    f, q = ground_loads(r, v, omega, tau, e, c, dim)
    f = f + medium_loads(v, tau, c)
    if c.obstacles is not None:   # docs/obstacles.md §6
        f = f + obstacle_force(r, v, e, c.obstacles)
    return f, q


def _in_space(vector2, third=0.0):
    return ufl.as_vector((vector2[0], vector2[1], third))


def planar_environment_term(x, v, c, position: int, angle: int, m):
    """- ∫ (f·δr + q_z δθ) dv of the planar rod (``x`` a PlanarState, ``v`` its split tests)."""
    omega = ufl.as_vector((0.0, 0.0, x.angle_rate))
    f, q = environment_loads(_in_space(x.r), _in_space(x.velocity), omega, _in_space(x.tangent), x.stretch,
                             c.environment, 2)
    return -(f[0] * v[position][0] + f[1] * v[position][1] + q[2] * v[angle]) * m.dv


def spatial_environment_term(x, v, c, m):
    """- ∫ (f·δr + q·δψ) dv of the 3D rod (``x`` a SpatialState, ``v`` its SpatialTests), with the nodal
    frame and the nodal spin of the rotary term."""
    frame = quat.rotation_matrix(x.q)
    omega = ufl.dot(frame, quat.nodal_angular_velocity(x.q, x.past.quaternions, c.scheme.omega_coefficients))
    f, q = environment_loads(x.r, x.velocity, omega, frame[:, 0], x.stretch, c.environment, 3)
    return -(ufl.dot(f, v.r) + ufl.dot(q, v.rotation)) * m.dv
