"""The planar box equations (docs/theory/rod.md#theory-balance-laws, docs/theory/box_method.md#theory-box-planar-rows) against the balance laws and their Jacobian.

* The six box rows, evaluated on a smooth manufactured field, converge to the
  balance laws written independently with 3-vector cross products (linear
  momentum, compatibility, kinematics, moment balance), at second order in Δs
  and at the scheme's order in Δt. This checks every sign of the planar rows.
* The analytic Jacobian matches plain central finite differences.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.solvers.box import planar_equations as eq
from fem_rod.time_schemes import SCHEMES
from tests.conftest import box_jacobians, flat_ground

EA, EI, ALPHA, KAPPA2, KF, KB, EPSV = 50.0, 2.0, 0.3, 1.5, 0.4, 0.7, 0.2

# Manufactured fields f(s, t) = a + b sin(p s + q t + c), for y = [T_τ, T_n, V_τ, V_n, θ, Ω_b].
COEFFS = np.array([[0.3, 1.0, 2.0, 1.3, 0.1], [-0.2, 0.8, 1.5, -2.0, 0.7], [0.1, 0.6, 1.1, 1.7, 0.3],
                   [0.05, 0.9, 2.3, -1.2, 1.1], [0.4, 0.5, 1.7, 0.9, 0.2], [-0.1, 1.2, 1.9, -1.4, 0.5]])


def fields(s, t, ds_order=0, dt_order=0):
    a, b, p, q, c = COEFFS.T
    phase = p[None, :] * np.asarray(s)[:, None] + q * t + c
    k = ds_order + dt_order
    wave = [np.sin, np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x)][k % 4](phase)
    value = b * p ** ds_order * q ** dt_order * wave
    return value + (a if k == 0 else 0.0)


def torque(s, t):
    return 0.7 * np.cos(2 * np.pi * (s - t))


def continuous_rows(s, t):
    """The balance laws with cross products, mapped to the box rows' order and signs."""
    y, y_s, y_t = fields(s, t), fields(s, t, ds_order=1), fields(s, t, dt_order=1)
    y_st = fields(s, t, 1, 1)
    zero = np.zeros_like(s)
    vec = lambda a, b, c: np.stack([a, b, c], axis=1)  # noqa: E731
    eps, eps_t = y[:, 0] / EA, y_t[:, 0] / EA
    T, T_s = vec(y[:, 0], y[:, 1], zero), vec(y_s[:, 0], y_s[:, 1], zero)
    V, V_s, V_t = vec(y[:, 2], y[:, 3], zero), vec(y_s[:, 2], y_s[:, 3], zero), vec(y_t[:, 2], y_t[:, 3], zero)
    Omega, omega = vec(zero, zero, y[:, 5]), vec(zero, zero, y_t[:, 4])
    tau = vec(1 + zero, zero, zero)
    speed = np.sqrt(y[:, 2] ** 2 + y[:, 3] ** 2 + EPSV ** 2)
    ratio = KB + (KF - KB) * 0.5 * (1 + np.tanh(y[:, 2] / EPSV))
    F = vec(-KAPPA2 * ratio * y[:, 2] / speed, -KAPPA2 * y[:, 3] / speed, zero)
    M_s = vec(zero, zero, EI * (y_s[:, 5] + ALPHA * y_st[:, 5]))
    M = vec(zero, zero, EI * (y[:, 5] + ALPHA * y_t[:, 5]))
    Q = vec(zero, zero, torque(s, t))
    e = (1 + eps)[:, None]
    momentum = (V_t + np.cross(omega, V)) - T_s - np.cross(Omega, T) - e * F
    compat = eps_t[:, None] * tau + e * np.cross(omega, tau) - V_s - np.cross(Omega, V)
    moment = M_s + np.cross(Omega, M) + e ** 3 * np.cross(tau, T) + e ** 2 * Q
    return np.stack([-momentum[:, 0], -momentum[:, 1], -compat[:, 0], -compat[:, 1],
                     y_s[:, 4] - y[:, 5], moment[:, 2]], axis=1)


def parameters(ds, c0):
    par = np.zeros(eq.N_PARAMS)
    par[[eq.P_DS, eq.P_C0, eq.P_MASS, eq.P_COMPLIANCE, eq.P_EI, eq.P_ALPHA]] = ds, c0, 1.0, 1 / EA, EI, ALPHA
    par[[eq.P_PT, eq.P_PQ]] = 3, 2
    return par


def ground(n_cells):
    """The rows' surroundings: the ground of the exact fields' friction."""
    return flat_ground(n_cells, kappa2=KAPPA2, kappa1_forward=KF, kappa1_backward=KB, eps_v=EPSV)


def box_rows_on_exact_fields(n_nodes, dt, scheme, t=0.4, reference=True):
    s = np.linspace(0.0, 1.0, n_nodes)
    s_mid = 0.5 * (s[1:] + s[:-1])
    a0, a1, a2 = SCHEMES[scheme].coefficients(dt, dt)
    y = fields(s, t)
    history = (a1 * fields(s, t - dt) + a2 * fields(s, t - 2 * dt)) / dt
    strain_history = history[:, 0] / EA
    par = parameters(s[1] - s[0], a0 / dt)
    env_par, programs, cells, *_ = ground(n_nodes - 1)
    active = np.zeros(n_nodes)
    inputs = (history, strain_history, active, torque(s_mid, t), par, env_par, programs, cells, None, None)
    rhs = np.empty(eq.N_FIELDS * n_nodes)
    eq.assemble(y, inputs, np.empty((1, 1)), rhs, False)
    rows = rhs[eq.TAIL_ROWS:eq.TAIL_ROWS + eq.N_FIELDS * (n_nodes - 1)].reshape(n_nodes - 1, eq.N_FIELDS)
    if not reference:
        return rows
    return np.max(np.abs(rows - continuous_rows(s_mid, t)), axis=0)


def test_box_rows_converge_to_balance_laws_second_order_in_space():
    sizes = np.array([11, 21, 41, 81])
    errors = np.array([box_rows_on_exact_fields(n, 1e-7, "bdf2") for n in sizes])
    for row in range(eq.N_FIELDS):
        order = np.polyfit(np.log(1.0 / (sizes - 1)), np.log(errors[:, row]), 1)[0]
        assert order == pytest.approx(2.0, abs=0.15), (row, errors[:, row])


@pytest.mark.parametrize("scheme,expected", [("backward_euler", 1.0), ("bdf2", 2.0)])
def test_box_rows_converge_in_time_at_scheme_order(scheme, expected):
    # The time-discretisation error alone: against the same boxes at a vanishing step.
    steps = np.array([0.02, 0.01, 0.005, 0.0025])
    limit = box_rows_on_exact_fields(101, 1e-5, "bdf2", reference=False)
    errors = np.array([np.max(np.abs(box_rows_on_exact_fields(101, dt, scheme, reference=False) - limit), axis=0)
                       for dt in steps])
    # Rows with a time derivative: both momentum rows, both compatibility rows, the moment row.
    for row in (0, 1, 2, 3, 5):
        order = np.polyfit(np.log(steps), np.log(errors[:, row]), 1)[0]
        assert order == pytest.approx(expected, abs=0.15), (row, errors[:, row])


@pytest.mark.parametrize("alpha_axial,with_ground,powers", [(0.0, True, (3, 2)), (0.2, True, (1, 0)),
                                                             (0.0, False, (3, 2))])
def test_analytic_jacobian_matches_finite_differences(alpha_axial, with_ground, powers):
    rng = np.random.default_rng(3)
    n = 9
    y = rng.normal(size=(n, eq.N_FIELDS))
    history = rng.normal(size=(n, eq.N_FIELDS))
    strain_history = rng.normal(size=n) * 0.01
    active = rng.normal(size=n)
    torque_mid = rng.normal(size=n - 1)
    par = parameters(1.0 / (n - 1), 37.0)
    par[eq.P_ALPHA_AXIAL] = alpha_axial
    par[eq.P_PT], par[eq.P_PQ] = powers
    surroundings = ground(n - 1) if with_ground else (None, None, None, None)
    J, fd = box_jacobians(eq.assemble, y, (history, strain_history, active, torque_mid), par, eq.BANDS, surroundings)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
