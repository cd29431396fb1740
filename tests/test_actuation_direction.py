"""``actuation.direction``: a wave from tail to head (``s - t``, the default) or from head to tail (``s + t``).

docs/theory/rod.md#theory-sign-convention: a stride is positive when the body moves the way the torque wave
travels. Relabelling the material points ``s → 1 - s`` turns a tail-to-head wave
on a body into a head-to-tail wave on the same body pointing the other way
(τ → -τ, n → -n, b = k kept, so the torque field ``Q b`` is unchanged), so the two
runs are one motion and must have the same stride relative to the wave.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.observables import measure_gait
from fem_rod.observables.gait import bending_curvature
from fem_rod.physics.actuation import travel_sign
from fem_rod.protocols import measure_run
from fem_rod.io.scenes import load_scene
from tests.conftest import SCENES, make_scene, single_wave as wave
from tests.test_observables import serpentine

NOMINAL = SCENES / "nominal.toml"
HEAD_TO_TAIL = 'actuation.direction="head_to_tail"'


def test_the_default_is_the_papers_formula_bit_for_bit():
    act = make_scene(actuation={"amplitude": 66.0, "n_w": 1.5, "phase": 0.3}).actuation
    explicit = make_scene(actuation={"amplitude": 66.0, "n_w": 1.5, "phase": 0.3, "direction": "tail_to_head"})
    assert act.direction == "tail_to_head" and explicit.actuation == act and travel_sign(act) == 1
    s = np.linspace(0.0, 1.0, 37)
    for t in (0.0, 0.137, 3.9):
        formula = 66.0 * np.cos(2.0 * np.pi * 1.5 * (s - t) + 0.3)
        assert np.array_equal(wave(act, s, t), formula)       # the single-wave scenes mean what they meant


def test_a_head_to_tail_wave_travels_towards_the_tail():
    act = make_scene(actuation={"amplitude": 2.0, "direction": "head_to_tail"}).actuation
    tail_to_head = make_scene(actuation={"amplitude": 2.0}).actuation
    assert travel_sign(act) == -1 and travel_sign(None) == 1
    s = np.linspace(0.0, 1.0, 2001)
    assert np.allclose(wave(act, s, 0.37), 2.0 * np.cos(2.0 * np.pi * (s + 0.37)), rtol=0, atol=1e-13)
    # The crest at s = 0.5 (t = 0.5) has moved to s = 0.4 at t = 0.6: towards the tail.
    crests = [s[np.argmax(wave(act, s, t) * (np.abs(s - 0.45) < 0.3))] for t in (0.5, 0.6)]
    assert crests == pytest.approx([0.5, 0.4], abs=1e-3)
    # It is the tail-to-head wave read from the other end (n_w = 1).
    assert np.allclose(wave(act, s, 0.37), wave(tail_to_head, 1.0 - s, 0.37), rtol=0, atol=1e-12)


def test_the_direction_survives_si_conversion_and_is_checked():
    scene = load_scene({"units": "SI", "body": {"length": 2.0, "mass_per_length": 1.0, "EI": 4.0},
                        "actuation": {"amplitude": 1.0, "wave_speed": 1.0, "direction": "head_to_tail"}})
    assert scene.actuation.direction == "head_to_tail"
    with pytest.raises(ValueError, match="direction"):
        load_scene(NOMINAL, ['actuation.direction="backwards"'])


def test_gait_signs_are_relative_to_the_wave():
    traj, _ = serpentine(0.04, 0.8)          # slides tail first; its curvature wave runs tail to head
    with_wave = measure_gait(traj, 1.0, 2)
    against = measure_gait(traj, 1.0, 2, wave_direction=-1)
    assert with_wave.stride == pytest.approx(-0.8, rel=1e-4) and with_wave.curvature_wave_direction == 1
    # Read against a head-to-tail wave, the same motion goes with the wave, and so does its curvature.
    assert against.stride == -with_wave.stride and against.curvature_wave_direction == -1
    assert against.stride_per_period == [-v for v in with_wave.stride_per_period]
    assert against.shape_ratio == with_wave.shape_ratio and against.speed == with_wave.speed
    with pytest.raises(ValueError, match="wave_direction"):
        measure_gait(traj, 1.0, 2, wave_direction=0)


def _mirror_pair(overrides, protocol="finite"):
    common = ["alpha=0.1", "kappa1=0.3", f"protocol={protocol}", *overrides]
    forward = measure_run(load_scene(NOMINAL, common), "box")
    mirrored = measure_run(load_scene(NOMINAL, common + [HEAD_TO_TAIL, "initial.heading=180"]), "box")
    return forward, mirrored


def _centre_of_mass_displacement(measured):
    """∫∫ V ds dt over the measured window: the centre of mass moved by the velocity field itself."""
    traj, (t0, t1) = measured.result.trajectory, measured.gait.window
    window = traj.window(t0, t1)
    velocity = trapezoid(window["V"], window.s, axis=1)
    return trapezoid(velocity, window.t, axis=0)


def test_a_head_to_tail_wave_on_the_mirrored_body_is_the_same_motion():
    forward, mirrored = _mirror_pair(["periods=6", "run.measure_periods=2"])
    a, b = forward.result.trajectory, mirrored.result.trajectory
    # The dynamics are mirror images to round-off: Ω_b(s') = -Ω_b(1 - s), V(s') = V(1 - s).
    assert np.max(np.abs(bending_curvature(b) + bending_curvature(a)[:, ::-1])) < 1e-10
    assert np.max(np.abs(b["V"] - a["V"][:, ::-1])) < 1e-10
    # So the centre of mass moves the same way, and both runs go against their torque wave.
    assert np.allclose(_centre_of_mass_displacement(mirrored), _centre_of_mass_displacement(forward),
                       rtol=0, atol=1e-9)
    assert forward.gait.stride < -0.005 and mirrored.gait.stride < -0.005
    assert mirrored.gait.curvature_wave_direction == forward.gait.curvature_wave_direction == 1
    # The box recovers positions from the tail node (its own tail in each run: opposite physical ends),
    # so the gait's stride and shape ratio agree to that end's time-integration error only (1.2e-4 here).
    assert mirrored.gait.stride == pytest.approx(forward.gait.stride, rel=0, abs=3e-4)
    assert 1.0 / mirrored.gait.shape_ratio == pytest.approx(forward.gait.shape_ratio, rel=1e-3)


def test_the_mirror_gap_is_a_time_step_error():
    gaps = []
    for dt in (0.02, 0.01):
        forward, mirrored = _mirror_pair(["periods=6", "run.measure_periods=2", f"dt={dt}"])
        gaps.append(abs(mirrored.gait.stride - forward.gait.stride))
    assert gaps[1] < gaps[0] / 4                # third order in dt here; a sign error would not shrink


def test_the_limit_cycle_is_measured_relative_to_the_wave_too():
    forward, mirrored = _mirror_pair(["N=21"], protocol="steady")
    assert forward.data["steady"] and mirrored.data["steady"]
    assert forward.gait.stride < -0.005
    assert mirrored.gait.stride == pytest.approx(forward.gait.stride, rel=0, abs=3e-4)
    assert math.copysign(1, mirrored.gait.stride) == math.copysign(1, forward.gait.stride)
