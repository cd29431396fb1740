"""User force laws (fem_rod.physics.user_laws): one Python function, implicit in both solvers.

* The resistive-force drag of the built-in medium (docs/theory/environment.md, eq. env-rft), written as a
  user law, gives the built-in answer to 1e-10 (stride and final positions) on both solvers.
* A stiff drag, which an explicit hook (ExplicitLoads, lagged one step) cannot carry at the scene's dt,
  stays stable as a law, and its stride is the refined one.
* A law that returns the wrong shape, NaN, or raises, is refused before any solve, by name.
* The box rows' Jacobian of a nonlinear law (complex step) matches central differences.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.observables import energy_budget, measure_gait
from fem_rod.physics.user_laws import ForceLaw, ForceLawError, nodal_force
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.hooks import ExplicitLoads, Hooks
from tests.conftest import SCENES, SOLVERS, assert_names, make_scene, needs_dolfinx

C_T, C_N = 0.5, 2.0


def nominal(periods=3, dim=2, **sections):
    """The paper's nominal crawler for ``periods`` periods, with the given sections added."""
    import tomllib

    with open(SCENES / "nominal.toml", "rb") as file:
        base = tomllib.load(file)
    base["run"].update(periods=periods, measure_periods=2)
    base["dim"] = dim
    return make_scene(**{**base, **sections})


def rft_drag(r, v, s, t, m, tau):
    """The built-in medium's drag -C_t (V·τ) τ - C_n (V - (V·τ) τ), as a user law."""
    along = m.dot(v, tau)
    return -C_T * along * tau - C_N * (v - along * tau)


def stride_of(result):
    return measure_gait(result.trajectory, result.scene.period, result.scene.run.measure_periods).stride


# -- the built-in drag, written as a law ----------------------------------------------------------------

@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("dim", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_the_medium_written_as_a_law_gives_the_built_in_answer(solver, dim):
    builtin = simulate(nominal(dim=dim, environment={"medium": {"C_t": C_T, "C_n": C_N}}), solver)
    # an empty [environment] table: the same ground, integrated as the medium's scene integrates it (FEM)
    as_law = simulate(nominal(dim=dim, environment={}), solver, laws=[ForceLaw(rft_drag)])
    assert builtin.completed and as_law.completed, (builtin.message, as_law.message)
    assert as_law.extras["laws"] == ["rft_drag"]
    r_builtin, r_law = builtin.trajectory["r"][-1], as_law.trajectory["r"][-1]
    assert np.max(np.abs(r_law - r_builtin)) < 1e-10
    assert stride_of(as_law) == pytest.approx(stride_of(builtin), abs=1e-10)
    # the sampled force of the surroundings holds the law (the energy budget sees it)
    np.testing.assert_allclose(as_law.trajectory["F"], builtin.trajectory["F"], rtol=0, atol=1e-10)
    without = simulate(nominal(periods=3, dim=dim, environment={}), solver)
    assert abs(stride_of(without) - stride_of(builtin)) > 0.05   # the drag matters: the test can fail


def test_the_energy_budget_closes_with_a_law():
    scene = nominal(periods=3, environment={})
    with_law = energy_budget(simulate(scene, "box", laws=[rft_drag]).trajectory, scene)
    builtin_scene = nominal(periods=3, environment={"medium": {"C_t": C_T, "C_n": C_N}})
    builtin = energy_budget(simulate(builtin_scene, "box").trajectory, builtin_scene)
    assert with_law.relative_residual() == pytest.approx(builtin.relative_residual(), abs=1e-9)
    assert with_law.relative_residual() < 1e-2


# -- a stiff drag: explicit blows up, implicit holds ----------------------------------------------------

STIFF_T, STIFF_N = 500.0, 1000.0   # C dt = 10 and 20 at the nominal dt = 0.02: BDF2 with a lagged drag needs C dt < 4


def stiff_drag(r, v, s, t, m, tau):
    along = m.dot(v, tau)
    return -STIFF_T * along * tau - STIFF_N * (v - along * tau)


def lagged_stiff_drag(s, t, sample):
    """The same drag, explicit: from the last accepted sample, interpolated to the points ``s``."""
    at = lambda field: np.column_stack([np.interp(s, sample.s, sample[field][:, i]) for i in range(3)])  # noqa: E731
    v, tau = at("V"), at("tangent")
    along = np.sum(v * tau, axis=1)[:, None]
    return -STIFF_T * along * tau - STIFF_N * (v - along * tau)


def test_a_stiff_drag_is_unstable_explicit_and_stable_as_a_law():
    scene = nominal(periods=3)
    explicit = simulate(scene, make_solver("box", scene, hooks=Hooks(loads=ExplicitLoads(force=lagged_stiff_drag))))
    explicit_speed = np.max(np.abs(explicit.trajectory["V"]))
    assert not explicit.completed or not np.isfinite(explicit_speed) or explicit_speed > 1e3
    implicit = simulate(scene, "box", laws=[stiff_drag])
    refined = simulate(nominal(periods=3, numerics={"dt": 0.005}), "box", laws=[stiff_drag])
    assert implicit.completed and refined.completed
    assert np.max(np.abs(implicit.trajectory["V"])) < 10.0
    stride, fine = stride_of(implicit), stride_of(refined)
    assert np.isfinite(stride) and abs(stride) > 1e-3
    assert stride == pytest.approx(fine, rel=0.02)
    # the same drag built in: the law is as implicit as the medium
    builtin = simulate(nominal(periods=3, environment={"medium": {"C_t": STIFF_T, "C_n": STIFF_N}}), "box")
    assert stride_of(builtin) == pytest.approx(stride, rel=1e-3)


# -- refused before any solve, by name ------------------------------------------------------------------

def planar_force(r, v, s, t, m):
    return m.vector(-v[0], -v[1], 0.0)[:2]


def nan_force(r, v, s, t, m):
    return m.vector(m.sqrt(-1.0 - s), 0.0, 0.0)


def broken_force(r, v, s, t, m):
    return v * undefined_coefficient   # noqa: F821


def no_time(r, v, s, m):
    return -v


@pytest.mark.parametrize("law,what", [(planar_force, ["shape", "(2,)", "(3,)"]), (nan_force, ["NaN"]),
                                      (broken_force, ["NameError", "undefined_coefficient"]),
                                      (no_time, ["(r, v, s, m)", "(r, v, s, t, m)"])])
def test_a_bad_law_is_refused_with_its_name(law, what):
    with np.errstate(invalid="ignore"):
        with pytest.raises(ForceLawError) as refusal:
            ForceLaw(law)
        assert_names(str(refusal.value), law.__name__)
        for part in what:
            assert part in str(refusal.value)
        with pytest.raises(ForceLawError, match=law.__name__):   # simulate refuses it before building a solver
            simulate(nominal(periods=1), "box", laws=[law])


def test_a_law_numba_cannot_compile_is_refused_by_name():
    table = {"c": 2.0}

    def dict_drag(r, v, s, t, m):
        return -table["c"] * v
    with pytest.raises(ForceLawError, match="'dict_drag' cannot be compiled by numba"):
        make_solver("box", nominal(periods=1), laws=[dict_drag])


@needs_dolfinx
@pytest.mark.fem
def test_a_law_that_does_not_trace_into_ufl_is_refused_by_name():
    def branchy(r, v, s, t, m):
        return -v if v[0] > 0 else -2.0 * v
    with pytest.raises(ValueError, match="'branchy' cannot be traced into UFL"):
        make_solver("fem", nominal(periods=1), laws=[branchy])


def test_the_sampled_law_force_is_the_law_at_each_node():
    rng = np.random.default_rng(1)
    r, v, tau = rng.normal(size=(3, 7, 3))
    s = np.linspace(0, 1, 7)
    law = ForceLaw(lambda r, v, s, t, m, tau: m.vector(m.exp(-s) * v[0], m.tanh(r[1]) * tau[1], t * m.norm(v)),
                   name="mixed")
    expected = [[np.exp(-s[k]) * v[k, 0], np.tanh(r[k, 1]) * tau[k, 1], 0.3 * np.linalg.norm(v[k])] for k in range(7)]
    np.testing.assert_allclose(nodal_force([law], r, v, s, 0.3, tau), expected, rtol=1e-14)


# -- the box rows' Jacobian of a law ----------------------------------------------------------------------

def wavy_law(r, v, s, t, m, tau):
    """A nonlinear law of every input: position, velocity, tangent, s and t."""
    swirl = m.cross(tau, v)
    return (-2.0 * m.exp(-m.dot(r, r)) * v + 0.7 * m.tanh(v[0] - r[1]) * tau
            + (0.3 + s * t) * m.sqrt(1.0 + m.dot(v, v)) * swirl)


def law_rows_jacobian(eq, add_user_laws, y, par, cells, law, extra=()):
    """(complex-step, central-difference) Jacobians of the rows the law adds (dense)."""
    size, offset = y.size, eq.BANDS[0] + eq.BANDS[1]
    ab, rhs = np.zeros((size, 2 * eq.BANDS[0] + eq.BANDS[1] + 1)), np.zeros(size)
    add_user_laws(y, *extra, par, law, cells, ab, rhs, True)
    analytic = np.zeros((size, size))
    for col in range(size):
        for row in range(max(0, col - eq.BANDS[1]), min(size, col + eq.BANDS[0] + 1)):
            analytic[row, col] = ab[col, offset + row - col]
    differences, h = np.zeros_like(analytic), 1e-6
    for col in range(size):
        plus, minus = np.zeros(size), np.zeros(size)
        yp, ym = y.copy().ravel(), y.copy().ravel()
        yp[col] += h
        ym[col] -= h
        add_user_laws(yp.reshape(y.shape), *extra, par, law, cells, ab, plus, False)
        add_user_laws(ym.reshape(y.shape), *extra, par, law, cells, ab, minus, False)
        differences[:, col] = (plus - minus) / (2 * h)
    return analytic, differences


@pytest.mark.parametrize("dim", [2, 3])
def test_the_box_rows_jacobian_of_a_law_matches_finite_differences(dim):
    from fem_rod.solvers.box import planar_equations, spatial_equations
    from fem_rod.solvers.box.user_laws import N_USER_CELL, compile_laws

    eq = planar_equations if dim == 2 else spatial_equations
    rng = np.random.default_rng(11)
    n = 7
    y = rng.normal(size=(n, eq.N_FIELDS))
    if dim == 3:
        y[:, eq.BETA] += [1.5, 0.0, 0.0, 0.0]
    par = np.zeros(eq.N_PARAMS)
    par[eq.P_C0] = 37.0
    cells = np.zeros((n - 1, N_USER_CELL))
    cells[:, :3] = rng.normal(size=(n - 1, 3)) * 20.0   # h̄_r: positions of order one
    cells[:, 3], cells[:, 4] = np.linspace(0.05, 0.95, n - 1), 0.4
    law = compile_laws((ForceLaw(wavy_law),))
    extra = () if dim == 2 else (np.zeros((n, 3, 4)),)
    jac, fd = law_rows_jacobian(eq, eq.add_user_laws, y, par, cells, law, extra)
    assert np.abs(fd).max() > 0.1   # the law reaches the rows
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())
    momentum_rows = [eq.TAIL_ROWS + eq.N_FIELDS * k + i for k in range(n - 1) for i in range(dim)]
    other = np.setdiff1d(np.arange(y.size), momentum_rows)
    assert np.all(jac[other] == 0.0)   # only the momentum rows
