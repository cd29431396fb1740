"""The environment's load on the body: one law, ``(f, q) = E(r, V, ω, τ, n, b, e; fields)`` (docs/environment.md).

``f`` is the force and ``q`` the couple per unstretched length (global components, the
ground frame) at one material point, from its position ``r``, velocity ``V``, angular
velocity ``ω``, material frame ``(τ, n, b)`` and stretch ``e = 1 + ε``:

* the ground (§2–§3): the normal load (carried, ``μ_n W = e κ2 cos φ``, or unilateral
  contact ``N ν`` with ``N = e N(k p, c w ḋ) ≈ e max(k p - c w ḋ, 0)``, which cannot pull:
  :mod:`fem_rod.physics.contact_pressure`), gravity (its in-plane part when the ground
  carries the body, all of it with contact), friction on the tangent plane with the
  position-dependent ``κ2``, ``κ_f``, ``κ_b`` (:mod:`fem_rod.physics.fields`), the static
  factor ``S(U)``, the plane's support ``-e c V_z k`` (3D, carried), and with rolling the
  slip at the contact point ``U = V + ω × (-a ν)`` and the couple ``(-a ν) × F``;
* the medium (§4): ``-C_t (V·τ) τ - C_n (V - (V·τ) τ)``.

Implementations: :func:`environment_loads` (numba, complex-step safe: the box rows
differentiate through it), :func:`environment_loads_at_nodes` (the same kernel over
arrays: every solver's sampled ground force) and the UFL twin
:func:`fem_rod.forms.environment.environment_loads` (the FEM residual), checked against each
other pointwise in ``tests/test_environment_laws.py``. The scalar parameters live in one
float array (layout ``EP_*``), built once from the scene by :func:`environment_parameters`;
the fields in one flat "program" array (:func:`field_programs`).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from fem_rod.physics import fields as F
from fem_rod.physics.contact_pressure import contact_pressure
from fem_rod.physics.friction import friction_and_slopes
from fem_rod.physics.obstacles import obstacle_loads
from fem_rod.physics.smooth import softplus_and_logistic
from fem_rod.scene.environment import Environment

# Layout of the parameter vector.
(EP_ON, EP_GROUND, EP_DIM, EP_KAPPA2, EP_KF, EP_KB, EP_EPSV, EP_GRAVITY, EP_SLOPE_SIN, EP_SLOPE_COS,
 EP_UP_X, EP_UP_Y, EP_CONTACT, EP_STIFFNESS, EP_DAMPING, EP_SMOOTHING, EP_SUPPORT, EP_ROLL_RADIUS,
 EP_STATIC_RATIO, EP_STRIBECK, EP_MEDIUM, EP_C_T, EP_C_N, EP_FIELD_HEIGHT, EP_FIELD_KAPPA2, EP_FIELD_KF,
 EP_FIELD_KB) = range(27)
# obstacles (docs/obstacles.md): offset of their packed data in the field programs (-1: none), and the
# number of candidate columns of the cell data (set per step by the box; 0: no obstacle term)
EP_OBSTACLES, EP_OBSTACLE_SLOTS = 27, 28
# the contact's roll friction (docs/environment.md §2.1): the lever arm ℓ of the belly's friction couple (0: none)
EP_ROLL_ARM = 29
N_ENV_PARAMS = 32     # a few free slots for terms to come
# Per-cell data a box solver hands its rows (from column CELL_FREE on: free for terms to come).
CELL_R_HISTORY = 0    # 3 columns: the BDF history part of the cell's position
CELL_FREE = 3
NO_FIELD = -1.0


@numba.njit(cache=True)
def _field_or(par, fields, slot, fallback_slot, x, y):
    """The field at (x, y) when the scene maps it, else the uniform value ``par[fallback_slot]``."""
    offset = par[slot]
    if offset < 0.0:
        return par[fallback_slot] + 0.0 * x, 0.0 * x, 0.0 * x
    return F.field_value(fields, int(offset), x, y)


@numba.njit(cache=True)
def in_plane_gravity(par):
    """(g_x, g_y) = -g~ sin φ û: the slope's part of gravity in the ground plane, per unit mass."""
    s_phi = par[EP_SLOPE_SIN]
    return -par[EP_GRAVITY] * s_phi * par[EP_UP_X], -par[EP_GRAVITY] * s_phi * par[EP_UP_Y]


@numba.njit(cache=True)
def ground_loads(r, v, omega, tau, e, par, fields, out):
    """Add the ground's force (out[0:3]) and couple (out[3:6]) at one point (module docstring)."""
    x, y, z = r[0], r[1], r[2]
    zero = 0.0 * (x + v[0] + tau[0] + e + omega[0])
    # the surface and its normal ν
    h, hx, hy = zero, zero, zero
    if par[EP_FIELD_HEIGHT] >= 0.0:
        h, hx, hy = F.field_value(fields, int(par[EP_FIELD_HEIGHT]), x + zero, y + zero)
    root = np.sqrt(1.0 + hx * hx + hy * hy)
    nu_x, nu_y, nu_z = -hx / root, -hy / root, 1.0 / root
    kappa2, _, _ = _field_or(par, fields, EP_FIELD_KAPPA2, EP_KAPPA2, x + zero, y + zero)
    kf, _, _ = _field_or(par, fields, EP_FIELD_KF, EP_KF, x + zero, y + zero)
    kb, _, _ = _field_or(par, fields, EP_FIELD_KB, EP_KB, x + zero, y + zero)
    g = par[EP_GRAVITY]
    s_phi, c_phi = par[EP_SLOPE_SIN], par[EP_SLOPE_COS]
    fx, fy, fz = zero, zero, zero
    if par[EP_CONTACT] > 0.0:   # unilateral contact: N ν, with the whole gravity
        gap = (z - h) / root
        delta = par[EP_SMOOTHING]
        depth, indicator = softplus_and_logistic(-gap / delta)
        penetration = delta * depth
        gap_rate = v[0] * nu_x + v[1] * nu_y + v[2] * nu_z
        normal_force = e * contact_pressure(par[EP_STIFFNESS] * penetration, par[EP_DAMPING] * indicator * gap_rate)
        fx += normal_force * nu_x
        fy += normal_force * nu_y
        fz += normal_force * nu_z
        scale = kappa2 * normal_force / g
        gx, gy = in_plane_gravity(par)
        fx += gx
        fy += gy
        fz -= g * c_phi
    else:                        # the plane carries the weight's normal part
        scale = kappa2 * e * c_phi
        if s_phi != 0.0:
            gx, gy = in_plane_gravity(par)
            fx += gx
            fy += gy
        if par[EP_SUPPORT] > 0.0:
            fz -= e * par[EP_SUPPORT] * v[2]
    # slip velocity at the contact point
    radius = par[EP_ROLL_RADIUS]
    ux, uy, uz = v[0], v[1], v[2]
    if radius > 0.0:   # U = V + ω × (-a ν)
        ux = ux - radius * (omega[1] * nu_z - omega[2] * nu_y)
        uy = uy - radius * (omega[2] * nu_x - omega[0] * nu_z)
        uz = uz - radius * (omega[0] * nu_y - omega[1] * nu_x)
    # the axes: n̂ = ν × τ/|ν × τ| in the surface; along the body τ itself on a plane that carries it, the
    # tangent plane's t̂ = n̂ × ν (τ projected) where the body touches the surface by contact
    nx, ny, nz = nu_y * tau[2] - nu_z * tau[1], nu_z * tau[0] - nu_x * tau[2], nu_x * tau[1] - nu_y * tau[0]
    size = np.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / size, ny / size, nz / size
    tx, ty, tz = tau[0], tau[1], tau[2]
    if par[EP_CONTACT] > 0.0:
        tx, ty, tz = ny * nu_z - nz * nu_y, nz * nu_x - nx * nu_z, nx * nu_y - ny * nu_x
    u_t = ux * tx + uy * ty + uz * tz
    u_n = ux * nx + uy * ny + uz * nz
    eps_v = par[EP_EPSV]
    if par[EP_STATIC_RATIO] != 1.0:
        v_s = par[EP_STRIBECK]
        scale = scale * (1.0 + (par[EP_STATIC_RATIO] - 1.0) * np.exp(-(u_t * u_t + u_n * u_n) / (v_s * v_s)))
    f_t, f_n, _, _, _, _ = friction_and_slopes(u_t, u_n, scale, kf, kb, eps_v)
    px, py, pz = f_t * tx + f_n * nx, f_t * ty + f_n * ny, f_t * tz + f_n * nz
    out[0] += fx + px
    out[1] += fy + py
    out[2] += fz + pz
    if radius > 0.0:   # q = (-a ν) × F
        out[3] -= radius * (nu_y * pz - nu_z * py)
        out[4] -= radius * (nu_z * px - nu_x * pz)
        out[5] -= radius * (nu_x * py - nu_y * px)
    arm = par[EP_ROLL_ARM]
    if arm > 0.0:   # the belly resists the section's spin about its axis: -μ_n W ℓ (ℓ ω_τ)/sqrt((ℓ ω_τ)² + ε_v²) τ
        spin = arm * (omega[0] * tau[0] + omega[1] * tau[1] + omega[2] * tau[2])
        couple = -scale * arm * spin / np.sqrt(spin * spin + eps_v * eps_v)
        out[3] += couple * tau[0]
        out[4] += couple * tau[1]
        out[5] += couple * tau[2]


@numba.njit(cache=True)
def medium_loads(v, tau, par, out):
    """Add the resistive-force drag -C_t (V·τ) τ - C_n (V - (V·τ) τ) to out[0:3]."""
    along = v[0] * tau[0] + v[1] * tau[1] + v[2] * tau[2]
    c_t, c_n = par[EP_C_T], par[EP_C_N]
    for i in range(3):
        out[i] += -c_t * along * tau[i] - c_n * (v[i] - along * tau[i])


@numba.njit(cache=True)
def environment_loads(r, v, omega, tau, e, par, fields, cell, out):
    """(f, q) per unstretched length into ``out`` (6: f then q, global) at one point.

    ``r``, ``v``, ``omega``, ``tau``: 3-vectors (global); ``e`` the stretch; ``par`` the
    ``EP_*`` parameters; ``fields`` the field programs; ``cell`` the point's own data
    (box: its row of the cell data; free columns from ``CELL_FREE`` for terms to come).
    """
    zero = 0.0 * (r[0] + v[0] + tau[0] + e + omega[0])
    for i in range(6):
        out[i] = zero
    if par[EP_GROUND] > 0.0:
        ground_loads(r, v, omega, tau, e, par, fields, out)
    if par[EP_MEDIUM] > 0.0:
        medium_loads(v, tau, par, out)
    if par[EP_OBSTACLE_SLOTS] > 0.0:   # the obstacles among the cell's candidates (docs/obstacles.md §6)
        obstacle_loads(r, v, e, fields[int(par[EP_OBSTACLES]):], cell, CELL_FREE, int(par[EP_OBSTACLE_SLOTS]), out)


@numba.njit(cache=True)
def environment_loads_into(r, v, omega, tau, e, par, fields, cells, out):
    """:func:`environment_loads` at every point: arrays (n, 3), ``e`` (n,), ``cells`` (n, k); ``out`` (n, 6)."""
    row = np.empty(6)
    for k in range(r.shape[0]):
        environment_loads(r[k], v[k], omega[k], tau[k], e[k], par, fields, cells[k], row)
        for i in range(6):
            out[k, i] = row[i]


def environment_loads_at_nodes(r, v, omega, tau, e, par, fields, cells=None) -> tuple[np.ndarray, np.ndarray]:
    """(f (n, 3), q (n, 3)): the law at arrays of points (the sampled ground force of every solver)."""
    n = r.shape[0]
    cells = np.zeros((n, CELL_FREE)) if cells is None else cells
    out = np.empty((n, 6))
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (r, v, omega, tau)]
    environment_loads_into(*arrays, np.ascontiguousarray(e, dtype=float), par, fields,
                           np.ascontiguousarray(cells, dtype=float), out)
    return out[:, :3], out[:, 3:]


# -- from the scene ------------------------------------------------------------------------

FLAT_GROUND = Environment()


def environment_of(scene) -> Environment | None:
    """The scene's ``[environment]``; without one the flat, uniform ground (the default table) when the
    scene has a ``[ground]``, else None (nothing around the body)."""
    if scene.environment is not None:
        return scene.environment
    return FLAT_GROUND if scene.ground is not None else None


def gravity_value(scene) -> float:
    """g~ of the scene: ``environment.gravity``, else the SI file's g L/c², else 0 (not needed)."""
    env = scene.environment
    if env is not None and env.gravity is not None:
        return env.gravity
    if scene.scales.units == "SI":
        return scene.scales.gravity * scene.scales.length / scene.scales.speed ** 2
    return 0.0


def tilt(scene) -> tuple[float, np.ndarray]:
    """(φ, û): the slope angle (radians) and the uphill unit vector of the ground plane."""
    return (environment_of(scene) or FLAT_GROUND).tilt(scene.initial.heading)


def gravity_vector(scene) -> np.ndarray:
    """The environment's gravity on the body per unit mass (the energy budget's gravity): the in-plane part
    ``-g~ sin φ û`` when the ground carries the body, all of ``-g~ (sin φ û + cos φ k)`` with contact."""
    env = environment_of(scene)
    if env is None:
        return np.zeros(3)
    angle, uphill = tilt(scene)
    g = gravity_value(scene)
    vector = -g * math.sin(angle) * uphill
    if env.contact is not None:
        vector = vector - g * math.cos(angle) * np.array([0.0, 0.0, 1.0])
    return vector


def height_program(env) -> list[float]:
    """The program of the terrain h(x, y) (:mod:`fem_rod.physics.fields`)."""
    height = env.height
    if height.grid is not None:
        grid = height.grid
        return F.spline_program(np.asarray(grid.x), np.asarray(grid.y), np.asarray(grid.z))
    components = []
    for part in height.components:
        if part.kind == "sine":
            wave = 2.0 * math.pi / part.wavelength
            angle = math.radians(part.direction)
            components.append((F.SINE, part.amplitude, wave * math.cos(angle), wave * math.sin(angle), part.phase,
                               0.0))
        elif part.kind == "bump":
            components.append((F.BUMP, part.amplitude, part.centre[0], part.centre[1], part.width, 0.0))
        else:
            components.append((F.PLANE, part.gradient[0], part.gradient[1], 0.0, 0.0, 0.0))
    return F.sum_program(0.0, components)


FRICTION_FIELDS = ("kappa2", "kappa1_forward", "kappa1_backward")


def friction_program(friction_map, name: str, background: float):
    """The program of one friction value over the ground (None if the map leaves it uniform)."""
    if friction_map.grid is not None:
        table = friction_map.grid.table(name)
        if table is None:
            return None
        # monotone: friction stays within the table's bounds, never below 0 (docs/environment.md §3.2)
        return F.monotone_spline_program(np.asarray(friction_map.grid.x), np.asarray(friction_map.grid.y),
                                         np.asarray(table))
    edge = friction_map.edge
    if friction_map.stripes is not None:
        stripes = friction_map.stripes
        value = stripes.values.value(name)
        if value is None:
            return None
        angle = math.radians(stripes.direction)
        return F.patches_program(background, [(F.STRIPES, math.cos(angle), math.sin(angle), stripes.period,
                                               stripes.fraction, edge, value)])
    patches = []
    for patch in friction_map.patches:
        value = patch.value(name)
        if value is None:
            continue
        if patch.shape == "rectangle":
            patches.append((F.RECTANGLE, patch.x[0], patch.x[1], patch.y[0], patch.y[1], edge, value))
        else:
            patches.append((F.DISC, patch.centre[0], patch.centre[1], patch.radius, 0.0, edge, value))
    return F.patches_program(background, patches) if patches else None


def field_programs(scene) -> tuple[np.ndarray, dict[str, float]]:
    """(the flat program array, {EP slot name: offset}) of the scene's fields: height, κ2, κ_f, κ_b."""
    env, ground = environment_of(scene), scene.ground
    program: list[float] = []
    offsets: dict[str, float] = {}
    if env.height is not None and scene.dim == 3:
        offsets["height"] = float(len(program))
        program += height_program(env)
    if env.friction_map is not None and ground is not None:
        backgrounds = {"kappa2": ground.kappa2, "kappa1_forward": ground.forward_ratio,
                       "kappa1_backward": ground.backward_ratio}
        for name in FRICTION_FIELDS:
            piece = friction_program(env.friction_map, name, backgrounds[name])
            if piece is not None:
                offsets[name] = float(len(program))
                program += piece
    return np.asarray(program or [0.0], dtype=float), offsets


def medium_coefficients(scene) -> tuple[float, float]:
    """(C_t, C_n) of the scene's medium."""
    medium = scene.environment.medium
    wavelength = scene.actuation.period if scene.actuation is not None else 1.0
    return medium.coefficients(scene.body.radius, wavelength)


def environment_parameters(scene, with_obstacles: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(``EP_*`` parameters, field programs) of the scene; all zero (``EP_ON = 0``) without an environment.
    ``with_obstacles`` False: without the obstacles' packed data (the sampling's nodal law reads none)."""
    par = np.zeros(N_ENV_PARAMS)
    par[EP_STATIC_RATIO] = 1.0
    par[EP_SLOPE_COS] = 1.0
    par[EP_EPSV] = 1.0
    for slot in (EP_FIELD_HEIGHT, EP_FIELD_KAPPA2, EP_FIELD_KF, EP_FIELD_KB, EP_OBSTACLES):
        par[slot] = NO_FIELD
    env = environment_of(scene)
    if env is None:
        return par, np.zeros(1)
    par[EP_ON] = 1.0
    par[EP_DIM] = scene.dim
    ground = scene.ground
    angle, uphill = tilt(scene)
    par[EP_GRAVITY] = gravity_value(scene)
    par[EP_SLOPE_SIN], par[EP_SLOPE_COS] = math.sin(angle), math.cos(angle)
    par[EP_UP_X], par[EP_UP_Y] = uphill[0], uphill[1]
    if ground is not None or env.contact is not None or env.tilted:
        par[EP_GROUND] = 1.0
    if ground is not None:
        par[EP_KAPPA2], par[EP_KF], par[EP_KB] = ground.kappa2, ground.forward_ratio, ground.backward_ratio
        par[EP_EPSV] = ground.eps_v
        if scene.dim == 3 and env.contact is None:
            par[EP_SUPPORT] = ground.support_damping
    if env.contact is not None:
        par[EP_CONTACT] = 1.0
        par[EP_STIFFNESS] = env.contact.stiffness
        par[EP_DAMPING] = env.contact.damping_value
        par[EP_SMOOTHING] = env.contact.smoothing
        if env.contact.at_surface:
            par[EP_ROLL_RADIUS] = scene.body.radius
        par[EP_ROLL_ARM] = env.contact.roll_arm(scene.body.radius)
    if env.static_friction is not None:
        par[EP_STATIC_RATIO] = env.static_friction.ratio
        par[EP_STRIBECK] = env.static_friction.stribeck_speed
    if env.medium is not None:
        par[EP_MEDIUM] = 1.0
        par[EP_C_T], par[EP_C_N] = medium_coefficients(scene)
    program, offsets = field_programs(scene)
    for name, slot in (("height", EP_FIELD_HEIGHT), ("kappa2", EP_FIELD_KAPPA2), ("kappa1_forward", EP_FIELD_KF),
                       ("kappa1_backward", EP_FIELD_KB)):
        if name in offsets:
            par[slot] = offsets[name]
    if env.obstacles is not None and with_obstacles:   # their law and records after the fields (docs/obstacles.md §6)
        from fem_rod.physics.obstacles import law_parameters, obstacle_index, packed_data

        par[EP_OBSTACLES] = float(len(program))
        program = np.concatenate([program, packed_data(law_parameters(env.obstacles, scene.body.radius),
                                                       obstacle_index(env.obstacles).records)])
    return par, program


def effective_static_ratio(ratio: float, stribeck_speed: float, eps_v: float) -> float:
    """The peak of S(U) U/sqrt(U² + ε_v²) over U: the static resistance the regularised law reaches."""
    from scipy.optimize import minimize_scalar

    def resistance(u):
        return -(1.0 + (ratio - 1.0) * math.exp(-(u / stribeck_speed) ** 2)) * u / math.sqrt(u * u + eps_v * eps_v)

    best = minimize_scalar(resistance, bounds=(0.0, 5.0 * stribeck_speed + 10.0 * eps_v), method="bounded",
                           options={"xatol": 1e-12 * max(stribeck_speed, eps_v)})
    return float(-best.fun)
