"""Where the environment enters the box rows (docs/environment.md §5, "Box rows").

The load ``(f, q)`` of :func:`fem_rod.physics.environment.environment_loads` joins the
momentum rows (``f``) and the moment rows (``q``) of each cell, evaluated at the cell
means of the unknowns, as every other undifferentiated term of a box. The cell's position
is not an unknown; it follows from the cell's own velocity unknowns through the BDF rule
of the step, ``ṙ = c0 r + h_r``:

    r_c = (R(ū) V̄ - h̄_r)/c0,

``h̄_r`` the history part of the chain midpoints of the past levels (column
``CELL_R_HISTORY`` of the cell data, :meth:`BoxEnvironment.cell_data`). The planar rows call
:func:`planar_cell_terms`: a uniform law (:func:`planar_is_uniform`) with analytic slopes
(:func:`planar_uniform_terms`), the obstacles' analytic slopes by the chain rule
(:func:`planar_obstacle_terms`), any other law by complex step through :func:`planar_cell_loads`
(exact to round-off); the 3D rows take :func:`spatial_cell_loads` by complex step in the inputs it reads.
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.constants import COMPLEX_STEP, N_LAW, N_RECORD
from fem_rod.physics import environment as law
from fem_rod.physics.friction import friction_and_slopes
from fem_rod.physics.material import strain_from_tension, strain_slope
from fem_rod.physics.obstacles import clearly_out_of_range, obstacle_force_slopes, obstacle_force_sum
from fem_rod.physics.rotations import C_matrix_into


# The cell means the planar law reads (T_τ through the strain, V_τ, V_n, θ); T_n and Ω_b it does not.
PLANAR_INPUTS = (0, 2, 3, 4)



@numba.njit(cache=True)
def planar_scratch():
    """The real work space of :func:`planar_cell_terms`, allocated once per assembly: u (6), out (3), slopes
    (3, 6), work (4, 3), loads (6), obstacle slopes (3, 6). One array each: the rows unpack the tuple, where
    slicing one array in every cell cost 0.1 µs a cell."""
    return np.zeros(6), np.zeros(3), np.zeros((3, 6)), np.zeros((4, 3)), np.zeros(6), np.zeros((3, 6))


@numba.njit(cache=True)
def planar_cell_loads(u, strain_history, angle_history, compliance, alpha_axial, c0, env_par, fields, cell, out,
                      work, loads):
    """(f·τ, f·n, q·k) at the cell means ``u = [T_τ, T_n, V_τ, V_n, θ, Ω_b]`` of a planar box.

    ``work`` (4, 3) and ``loads`` (6): scratch of ``u``'s type (no allocation in the rows' loop)."""
    e = 1.0 + strain_from_tension(u[0], strain_history, compliance, alpha_axial, c0)
    cos_t, sin_t = np.cos(u[4]), np.sin(u[4])
    zero = 0.0 * u[0]
    tau, v, r, omega = work[0], work[1], work[2], work[3]
    tau[0], tau[1], tau[2] = cos_t, sin_t, zero
    v[0] = u[2] * cos_t - u[3] * sin_t
    v[1] = u[2] * sin_t + u[3] * cos_t
    v[2] = zero
    for i in range(3):
        r[i] = (v[i] - cell[law.CELL_R_HISTORY + i]) / c0
    omega[0], omega[1], omega[2] = zero, zero, c0 * u[4] + angle_history
    law.environment_loads(r, v, omega, tau, e, env_par, fields, cell, loads)
    out[0] = loads[0] * cos_t + loads[1] * sin_t
    out[1] = -loads[0] * sin_t + loads[1] * cos_t
    out[2] = loads[5]


@numba.njit(cache=True)
def planar_is_uniform(env_par):
    """No field, no static factor: the planar law without its obstacles is the paper's friction (times
    e cos φ), a constant in-plane gravity and the linear drag (:func:`planar_uniform_terms`, analytic
    slopes; the obstacles' are analytic always: :func:`planar_obstacle_terms`)."""
    return (env_par[law.EP_FIELD_KAPPA2] < 0.0 and env_par[law.EP_FIELD_KF] < 0.0 and env_par[law.EP_FIELD_KB] < 0.0
            and env_par[law.EP_STATIC_RATIO] == 1.0 and env_par[law.EP_CONTACT] == 0.0)


@numba.njit(cache=True, inline="always")   # in the rows: a call passing its arrays cost more than the law
def planar_uniform_terms(u, strain_history, compliance, alpha_axial, c0, env_par, out, slopes, with_slopes, work):
    """The uniform planar law (:func:`planar_is_uniform`, obstacles aside) in the cell's frame into ``out``
    (:func:`planar_uniform_loads` at the cell means ``u``); with ``with_slopes`` its ∂/∂u into ``slopes`` (3, 6),
    of which only rows 0, 1 at :data:`PLANAR_INPUTS` are written (the others are zero for this law and are
    left as they are)."""
    e = 1.0 + strain_from_tension(u[0], strain_history, compliance, alpha_axial, c0)
    f_t, f_n, d_t0, d_n0, d_t2, d_t3, d_n2, d_n3, d_t4, d_n4 = planar_uniform_loads(
        e, strain_slope(compliance, alpha_axial, c0), u[2], u[3], u[4], env_par, with_slopes, work)
    out[0], out[1], out[2] = f_t, f_n, 0.0
    if with_slopes:
        slopes[0, 0], slopes[1, 0] = d_t0, d_n0
        slopes[0, 2], slopes[0, 3], slopes[1, 2], slopes[1, 3] = d_t2, d_t3, d_n2, d_n3
        slopes[0, 4], slopes[1, 4] = d_t4, d_n4


@numba.njit(cache=True, inline="always")
def planar_uniform_loads(e, de, v_t, v_n, theta, env_par, with_slopes, work):
    """The uniform planar law (:func:`planar_is_uniform`, obstacles aside) in the cell's frame: the carried
    ground's ``e cos φ (F_τ, F_n)`` (:func:`fem_rod.physics.friction.friction_and_slopes`), the in-plane gravity
    (:func:`fem_rod.physics.environment.in_plane_gravity`) and the medium's drag
    (:func:`fem_rod.physics.environment.medium_loads`, evaluated in the cell's frame), no couple; the same law
    as :func:`planar_cell_loads` to round-off.

    ``e`` the stretch and ``de`` its slope by T_τ, ``(v_t, v_n)`` the cell's velocity, ``theta`` its angle;
    ``work`` (4, ≥3): real scratch. Returns ``(f_τ, f_n)`` and, with ``with_slopes`` (else zeros), their
    analytic derivatives by T_τ, V_τ, V_n and θ: ``(∂f_τ/∂T_τ, ∂f_n/∂T_τ, ∂f_τ/∂V_τ, ∂f_τ/∂V_n, ∂f_n/∂V_τ,
    ∂f_n/∂V_n, ∂f_τ/∂θ, ∂f_n/∂θ)`` (7 times cheaper than complex steps, checked against them in
    tests/test_environment_laws.py). Scalars in and out: in the rows' loop this ran 40 % faster than arrays."""
    f_t = f_n = d_t0 = d_n0 = d_t2 = d_t3 = d_n2 = d_n3 = d_t4 = d_n4 = 0.0
    if env_par[law.EP_GROUND] > 0.0:
        load = env_par[law.EP_SLOPE_COS]
        g_t, g_n, dtt, dtn, dnt, dnn = friction_and_slopes(v_t, v_n, env_par[law.EP_KAPPA2], env_par[law.EP_KF],
                                                           env_par[law.EP_KB], env_par[law.EP_EPSV])
        f_t, f_n = e * load * g_t, e * load * g_n
        if with_slopes:
            d_t0, d_n0 = de * load * g_t, de * load * g_n
            d_t2, d_t3 = e * load * dtt, e * load * dtn
            d_n2, d_n3 = e * load * dnt, e * load * dnn
        if env_par[law.EP_SLOPE_SIN] != 0.0:
            # gravity's in-plane part G = -g sin φ û in the local axes: (G·τ, G·n), ∂/∂θ = (G·n, -G·τ)
            cos_t, sin_t = np.cos(theta), np.sin(theta)
            gx, gy = law.in_plane_gravity(env_par)
            g_t = gx * cos_t + gy * sin_t
            g_n = -gx * sin_t + gy * cos_t
            f_t += g_t
            f_n += g_n
            d_t4, d_n4 = g_n, -g_t
    if env_par[law.EP_MEDIUM] > 0.0:
        g_t, g_n = drag_in_cell_frame(v_t, v_n, env_par, work)
        f_t += g_t
        f_n += g_n
        if with_slopes:   # linear in V: its slopes are the law at V = τ and at V = n
            g_t, g_n = drag_in_cell_frame(1.0, 0.0, env_par, work)
            d_t2 += g_t
            d_n2 += g_n
            g_t, g_n = drag_in_cell_frame(0.0, 1.0, env_par, work)
            d_t3 += g_t
            d_n3 += g_n
    return f_t, f_n, d_t0, d_n0, d_t2, d_t3, d_n2, d_n3, d_t4, d_n4


@numba.njit(cache=True, inline="always")
def drag_in_cell_frame(v_t, v_n, env_par, work):
    """(f_τ, f_n) of the medium's drag (:func:`fem_rod.physics.environment.medium_loads`) at the cell's
    velocity ``(V_τ, V_n)``: the law evaluated in the cell's frame (τ = e1). ``work`` (≥3, 3): real scratch."""
    tau, v, drag = work[0], work[1], work[2]
    tau[0], tau[1], tau[2] = 1.0, 0.0, 0.0
    v[0], v[1], v[2] = v_t, v_n, 0.0
    drag[0] = drag[1] = drag[2] = 0.0
    law.medium_loads(v, tau, env_par, drag)
    return drag[0], drag[1]


@numba.njit(cache=True)
def no_candidate_near(cell, data, n_slots, c0, slack):
    """True when each candidate of the cell (columns from ``CELL_FREE``) is clearly out of range of every
    point within ``slack`` of ``-h̄_r/c0`` (:func:`fem_rod.physics.obstacles.clearly_out_of_range`)."""
    law_vector = data[:N_LAW]
    cx = -cell[law.CELL_R_HISTORY] / c0
    cy = -cell[law.CELL_R_HISTORY + 1] / c0
    cz = -cell[law.CELL_R_HISTORY + 2] / c0
    for slot in range(n_slots):
        j = int(cell[law.CELL_FREE + slot])
        if j < 0:
            break
        if not clearly_out_of_range(cx, cy, cz, data, N_LAW + j * N_RECORD, law_vector, slack):
            return False
    return True


@numba.njit(cache=True)
def planar_obstacle_terms(u, strain_history, compliance, alpha_axial, c0, env_par, fields, cell, out, slopes,
                          with_loads, with_slopes, work, jacobians):
    """Add the obstacles' part of (f·τ, f·n) to ``out`` (``with_loads``) and of its ∂/∂u to ``slopes`` (3, 6;
    ``with_slopes``), analytic (docs/obstacles.md §6). ``work`` (4, ≥3), ``jacobians`` (3, 6): real scratch.

    Their load is ``e G(r, V)`` in the cell's mean frame, ``G = Σ_j F_o,j``
    (:func:`fem_rod.physics.obstacles.obstacle_force_slopes`), with ``V = V_τ τ + V_n n`` and the
    BDF position ``r = (V - h̄_r)/c0``: ``dG = (∂G/∂r / c0 + ∂G/∂V) dV``, ``∂V/∂V_τ = τ``, ``∂V/∂V_n = n``,
    ``∂V/∂θ = k × V``, ``∂τ/∂θ = n``, ``∂n/∂θ = -τ``, ``∂e/∂T_τ`` the strain's slope.

    Nothing when every candidate is clearly out of range of the whole disc ``|r + h̄_r/c0| ≤ |V|/c0`` that
    ``r`` fills whatever ``θ`` (most cells most of the time: no frame, no law)."""
    data = fields[int(env_par[law.EP_OBSTACLES]):]
    slots = int(env_par[law.EP_OBSTACLE_SLOTS])
    if no_candidate_near(cell, data, slots, c0, np.sqrt(u[2] * u[2] + u[3] * u[3]) / c0):
        return
    e = 1.0 + strain_from_tension(u[0], strain_history, compliance, alpha_axial, c0)
    cos_t, sin_t = np.cos(u[4]), np.sin(u[4])
    vx = u[2] * cos_t - u[3] * sin_t
    vy = u[2] * sin_t + u[3] * cos_t
    force, v, r = work[0], work[1], work[2]
    v[0], v[1], v[2] = vx, vy, 0.0
    for i in range(3):
        r[i] = (v[i] - cell[law.CELL_R_HISTORY + i]) / c0
    if not with_slopes:
        obstacle_force_sum(r, v, data, cell, law.CELL_FREE, slots, force)
    else:
        d_dr, d_dv = jacobians[:, 0:3], jacobians[:, 3:6]
        obstacle_force_slopes(r, v, data, cell, law.CELL_FREE, slots, force, d_dr, d_dv)
    g_t = force[0] * cos_t + force[1] * sin_t
    g_n = -force[0] * sin_t + force[1] * cos_t
    if with_loads:
        out[0] += e * g_t
        out[1] += e * g_n
    if not with_slopes:
        return
    de = strain_slope(compliance, alpha_axial, c0)
    slopes[0, 0] += de * g_t
    slopes[1, 0] += de * g_n
    slopes[0, 4] += e * g_n
    slopes[1, 4] -= e * g_t
    for column in (2, 3, 4):
        if column == 2:
            dx, dy = cos_t, sin_t
        elif column == 3:
            dx, dy = -sin_t, cos_t
        else:
            dx, dy = -vy, vx
        mx = (d_dr[0, 0] * dx + d_dr[0, 1] * dy) / c0 + d_dv[0, 0] * dx + d_dv[0, 1] * dy
        my = (d_dr[1, 0] * dx + d_dr[1, 1] * dy) / c0 + d_dv[1, 0] * dx + d_dv[1, 1] * dy
        slopes[0, column] += e * (mx * cos_t + my * sin_t)
        slopes[1, column] += e * (-mx * sin_t + my * cos_t)


@numba.njit(cache=True, inline="always")   # (as planar_uniform_terms)
def planar_cell_terms(u, strain_history, angle_history, compliance, alpha_axial, c0, env_par, uniform, fields, cells,
                      k, out, slopes, with_slopes, work, loads, jacobians):
    """The environment's (f·τ, f·n, q·k) at the cell means ``u`` of cell ``k`` into ``out`` (3) and, with
    ``with_slopes``, its derivatives by ``u`` into ``slopes`` (3, 6): a uniform law (``uniform``, the value of
    :func:`planar_is_uniform`, decided once per assembly) and the obstacles analytic, writing only
    rows 0, 1 at :data:`PLANAR_INPUTS`; any other law by :func:`planar_general_terms`, every entry. ``cells``: the cells'
    data (:meth:`BoxEnvironment.cell_data`). ``work`` (4, ≥3), ``loads`` (6), ``jacobians`` (3, 6): real
    scratch."""
    if not uniform:
        planar_general_terms(u, strain_history, angle_history, compliance, alpha_axial, c0, env_par, fields, cells[k],
                             out, slopes, with_slopes, work, loads, jacobians)
        return
    planar_uniform_terms(u, strain_history, compliance, alpha_axial, c0, env_par, out, slopes, with_slopes, work)
    if env_par[law.EP_OBSTACLE_SLOTS] > 0.0 and cells[k, law.CELL_FREE] >= 0.0:   # (most cells list none)
        planar_obstacle_terms(u, strain_history, compliance, alpha_axial, c0, env_par, fields, cells[k], out, slopes,
                              True, with_slopes, work, jacobians)


@numba.njit(cache=True)
def planar_general_terms(u, strain_history, angle_history, compliance, alpha_axial, c0, env_par, fields, cell, out,
                         slopes, with_slopes, work, loads, jacobians):
    """:func:`planar_cell_terms` of a law that is not uniform: :func:`planar_cell_loads`, differentiated by a
    complex step in each input it reads (:data:`PLANAR_INPUTS`, the obstacles left out of the steps: their
    slopes are analytic; the other columns stay 0)."""
    with_obstacles = env_par[law.EP_OBSTACLE_SLOTS] > 0.0
    planar_cell_loads(u, strain_history, angle_history, compliance, alpha_axial, c0, env_par, fields, cell, out,
                      work, loads)
    if not with_slopes:
        return
    for i in range(3):
        for j in range(6):
            slopes[i, j] = 0.0
    par = env_par
    if with_obstacles:
        par = env_par.copy()
        par[law.EP_OBSTACLE_SLOTS] = 0.0
    u_c = np.empty(6, np.complex128)
    out_c = np.empty(3, np.complex128)
    work_c = np.empty((4, 3), np.complex128)
    loads_c = np.empty(6, np.complex128)
    for j in PLANAR_INPUTS:
        for i in range(6):
            u_c[i] = u[i]
        u_c[j] += 1j * COMPLEX_STEP
        planar_cell_loads(u_c, strain_history, angle_history, compliance, alpha_axial, c0, par, fields, cell,
                          out_c, work_c, loads_c)
        for i in range(3):
            slopes[i, j] = out_c[i].imag / COMPLEX_STEP
    if with_obstacles:
        planar_obstacle_terms(u, strain_history, compliance, alpha_axial, c0, env_par, fields, cell, out, slopes,
                              False, True, work, jacobians)


@numba.njit(cache=True)
def spatial_scratch(z):
    """The work space of :func:`spatial_cell_loads` in ``z``'s number type (real, or complex for the steps):
    the frame (3, 3), four 3-vectors and the loads (6), allocated once per assembly."""
    return np.empty((3, 3), z.dtype), np.empty((4, 3), z.dtype), np.empty(6, z.dtype)


@numba.njit(cache=True)
def spatial_cell_loads(z, e, c0, env_par, fields, cell, out, scratch):
    """(C(β̄) f, C(β̄) q) of a 3D box into ``out`` (6): the surroundings' force and couple in the cell's frame.

    ``z = [ū (13), ω̄ (3)]``: local components; the frame is ``C(β̄)/|β̄|²`` (a rotation). ``scratch``:
    :func:`spatial_scratch` of ``z``'s type."""
    C, vectors, loads = scratch
    v, omega, tau, r = vectors[0], vectors[1], vectors[2], vectors[3]
    b0, b1, b2, b3 = z[6], z[7], z[8], z[9]
    norm2 = b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3
    C_matrix_into(z[6:10], C)   # the paper's eq. (2), scaled back to a rotation below
    for i in range(3):
        for j in range(3):
            C[i, j] = C[i, j] / norm2
    for j in range(3):   # global components: R x = Cᵀ x
        v[j] = C[0, j] * z[3] + C[1, j] * z[4] + C[2, j] * z[5]
        omega[j] = C[0, j] * z[13] + C[1, j] * z[14] + C[2, j] * z[15]
        tau[j] = C[0, j]
        r[j] = (v[j] - cell[law.CELL_R_HISTORY + j]) / c0
    law.environment_loads(r, v, omega, tau, e, env_par, fields, cell, loads)
    for i in range(3):
        out[i] = C[i, 0] * loads[0] + C[i, 1] * loads[1] + C[i, 2] * loads[2]
        out[3 + i] = C[i, 0] * loads[3] + C[i, 1] * loads[4] + C[i, 2] * loads[5]


class BoxEnvironment:
    """The surroundings' arrays of one box solver: parameters, field programs and per-step cell data.

    ``on``: the scene has surroundings (a ground, or an ``[environment]``); ``reads_positions``: its law
    depends on where the body is (terrain, friction maps, contact, obstacles), so a step needs the cells'
    position history (the flat default does not)."""

    def __init__(self, scene, n_cells: int):
        self.par, self.fields = law.environment_parameters(scene)
        self.on = law.environment_of(scene) is not None
        par = self.par
        self.reads_positions = self.on and (par[law.EP_CONTACT] > 0.0 or par[law.EP_OBSTACLES] >= 0.0 or any(
            par[slot] >= 0.0 for slot in (law.EP_FIELD_HEIGHT, law.EP_FIELD_KAPPA2, law.EP_FIELD_KF, law.EP_FIELD_KB)))
        self.cells = np.zeros((n_cells, law.CELL_FREE))

    def cell_data(self, chains: list[np.ndarray], coefficients: tuple[float, ...], dt: float) -> np.ndarray:
        """The cells' data of a step: ``h̄_r = Σ_j a_j r̄_{n-j}/Δt`` from the chain positions (N, 3) of the
        past levels (newest first) and the BDF coefficients ``(a1, a2)``."""
        cells = self.cells
        cells[:, law.CELL_R_HISTORY:law.CELL_R_HISTORY + 3] = 0.0
        for chain, a in zip(chains, coefficients):
            if a != 0.0:
                cells[:, law.CELL_R_HISTORY:law.CELL_R_HISTORY + 3] += a * 0.5 * (chain[1:] + chain[:-1])
        cells[:, law.CELL_R_HISTORY:law.CELL_R_HISTORY + 3] /= dt
        return cells

    @staticmethod
    def cell_positions(cells: np.ndarray, velocities: np.ndarray, c0: float) -> np.ndarray:
        """r_c = (R V̄ - h̄_r)/c0 for the cells' mean global velocities (n_cells, 3) (the rows' positions)."""
        return (velocities - cells[:, law.CELL_R_HISTORY:law.CELL_R_HISTORY + 3]) / c0
