"""The energy budget with the axial Kelvin–Voigt loss (fem_rod.observables.energy, docs/theory/rod.md#theory-energy-budget)."""
from __future__ import annotations

import numpy as np

from fem_rod.observables import energy_budget
from fem_rod.simulation import simulate
from tests.conftest import make_scene


def spinning_rod(dt: float):
    """A free rod spun up from rest length: its centrifugal stretch rings axially and the axial damping
    (alpha_axial = 0.05, EA~ = 50) takes about 4 % of the energy within one time unit."""
    return make_scene(body={"EI": 1.0, "moment_balance": "kirchhoff", "EA": 50.0, "alpha_axial": 0.05},
                      initial={"spin": 5.0}, run={"periods": 1.0}, numerics={"N": 41, "dt": dt})


def test_energy_budget_closes_with_axial_damping_box():
    residuals = []
    for dt in (0.004, 0.002, 0.001, 0.0005):
        scene = spinning_rod(dt)
        result = simulate(scene, "box")
        assert result.completed, result.message
        budget = energy_budget(result.trajectory, scene)
        residuals.append(budget.residual[-1])
        without = energy_budget(result.trajectory,
                                scene.model_copy(update={"body": scene.body.model_copy(update={"alpha_axial": 0.0})}))
        # measured: 4.9e-4 ... 6.3e-5 with the axial loss, 0.044 without it
        assert budget.relative_residual() < 1e-3 and without.relative_residual() > 0.03
        assert np.abs(result.trajectory["eps"]).max() > 0.05               # the rod does stretch
    differences = np.abs(np.diff(residuals))
    np.testing.assert_allclose(np.log2(differences[:-1] / differences[1:]), 2.0, atol=0.2)   # BDF2
