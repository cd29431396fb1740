"""Adaptive time steps (policy in fem_rod.simulation) and checkpoints that survive kill -9."""
from __future__ import annotations

import sys

import numpy as np
import pytest

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from tests.conftest import SCENES, SOLVERS, assert_resume_equals_uninterrupted, kill_run_after_first_checkpoint

NOMINAL = SCENES / "nominal.toml"


def stride(scene, solver="box"):
    result = simulate(scene, solver)
    assert result.completed, result.message
    return measure_gait(result.trajectory, scene.period, scene.run.measure_periods).stride, result


@pytest.mark.compat
@pytest.mark.slow
@pytest.mark.parametrize("solver", SOLVERS)
def test_adaptive_steps_converge_to_the_fixed_step_result(solver):
    reference, _ = stride(load_scene(NOMINAL, ["periods=6", "dt=0.005"]), solver)
    errors, steps = [], []
    for tol in (1e-2, 1e-3):
        value, result = stride(load_scene(NOMINAL, ["periods=6", "numerics.adaptive=true",
                                                    f"numerics.step_tol={tol}"]), solver)
        errors.append(abs(value - reference))
        steps.append(result.stats.n_steps)
        assert result.trajectory.t[-1] == pytest.approx(6.0, abs=1e-12)   # lands on the duration
    assert errors[1] < errors[0] and errors[1] < 1e-3 * abs(reference)
    assert steps[1] > 1.5 * steps[0]                                        # a tighter tolerance takes more


def test_adaptive_step_rejects_and_recovers_where_the_start_is_impulsive():
    _, result = stride(load_scene(NOMINAL, ["periods=2", "numerics.adaptive=true", "numerics.step_tol=1e-3",
                                            "dt=0.05"]))
    assert result.stats.rejected_steps > 0
    dts = np.diff(result.trajectory.t)
    assert dts.min() < 0.5 * dts.max()                                      # the step did vary


def test_adaptive_step_below_minimum_fails_clearly():
    scene = load_scene(NOMINAL, ["periods=1", "numerics.adaptive=true", "numerics.step_tol=1e-9",
                                 "numerics.dt_min=1e-3"])
    result = simulate(scene, "box")
    assert result.status == "failed" and "below dt_min" in result.message


@pytest.mark.slow
def test_killed_run_resumes_from_its_checkpoint(tmp_path):
    args = [sys.executable, "-m", "fem_rod", "run", str(NOMINAL), "--quiet", "--periods", "60",
            "--checkpoint-every", "0.2", "--out", str(tmp_path / "killed")]
    checkpoint = tmp_path / "killed" / "checkpoint.npz"
    kill_run_after_first_checkpoint(args, checkpoint)
    assert checkpoint.exists() and not (tmp_path / "killed" / "result.npz").exists()
    with np.load(checkpoint) as archive:
        assert 0 < archive["traj/t"][-1] < 60
    assert_resume_equals_uninterrupted(args, tmp_path)   # the box state is restored exactly
    assert not checkpoint.exists()                       # removed once the run ended


def test_checkpoint_of_another_scene_is_ignored(tmp_path, capsys):
    from fem_rod.simulation import _Checkpointer

    path = tmp_path / "checkpoint.npz"
    scene = load_scene(NOMINAL, ["periods=1"])
    first = simulate(scene, "box", checkpoint=path, checkpoint_interval_s=0.0)
    assert first.completed and not path.exists()              # removed at the end
    # A checkpoint written for alpha = 0.1 is not used for alpha = 1.
    from fem_rod.solvers import make_solver
    rod = make_solver("box", scene)
    saver = _Checkpointer(path, 0.0, scene, "box")
    from fem_rod.trajectory import Recorder
    recorder = Recorder(rod.s, 4)
    recorder.record(rod.sample())
    from fem_rod.simulation import RunStats
    saver.save(rod, recorder, {"n": 0, "dt": 0.02}, RunStats())
    other = load_scene(NOMINAL, ["periods=1", "alpha=1"])
    assert _Checkpointer(path, 0.0, other, "box").load(make_solver("box", other)) is None
    assert "made by another scene" in capsys.readouterr().err
