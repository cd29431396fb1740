"""Both planar solvers on the reference cases of docs/theory/rod.md#theory-reference-solutions, with numbers.

Every case runs with the box method and with the FEniCSx solver (skipped where
DOLFINx is missing). Orders are fitted from successive differences
``q(h) - q(h/2)``, which removes the error of the other (fixed) parameter.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import trapezoid
import pytest
from scipy.optimize import curve_fit

from fem_rod.observables import energy_budget, measure_gait
from fem_rod.physics.modes import free_free_frequency, free_free_shape
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from tests.conftest import SCENES, SOLVERS, make_scene


def run(solver, overrides=(), **sections):
    scene = make_scene(overrides, **sections)
    result = simulate(scene, solver)
    assert result.completed, result.message
    return scene, result.trajectory


def difference_orders(values, ratio=2.0):
    """Observed orders from successive differences of a refinement sequence."""
    values = np.asarray(values, dtype=float)
    diffs = np.linalg.norm(np.diff(values, axis=0).reshape(len(values) - 1, -1), axis=1)
    return np.log(diffs[:-1] / diffs[1:]) / np.log(ratio)


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("mode", [1, 2, 3])
def test_free_free_frequencies_and_kelvin_voigt_decay(solver, mode):
    omega = free_free_frequency(mode, EI=1.0)          # (β_k L)² sqrt(EI/(m L⁴))
    period = 2 * np.pi / omega
    fitted = {}
    for alpha in (0.0, 1e-3):
        scene, traj = run(solver, body={"EI": 1.0, "inextensible": True, "alpha": alpha},
                          initial={"mode": mode, "mode_velocity": 1e-4},
                          numerics={"N": 101, "dt": period / 200}, run={"periods": 5 * period})
        modal = trapezoid(traj["V"][:, :, 1] * free_free_shape(mode, traj.s), traj.s, axis=1)
        damped = lambda t, a, rate, w, phase: a * np.exp(-rate * t) * np.cos(w * t + phase)  # noqa: E731
        (_, rate, w, _), _ = curve_fit(damped, traj.t, modal, p0=[modal[0], 0.0, omega, 0.0])
        fitted[alpha] = (w, rate)
    w0, rate0 = fitted[0.0]
    assert w0 == pytest.approx(omega, rel=2e-3)
    # Kelvin–Voigt: decay rate α ω²/2 (the scheme's own small damping subtracted).
    assert fitted[1e-3][1] - rate0 == pytest.approx(1e-3 * omega ** 2 / 2, rel=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("velocity,expected", [([1.0, 0.0], 1.0), ([0.0, 1.0], 0.5)])
def test_rigid_sliding_stopping_distance(solver, velocity, expected):
    # κ2 = μ_n g = 1, κ1 = 0.5 so μ_τ g = 0.5; v0 = 1: distance v0²/(2 μ g).
    errors = []
    for eps_v in (1e-1, 1e-2, 1e-3):
        scene, traj = run(solver, body={"EI": 1.0}, ground={"kappa1": 0.5, "kappa2": 1.0, "eps_v": eps_v},
                          initial={"velocity": velocity}, numerics={"N": 11, "dt": 1e-3}, run={"periods": 3.0})
        rc = trapezoid(traj["r"], traj.s, axis=1)
        distance = np.linalg.norm(rc[-1] - rc[0])
        assert np.abs(traj["V"][-1]).max() < 0.1 * eps_v  # stopped, up to the regularisation
        errors.append(abs(distance / expected - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("velocity,ratio", [([2.0, 0.0], 0.5), ([-2.0, 0.0], 0.2)])
def test_fast_sliding_at_a_tiny_regularisation(solver, velocity, ratio):
    """ε_v = 1e-6 and distinct forward/backward ratios (0.5, 0.2): at |V|/ε_v = 2e6 the switch of
    the friction law sits far out in its flat tail. The FEM used to stop with DIVERGED_FNORM_NAN
    (UFL's derivative of tanh overflows past 355); both solvers now stop the rod after
    v0²/(2 μ g) with the coefficient of its direction of sliding (4 L forward, 10 L backward)."""
    scene, traj = run(solver, body={"EI": 1.0}, ground={"kappa1_forward": 0.5, "kappa1_backward": 0.2,
                                                        "kappa2": 1.0, "eps_v": 1e-6},
                      initial={"velocity": velocity}, numerics={"N": 11, "dt": 5e-3}, run={"periods": 10.5})
    rc = trapezoid(traj["r"], traj.s, axis=1)
    expected = np.dot(velocity, velocity) / (2 * ratio)
    assert np.linalg.norm(rc[-1] - rc[0]) == pytest.approx(expected, rel=2e-3)
    assert np.abs(traj["V"][-1]).max() < 1e-5
    assert np.all(np.isfinite(traj["F"]))


@pytest.mark.parametrize("solver", SOLVERS)
def test_spinning_rod_tension_profile(solver):
    """T(x) = m ω² (L²/4 - x²)/2: exact for the box nodes; second order for the FEM's DG0 force."""
    omega = 3.0
    errors = []
    for n_nodes in (21, 41):
        scene, traj = run(solver, body={"EI": 1.0, "inextensible": True}, initial={"spin": omega},
                          numerics={"N": n_nodes, "dt": 1e-3}, run={"periods": 0.05})
        x = traj.s - 0.5
        tension = np.einsum("ij,ij->i", traj["T"][-1], traj["tangent"][-1])
        exact = omega ** 2 * (0.25 - x ** 2) / 2
        # A DG0 force is sampled at a vertex as the mean of its two cells (one-sided at the ends).
        errors.append(np.max(np.abs(tension - exact)[1:-1]))
        h = traj.s[1] - traj.s[0]
        assert errors[-1] <= (1e-9 if solver == "box" else omega ** 2 * h ** 2 / 4)
    if solver == "fem":
        assert np.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.1)


ENERGY_SCENE = dict(body={"EI": 13.0, "alpha": 0.1, "moment_balance": "kirchhoff", "EA": 1e4},
                    ground={"kappa1": 0.3, "kappa2": 7.8, "eps_v": 0.05},
                    actuation={"amplitude": 66.0, "ramp_periods": 0.5}, run={"periods": 0.5})


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("scheme,order", [("backward_euler", 1.0), pytest.param("bdf2", 2.0, marks=pytest.mark.compat)])
def test_energy_balance_closes_at_scheme_order(solver, scheme, order):
    residuals = []
    for dt in (0.01, 0.005, 0.0025, 0.00125):
        scene, traj = run(solver, numerics={"N": 101, "dt": dt, "scheme": scheme}, **ENERGY_SCENE)
        budget = energy_budget(traj, scene)
        residuals.append(budget.residual[-1])
        assert budget.relative_residual() < 0.05
    np.testing.assert_allclose(difference_orders(residuals), order, atol=0.2)


SMOOTH_CRAWLER = dict(body={"EI": 13.0, "alpha": 0.1}, ground={"kappa1": 0.3, "kappa2": 7.8, "eps_v": 0.1},
                      actuation={"amplitude": 66.0, "ramp_periods": 0.25}, run={"periods": 0.5})


@pytest.mark.parametrize("solver", SOLVERS)
def test_second_order_in_space(solver):
    heads = [run(solver, numerics={"N": n, "dt": 1e-3}, **SMOOTH_CRAWLER)[1]["r"][-1, -1] for n in (11, 21, 41, 81)]
    np.testing.assert_allclose(difference_orders(heads), 2.0, atol=0.15)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("scheme,order", [("backward_euler", 1.0), ("bdf2", 2.0)])
def test_time_order_of_schemes(solver, scheme, order):
    heads = [run(solver, numerics={"N": 21, "dt": dt, "scheme": scheme}, **SMOOTH_CRAWLER)[1]["r"][-1, -1]
             for dt in (0.02, 0.01, 0.005, 0.0025)]
    np.testing.assert_allclose(difference_orders(heads), order, atol=0.2)


@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_nominal_defaults_are_converged_to_one_percent(solver):
    """The nominal scene's N and dt give the stride to 1 % (refining each halves the step)."""
    strides = {}
    for label, overrides in {"default": [], "2N": ["N=99"], "dt/2": ["dt=0.01"]}.items():
        scene = load_scene(SCENES / "nominal.toml", overrides)
        result = simulate(scene, solver)
        assert result.completed
        strides[label] = measure_gait(result.trajectory, scene.period, scene.run.measure_periods).stride
    reference = strides["default"]
    assert abs(strides["2N"] / reference - 1) < 0.01
    assert abs(strides["dt/2"] / reference - 1) < 0.01
