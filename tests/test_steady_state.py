"""The periodic steady state (docs/theory/steady_states.md#theory-limit-cycle): shooting on the period map against brute force."""
from __future__ import annotations

import json

import pytest

from fem_rod.cli import main
from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.protocols.steady import periodic_steady_state
from tests.conftest import SCENES, needs_dolfinx

NOMINAL = SCENES / "nominal.toml"
COARSE = ["N=21", "dt=0.02"]          # cheap numerics: the comparison is at equal numerics


@pytest.mark.slow
def test_shooting_finds_the_cycle_that_long_brute_force_reaches():
    """α~ = 1, κ1 = 0: brute force needs ~1000 periods; shooting starts from 20."""
    brute = load_scene(NOMINAL, COARSE + ["alpha=1", "periods=1500", "numerics.output_every=50"])
    result = simulate(brute, "box")
    assert result.completed
    long_run = measure_gait(result.trajectory, 1.0, 2)
    steady = periodic_steady_state(load_scene(NOMINAL, COARSE + ["alpha=1"]), "box")
    assert steady.converged and steady.residual < 1e-8
    assert steady.gait.periodicity_residual < 1e-7
    assert steady.gait.stride == pytest.approx(long_run.stride, rel=1e-5)
    # The finite 20-period run from rest is far from it: the protocol matters.
    finite = simulate(load_scene(NOMINAL, COARSE + ["alpha=1"]), "box")
    assert abs(measure_gait(finite.trajectory, 1.0, 4).stride / steady.gait.stride - 1) > 0.3


@pytest.mark.slow
def test_continuation_in_damping_reaches_highly_damped_cycles():
    """At α~ = 10 the cold start from 20 periods stalls (its budget of 300 maps is spent); the cycle is
    then followed from α~ = 1 in steps of 1.5 (7 stages, 638 maps in all, measured)."""
    steady = periodic_steady_state(load_scene(NOMINAL, COARSE + ["alpha=10"]), "box")
    assert steady.converged and steady.residual < 1e-8
    assert "cold start stalled" in steady.message and "followed the cycle from alpha = 1 in 7 steps" in steady.message
    assert steady.map_evaluations > 300


def test_cli_steady_protocol_reports_residual(capsys):
    assert main(["run", str(NOMINAL), "--protocol", "steady", "--json", "--set", "alpha=0.3"] +
                [f"--set={o}" for o in COARSE]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["protocol"] == "steady" and data["steady"] is True
    assert data["periodicity_residual"] < 1e-8 and data["map_evaluations"] > 0
    assert len(data["stride_per_period"]) == 4 and max(data["stride_per_period"]) - min(data["stride_per_period"]) < 1e-6


@pytest.mark.slow   # not compat: the FEM's steady protocol is test_sensitivities' compat case too
@pytest.mark.fem
@needs_dolfinx
def test_fem_steady_state_is_the_cycle_of_a_long_fem_run():
    """α~ = 0.1, κ1 = 0, FEM: the shot cycle's stride equals a 100-period run's to 1e-6
    (measured -0.6963305260 against -0.6963305290, 4e-9), the 20-period run is 3e-3 off."""
    scene = load_scene(NOMINAL, COARSE + ["alpha=0.1"])
    steady = periodic_steady_state(scene, "fem")
    assert steady.converged and steady.residual < 1e-8, steady.message
    long_run = simulate(load_scene(NOMINAL, COARSE + ["alpha=0.1", "periods=100"]), "fem")
    assert steady.gait.stride == pytest.approx(measure_gait(long_run.trajectory, 1.0, 2).stride, rel=1e-6)
    finite = long_run.trajectory.window(0.0, scene.duration)   # the scene's own run: the same first periods
    assert abs(measure_gait(finite, 1.0, 2).stride / steady.gait.stride - 1) > 1e-3


def test_steady_protocol_is_refused_in_3d():
    from fem_rod.solvers.base import UnsupportedScene

    with pytest.raises(UnsupportedScene, match="planar scenes only"):
        periodic_steady_state(load_scene(NOMINAL, COARSE + ["dim=3"]), "box")


def test_the_shooting_silences_only_the_warnings_of_anderson_mixing(monkeypatch):
    """Anderson's own LinAlgWarning/RuntimeWarning are filtered by module; a warning raised while the
    solver steps the period map still reaches the caller."""
    import warnings

    from fem_rod.protocols import steady

    original = steady.advance

    def noisy_advance(*args, **kwargs):
        warnings.warn("raised by the solver", RuntimeWarning)
        return original(*args, **kwargs)

    monkeypatch.setattr(steady, "advance", noisy_advance)
    with pytest.warns(RuntimeWarning, match="raised by the solver"):
        steady.shoot_cycle(load_scene(NOMINAL, COARSE + ["alpha=1", "periods=2"]), "box", max_evaluations=3)
