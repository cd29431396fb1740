"""The 3D box method (docs/theory/rod.md#theory-balance-laws, docs/theory/rod.md#theory-boundary-conditions, docs/theory/box_method.md#theory-box-3d), with numbers.

* Equations: the 13 box rows on a smooth manufactured field converge to the balance
  laws written independently with cross products and rotation matrices, at second
  order in Δs and at the scheme's order in Δt; the complex-step Jacobian matches
  plain central differences.
* Planar scenes run with dim = 3 reproduce the planar solver to solver tolerance
  (nominal crawler, free–free vibration); an out-of-plane torque without ground is
  the planar run rotated about the body axis; out-of-plane bending modes vibrate at
  the free–free frequencies; the torsion mode at kπ sqrt(GJ/J).
* A free rod in general 3D motion conserves linear and angular momentum and energy,
  the drifts vanishing at second order as Δs and Δt are refined together.
* The 3D initial-state fields are validated (planar scenes must stay planar).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.optimize import curve_fit

from fem_rod.physics.initial import initial_velocity
from fem_rod.observables import measure_gait
from fem_rod.physics import rotations as rot
from fem_rod.physics.modes import free_free_frequency, free_free_shape
from fem_rod.scene import SceneError
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.box import spatial_equations as eq
from fem_rod.solvers.box.spatial import SpatialBoxSolver
from fem_rod.time_schemes import SCHEMES
from tests.conftest import SCENES, box_jacobians, flat_ground, make_scene

EA, EI, GJ, ALPHA, KAPPA2, KF, KB, EPSV, J = 50.0, 2.0, 1.3, 0.3, 1.5, 0.4, 0.7, 0.2, 0.05

# Manufactured fields a + b sin(p s + q t + c): T (3), V (3), Ω (3); M_act (3), Q (3);
# β = u/|u| with u (4) of the same form.
VECTOR_COEFFS = np.array([[0.3, 1.0, 2.0, 1.3, 0.1], [-0.2, 0.8, 1.5, -2.0, 0.7], [0.1, 0.5, 1.2, 0.8, -0.4],
                          [0.1, 0.6, 1.1, 1.7, 0.3], [0.05, 0.9, 2.3, -1.2, 1.1], [-0.3, 0.4, 1.6, 1.1, 0.6],
                          [0.2, 0.7, 1.4, -0.9, 0.2], [-0.1, 1.2, 1.9, -1.4, 0.5], [0.4, 0.9, 0.8, 1.3, -0.7]])
ACTIVE_COEFFS = np.array([[0.1, 0.3, 1.1, 0.7, 0.2], [-0.2, 0.4, 1.3, -0.5, 0.9], [0.0, 0.5, 0.9, 1.2, -0.3]])
TORQUE_COEFFS = np.array([[0.2, 0.3, 1.7, -1.1, 0.4], [0.1, 0.6, 1.2, 0.9, -0.8], [-0.3, 0.7, 2.1, 1.4, 0.0]])
QUAT_COEFFS = np.array([[0.7, 0.3, 1.3, 0.5, 0.0], [0.2, 0.4, 2.1, -0.8, 0.3], [-0.4, 0.5, 0.9, 1.1, -1.3],
                        [0.6, 0.3, 1.7, -0.6, -0.2]])


def waves(coeffs, s, t, ds_order=0, dt_order=0):
    a, b, p, q, c = coeffs.T
    phase = p[None, :] * np.asarray(s)[:, None] + q * t + c
    k = ds_order + dt_order
    wave = [np.sin, np.cos, lambda x: -np.sin(x), lambda x: -np.cos(x)][k % 4](phase)
    return b * p ** ds_order * q ** dt_order * wave + (a if k == 0 else 0.0)


def quaternion(s, t):
    u = waves(QUAT_COEFFS, s, t)
    return u / np.sqrt(np.sum(u * u, axis=1, keepdims=True))


def complex_step(f, x, h=1e-30):
    return f(x + 1j * h).imag / h


def frames(beta):
    return np.array([rot.C_matrix(b) for b in beta])


def angular_velocity_from_frames(s, t):
    """ω from -[ω]× = (∂C/∂t) Cᵀ (independent of G)."""
    C = frames(quaternion(s, t))
    C_t = complex_step(lambda x: frames(quaternion(s, x)), t)
    W = -np.einsum("nij,nkj->nik", C_t, C)
    return np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)


def friction_global(V, C):
    """docs/theory/environment.md#theory-friction with the in-plane normal k × τ/|k × τ|, built in global components."""
    tau = C[:, 0]
    normal = np.cross([0.0, 0.0, 1.0], tau)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    V_glob = np.einsum("nji,nj->ni", C, V)
    v_t, v_n = np.einsum("ni,ni->n", V_glob, tau), np.einsum("ni,ni->n", V_glob, normal)
    speed = np.sqrt(v_t ** 2 + v_n ** 2 + EPSV ** 2)
    ratio = KB + (KF - KB) * 0.5 * (1 + np.tanh(v_t / EPSV))
    F_glob = -KAPPA2 * (ratio * v_t / speed)[:, None] * tau - KAPPA2 * (v_n / speed)[:, None] * normal
    return np.einsum("nij,nj->ni", C, F_glob)


def continuous_rows(s, t, powers=(3, 2)):
    """The balance laws of docs/theory/rod.md#theory-balance-laws (local components), in the box rows' order and signs."""
    y, y_s, y_t = waves(VECTOR_COEFFS, s, t), waves(VECTOR_COEFFS, s, t, 1), waves(VECTOR_COEFFS, s, t, 0, 1)
    y_st = waves(VECTOR_COEFFS, s, t, 1, 1)
    T, V, Omega = y[:, 0:3], y[:, 3:6], y[:, 6:9]
    T_s, V_s, V_t = y_s[:, 0:3], y_s[:, 3:6], y_t[:, 3:6]
    eps, eps_t = T[:, 0] / EA, y_t[:, 0] / EA
    e = (1 + eps)[:, None]
    beta = quaternion(s, t)
    beta_s = complex_step(lambda x: quaternion(x, t), s)
    C = frames(beta)
    omega = angular_velocity_from_frames(s, t)
    h = 1e-4
    twist_t = (angular_velocity_from_frames(s, t + h)[:, 0] - angular_velocity_from_frames(s, t - h)[:, 0]) / (2 * h)
    stiff = np.array([GJ, EI, EI])
    M = stiff * (Omega + ALPHA * y_t[:, 6:9]) - waves(ACTIVE_COEFFS, s, t)
    M_s = stiff * (y_s[:, 6:9] + ALPHA * y_st[:, 6:9]) - waves(ACTIVE_COEFFS, s, t, 1)
    Q = waves(TORQUE_COEFFS, s, t)
    tau = np.array([1.0, 0.0, 0.0])
    F = friction_global(V, C)
    momentum = T_s + np.cross(Omega, T) + e * F - (V_t + np.cross(omega, V))
    compat = V_s + np.cross(Omega, V) - eps_t[:, None] * tau - e * np.cross(omega, tau)
    kinematics = beta_s - 0.5 * np.einsum("nij,ni->nj", np.array([rot.G_matrix(b) for b in beta]), Omega)
    spin = J * (twist_t[:, None] * tau + omega[:, :1] * np.cross(omega, tau))
    moment = M_s + np.cross(Omega, M) + e ** powers[0] * np.cross(tau, T) + e ** powers[1] * Q - spin
    return np.concatenate([momentum, compat, kinematics, moment], axis=1)


def parameters(ds, c0, powers=(3, 2)):
    par = np.zeros(eq.N_PARAMS)
    par[[eq.P_DS, eq.P_C0, eq.P_MASS, eq.P_COMPLIANCE]] = ds, c0, 1.0, 1 / EA
    par[[eq.P_EI, eq.P_GJ, eq.P_ALPHA]] = EI, GJ, ALPHA
    par[[eq.P_PT, eq.P_PQ, eq.P_ROTARY]] = *powers, J
    return par


def ground(n_cells):
    """The rows' surroundings: the ground of the exact fields' friction (no support: the fields leave the plane)."""
    return flat_ground(n_cells, dim=3, kappa2=KAPPA2, kappa1_forward=KF, kappa1_backward=KB, eps_v=EPSV,
                       support_damping=0.0)


def nodal_state(s, t):
    y = np.zeros((s.size, eq.N_FIELDS))
    fields = waves(VECTOR_COEFFS, s, t)
    y[:, eq.TENSION], y[:, eq.VELOCITY], y[:, eq.CURVATURE] = fields[:, 0:3], fields[:, 3:6], fields[:, 6:9]
    y[:, eq.BETA] = quaternion(s, t)
    return y


def box_rows_on_exact_fields(n_nodes, dt, scheme, t=0.4, reference=True, powers=(3, 2)):
    s = np.linspace(0.0, 1.0, n_nodes)
    s_mid = 0.5 * (s[1:] + s[:-1])
    a0, a1, a2 = SCHEMES[scheme].coefficients(dt, dt)
    past = [nodal_state(s, t - dt), nodal_state(s, t - 2 * dt)]
    history = (a1 * past[0] + a2 * past[1]) / dt
    strain_history = history[:, eq.T_TAN] / EA
    beta_past = np.array([p[:, eq.BETA] for p in past])
    # The past ω_τ as the solver holds them: the discrete ω of their own levels (exact frames).
    omega_coef = np.array([a1, a2]) / dt
    twist = [eq.nodal_angular_velocities(nodal_state(s, t - j * dt), np.array(
        [quaternion(s, t - (j + 1) * dt), quaternion(s, t - (j + 2) * dt)]), omega_coef)[:, 0] for j in (1, 2)]
    twist_history = (a1 * twist[0] + a2 * twist[1]) / dt
    par = parameters(s[1] - s[0], a0 / dt, powers)
    size = n_nodes * eq.N_FIELDS
    ab, rhs = np.zeros((size, 2 * eq.BANDS[0] + eq.BANDS[1] + 1)), np.zeros(size)
    eq.assemble(nodal_state(s, t), (history, strain_history, beta_past, omega_coef, twist_history,
                                    waves(ACTIVE_COEFFS, s, t), waves(TORQUE_COEFFS, s_mid, t), par,
                                    *ground(n_nodes - 1)), ab, rhs, False)
    rows = rhs[eq.TAIL_ROWS:eq.TAIL_ROWS + eq.N_FIELDS * (n_nodes - 1)].reshape(n_nodes - 1, eq.N_FIELDS)
    if not reference:
        return rows
    return np.max(np.abs(rows - continuous_rows(s_mid, t, powers)), axis=0)


@pytest.mark.parametrize("powers", [(3, 2), (1, 0)], ids=["tjavaras", "kirchhoff"])
def test_box_rows_converge_to_balance_laws_second_order_in_space(powers):
    sizes = np.array([11, 21, 41, 81])
    errors = np.array([box_rows_on_exact_fields(n, 1e-4, "bdf2", powers=powers) for n in sizes])
    orders = [np.polyfit(np.log(1.0 / (sizes - 1)), np.log(errors[:, row]), 1)[0] for row in range(eq.N_FIELDS)]
    np.testing.assert_allclose(orders, 2.0, atol=0.15, err_msg=str(errors))


@pytest.mark.parametrize("scheme,expected", [("backward_euler", 1.0), ("bdf2", 2.0)])
def test_box_rows_converge_in_time_at_scheme_order(scheme, expected):
    steps = np.array([0.02, 0.01, 0.005, 0.0025])
    limit = box_rows_on_exact_fields(41, 1e-4, "bdf2", reference=False)
    errors = np.array([np.max(np.abs(box_rows_on_exact_fields(41, dt, scheme, reference=False) - limit), axis=0)
                       for dt in steps])
    # Rows with a time derivative: momentum, compatibility, moment (β rows have none).
    for row in (0, 1, 2, 3, 4, 5, 10, 11, 12):
        order = np.polyfit(np.log(steps), np.log(errors[:, row]), 1)[0]
        assert order == pytest.approx(expected, abs=0.15), (row, errors[:, row])
    assert np.max(errors[:, 6:10]) < 1e-12


@pytest.mark.parametrize("alpha_axial,with_ground,powers,rotary", [(0.0, True, (3, 2), J), (0.2, True, (1, 0), J),
                                                                    (0.0, False, (3, 2), 0.0)])
def test_complex_step_jacobian_matches_finite_differences(alpha_axial, with_ground, powers, rotary):
    rng = np.random.default_rng(5)
    n = 6
    y = rng.normal(size=(n, eq.N_FIELDS))
    y[:, eq.BETA] += [1.5, 0.0, 0.0, 0.0]   # keep the frames away from w = 0 of the logarithm
    args = (rng.normal(size=(n, eq.N_FIELDS)), rng.normal(size=n) * 0.01,
            y[None, :, eq.BETA] + 0.1 * rng.normal(size=(2, n, 4)), np.array([-60.0, 15.0]), rng.normal(size=n),
            rng.normal(size=(n, 3)), rng.normal(size=(n - 1, 3)))
    par = parameters(1.0 / (n - 1), 37.0)
    par[eq.P_ALPHA_AXIAL], par[eq.P_ROTARY] = alpha_axial, rotary
    par[eq.P_PT], par[eq.P_PQ] = powers
    jac, fd = box_jacobians(eq.assemble, y, args, par, eq.BANDS, ground(n - 1) if with_ground else (None,) * 4)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


# -- the solver ---------------------------------------------------------------------------------

def run(dim, overrides=(), **sections):
    scene = make_scene([*overrides, f"dim={dim}"], **sections)
    result = simulate(scene, "box")
    assert result.completed, result.message
    return scene, result.trajectory


def test_registry_returns_the_spatial_solver_and_a_failed_step_changes_nothing():
    scene = load_scene(SCENES / "nominal.toml", ["dim=3", "numerics.newton_max_iter=1"])
    solver = make_solver("box", scene)
    assert isinstance(solver, SpatialBoxSolver) and solver.name == "box"
    before = solver.sample()
    report = solver.try_step(0.02)   # one Newton iteration cannot reach 1e-9 from rest
    assert not report.converged and report.iterations == 1
    after = solver.sample()
    assert solver.time == 0.0 and after.t == 0.0
    for name, value in before.fields.items():
        np.testing.assert_array_equal(after[name], value, err_msg=name)


@pytest.mark.parametrize("source,expect", [
    ({"initial": {"spin": 1.0, "spin_axis": [0, 1, 0]}}, "needs dim = 3"),
    ({"initial": {"mode": 1, "mode_velocity": 0.1, "mode_direction": [0, 0, 1]}}, "needs dim = 3"),
    ({"dim": 3, "initial": {"mode": 1, "mode_velocity": 0.1, "mode_direction": [2, 0, 0]}},
     "parallel to the body axis"),
    ({"dim": 3, "initial": {"twist_velocity": 1.0}}, "twist_velocity needs twist_mode"),
    ({"dim": 3, "initial": {"spin_axis": [0, 0]}}, "spin_axis must have 3 finite components"),
    ({"dim": 3, "body": {"rotary_inertia": 0.0}}, "body.rotary_inertia = 0.0"),
])
def test_3d_initial_fields_are_validated(source, expect):
    with pytest.raises(SceneError) as info:
        load_scene({"units": "dimensionless", **source})
    assert expect in " | ".join(info.value.problems)


def test_planar_defaults_of_the_new_initial_fields():
    scene = make_scene(initial={"spin": 1.0, "spin_axis": [0, 0, -2], "mode": 1, "mode_velocity": 0.1,
                                "mode_direction": [1, 1, 0]})
    assert scene.initial.is_planar and scene.body.polar_inertia == pytest.approx(0.5 * 0.02 ** 2)
    s = np.linspace(0, 1, 5)
    reference = make_scene(initial={"spin": -1.0, "mode": 1, "mode_velocity": 0.1})
    np.testing.assert_allclose(initial_velocity(scene, s), initial_velocity(reference, s), atol=1e-15)


PLANAR_SCENES = {
    "free-free mode 2": dict(body={"EI": 1.0, "inextensible": True, "alpha": 1e-3},
                             initial={"mode": 2, "mode_velocity": 0.05}, numerics={"N": 31, "dt": 0.005},
                             run={"periods": 0.5}),
    "sliding, directional friction, heading 150°": dict(
        body={"EI": 2.0, "moment_balance": "kirchhoff", "alpha_axial": 0.05, "EA": 300.0},
        ground={"kappa1_forward": 0.2, "kappa1_backward": 0.8, "kappa2": 2.0, "eps_v": 0.01},
        initial={"heading": 150.0, "velocity": [0.4, -0.3], "spin": 1.5}, numerics={"N": 21, "dt": 0.01},
        run={"periods": 1.0}),
    "active moment, envelope": dict(
        body={"EI": 5.0, "alpha": 0.5}, ground={"kappa1": 0.3, "kappa2": 5.0, "eps_v": 0.01},
        actuation={"mode": "active_moment", "amplitude": 3.0, "envelope": [[0.0, 0.2], [1.0, 1.0]],
                   "ramp_periods": 0.5}, numerics={"N": 21, "dt": 0.02}, run={"periods": 1.5}),
    "preferred curvature": dict(
        body={"EI": 5.0, "alpha": 0.2}, ground={"kappa1": 0.5, "kappa2": 5.0, "eps_v": 0.01},
        actuation={"mode": "curvature", "amplitude": 6.0, "n_w": 1.5}, numerics={"N": 21, "dt": 0.02},
        run={"periods": 1.5}),
}


@pytest.mark.parametrize("name", list(PLANAR_SCENES))
def test_planar_scenes_with_dim3_reproduce_the_planar_solver(name):
    _, planar = run(2, **PLANAR_SCENES[name])
    _, spatial = run(3, **PLANAR_SCENES[name])
    for field, value in planar.fields.items():
        scale = max(np.abs(value).max(), 1e-12)
        assert np.abs(spatial[field] - value).max() <= 1e-9 * scale, field   # measured at most 4.2e-12


def test_nominal_crawler_with_dim3_reproduces_the_planar_gait():
    gaits, trajectories = {}, {}
    for dim in (2, 3):
        scene = load_scene(SCENES / "nominal.toml", [f"dim={dim}", "periods=4"])
        result = simulate(scene, "box")
        assert result.completed, result.message
        gaits[dim] = measure_gait(result.trajectory, scene.period, 2)
        trajectories[dim] = result.trajectory
    assert gaits[3].stride == pytest.approx(gaits[2].stride, rel=1e-9, abs=1e-12)
    assert gaits[3].shape_ratio == pytest.approx(gaits[2].shape_ratio, rel=1e-9)
    assert gaits[3].efficiency == pytest.approx(gaits[2].efficiency, rel=1e-9)
    assert np.abs(trajectories[3]["r"] - trajectories[2]["r"]).max() < 1e-9
    assert np.abs(trajectories[3]["r"][..., 2]).max() == 0.0   # out-of-plane parts stay exactly zero


def test_out_of_plane_torque_without_ground_is_the_planar_run_rolled_about_the_body_axis():
    """Q = w (0, a, 1) is a planar torque √(1+a²) w about k rotated by -atan(a) about x (isotropic rod)."""
    a = 0.75
    common = dict(body={"EI": 13.0, "alpha": 0.1}, numerics={"N": 31, "dt": 0.02}, run={"periods": 2})
    _, planar = run(2, actuation={"amplitude": 50.0, "ramp_periods": 0.5}, **common)
    _, spatial = run(3, actuation={"amplitude": 40.0, "out_of_plane": a, "ramp_periods": 0.5}, **common)
    roll = -np.arctan(a)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(roll), -np.sin(roll)], [0.0, np.sin(roll), np.cos(roll)]])
    for field in ("r", "V", "T", "M", "Omega", "omega", "Q"):
        rolled = np.einsum("ij,tnj->tni", Rx, planar[field])
        # measured up to 4e-10 (ω): the Newton iterates differ, each converged to the 1e-9 update tolerance
        assert np.abs(spatial[field] - rolled).max() <= 1e-8 * np.abs(rolled).max(), field
    assert np.abs(spatial["r"][..., 2]).max() > 0.02   # it did leave the plane


def fitted_oscillation(t, signal, omega):
    """(angular frequency, decay rate) of a * exp(-rate t) cos(w t + phase) fitted to ``signal``."""
    damped = lambda t, a, rate, w, phase: a * np.exp(-rate * t) * np.cos(w * t + phase)  # noqa: E731
    (_, rate, w, _), _ = curve_fit(damped, t, signal, p0=[signal[0], 0.0, omega, 0.0])
    return w, rate


@pytest.mark.parametrize("mode", [1, 2])
def test_out_of_plane_free_free_frequencies_and_decay(mode):
    """Bending about n (velocity along z): (β_k L)² sqrt(EI/m L⁴), decay α ω²/2, and the planar numbers."""
    omega = free_free_frequency(mode, EI=1.0)
    period = 2 * np.pi / omega
    fitted = {}
    for alpha in (0.0, 1e-3):
        sections = dict(body={"EI": 1.0, "inextensible": True, "alpha": alpha},
                        numerics={"N": 51, "dt": period / 100}, run={"periods": 3 * period})
        _, spatial = run(3, initial={"mode": mode, "mode_velocity": 1e-4, "mode_direction": [0.0, 0.0, 1.0]},
                         **sections)
        _, planar = run(2, initial={"mode": mode, "mode_velocity": 1e-4}, **sections)
        np.testing.assert_allclose(spatial["V"][..., 2], planar["V"][..., 1], rtol=0, atol=1e-12)
        assert np.abs(spatial["V"][..., 1]).max() == 0.0
        modal = trapezoid(spatial["V"][..., 2] * free_free_shape(mode, spatial.s), spatial.s, axis=1)
        fitted[alpha] = fitted_oscillation(spatial.t, modal, omega)
    assert fitted[0.0][0] == pytest.approx(omega, rel=4e-3)      # measured 1.3e-4 (mode 1), 2.8e-3 (mode 2)
    assert fitted[1e-3][1] - fitted[0.0][1] == pytest.approx(1e-3 * omega ** 2 / 2, rel=1e-2)


def test_torsion_mode_frequency_and_decay():
    """ω_τ ∝ cos(π s): J ∂²ω_τ/∂t² = GJ ∂²ω_τ/∂s², frequency π sqrt(GJ/J), Kelvin–Voigt decay α ω²/2."""
    GJ_, J_ = 1.0, 0.01
    omega = np.pi * np.sqrt(GJ_ / J_)
    period = 2 * np.pi / omega
    fitted = {}
    for alpha in (0.0, 1e-3):
        _, traj = run(3, body={"EI": 1.0, "GJ": GJ_, "rotary_inertia": J_, "inextensible": True, "alpha": alpha},
                      initial={"twist_mode": 1, "twist_velocity": 1e-3}, numerics={"N": 51, "dt": period / 100},
                      run={"periods": 3 * period})
        twist = np.einsum("tni,tni->tn", traj["omega"], traj["tangent"])
        modal = trapezoid(twist * np.cos(np.pi * traj.s), traj.s, axis=1)
        fitted[alpha] = fitted_oscillation(traj.t, modal, omega)
        assert np.abs(traj["r"] - traj["r"][0]).max() < 1e-12   # pure twist: the centreline does not move
    assert fitted[0.0][0] == pytest.approx(omega, rel=2e-3)      # measured -9.8e-4
    assert fitted[1e-3][1] - fitted[0.0][1] == pytest.approx(1e-3 * omega ** 2 / 2, rel=1e-2)


def test_spin_about_an_in_plane_axis_tension_profile():
    """A straight rod spinning about y: T(x) = m ω² (L²/4 - x²)/2, the body turning in the x–z plane."""
    omega = 3.0
    _, traj = run(3, body={"EI": 1.0, "inextensible": True}, initial={"spin": omega, "spin_axis": [0.0, 1.0, 0.0]},
                  numerics={"N": 21, "dt": 1e-3}, run={"periods": 0.05})
    x = traj.s - 0.5
    tension = np.einsum("ij,ij->i", traj["T"][-1], traj["tangent"][-1])
    np.testing.assert_allclose(tension, omega ** 2 * (0.25 - x ** 2) / 2, atol=1e-9)
    turned = omega * traj.t[-1]
    np.testing.assert_allclose(traj["tangent"][-1], np.tile([np.cos(turned), 0.0, -np.sin(turned)], (21, 1)),
                               atol=1e-9)


@pytest.mark.parametrize("velocity,expected", [([1.0, 0.0, 0.5], 1.0), ([0.0, 1.0, 0.5], 0.5)])
def test_sliding_with_a_vertical_velocity_stops_horizontally_only(velocity, expected):
    """Friction acts on V·τ and V·(k×τ) only (docs/theory/environment.md#theory-friction): the planar stopping distance v0²/(2 μ g), v_z kept
    (with the plane's vertical support switched off)."""
    _, traj = run(3, body={"EI": 1.0}, ground={"kappa1": 0.5, "kappa2": 1.0, "eps_v": 1e-2, "support_damping": 0.0},
                  initial={"velocity": velocity}, numerics={"N": 11, "dt": 2e-3}, run={"periods": 2.5})
    centre = trapezoid(traj["r"], traj.s, axis=1)
    distance = np.hypot(*(centre[-1] - centre[0])[:2])
    assert distance == pytest.approx(expected, rel=1e-3)          # measured 5.8e-4 (the ε_v error)
    assert np.abs(traj["V"][-1, :, :2]).max() < 1e-3 * 1e-2        # stopped, up to the regularisation
    np.testing.assert_allclose(traj["V"][..., 2], 0.5, atol=1e-12)


FREE_ROTARY_INERTIA = 0.01


def invariants(traj):
    """Linear momentum, angular momentum about the origin and energy (translation, spin about τ, bending, twist)."""
    s, V, r, tau = traj.s, traj["V"], traj["r"], traj["tangent"]
    J_ = FREE_ROTARY_INERTIA
    twist_rate = np.einsum("tni,tni->tn", traj["omega"], tau)
    Omega = traj["Omega"]
    twist = np.einsum("tni,tni->tn", Omega, tau)
    bending = np.einsum("tni,tni->tn", Omega, Omega) - twist ** 2
    momentum = trapezoid(V, s, axis=1)
    angular = trapezoid(np.cross(r, V) + J_ * twist_rate[..., None] * tau, s, axis=1)
    energy = trapezoid(0.5 * np.einsum("tni,tni->tn", V, V) + 0.5 * J_ * twist_rate ** 2
                       + 0.5 * bending + 0.5 * twist ** 2, s, axis=1)   # EI = GJ = 1
    return momentum, angular, energy


def test_free_rod_in_3d_conserves_momenta_and_energy_at_second_order():
    """Spin about a tilted axis (part of it about τ) + translation + a bending mode out of the plane, α = 0."""
    drifts = []
    for n_nodes, dt in ((21, 0.01), (41, 0.005), (81, 0.0025)):
        _, traj = run(3, body={"EI": 1.0, "inextensible": True, "rotary_inertia": FREE_ROTARY_INERTIA},
                      initial={"velocity": [0.3, -0.2, 0.5], "spin": 2.0, "spin_axis": [0.3, 1.0, 0.5], "mode": 1,
                               "mode_velocity": 0.3, "mode_direction": [0.0, 0.6, 0.8]},
                      numerics={"N": n_nodes, "dt": dt}, run={"periods": 0.5})
        momentum, angular, energy = invariants(traj)
        drifts.append([np.abs(q - q[0]).max() for q in (momentum, angular, energy)])
    assert np.abs(traj["r"][..., 2]).max() > 0.3 and np.abs(traj["Omega"]).max() > 0.1   # genuinely 3D, bent
    drifts = np.array(drifts)
    orders = np.log2(drifts[:-1] / drifts[1:])
    # measured: P 1.95, 1.99; L 1.90, 1.97; E 2.17, 2.15 (Δs and Δt halved together)
    np.testing.assert_allclose(orders, 2.0, atol=0.25, err_msg=str(drifts))
    assert drifts[-1, 2] < 3e-4 * energy[0]


def test_the_plane_carries_the_body():
    """With the default support (-c V_z per length) a vertical velocity dies out as exp(-c t / m)."""
    c = 1000.0
    _, traj = run(3, body={"EI": 1.0}, ground={"kappa1": 0.5, "kappa2": 1.0, "eps_v": 1e-2},
                  initial={"velocity": [0.0, 0.0, 0.5]}, numerics={"N": 11, "dt": 1e-4}, run={"periods": 0.003})
    v_z = traj["V"][:, :, 2].mean(axis=1)
    rate = -np.polyfit(traj.t[5:20], np.log(v_z[5:20]), 1)[0]
    assert rate == pytest.approx(c, rel=0.05)
    assert abs(traj["r"][-1, :, 2].mean() - 0.5 / c) < 0.05 * 0.5 / c   # the body sinks back by v0 m/c at most
    # the sampled ground force carries the support, e (f - c V_z k), as the rows do (energy budgets use it)
    stretch = 1.0 + traj["eps"]
    np.testing.assert_allclose(traj["F"][..., 2], -c * stretch * traj["V"][..., 2], rtol=1e-12, atol=1e-14)
