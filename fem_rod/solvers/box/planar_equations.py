"""Planar box equations: docs/theory/rod.md#theory-balance-laws reduced to the ground plane, discretised as docs/theory/box_method.md#theory-box-planar.

Unknowns per node, ``y = [T_τ, T_n, V_τ, V_n, θ, Ω_b]`` (local components,
``τ = (cos θ, sin θ)``, ``b = k``). ``T_τ`` replaces the paper's ``ε`` as the
unknown (``ε = T_τ/EA``, or the Kelvin–Voigt law with ``alpha_axial``), so the
inextensible limit ``1/EA = 0`` is regular. With ``w = ∂θ/∂t``, ``e = 1 + ε``:

    ∂T_τ/∂s - Ω_b T_n + f_τ - m (∂V_τ/∂t - w V_n) = 0        tangential momentum
    ∂T_n/∂s + Ω_b T_τ + f_n - m (∂V_n/∂t + w V_τ) = 0        normal momentum
    ∂V_τ/∂s - Ω_b V_n - ∂ε/∂t = 0                           compatibility (τ)
    ∂V_n/∂s + Ω_b V_τ - e w = 0                             compatibility (n)
    ∂θ/∂s - Ω_b = 0                                         kinematics
    ∂M_b/∂s + e^pT T_n + e^pQ Q_b + q_b = 0                 moment balance

``M_b = EI (Ω_b + α ∂Ω_b/∂t) - M_act``, ``(pT, pQ) = (3, 2)`` (Tjavaras) or
``(1, 0)`` (Kirchhoff). The box for cell ``k+½`` evaluates every undifferentiated
term at the cell mean of its two nodes, ``∂/∂s`` as the nodal difference over
``Δs`` and ``∂/∂t`` with the BDF rule of the scheme; the moment is evaluated at
the nodes first, then differenced (docs/theory/box_method.md#theory-box-nodal-moment). ``(f, q)`` is the load of the surroundings per
unstretched length (the ground's friction, a slope, a medium, obstacles:
:mod:`fem_rod.solvers.box.environment`), in the cell's frame. Gravity adds ``m g`` (local
components ``g·τ``, ``g·n`` at the cell's mean angle) to the momentum rows.

End rows (docs/theory/box_method.md#theory-box-ends), three at each end, chosen by the end's parameters (``E_*``):
``(T_τ, T_n) = `` the end force or ``(V_τ, V_n) = `` the end velocity (given in local
components, or in global ones and rotated by the end's ``θ``), and ``M_b = `` the
end moment or ``θ = `` the held angle. Free ends: ``T_τ = T_n = M_b = 0``.

Static solve (``P_STATIC``, ``c0 = 0`` and no history): the velocity slots carry the
position in local components, ``p = (r·τ, r·n)``, and the compatibility rows become
``∂p_τ/∂s - Ω_b p_n - (1+ε) = 0``, ``∂p_n/∂s + Ω_b p_τ = 0`` (``∂r/∂s = (1+ε)τ`` in the
turning frame): an end whose position is held then holds ``p``, so two held ends
are two position conditions, and the band structure does not change.

The kernels are compiled with numba; the Jacobian is analytic (a test checks
it against finite differences).
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.constants import COMPLEX_STEP
from fem_rod.physics.material import moment_component, strain_from_tension, strain_slope
from fem_rod.solvers import newton
from fem_rod.physics.environment import CELL_FREE, EP_OBSTACLE_SLOTS
from fem_rod.solvers.box.environment import (PLANAR_INPUTS, planar_general_terms, planar_is_uniform,
                                             planar_obstacle_terms, planar_scratch, planar_uniform_loads)
from fem_rod.solvers.box.user_laws import PLANAR_LAW_INPUTS, planar_law_terms


N_FIELDS = 6
T_TAN, T_NOR, V_TAN, V_NOR, THETA, CURV = range(N_FIELDS)
TAIL_ROWS = 3
BANDS = (8, 8)  # (lower, upper) bandwidths of the Newton matrix
BAND_OFFSET = BANDS[0] + BANDS[1]  # A[i, j] is ab[j, BAND_OFFSET + i - j] (LAPACK layout)
ALL_COLUMNS = (0, 1, 2, 3, 4, 5)

# Layout of the parameter vector handed to the kernels.
P_DS, P_C0, P_MASS, P_COMPLIANCE, P_ALPHA_AXIAL, P_EI, P_ALPHA, P_PT, P_PQ, P_STATIC, P_GRAVITY, P_GX, \
    P_GY = range(13)
# Each end's boundary rows (all zero: a free, unloaded end):
# rows on V (1) or T (0); target vector global (1, rotate by θ) or local (0); the vector;
# third row on θ (1) or M_b (0); its target.
E_KINEMATIC, E_GLOBAL, E_X, E_Y, E_HOLD_ANGLE, E_VALUE = range(6)
N_END = 6
P_TAIL = 13
P_HEAD = P_TAIL + N_END
N_PARAMS = P_HEAD + N_END


@numba.njit(cache=True)
def nodal_strain(tension, strain_history, par):
    """ε at a node (the axial law of :mod:`fem_rod.physics.material`)."""
    return strain_from_tension(tension, strain_history, par[P_COMPLIANCE], par[P_ALPHA_AXIAL], par[P_C0])


@numba.njit(cache=True)
def nodal_moment(curvature, curvature_history, active, par):
    """M_b = EI (Ω_b + α ∂Ω_b/∂t) - M_act at a node (:func:`fem_rod.physics.material.moment_component`)."""
    return moment_component(par[P_EI], curvature, par[P_C0] * curvature + curvature_history, par[P_ALPHA], active)


@numba.njit(cache=True, inline="always")
def box_rows(yl, yr, hl, hr, hel, her, mal, mar, torque, par, out, jac_left, jac_right, with_jacobian,
             uniform_law=None, work=None):
    """The six box equations of one cell, and their derivatives by the two nodes.

    Each row is a difference term over ``Δs`` plus a function ``G(u)`` of the
    cell means ``u = (y_l + y_r)/2`` (the rates are linear in ``u``), so
    ``∂R/∂y_l = -D/Δs + ½ ∂G/∂u`` and ``∂R/∂y_r = D/Δs + ½ ∂G/∂u``. ``uniform_law``: the
    environment's parameters when its law is uniform
    (:func:`~fem_rod.solvers.box.environment.planar_uniform_loads`, ``work`` its scratch), whose load
    joins ``G`` here; the loads of any other law and the explicit ones are added by
    :func:`assemble_rows`.
    """
    ds, c0, mass = par[P_DS], par[P_C0], par[P_MASS]
    eps_slope = strain_slope(par[P_COMPLIANCE], par[P_ALPHA_AXIAL], c0)
    eps_l = nodal_strain(yl[0], hel, par)
    eps_r = nodal_strain(yr[0], her, par)
    eps = 0.5 * (eps_l + eps_r)
    e = 1.0 + eps
    eps_rate = c0 * eps + 0.5 * (hel + her)
    tt = 0.5 * (yl[0] + yr[0])
    tn = 0.5 * (yl[1] + yr[1])
    vt = 0.5 * (yl[2] + yr[2])
    vn = 0.5 * (yl[3] + yr[3])
    kb = 0.5 * (yl[5] + yr[5])
    vt_rate = c0 * vt + 0.5 * (hl[2] + hr[2])
    vn_rate = c0 * vn + 0.5 * (hl[3] + hr[3])
    w = c0 * 0.5 * (yl[4] + yr[4]) + 0.5 * (hl[4] + hr[4])
    ml = nodal_moment(yl[5], hl[5], mal, par)
    mr = nodal_moment(yr[5], hr[5], mar, par)
    p_t, p_q = int(par[P_PT]), int(par[P_PQ])
    e_pt = e ** p_t
    e_pq = e ** p_q
    out[0] = (yr[0] - yl[0]) / ds - kb * tn - mass * (vt_rate - w * vn)
    out[1] = (yr[1] - yl[1]) / ds + kb * tt - mass * (vn_rate + w * vt)
    out[2] = (yr[2] - yl[2]) / ds - kb * vn - eps_rate
    g_t = g_n = 0.0
    if par[P_GRAVITY] > 0.0:
        theta = 0.5 * (yl[4] + yr[4])
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        g_t = par[P_GX] * cos_t + par[P_GY] * sin_t
        g_n = -par[P_GX] * sin_t + par[P_GY] * cos_t
        out[0] += mass * g_t
        out[1] += mass * g_n
    if par[P_STATIC] > 0.0:
        out[2] -= e   # ∂p_τ/∂s - Ω_b p_n - (1+ε): the velocity slots hold the position
    out[3] = (yr[3] - yl[3]) / ds + kb * vt - e * w
    out[4] = (yr[4] - yl[4]) / ds - kb
    out[5] = (mr - ml) / ds + e_pt * tn + e_pq * torque
    f_t = f_n = d_t0 = d_n0 = d_t2 = d_t3 = d_n2 = d_n3 = d_t4 = d_n4 = 0.0
    if uniform_law is not None:   # the surroundings' load (docs/environment.md §5)
        f_t, f_n, d_t0, d_n0, d_t2, d_t3, d_n2, d_n3, d_t4, d_n4 = planar_uniform_loads(
            e, eps_slope, vt, vn, 0.5 * (yl[4] + yr[4]), uniform_law, with_jacobian, work)
        out[0] += f_t
        out[1] += f_n
    if not with_jacobian:
        return
    g = np.zeros((N_FIELDS, N_FIELDS))  # ∂G/∂u
    g[0, 1] = -kb
    g[0, 2] = -mass * c0
    g[0, 3] = mass * w
    g[0, 4] = mass * c0 * vn
    g[0, 5] = -tn
    g[1, 0] = kb
    g[1, 2] = -mass * w
    g[1, 3] = -mass * c0
    g[1, 4] = -mass * c0 * vt
    g[1, 5] = tt
    g[2, 0] = -c0 * eps_slope
    if par[P_STATIC] > 0.0:
        g[2, 0] -= eps_slope
    if par[P_GRAVITY] > 0.0:
        g[0, 4] += mass * g_n
        g[1, 4] -= mass * g_t
    g[2, 3] = -kb
    g[2, 5] = -vn
    g[3, 0] = -eps_slope * w
    g[3, 2] = kb
    g[3, 4] = -e * c0
    g[3, 5] = vt
    g[4, 5] = -1.0
    de_pt = p_t * e ** (p_t - 1) if p_t > 0 else 0.0
    de_pq = p_q * e ** (p_q - 1) if p_q > 0 else 0.0
    g[5, 0] = eps_slope * (de_pt * tn + de_pq * torque)
    g[5, 1] = e_pt
    if uniform_law is not None:
        g[0, 0] += d_t0
        g[1, 0] += d_n0
        g[0, 2] += d_t2
        g[0, 3] += d_t3
        g[1, 2] += d_n2
        g[1, 3] += d_n3
        g[0, 4] += d_t4
        g[1, 4] += d_n4
    for i in range(N_FIELDS):
        for j in range(N_FIELDS):
            jac_left[i, j] = 0.5 * g[i, j]
            jac_right[i, j] = 0.5 * g[i, j]
    for i in range(5):
        jac_left[i, i] -= 1.0 / ds
        jac_right[i, i] += 1.0 / ds
    moment_slope = par[P_EI] * (1.0 + par[P_ALPHA] * c0)
    jac_left[5, 5] -= moment_slope / ds
    jac_right[5, 5] += moment_slope / ds


@numba.njit(cache=True)
def end_rows(y, h, active, par, base, out, jac):
    """The three boundary rows of one end (docs/theory/rod.md#theory-boundary-conditions) and their derivatives by its node.

    Rows 0, 1: ``T - F`` or ``V - v`` (``y[slot] - target``), the target rotated into the
    local frame by the end's ``θ`` when it is given in global components; row 2:
    ``M_b - M`` or ``θ - θ_held``. ``base`` is ``P_TAIL`` or ``P_HEAD``.
    """
    slot = 2 if par[base + E_KINEMATIC] > 0.0 else 0
    x, z = par[base + E_X], par[base + E_Y]
    target_t, target_n = x, z
    for i in range(3):
        for j in range(N_FIELDS):
            jac[i, j] = 0.0
    if par[base + E_GLOBAL] > 0.0:
        cos_t, sin_t = np.cos(y[4]), np.sin(y[4])
        target_t = x * cos_t + z * sin_t
        target_n = -x * sin_t + z * cos_t
        jac[0, 4] = -target_n        # ∂(target·τ)/∂θ = target·n
        jac[1, 4] = target_t
    out[0] = y[slot] - target_t
    out[1] = y[slot + 1] - target_n
    jac[0, slot] = 1.0
    jac[1, slot + 1] = 1.0
    if par[base + E_HOLD_ANGLE] > 0.0:
        out[2] = y[4] - par[base + E_VALUE]
        jac[2, 4] = 1.0
    else:
        out[2] = nodal_moment(y[5], h[5], active, par) - par[base + E_VALUE]
        jac[2, 5] = par[P_EI] * (1.0 + par[P_ALPHA] * par[P_C0])


@numba.njit(cache=True)
def assemble(y, inputs, ab, rhs, with_jacobian):
    """Residual ``rhs`` (flat, rows ordered tail BC, boxes, head BC) and band matrix ``ab``.

    ``inputs`` = ``(h, he, active, torque, par, env_par, env_fields, env_cells, loads, user_laws)``:
    ``h``/``he`` the history parts of ∂y/∂t and ∂ε/∂t at the nodes (∂y/∂t = c0 y + h);
    ``active`` M_act at the nodes; ``torque`` Q_b at the cell midpoints; ``par`` the ``P_*``
    parameters; ``env_par``, ``env_fields``, ``env_cells`` (one row a cell) the surroundings, or None
    when the scene has none; ``loads`` (N-1, 3) explicit extra loads of the cells (global f_x, f_y and
    q_z), or None; ``user_laws`` ``(law, cells)`` the run's user force laws
    (:mod:`fem_rod.solvers.box.user_laws`), or None. ``ab`` is in LAPACK band layout (see :mod:`fem_rod.solvers.newton`).
    """
    assemble_rows(y, *inputs, ab, rhs, with_jacobian)


@numba.njit(cache=True)
def assemble_rows(y, h, he, active, torque, par, env_par, env_fields, env_cells, loads, user_laws, ab, rhs,
                  with_jacobian):
    """:func:`assemble` with its inputs unpacked: the rod's rows of each cell (:func:`box_rows`) with the
    surroundings' load of a uniform law, then any other law's load
    (:func:`add_surroundings`), the user force laws (:func:`add_user_laws`) and the explicit loads
    (:func:`add_explicit_loads`) added to the momentum and moment rows. ``env_par``, ``loads`` or
    ``user_laws`` None: numba compiles without that part."""
    n_nodes = y.shape[0]
    offset = BAND_OFFSET
    last = n_nodes - 1
    head_row = TAIL_ROWS + N_FIELDS * last
    if with_jacobian:
        ab[:, :] = 0.0
    end_out = np.empty(3)
    end_jac = np.empty((3, N_FIELDS))
    for end_node, first_row, base in ((0, 0, P_TAIL), (last, head_row, P_HEAD)):
        end_rows(y[end_node], h[end_node], active[end_node], par, base, end_out, end_jac)
        newton.put_rows(ab, rhs, first_row, N_FIELDS * end_node, end_out, end_jac, offset, with_jacobian)
    out = np.empty(N_FIELDS)
    jac_left = np.empty((N_FIELDS, N_FIELDS))
    jac_right = np.empty((N_FIELDS, N_FIELDS))
    uniform = False
    if env_par is not None:   # (decided once: deciding it in each cell cost as much as the law)
        uniform = planar_is_uniform(env_par)
    work = np.zeros((4, 3))
    for k in range(last):
        row0 = TAIL_ROWS + N_FIELDS * k
        yl, yr = y[k], y[k + 1]
        if uniform:
            box_rows(yl, yr, h[k], h[k + 1], he[k], he[k + 1], active[k], active[k + 1], torque[k], par, out,
                     jac_left, jac_right, with_jacobian, env_par, work)
        else:
            box_rows(yl, yr, h[k], h[k + 1], he[k], he[k + 1], active[k], active[k + 1], torque[k], par, out,
                     jac_left, jac_right, with_jacobian)
        for i in range(N_FIELDS):
            rhs[row0 + i] = out[i]
        if not with_jacobian:
            continue
        for i in range(N_FIELDS):
            row = row0 + i
            for j in range(N_FIELDS):
                col = N_FIELDS * k + j
                ab[col, offset + row - col] = jac_left[i, j]
                col += N_FIELDS
                ab[col, offset + row - col] = jac_right[i, j]
    if env_par is not None:
        add_surroundings(y, h, he, par, env_par, env_fields, env_cells, uniform, ab, rhs, with_jacobian)
    if user_laws is not None:
        add_user_laws(y, par, user_laws[0], user_laws[1], ab, rhs, with_jacobian)
    if loads is not None:
        add_explicit_loads(y, loads, ab, rhs, with_jacobian)


@numba.njit(cache=True, inline="always")
def add_to_cell(ab, rhs, k, row, value, slopes, i, columns, with_jacobian):
    """Add ``value`` to row ``row`` (0–5) of cell ``k``'s box and, with the Jacobian, ``½ slopes[i, j]`` by
    field ``j`` of both its nodes, for each ``j`` in ``columns`` (a function of the cell means)."""
    row = TAIL_ROWS + N_FIELDS * k + row
    rhs[row] += value
    if with_jacobian:
        for j in columns:
            col = N_FIELDS * k + j
            ab[col, BAND_OFFSET + row - col] += 0.5 * slopes[i, j]
            col += N_FIELDS
            ab[col, BAND_OFFSET + row - col] += 0.5 * slopes[i, j]


@numba.njit(cache=True)
def add_surroundings(y, h, he, par, env_par, env_fields, env_cells, uniform, ab, rhs, with_jacobian):
    """Add the surroundings' (f·τ, f·n, q·k) of each cell (docs/environment.md §5) to its momentum rows and
    moment row, besides a uniform law's (added with the rod's rows, :func:`box_rows`): the obstacles'
    analytic part for the cells that list candidates, or a law that is not uniform
    (:func:`~fem_rod.solvers.box.environment.planar_general_terms`, obstacles included)."""
    if uniform and not env_par[EP_OBSTACLE_SLOTS] > 0.0:
        return
    u, out, slopes, work, loads, jacobians = planar_scratch()
    compliance, alpha_axial, c0 = par[P_COMPLIANCE], par[P_ALPHA_AXIAL], par[P_C0]
    for k in range(y.shape[0] - 1):
        if uniform and env_cells[k, CELL_FREE] < 0.0:   # (most cells list no obstacle)
            continue
        for i in range(N_FIELDS):
            u[i] = 0.5 * (y[k, i] + y[k + 1, i])
        strain_history = 0.5 * (he[k] + he[k + 1])
        if uniform:   # the obstacles alone (no couple; the slopes by the fields they read)
            out[:] = 0.0
            slopes[:, :] = 0.0
            planar_obstacle_terms(u, strain_history, compliance, alpha_axial, c0, env_par, env_fields,
                                  env_cells[k], out, slopes, True, with_jacobian, work, jacobians)
            add_to_cell(ab, rhs, k, 0, out[0], slopes, 0, PLANAR_INPUTS, with_jacobian)
            add_to_cell(ab, rhs, k, 1, out[1], slopes, 1, PLANAR_INPUTS, with_jacobian)
        else:
            planar_general_terms(u, strain_history, 0.5 * (h[k, THETA] + h[k + 1, THETA]), compliance, alpha_axial,
                                 c0, env_par, env_fields, env_cells[k], out, slopes, with_jacobian, work, loads,
                                 jacobians)
            add_to_cell(ab, rhs, k, 0, out[0], slopes, 0, ALL_COLUMNS, with_jacobian)
            add_to_cell(ab, rhs, k, 1, out[1], slopes, 1, ALL_COLUMNS, with_jacobian)
            add_to_cell(ab, rhs, k, CURV, out[2], slopes, 2, ALL_COLUMNS, with_jacobian)


@numba.njit(cache=True)
def add_user_laws(y, par, law, cells, ab, rhs, with_jacobian):
    """Add the user force laws' (f·τ, f·n) of each cell (:func:`~fem_rod.solvers.box.user_laws.planar_law_terms`
    at the cell means, ``cells`` their data) to its momentum rows and, with the Jacobian, their derivatives by
    ``V_τ, V_n, θ`` by complex step."""
    c0 = par[P_C0]
    u = np.empty(N_FIELDS, np.complex128)
    x = np.empty(9, np.complex128)
    f = np.empty(3, np.complex128)
    out = np.empty(2, np.complex128)
    slopes = np.zeros((2, N_FIELDS))
    for k in range(y.shape[0] - 1):
        for i in range(N_FIELDS):
            u[i] = 0.5 * (y[k, i] + y[k + 1, i])
        planar_law_terms(law, u, cells[k], c0, x, f, out)
        f_t, f_n = out[0].real, out[1].real
        if with_jacobian:
            for j in PLANAR_LAW_INPUTS:
                u[j] += 1j * COMPLEX_STEP
                planar_law_terms(law, u, cells[k], c0, x, f, out)
                u[j] = u[j].real
                slopes[0, j] = out[0].imag / COMPLEX_STEP
                slopes[1, j] = out[1].imag / COMPLEX_STEP
        add_to_cell(ab, rhs, k, 0, f_t, slopes, 0, PLANAR_LAW_INPUTS, with_jacobian)
        add_to_cell(ab, rhs, k, 1, f_n, slopes, 1, PLANAR_LAW_INPUTS, with_jacobian)


@numba.njit(cache=True)
def add_explicit_loads(y, loads, ab, rhs, with_jacobian):
    """Add the explicit loads (N-1, 3) of the cells (global f_x, f_y and q_z per unstretched length: Python
    hooks, docs/actuation.md §7) to the momentum and moment rows, the force turned into the cell's mean frame
    like gravity."""
    for k in range(y.shape[0] - 1):
        theta = 0.5 * (y[k, THETA] + y[k + 1, THETA])
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        load_t = loads[k, 0] * cos_t + loads[k, 1] * sin_t
        load_n = -loads[k, 0] * sin_t + loads[k, 1] * cos_t
        row0 = TAIL_ROWS + N_FIELDS * k
        rhs[row0] += load_t
        rhs[row0 + 1] += load_n
        rhs[row0 + CURV] += loads[k, 2]
        if with_jacobian:
            for row, slope in ((row0, load_n), (row0 + 1, -load_t)):
                for col in (N_FIELDS * k + THETA, N_FIELDS * (k + 1) + THETA):
                    ab[col, BAND_OFFSET + row - col] += 0.5 * slope
