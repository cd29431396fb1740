"""The load of the surroundings in UFL: the FEM twin of :mod:`fem_rod.physics.environment` (docs/environment.md).

:func:`environment_loads` writes ``(f, q) = E(r, V, ω, τ, e)``, the force and couple per
unstretched length (3-vectors, global) of the ground (normal load, contact, gravity,
friction with maps and the static factor, the plane's support, rolling) and the medium,
term by term as the numba kernel, with the friction law of :func:`fem_rod.forms.laws.coulomb_friction`.

Two sets of coefficients, one law (:class:`EnvironmentCoefficients`):

* the flat default (a ``[ground]`` and no ``[environment]`` table) names only the friction
  coefficients and, in 3D, the plane's support: the law is the friction of the carried plane
  ``z = 0``, integrated like the rod's other distributed terms (Gauss points, the cell's frame);
* an ``[environment]`` table names every feature as a coefficient *value* of
  :class:`EnvironmentTable` (a 0/1 switch for the ground and for contact, slope 0, ``r_s = 1``,
  ``a = 0``, ``C = 0``), so one compiled form serves every table of a dimension. Its fields enter as
  Taylor expansions about ``r*``, the current Newton iterate at the nodes
  (:class:`EnvironmentFields`, refreshed by the solver before each assembly): the height to second
  order (the residual reads ``h`` and ``∇h``, the Jacobian ``∇²h`` too), the friction values to first
  order; with the vertex rule ``dv`` the expansions are exact at ``r = r*``, residual and Jacobian
  alike. Planar forms (``dim = 2``) leave out what only 3D has (contact, terrain, rolling).

:func:`planar_environment_term`, :func:`spatial_environment_term`: the weak-form term
``- ∫ (f·δr + q·δψ)`` of each rod residual. Pure UFL: no mesh, no PETSc.

No product here has two constants as its operands (``c.stiffness * (c.smoothing * …)``, not
``c.stiffness * c.smoothing * …``): UFL orders the operands of a product of two terminals of one
type by their text, which holds the constants' global counts, so such a product would make the
form's signature (and FFCx's cache key) depend on how many constants the process created before
(a new compiled variant per solver built; measured).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import ufl

from fem_rod.forms import quaternion as quat
from fem_rod.forms.contact_pressure import contact_pressure
from fem_rod.forms.laws import coulomb_friction, in_plane_normal
from fem_rod.forms.obstacles import obstacle_force
from fem_rod.forms.smooth import softplus_and_logistic

K_AXIS = ufl.as_vector((0.0, 0.0, 1.0))
ZERO = ufl.as_vector((0.0, 0.0, 0.0))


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
class EnvironmentTable:
    """What an ``[environment]`` table adds: the ``EP_*`` parameters of :mod:`fem_rod.physics.environment` as
    UFL constants (``uphill``: a 3-vector; ``inverse_gravity`` 1/g~ or 0) and the fields."""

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
    roll_radius: Any
    static_ratio: Any
    stribeck_speed: Any
    C_t: Any
    C_n: Any
    fields: EnvironmentFields
    roll_arm: Any = None       # the lever arm ℓ of the contact's roll friction (None: no such term)


@dataclass(frozen=True)
class EnvironmentCoefficients:
    """The coefficients of the surroundings: the ground's uniform friction (κ2, κ_f, κ_b, ε_v; the table's
    fields hold the values where a table maps them), the 3D plane's support ``c`` (None in the plane), the
    table (None: the flat default) and the obstacles (None without)."""

    kappa2: Any
    kappa_forward: Any
    kappa_backward: Any
    eps_v: Any
    support: Any = None
    table: Optional[EnvironmentTable] = None
    obstacles: Any = None      # forms/obstacles.py ObstacleCoefficients, only with obstacles (its own variant)


def _linear(value, gradient, delta):
    return value + ufl.dot(gradient, delta)


def _height(fields: EnvironmentFields, delta):
    """(h, ∇h) of the quadratic expansion at the offset ``delta`` from the expansion point."""
    hxx, hxy, hyy = fields.height_hessian[0], fields.height_hessian[1], fields.height_hessian[2]
    hessian_delta = ufl.as_vector((hxx * delta[0] + hxy * delta[1], hxy * delta[0] + hyy * delta[1]))
    gradient = fields.height_gradient + hessian_delta
    value = fields.height + ufl.dot(fields.height_gradient, delta) + 0.5 * ufl.dot(delta, hessian_delta)
    return value, gradient


def _plane_normal(tau, dim: int):
    """n̂ = k × τ/|k × τ| (the frame's own normal in the plane)."""
    if dim == 2:
        return ufl.as_vector((-tau[1], tau[0], 0.0))
    return in_plane_normal(tau)


def flat_ground_loads(v, tau, e, c: EnvironmentCoefficients, dim: int):
    """The flat default: the friction of the plane ``z = 0`` that carries the body, normal load ``κ2 e``, and in
    3D the support ``-e c V_z k``."""
    normal = _plane_normal(tau, dim)
    f_t, f_n = coulomb_friction(ufl.dot(v, tau), ufl.dot(v, normal), c.kappa2 * e, c.kappa_forward,
                                c.kappa_backward, c.eps_v)
    force = f_t * tau + f_n * normal
    if c.support is not None:
        force = force - (e * c.support) * v[2] * K_AXIS
    return force


def ground_loads(r, v, omega, tau, e, c: EnvironmentCoefficients, dim: int):
    """(f, q) of the ground of a table (3-vectors), as :func:`fem_rod.physics.environment.ground_loads`."""
    t = c.table
    fields = t.fields
    delta = ufl.as_vector((r[0], r[1])) - fields.expansion_point
    kappa2 = _linear(fields.kappa2, fields.kappa2_gradient, delta)
    kf = _linear(fields.kappa_forward, fields.kappa_forward_gradient, delta)
    kb = _linear(fields.kappa_backward, fields.kappa_backward_gradient, delta)
    gravity_in_plane = -t.gravity * t.slope_sin * t.uphill
    carried_scale = kappa2 * e * t.slope_cos
    if dim == 2:
        nu = K_AXIS
        scale = carried_scale
        force = gravity_in_plane
        slip = v
        normal = _plane_normal(tau, 2)
        along_body = tau
    else:
        h, gradient = _height(fields, delta)
        root = ufl.sqrt(1.0 + ufl.dot(gradient, gradient))
        nu = ufl.as_vector((-gradient[0], -gradient[1], 1.0)) / root
        gap = (r[2] - h) / root
        depth, indicator = softplus_and_logistic(-gap / t.smoothing)
        normal_force = e * contact_pressure(t.stiffness * (t.smoothing * depth), t.damping * indicator * ufl.dot(v, nu))
        contact, carried = t.contact, 1.0 - t.contact
        scale = contact * kappa2 * normal_force * t.inverse_gravity + carried * carried_scale
        force = (gravity_in_plane + contact * (normal_force * nu - t.gravity * (t.slope_cos * K_AXIS))
                 - carried * (e * c.support) * v[2] * K_AXIS)
        slip = v - t.roll_radius * ufl.cross(omega, nu)
        # the axes (as the numba law): n̂ = ν × τ/|ν × τ|; along the body τ itself on a carried plane, the
        # tangent plane's n̂ × ν in contact
        across = ufl.cross(nu, tau)
        normal = across / ufl.sqrt(ufl.dot(across, across))
        along_body = contact * ufl.cross(normal, nu) + carried * tau
    u_t, u_n = ufl.dot(slip, along_body), ufl.dot(slip, normal)
    scale = scale * (1.0 + (t.static_ratio - 1.0) * ufl.exp(-(u_t ** 2 + u_n ** 2) / t.stribeck_speed ** 2))
    f_t, f_n = coulomb_friction(u_t, u_n, scale, kf, kb, c.eps_v)
    friction = f_t * along_body + f_n * normal
    couple = -t.roll_radius * ufl.cross(nu, friction) if dim == 3 else ZERO
    if dim == 3 and t.roll_arm is not None:   # the belly resists the spin about the axis (docs/environment.md §2.1)
        spin = t.roll_arm * ufl.dot(omega, tau)
        couple = couple - (scale * t.roll_arm) * spin / ufl.sqrt(spin ** 2 + c.eps_v ** 2) * tau
    return t.ground * (force + friction), t.ground * couple


def medium_loads(v, tau, t: EnvironmentTable):
    """-C_t (V·τ) τ - C_n (V - (V·τ) τ)."""
    along = ufl.dot(v, tau)
    return -t.C_t * along * tau - t.C_n * (v - along * tau)


def environment_loads(r, v, omega, tau, e, c: EnvironmentCoefficients, dim: int):
    """(f, q): the force and couple of the surroundings per unstretched length (3-vectors, global)."""
    if c.table is None:
        f, q = flat_ground_loads(v, tau, e, c, dim), ZERO
    else:
        f, q = ground_loads(r, v, omega, tau, e, c, dim)
        f = f + medium_loads(v, tau, c.table)
    if c.obstacles is not None:   # docs/obstacles.md §6
        f = f + obstacle_force(r, v, e, c.obstacles)
    return f, q


def _in_space(vector2, third=0.0):
    return ufl.as_vector((vector2[0], vector2[1], third))


def planar_environment_term(x, v, c, position: int, angle: int, m):
    """- ∫ (f·δr + q_z δθ) of the planar rod (``x`` a PlanarState, ``v`` its split tests): the vertex rule with a
    table (its expansions are exact at the nodes), Gauss points for the flat default."""
    omega = ufl.as_vector((0.0, 0.0, x.angle_rate))
    f, q = environment_loads(_in_space(x.r), _in_space(x.velocity), omega, _in_space(x.tangent), x.stretch,
                             c.environment, 2)
    measure = m.dx if c.environment.table is None else m.dv
    return -(f[0] * v[position][0] + f[1] * v[position][1] + q[2] * v[angle]) * measure


def spatial_environment_term(x, v, c, m):
    """- ∫ (f·δr + q·δψ) of the 3D rod (``x`` a SpatialState, ``v`` its SpatialTests): with a table at the nodes,
    with the nodal frame and the nodal spin of the rotary term; the flat default at the Gauss points with the
    cell's frame."""
    environment = c.environment
    if environment.table is None:
        return -ufl.dot(flat_ground_loads(x.velocity, x.tangent, x.stretch, environment, 3), v.r) * m.dx
    frame = quat.rotation_matrix(x.q)
    omega = ufl.dot(frame, quat.nodal_angular_velocity(x.q, x.past.quaternions, c.scheme.omega_coefficients))
    f, q = environment_loads(x.r, x.velocity, omega, frame[:, 0], x.stretch, environment, 3)
    return -(ufl.dot(f, v.r) + ufl.dot(q, v.rotation)) * m.dv
