"""What "converged" means (fem_rod.solvers.newton, fem_rod.solvers.fem.snes): the scaled residual
and the full Newton step must both be small. The size of an update alone is not a test.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import newton
from tests.conftest import SCENES, SOLVERS, make_scene

# A stiff friction law (ε_v = 1e-4, slopes κ2/ε_v ≈ 8e4): Newton steps overshoot and get damped.
STIFF = ["eps_v=1e-4", "periods=3", "N=21"]


def stride(solver, overrides):
    result = simulate(load_scene(SCENES / "nominal.toml", STIFF + overrides), solver)
    assert result.completed, result.message
    return measure_gait(result.trajectory, 1.0, 2).stride, result.stats


def test_a_tiny_update_with_a_large_residual_is_not_converged():
    """The kernel's test on its own: an update of 1e-12 (what a line search at its smallest step
    can leave) passes any step-size test, but the residual is 1/2 (scaled): not converged; nor is a
    small residual with a large full Newton step."""
    n_nodes, n_fields = 4, 2
    size = n_nodes * n_fields
    ab, rhs, delta, ipiv, ints, weights = newton.workspace(size, 1, 1)
    for j in range(size):               # J = 2 I in band storage
        ab[j, 2] = 2.0
    newton.row_weights(ab, np.zeros((n_nodes, n_fields)), 1, 1, weights)
    assert np.allclose(weights, 2.0)
    rhs[:] = 1.0
    assert newton.newton_direction(ab, rhs, delta, ipiv, ints) == newton.CONVERGED
    y = np.zeros((n_nodes, n_fields))
    trial = y + 1e-12
    rhs[:] = 1.0                        # the residual at the trial point
    delta[:] = 1e-12                    # a full Newton step that passes the step test
    status, residual, step = newton.accept_update(y, trial, delta, rhs, weights, 0, 1e-9, 1e-8)
    assert status == -1 and residual == pytest.approx(0.5) and step == pytest.approx(1e-12)
    rhs[:] = 1e-12
    status, residual, step = newton.accept_update(y, trial, delta, rhs, weights, 0, 1e-9, 1e-8)
    assert status == newton.CONVERGED and residual < 1e-11
    delta[:] = 0.5                      # a small residual with a large full step (a damped stall): not converged
    status, residual, step = newton.accept_update(y, trial, delta, rhs, weights, 0, 1e-9, 1e-8)
    assert status == -1 and step == pytest.approx(0.5)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_loose_step_tolerance_alone_accepts_wrong_states_and_the_residual_test_catches_them(solver):
    """With newton_tol = 1e-2 and the residual test switched off (residual_tol = 1e-2) the solvers
    accept states that move the stride by 4.8e-4 (box) and 8.2e-4 (FEM), measured; with the default
    residual_tol the same loose step tolerance stays within 1.2e-9 (box) and 6.4e-8 (FEM) of the
    tight answer."""
    tight, _ = stride(solver, ["numerics.newton_tol=1e-9"])
    step_only, _ = stride(solver, ["numerics.newton_tol=1e-2", "numerics.residual_tol=1e-2"])
    both, stats = stride(solver, ["numerics.newton_tol=1e-2"])
    assert abs(step_only / tight - 1) > 1e-4
    assert abs(both / tight - 1) < 1e-6
    for reason, outcome in stats.outcomes.items():
        assert reason.startswith("converged")
        assert outcome.max_residual <= 1e-8 and outcome.max_newton_step <= 1e-2


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_converged_step_reports_both_numbers_below_tolerance(solver):
    result = simulate(make_scene(["periods=1", "N=21", "dt=0.02"], ground={"kappa2": 7.8, "eps_v": 1e-3},
                                 actuation={"amplitude": 66.0}, body={"EI": 13.0, "alpha": 1.0}), solver)
    assert result.completed
    (reason, outcome), = result.stats.outcomes.items()
    assert reason.startswith("converged") and outcome.count == result.stats.n_steps == 50
    assert 0 < outcome.max_residual <= 1e-8 and 0 < outcome.max_newton_step <= 1e-9
