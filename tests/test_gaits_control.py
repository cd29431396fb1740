"""The built-in proprioceptive controller (issue 13 §3, docs/actuation.md §6, fem_rod/physics/control.py).

Behaviour with numbers: the wave that emerges travels from head to tail at a frequency set by the
body (self-oscillating head) or by the pacemaker; the controller's state survives a checkpoint
exactly, in process and after kill -9 (box, bit-identical); bad settings are refused.
"""
from __future__ import annotations

import sys

import numpy as np
import pytest

from fem_rod.protocols import measure_run
from fem_rod.scene.loader import SceneError
from fem_rod.io.scenes import load_scene
from fem_rod.solvers import make_solver
from tests.conftest import SCENES, SOLVERS, assert_resume_equals_uninterrupted, kill_run_after_first_checkpoint, make_scene

CRAWLER = SCENES / "proprioceptive_crawler.toml"


def test_the_controller_crawls_head_first_on_a_head_to_tail_wave():
    data = measure_run(load_scene(CRAWLER, ["periods=5"]), "box").data
    assert data["status"] == "completed" and data["hooks"] == {"controller": "proprioceptive"}
    assert data["wave_speed_body"] > 0.2          # the curvature wave runs the declared way, head to tail
    assert 1.2 < data["frequency"] < 2.5          # set by the self-oscillating head, not by n_w = 1
    assert data["stride"] < -0.2                  # the body moves against its wave: head first
    assert 0.0 < data["slip"] < 1.0


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_pacemaker_head_sets_the_frequency(solver):
    scene = load_scene(CRAWLER, ["periods=4", "run.measure_periods=2", "N=31",
                                 'actuation.controller.head="pacemaker"', "actuation.controller.head_frequency=1.5",
                                 'actuation.controller.switch="sigmoid"'])
    data = measure_run(scene, solver).data
    assert data["status"] == "completed"
    assert data["frequency"] == pytest.approx(1.5, rel=1e-2)
    assert data["wave_speed_body"] > 0.0


def steps(rod, first, n, dt):
    for k in range(first + 1, first + n + 1):
        assert rod.try_step(k * dt).converged
    return rod


def test_the_controller_state_is_restored_exactly_in_process():
    scene = load_scene(CRAWLER, ["periods=2"])
    dt = scene.time_step
    whole = steps(make_solver("box", scene), 0, 120, dt)
    first = steps(make_solver("box", scene), 0, 70, dt)
    state = {k: np.array(v) for k, v in first.get_state().items()}
    assert any(k.startswith("hooks/controller/") for k in state)
    resumed = make_solver("box", scene)
    resumed.set_state(state)
    steps(resumed, 70, 50, dt)
    assert np.array_equal(resumed.get_state()["hooks/controller/switch"], whole.get_state()["hooks/controller/switch"])
    for name, value in whole.get_state().items():
        assert np.array_equal(resumed.get_state()[name], value), name


@pytest.mark.slow
def test_the_controller_state_survives_kill_9_bit_identical(tmp_path):
    args = [sys.executable, "-m", "fem_rod", "run", str(CRAWLER), "--quiet", "--periods", "20",
            "--checkpoint-every", "0.2", "--out", str(tmp_path / "killed")]
    checkpoint = tmp_path / "killed" / "checkpoint.npz"
    kill_run_after_first_checkpoint(args, checkpoint)
    with np.load(checkpoint) as archive:
        assert 0 < archive["traj/t"][-1] < 20
        assert "solver/hooks/controller/switch" in archive.files
    assert_resume_equals_uninterrupted(args, tmp_path)   # the box state is restored exactly


def test_bad_controller_settings_are_refused():
    with pytest.raises(SceneError, match="segments"):
        make_scene(actuation={"controller": {"segments": 1}})
    with pytest.raises(SceneError, match="switch"):
        make_scene(actuation={"controller": {"switch": "relay"}})
    with pytest.raises(SceneError, match="belong to the single wave"):
        make_scene(actuation={"amplitude": 3.0, "controller": {}})
    with pytest.raises(SceneError, match="needs dim = 3"):
        make_scene(actuation={"controller": {"axis": "n"}})
