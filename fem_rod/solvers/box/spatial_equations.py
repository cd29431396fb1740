"""Spatial box equations: docs/theory/rod.md#theory-balance-laws in full (13 unknowns), discretised as docs/theory/box_method.md#theory-box-3d.

Unknowns per node, local components::

    y = [T_τ, T_n, T_b, V_τ, V_n, V_b, β0, β1, β2, β3, Ω_τ, Ω_n, Ω_b].

``T_τ`` replaces the paper's ``ε`` (``T_τ = EA (ε + α_a ∂ε/∂t)``), as in the planar
solver, so ``1/EA = 0`` is the regular inextensible limit. With ``e = 1 + ε``,
``e1 = τ = (1, 0, 0)`` and ``ω`` the angular velocity, the 13 rows of a box are::

    ∂T/∂s + Ω×T + f - m (∂V/∂t + ω×V) = 0                               linear momentum (3)
    ∂V/∂s + Ω×V - ∂ε/∂t e1 - e ω×e1 = 0                                 compatibility (3)
    ∂β/∂s - ½ Gᵀ(β) Ω = 0                                               kinematics (4)
    ∂M/∂s + Ω×M + e^pT e1×T + e^pQ Q + q - J (∂ω_τ/∂t e1 + ω_τ ω×e1) = 0 moment balance (3)

``M = K (Ω + α ∂Ω/∂t) - M_act`` with ``K = diag(GJ, EI, EI)`` (Kelvin–Voigt damping of
torsion and bending), ``(pT, pQ) = (3, 2)`` (Tjavaras) or ``(1, 0)`` (Kirchhoff), ``J``
the polar rotary inertia about ``τ`` that fixes the torsion gauge (docs/box_method.md).
``(f, q)`` is the load of the surroundings per unstretched length (the ground's friction, contact,
a medium, obstacles: :mod:`fem_rod.solvers.box.environment`), in the cell's frame.

Box of cell ``k+½``: undifferentiated terms at the cell mean ``ū`` of the two nodes'
local components, ``∂/∂s`` as the nodal difference over ``Δs``, ``∂/∂t`` by the BDF
rule at the nodes; the moment is formed at the nodes, then differenced (docs/theory/box_method.md#theory-box-nodal-moment). The two
kinematic relations are taken on the rotation group, so that planar frames reproduce
the planar box (``θ_{k+1} - θ_k = Δs Ω_b`` and ``ω_b`` = the BDF rate of ``θ``) exactly:

* along ``s``, the exact exponential over the cell,
  ``β_{k+1} ⊗ exp(-Δs Ω̄/4) = β_k ⊗ exp(Δs Ω̄/4)``, which is the paper's midpoint row
  ``(β_{k+1} - β_k)/Δs - ½ Gᵀ(β̄) Ω̄ tan(x)/x = 0``, ``x = Δs |Ω̄|/4`` (``tan x/x = 1 + O(Δs²)``);
  it keeps ``|β|`` exactly along ``s``;
* in time, the nodal angular velocity is the BDF rule on rotation vectors from the new
  frame to the old ones, ``ω^n = Σ_{j≥1} a_j log(β^n* ⊗ β^{n-j}) / Δt``; the cell takes
  the mean of its two nodes' ``ω``. The rotary term uses the BDF rate of ``ω_τ``.

Gravity adds ``m C(β̄) g / |β̄|²`` (the global body force per unit mass in the cell's mean
frame) to the momentum rows.

Boundary rows (docs/theory/box_method.md#theory-box-ends): tail six end rows and ``|β|² = 1``, head six end rows; free ends
``T = 0, M = 0``. An end's rows are chosen by its parameters (``E_*``): rows 0–2
``T = F`` or ``V = v`` (the target in local components, or in global ones turned into
the end's frame by ``C(β)``), rows 3–5 ``M = M_end`` (local or global likewise) or the
held orientation ``vec(β_held* ⊗ β) = 0`` (three rows; the tail's norm row and the
norm-keeping cell exponential make ``β = ±β_held``).

Static solve (``P_STATIC``, ``c0 = 0``, no history, ``ω = 0``): the velocity slots hold the
position in local components ``p = C r``, and the compatibility rows become
``∂p/∂s + Ω×p - (1+ε) e1 = 0`` (``∂r/∂s = (1+ε)τ`` in the turning frame), so a held end
holds ``p`` and two held ends are two position conditions in the same banded system.

Every box row is a difference term ``D (y_r - y_l)/Δs`` plus a function ``G(ū, ω̄)``;
``∂G`` is taken by complex step inside numba (exact to round-off), ``∂ω/∂β`` at the
nodes likewise. A test checks the assembled Jacobian against central differences.
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.physics.material import moment_component, strain_from_tension
from fem_rod.physics.rotations import C_matrix, C_matrix_beta, relative_rotation_vector_into, tan_over_x
from fem_rod.solvers import newton
from fem_rod.constants import COMPLEX_STEP
from fem_rod.physics.environment import EP_ROLL_ARM, EP_ROLL_RADIUS
from fem_rod.solvers.box.environment import spatial_cell_loads, spatial_scratch
from fem_rod.solvers.box.user_laws import SPATIAL_LAW_INPUTS, spatial_law_terms

N_FIELDS = 13
T_TAN, T_NOR, T_BIN, V_TAN, V_NOR, V_BIN, BETA0, BETA1, BETA2, BETA3, K_TAN, K_NOR, K_BIN = range(N_FIELDS)
TENSION, VELOCITY, BETA, CURVATURE = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13)
TAIL_ROWS = 7   # T = 0, M = 0, |β|² = 1
# A box row of cell k is 7 + 13 k + i and reaches columns 13 k … 13 k + 25.
BANDS = (TAIL_ROWS + N_FIELDS - 1, 2 * N_FIELDS - 1 - TAIL_ROWS)   # (lower, upper) = (19, 18)
BAND_OFFSET = BANDS[0] + BANDS[1]  # A[i, j] is ab[j, BAND_OFFSET + i - j] (LAPACK layout)

# Inputs of the cell function G: the cell means of y (13) and of ω (3).
N_CELL_INPUTS = N_FIELDS + 3
# Cell data (means of the nodal history parts, actuation): layout.
D_V_HISTORY, D_STRAIN_HISTORY, D_K_HISTORY, D_ACTIVE, D_TORQUE, D_TWIST_HISTORY = 0, 3, 4, 7, 10, 13
N_CELL_DATA = 14

# Layout of the parameter vector handed to the kernels.
P_DS, P_C0, P_MASS, P_COMPLIANCE, P_ALPHA_AXIAL, P_EI, P_GJ, P_ALPHA, P_PT, P_PQ, P_ROTARY, P_STATIC, \
    P_GRAVITY, P_GX, P_GY, P_GZ = range(16)
# Each end's six boundary rows (all zero: a free, unloaded end): rows 0–2 on V (1) or T (0),
# their target global (1, turned by C(β)) or local (0), the target; rows 3–5 the held
# orientation (1) or M (0), the moment global (1) or local (0), the moment, the held β.
E_KINEMATIC, E_GLOBAL, E_VECTOR, E_HOLD = 0, 1, 2, 5
E_MOMENT_GLOBAL, E_MOMENT, E_BETA = 6, 7, 10
N_END = 14
P_TAIL = P_GZ + 1
P_HEAD = P_TAIL + N_END
N_PARAMS = P_HEAD + N_END
# The surroundings' load (force, couple) joins these rows of a box, and reads these cell inputs: T_τ (the
# stretch), V, β (the frame and the position) and ω̄ (only a rolling section); not T_n, T_b, Ω.
ENVIRONMENT_ROWS = (0, 1, 2, K_TAN, K_NOR, K_BIN)
ENVIRONMENT_INPUTS = (T_TAN, V_TAN, V_NOR, V_BIN, BETA0, BETA1, BETA2, BETA3, N_FIELDS, N_FIELDS + 1, N_FIELDS + 2)


@numba.njit(cache=True)
def int_power(x, p):
    """x**p for a small integer p ≥ 0 by products (complex-step safe)."""
    result = x * 0.0 + 1.0
    for _ in range(p):
        result = result * x
    return result


@numba.njit(cache=True)
def nodal_strain(tension, strain_history, par):
    """ε (the axial law of :mod:`fem_rod.physics.material`)."""
    return strain_from_tension(tension, strain_history, par[P_COMPLIANCE], par[P_ALPHA_AXIAL], par[P_C0])


@numba.njit(cache=True)
def stiffness(component, par):
    """GJ for the twist component, EI for the two bending ones."""
    return par[P_GJ] if component == 0 else par[P_EI]


@numba.njit(cache=True)
def nodal_moment(curvature, curvature_history, active, par, out):
    """M = K (Ω + α ∂Ω/∂t) - M_act (local components; :func:`fem_rod.physics.material.moment_component`)."""
    for c in range(3):
        out[c] = moment_component(stiffness(c, par), curvature[c], par[P_C0] * curvature[c] + curvature_history[c],
                                  par[P_ALPHA], active[c])


@numba.njit(cache=True)
def nodal_angular_velocity(beta, beta_past, omega_coef, out):
    """ω = Σ_j a_j log(β* ⊗ β_{n-j}) / Δt at a node; ``omega_coef = [a1/Δt, a2/Δt]``."""
    phi = np.empty(3, beta.dtype)
    for c in range(3):
        out[c] = 0.0 * beta[0]
    for j in range(beta_past.shape[0]):
        if omega_coef[j] != 0.0:
            relative_rotation_vector_into(beta, beta_past[j], phi)
            for c in range(3):
                out[c] += omega_coef[j] * phi[c]


@numba.njit(cache=True)
def nodal_angular_velocities(y, beta_past, omega_coef):
    """ω (local) at every node, shape (N, 3); ``beta_past`` has shape (2, N, 4)."""
    n = y.shape[0]
    omega = np.empty((n, 3))
    for k in range(n):
        nodal_angular_velocity(y[k, BETA0:BETA3 + 1], beta_past[:, k, :], omega_coef, omega[k])
    return omega


@numba.njit(cache=True)
def cell_terms(z, data, par, out, load=None):
    """G(ū, ω̄): every term of the rod's 13 box rows except the differences (``z = [ū, ω̄]``; the
    surroundings' load is added by :func:`add_surroundings`); ``load``: an explicit extra force and couple
    per unstretched length (global, 6 values) or None."""
    ds, c0, mass = par[P_DS], par[P_C0], par[P_MASS]
    alpha, rotary = par[P_ALPHA], par[P_ROTARY]
    tt, tn, tb = z[0], z[1], z[2]
    vt, vn, vb = z[3], z[4], z[5]
    b0, b1, b2, b3 = z[6], z[7], z[8], z[9]
    kt, kn, kb = z[10], z[11], z[12]
    wt, wn, wb = z[13], z[14], z[15]

    eps = nodal_strain(tt, data[D_STRAIN_HISTORY], par)
    e = 1.0 + eps
    eps_rate = c0 * eps + data[D_STRAIN_HISTORY]
    vt_rate = c0 * vt + data[D_V_HISTORY]
    vn_rate = c0 * vn + data[D_V_HISTORY + 1]
    vb_rate = c0 * vb + data[D_V_HISTORY + 2]
    mt = moment_component(par[P_GJ], kt, c0 * kt + data[D_K_HISTORY], alpha, data[D_ACTIVE])
    mn = moment_component(par[P_EI], kn, c0 * kn + data[D_K_HISTORY + 1], alpha, data[D_ACTIVE + 1])
    mb = moment_component(par[P_EI], kb, c0 * kb + data[D_K_HISTORY + 2], alpha, data[D_ACTIVE + 2])

    # linear momentum: Ω×T - m (∂V/∂t + ω×V)
    out[0] = kn * tb - kb * tn - mass * (vt_rate + wn * vb - wb * vn)
    out[1] = kb * tt - kt * tb - mass * (vn_rate + wb * vt - wt * vb)
    out[2] = kt * tn - kn * tt - mass * (vb_rate + wt * vn - wn * vt)
    if par[P_GRAVITY] > 0.0:   # m C(β̄) g / |β̄|²: the frame of the cell mean, normalised
        scale = mass / (b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
        gx, gy, gz = par[P_GX], par[P_GY], par[P_GZ]
        out[0] += scale * ((b0 * b0 + b1 * b1 - b2 * b2 - b3 * b3) * gx + 2.0 * (b1 * b2 + b0 * b3) * gy
                           + 2.0 * (b1 * b3 - b0 * b2) * gz)
        out[1] += scale * (2.0 * (b1 * b2 - b0 * b3) * gx + (b0 * b0 - b1 * b1 + b2 * b2 - b3 * b3) * gy
                           + 2.0 * (b2 * b3 + b0 * b1) * gz)
        out[2] += scale * (2.0 * (b1 * b3 + b0 * b2) * gx + 2.0 * (b2 * b3 - b0 * b1) * gy
                           + (b0 * b0 - b1 * b1 - b2 * b2 + b3 * b3) * gz)
    # compatibility: Ω×V - ∂ε/∂t e1 - e ω×e1, ω×e1 = (0, ω_b, -ω_n)
    out[3] = kn * vb - kb * vn - eps_rate
    if par[P_STATIC] > 0.0:
        out[3] -= e   # ∂p/∂s + Ω×p - (1+ε) e1: the velocity slots hold the position
    out[4] = kb * vt - kt * vb - e * wb
    out[5] = kt * vn - kn * vt + e * wn
    # kinematics: -½ Gᵀ(β̄) Ω̄ tan(x)/x, x = Δs|Ω̄|/4 (the exact exponential over the cell)
    half = 0.5 * tan_over_x(ds * ds * (kt * kt + kn * kn + kb * kb) / 16.0)
    out[6] = half * (b1 * kt + b2 * kn + b3 * kb)
    out[7] = -half * (b0 * kt - b3 * kn + b2 * kb)
    out[8] = -half * (b3 * kt + b0 * kn - b1 * kb)
    out[9] = -half * (-b2 * kt + b1 * kn + b0 * kb)
    # moment balance: Ω×M + e^pT e1×T + e^pQ Q - J (∂ω_τ/∂t e1 + ω_τ ω×e1)
    e_pt = int_power(e, int(par[P_PT]))
    e_pq = int_power(e, int(par[P_PQ]))
    twist_rate = c0 * wt + data[D_TWIST_HISTORY]
    out[10] = kn * mb - kb * mn + e_pq * data[D_TORQUE] - rotary * twist_rate
    out[11] = kb * mt - kt * mb - e_pt * tb + e_pq * data[D_TORQUE + 1] - rotary * wt * wb
    out[12] = kt * mn - kn * mt + e_pt * tn + e_pq * data[D_TORQUE + 2] + rotary * wt * wn
    if load is not None:   # C(β̄) f / |β̄|², C(β̄) q / |β̄|²: the global loads in the cell's mean frame
        scale = 1.0 / (b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3)
        for offset, row in ((0, 0), (3, 10)):
            gx, gy, gz = load[offset], load[offset + 1], load[offset + 2]
            out[row] += scale * ((b0 * b0 + b1 * b1 - b2 * b2 - b3 * b3) * gx + 2.0 * (b1 * b2 + b0 * b3) * gy
                                 + 2.0 * (b1 * b3 - b0 * b2) * gz)
            out[row + 1] += scale * (2.0 * (b1 * b2 - b0 * b3) * gx + (b0 * b0 - b1 * b1 + b2 * b2 - b3 * b3) * gy
                                     + 2.0 * (b2 * b3 + b0 * b1) * gz)
            out[row + 2] += scale * (2.0 * (b1 * b3 + b0 * b2) * gx + 2.0 * (b2 * b3 - b0 * b1) * gy
                                     + (b0 * b0 - b1 * b1 - b2 * b2 + b3 * b3) * gz)


@numba.njit(cache=True)
def cell_terms_of(z, data, par, out, loads, k):
    """:func:`cell_terms` of cell ``k`` with the explicit loads, if the step has them."""
    if loads is None:   # (a simple `is None` test: numba prunes the branch it cannot type)
        cell_terms(z, data, par, out)
    else:
        cell_terms(z, data, par, out, loads[k])


@numba.njit(cache=True)
def difference_slopes(par, out):
    """Diagonal of D: ∂(difference term of row i)/∂(y_r[i] - y_l[i]) (the M rows: K (1 + α c0))."""
    for i in range(10):
        out[i] = 1.0
    damped = 1.0 + par[P_ALPHA] * par[P_C0]
    for c in range(3):
        out[10 + c] = stiffness(c, par) * damped


@numba.njit(cache=True)
def end_rows(y, moment, slopes, par, base, out, jac):
    """The six boundary rows of one end (docs/theory/rod.md#theory-boundary-conditions) and their derivatives by its node's unknowns.

    ``y`` the end node's unknowns, ``moment`` its nodal moment (local), ``slopes`` the
    diagonal of D (``∂M/∂Ω``); ``base`` is ``P_TAIL`` or ``P_HEAD``.
    """
    for i in range(6):
        for j in range(N_FIELDS):
            jac[i, j] = 0.0
    beta = y[BETA0:BETA3 + 1]
    turned = par[base + E_GLOBAL] > 0.0 or par[base + E_MOMENT_GLOBAL] > 0.0
    C = C_matrix(beta) if turned else np.empty((3, 3))
    C_beta = C_matrix_beta(beta) if turned else np.empty((3, 3, 4))
    slot = V_TAN if par[base + E_KINEMATIC] > 0.0 else T_TAN
    for i in range(3):
        target = par[base + E_VECTOR + i]
        if par[base + E_GLOBAL] > 0.0:
            target = 0.0
            for k in range(3):
                target += C[i, k] * par[base + E_VECTOR + k]
                for j in range(4):
                    jac[i, BETA0 + j] -= C_beta[i, k, j] * par[base + E_VECTOR + k]
        out[i] = y[slot + i] - target
        jac[i, slot + i] = 1.0
    if par[base + E_HOLD] > 0.0:
        # vec(β_held* ⊗ β): linear in β, rows of the left product by the conjugate p = β_held*.
        p0, p1, p2, p3 = par[base + E_BETA], -par[base + E_BETA + 1], -par[base + E_BETA + 2], \
            -par[base + E_BETA + 3]
        rows = np.array([[p1, p0, -p3, p2], [p2, p3, p0, -p1], [p3, -p2, p1, p0]])
        for i in range(3):
            value = 0.0
            for j in range(4):
                value += rows[i, j] * beta[j]
                jac[3 + i, BETA0 + j] = rows[i, j]
            out[3 + i] = value
        return
    for i in range(3):
        target = par[base + E_MOMENT + i]
        if par[base + E_MOMENT_GLOBAL] > 0.0:
            target = 0.0
            for k in range(3):
                target += C[i, k] * par[base + E_MOMENT + k]
                for j in range(4):
                    jac[3 + i, BETA0 + j] -= C_beta[i, k, j] * par[base + E_MOMENT + k]
        out[3 + i] = moment[i] - target
        jac[3 + i, K_TAN + i] = slopes[K_TAN + i]


@numba.njit(cache=True)
def assemble(y, inputs, ab, rhs, with_jacobian):
    """Residual ``rhs`` (flat; rows: tail BC, boxes, head BC) and band matrix ``ab``.

    ``inputs`` = ``(history, strain_history, beta_past, omega_coef, twist_history, active, torque, par,
    env_par, env_fields, env_cells, loads, user_laws)``: ``history``/``strain_history``/``twist_history``: history parts of
    ``y``, ``ε`` and ``ω_τ`` at the nodes (``∂y/∂t = c0 y + h``); ``beta_past`` (2, N, 4) the
    frames of the two previous levels, ``omega_coef = [a1/Δt, a2/Δt]``; ``active`` (N, 3)
    the active moment at the nodes, ``torque`` (N-1, 3) Q at the cell midpoints (local).
    ``ab`` is in LAPACK band layout (see :mod:`fem_rod.solvers.newton`). ``env_par``, ``env_fields``,
    ``env_cells`` (one row a cell): the surroundings, or None when the scene has none; ``loads`` (N-1, 6):
    explicit extra force and couple of the cells (global), or None; ``user_laws``: ``(law, cells)`` the run's
    user force laws (:mod:`fem_rod.solvers.box.user_laws`), or None.
    """
    assemble_rows(y, *inputs, ab, rhs, with_jacobian)


@numba.njit(cache=True)
def assemble_rows(y, history, strain_history, beta_past, omega_coef, twist_history, active, torque, par, env_par,
                  env_fields, env_cells, loads, user_laws, ab, rhs, with_jacobian):
    """:func:`assemble` with its inputs unpacked (``env_par``, ``loads`` or ``user_laws`` None: numba compiles
    without that part): the rod's rows, then the surroundings' load (:func:`add_surroundings`) and the user
    force laws' (:func:`add_user_laws`)."""
    n_nodes = y.shape[0]
    last = n_nodes - 1
    offset = BAND_OFFSET
    ds = par[P_DS]
    slopes = np.empty(N_FIELDS)
    difference_slopes(par, slopes)

    omega = np.empty((n_nodes, 3))
    omega_beta = np.zeros((n_nodes, 3, 4))   # ∂ω/∂β at the nodes
    beta_c = np.empty(4, np.complex128)
    omega_c = np.empty(3, np.complex128)
    for k in range(n_nodes):
        nodal_angular_velocity(y[k, BETA0:BETA3 + 1], beta_past[:, k, :], omega_coef, omega[k])
        if with_jacobian:
            for j in range(4):
                for i in range(4):
                    beta_c[i] = y[k, BETA0 + i]
                beta_c[j] += 1j * COMPLEX_STEP
                nodal_angular_velocity(beta_c, beta_past[:, k, :], omega_coef, omega_c)
                for c in range(3):
                    omega_beta[k, c, j] = omega_c[c].imag / COMPLEX_STEP

    moment = np.empty((n_nodes, 3))
    for k in range(n_nodes):
        nodal_moment(y[k, K_TAN:], history[k, K_TAN:], active[k], par, moment[k])

    head_row = TAIL_ROWS + N_FIELDS * last
    if with_jacobian:
        ab[:, :] = 0.0
    end_out = np.empty(6)
    end_jac = np.empty((6, N_FIELDS))
    for end_node, first_row, base in ((0, 0, P_TAIL), (last, head_row, P_HEAD)):
        end_rows(y[end_node], moment[end_node], slopes, par, base, end_out, end_jac)
        newton.put_rows(ab, rhs, first_row, N_FIELDS * end_node, end_out, end_jac, offset, with_jacobian)
    rhs[6] = y[0, BETA0] ** 2 + y[0, BETA1] ** 2 + y[0, BETA2] ** 2 + y[0, BETA3] ** 2 - 1.0
    if with_jacobian:
        for i in range(4):
            ab[BETA0 + i, offset + 6 - (BETA0 + i)] = 2.0 * y[0, BETA0 + i]

    data = np.empty(N_CELL_DATA)
    z = np.empty(N_CELL_INPUTS)
    g = np.empty(N_FIELDS)
    z_c = np.empty(N_CELL_INPUTS, np.complex128)
    g_c = np.empty(N_FIELDS, np.complex128)
    g_z = np.empty((N_FIELDS, N_CELL_INPUTS))   # ∂G/∂z
    for k in range(last):
        for c in range(3):
            data[D_V_HISTORY + c] = 0.5 * (history[k, V_TAN + c] + history[k + 1, V_TAN + c])
            data[D_K_HISTORY + c] = 0.5 * (history[k, K_TAN + c] + history[k + 1, K_TAN + c])
            data[D_ACTIVE + c] = 0.5 * (active[k, c] + active[k + 1, c])
            data[D_TORQUE + c] = torque[k, c]
            z[N_FIELDS + c] = 0.5 * (omega[k, c] + omega[k + 1, c])
        data[D_STRAIN_HISTORY] = 0.5 * (strain_history[k] + strain_history[k + 1])
        data[D_TWIST_HISTORY] = 0.5 * (twist_history[k] + twist_history[k + 1])
        for i in range(N_FIELDS):
            z[i] = 0.5 * (y[k, i] + y[k + 1, i])
        cell_terms_of(z, data, par, g, loads, k)
        row0 = TAIL_ROWS + N_FIELDS * k
        for i in range(K_TAN):
            rhs[row0 + i] = (y[k + 1, i] - y[k, i]) / ds + g[i]
        for c in range(3):
            rhs[row0 + K_TAN + c] = (moment[k + 1, c] - moment[k, c]) / ds + g[K_TAN + c]
        if not with_jacobian:
            continue
        for j in range(N_CELL_INPUTS):
            for i in range(N_CELL_INPUTS):
                z_c[i] = z[i]
            z_c[j] += 1j * COMPLEX_STEP
            cell_terms_of(z_c, data, par, g_c, loads, k)
            for i in range(N_FIELDS):
                g_z[i, j] = g_c[i].imag / COMPLEX_STEP
        for i in range(N_FIELDS):
            row = row0 + i
            for side in range(2):   # the difference term
                col = N_FIELDS * (k + side) + i
                ab[col, offset + row - col] += (2.0 * side - 1.0) * slopes[i] / ds
            for j in range(N_CELL_INPUTS):
                add_cell_slope(ab, k, row, j, g_z[i, j], omega_beta)
    if env_par is not None:
        add_surroundings(y, omega, omega_beta, strain_history, par, env_par, env_fields, env_cells, ab, rhs,
                         with_jacobian)
    if user_laws is not None:
        add_user_laws(y, omega_beta, par, user_laws[0], user_laws[1], ab, rhs, with_jacobian)


@numba.njit(cache=True)
def add_user_laws(y, omega_beta, par, law, cells, ab, rhs, with_jacobian):
    """Add the user force laws' force of each cell in its frame
    (:func:`~fem_rod.solvers.box.user_laws.spatial_law_terms` at the cell means, ``cells`` their data) to its
    momentum rows and, with the Jacobian, its derivatives by ``V`` and ``β`` by complex step."""
    c0 = par[P_C0]
    z = np.empty(N_FIELDS, np.complex128)
    C = np.empty((3, 3), np.complex128)
    x = np.empty(9, np.complex128)
    f = np.empty(3, np.complex128)
    out = np.empty(3, np.complex128)
    for k in range(y.shape[0] - 1):
        for i in range(N_FIELDS):
            z[i] = 0.5 * (y[k, i] + y[k + 1, i])
        spatial_law_terms(law, z, cells[k], c0, C, x, f, out)
        row0 = TAIL_ROWS + N_FIELDS * k
        for i in range(3):
            rhs[row0 + i] += out[i].real
        if not with_jacobian:
            continue
        for j in SPATIAL_LAW_INPUTS:
            z[j] += 1j * COMPLEX_STEP
            spatial_law_terms(law, z, cells[k], c0, C, x, f, out)
            z[j] = z[j].real
            for i in range(3):
                add_cell_slope(ab, k, row0 + i, j, out[i].imag / COMPLEX_STEP, omega_beta)


@numba.njit(cache=True, inline="always")
def add_cell_slope(ab, k, row, j, slope, omega_beta):
    """Add to row ``row`` the part ``½ slope`` by each node of cell ``k`` of ``slope = ∂G/∂z_j`` (``z`` the
    cell means: field ``j`` < 13 of the two nodes, or ω̄'s component ``j - 13``, through ∂ω/∂β of each node)."""
    for side in range(2):
        node = k + side
        if j < N_FIELDS:
            col = N_FIELDS * node + j
            ab[col, BAND_OFFSET + row - col] += 0.5 * slope
        else:
            for b in range(4):
                col = N_FIELDS * node + BETA0 + b
                ab[col, BAND_OFFSET + row - col] += 0.5 * slope * omega_beta[node, j - N_FIELDS, b]


@numba.njit(cache=True)
def add_surroundings(y, omega, omega_beta, strain_history, par, env_par, env_fields, env_cells, ab, rhs,
                     with_jacobian):
    """Add the surroundings' load of each cell (docs/environment.md §5:
    :func:`fem_rod.solvers.box.environment.spatial_cell_loads`, the force to the momentum rows, the couple to
    the moment rows) and, with the Jacobian, its derivatives by complex step in the cell inputs it reads
    (:data:`ENVIRONMENT_INPUTS`)."""
    c0 = par[P_C0]
    z = np.empty(N_CELL_INPUTS)
    z_c = np.empty(N_CELL_INPUTS, np.complex128)
    out = np.empty(6)
    out_c = np.empty(6, np.complex128)
    scratch = spatial_scratch(z)
    scratch_c = spatial_scratch(z_c)
    rolls = env_par[EP_ROLL_RADIUS] > 0.0 or env_par[EP_ROLL_ARM] > 0.0
    n_inputs = len(ENVIRONMENT_INPUTS) if rolls else len(ENVIRONMENT_INPUTS) - 3   # ω̄ only when it rolls
    for k in range(y.shape[0] - 1):
        for i in range(N_FIELDS):
            z[i] = 0.5 * (y[k, i] + y[k + 1, i])
        for c in range(3):
            z[N_FIELDS + c] = 0.5 * (omega[k, c] + omega[k + 1, c])
        strain_history_k = 0.5 * (strain_history[k] + strain_history[k + 1])
        e = 1.0 + nodal_strain(z[T_TAN], strain_history_k, par)
        cell = env_cells[k]
        spatial_cell_loads(z, e, c0, env_par, env_fields, cell, out, scratch)
        row0 = TAIL_ROWS + N_FIELDS * k
        for i in range(6):
            rhs[row0 + ENVIRONMENT_ROWS[i]] += out[i]
        if not with_jacobian:
            continue
        for column in range(n_inputs):
            j = ENVIRONMENT_INPUTS[column]
            for i in range(N_CELL_INPUTS):
                z_c[i] = z[i]
            z_c[j] += 1j * COMPLEX_STEP
            e_c = 1.0 + nodal_strain(z_c[T_TAN], strain_history_k, par)
            spatial_cell_loads(z_c, e_c, c0, env_par, env_fields, cell, out_c, scratch_c)
            for i in range(6):
                add_cell_slope(ab, k, row0 + ENVIRONMENT_ROWS[i], j, out_c[i].imag / COMPLEX_STEP, omega_beta)
