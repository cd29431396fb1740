"""Composable actuation (issue 13 §1, docs/actuation.md): components, modes, axes, shapes, damped curvature.

Known answers: the single ``[actuation]`` wave loads as one component with the same loads and
the same stride; two half waves add up to one; a free rod (no ground, M ≡ 0 to the order of its
inertia) driven by a preferred curvature follows ``Ω + α ∂Ω/∂t = κ0`` (amplitude ratio
``1/√(1 + (αω)²)``) and by a damped preferred curvature ``Ω = κ0``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fem_rod.physics.actuation import component_ramp, component_value, composed_loads, muscle_loads, muscle_power
from fem_rod.scene.loader import SceneError
from fem_rod.scene.model import ActuationComponent
from fem_rod.simulation import simulate
from tests.conftest import SCENES, SOLVERS, make_scene

NOMINAL = dict(body={"EI": 13.0, "EA": 1.0e4, "alpha": 0.1}, ground={"kappa1": 0.0, "kappa2": 7.8, "eps_v": 1e-3},
               numerics={"N": 41, "dt": 0.02}, run={"periods": 3, "measure_periods": 1})


def stride(scene, solver="box"):
    from fem_rod.protocols import measure_run

    return measure_run(scene, solver).data["stride"]


def test_the_single_wave_is_one_component_with_the_same_loads():
    single = make_scene(**NOMINAL, actuation={"mode": "torque", "amplitude": 66.0, "n_w": 1.0, "phase": 0.2})
    composed = make_scene(**NOMINAL, actuation={"components": [{"mode": "torque", "amplitude": 66.0, "phase": 0.2}]})
    assert composed.period == single.period == 1.0 and composed.actuation.direction == "tail_to_head"
    s = np.linspace(0.0, 1.0, 41)
    for t in (0.0, 0.31, 2.7):
        for got, want in zip(muscle_loads(composed.actuation, composed.body, s, t),
                             muscle_loads(single.actuation, single.body, s, t)):
            assert np.array_equal(got, want)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_one_component_list_gives_the_single_wave_stride(solver):
    single = make_scene(**NOMINAL, actuation={"mode": "torque", "amplitude": 66.0})
    composed = make_scene(**NOMINAL, actuation={"components": [{"mode": "torque", "amplitude": 66.0}]})
    want, got = stride(single, solver), stride(composed, solver)
    if solver == "box":   # the same arrays reach the same rows
        assert got == want
    else:                 # fields instead of the wave coefficient: another compiled form, round-off
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_two_half_waves_add_up_to_one_and_a_bias_turns():
    s = np.linspace(0.0, 1.0, 33)
    one = make_scene(**NOMINAL, actuation={"components": [{"amplitude": 66.0}]})
    halves = make_scene(**NOMINAL, actuation={"components": [{"amplitude": 33.0}, {"amplitude": 33.0}]})
    for t in (0.1, 0.77):
        assert np.allclose(muscle_loads(halves.actuation, halves.body, s, t)[1],
                           muscle_loads(one.actuation, one.body, s, t)[1], rtol=0, atol=1e-12)
    assert stride(halves) == pytest.approx(stride(one), rel=1e-10)
    # A constant active-moment bias on a free rod bends it into the arc Ω_b = M_b/EI (M ≡ 0 at rest).
    bias = make_scene(body={"EI": 13.0, "alpha": 0.2}, numerics={"N": 31, "dt": 0.02}, run={"periods": 4},
                      actuation={"components": [{"shape": "bias", "mode": "active_moment", "amplitude": -6.5,
                                                 "ramp_periods": 1.0}]})
    result = simulate(bias, "box")
    assert result.completed
    assert np.allclose(result.trajectory["Omega"][-1][:, 2], -0.5, rtol=0, atol=1e-3)


def test_modes_axes_and_ramps_map_to_the_right_loads():
    scene = make_scene(dim=3, body={"EI": 4.0, "alpha": 0.25}, actuation={"components": [
        {"mode": "torque", "axis": "n", "amplitude": 2.0},
        {"mode": "active_moment", "axis": "b", "amplitude": 3.0, "shape": "bias"},
        {"mode": "curvature", "axis": "n", "amplitude": 0.5, "shape": "bias"},
        {"mode": "damped_curvature", "axis": "b", "amplitude": 1.0, "phase": 0.4, "n_w": 2.0}]})
    s, t = np.linspace(0.0, 1.0, 9), 0.3
    active, torque = composed_loads(scene.actuation, scene.body, s, t)
    wave = np.cos(4.0 * np.pi * (s - t) + 0.4)
    wave_rate = 4.0 * np.pi * np.sin(4.0 * np.pi * (s - t) + 0.4)
    assert np.allclose(torque, np.stack([0 * s, 2.0 * np.cos(2 * np.pi * (s - t)), 0 * s], axis=1), atol=1e-14)
    assert np.allclose(active[:, 1], 4.0 * 0.5, atol=1e-14)
    assert np.allclose(active[:, 2], 3.0 + 4.0 * (wave + 0.25 * wave_rate), atol=1e-12)
    assert np.all(active[:, 0] == 0.0)
    # Both power parts count once the modes are mixed.
    omega, rate = np.ones((9, 3)), np.full((9, 3), 2.0)
    assert np.allclose(muscle_power(omega, torque, active, rate),
                       torque.sum(axis=1) + 2.0 * active.sum(axis=1))
    # Ramps: smooth and linear, with the derivative of each (central differences).
    for kind in ("smooth", "linear"):
        component = ActuationComponent(ramp=kind, ramp_periods=2.0)
        assert component_ramp(component, -1.0, 0.5) == (0.0, 0.0) and component_ramp(component, 1.0, 0.5) == (1.0, 0.0)
        r, rate = component_ramp(component, 0.3, 0.5)
        h = 1e-6
        assert rate == pytest.approx((component_ramp(component, 0.3 + h, 0.5)[0]
                                      - component_ramp(component, 0.3 - h, 0.5)[0]) / (2 * h), rel=1e-7)
        assert r == pytest.approx(0.3 if kind == "linear" else 0.5 * (1 - math.cos(0.3 * math.pi)))


def test_envelopes_linear_and_spline_and_the_rate_of_a_component():
    knots = [[0.0, 0.2], [0.3, 1.0], [0.7, 0.6], [1.0, 0.0]]
    s = np.linspace(0.0, 1.0, 401)
    for kind in ("linear", "spline"):
        component = ActuationComponent(shape="bias", envelope=knots, envelope_kind=kind)
        e = component_value(component, s, 1.0, 1.0)[0]
        assert np.allclose(e[[0, 120, 280, 400]], [0.2, 1.0, 0.6, 0.0], atol=1e-12)   # through the knots
        jumps = np.abs(np.diff(np.diff(e)))
        if kind == "spline":   # C²: second differences vary smoothly, no kink at the knots
            assert jumps.max() < 1e-4
        else:
            assert jumps.max() > 1e-3
    component = ActuationComponent(amplitude=2.0, n_w=1.5, speed=0.5, phase=0.1, direction="head_to_tail",
                                   envelope=knots, envelope_kind="spline", ramp_periods=1.0)
    h, t = 1e-6, 0.37
    value, rate = component_value(component, s, t, 1.0)
    numeric = (component_value(component, s, t + h, 1.0)[0] - component_value(component, s, t - h, 1.0)[0]) / (2 * h)
    assert np.allclose(rate, numeric, rtol=0, atol=1e-7)


def free_rod(mode, alpha=0.3):
    return make_scene(body={"EI": 13.0, "alpha": alpha}, numerics={"N": 41, "dt": 0.01},
                      run={"periods": 4, "measure_periods": 1},
                      actuation={"components": [{"mode": mode, "amplitude": 3.0, "ramp_periods": 1.0}]})


@pytest.mark.parametrize("solver", SOLVERS)
def test_damped_curvature_follows_its_target_and_plain_curvature_lags(solver):
    """Free rod, no ground: M ≈ 0, so Ω + α Ω̇ = κ0 (curvature) or Ω - κ0 + α (Ω̇ - κ̇0) = 0 (damped)."""
    ratios = {}
    for mode in ("curvature", "damped_curvature"):
        result = simulate(free_rod(mode), solver)
        assert result.completed
        tr = result.trajectory
        last = tr.t >= 3.0 - 1e-9
        inner = (tr.s > 0.2) & (tr.s < 0.8)
        curvature = tr["Omega"][last][:, inner, 2]
        target = 3.0 * np.cos(2 * np.pi * (tr.s[None, inner] - tr.t[last][:, None]))
        ratios[mode] = (np.max(np.abs(curvature)) / 3.0, np.max(np.abs(curvature - target)) / 3.0)
    omega_alpha = 0.3 * 2 * np.pi
    assert ratios["curvature"][0] == pytest.approx(1.0 / math.sqrt(1.0 + omega_alpha ** 2), rel=0.01)
    assert ratios["damped_curvature"][0] == pytest.approx(1.0, rel=0.01)
    assert ratios["damped_curvature"][1] < 0.01 < 0.5 < ratios["curvature"][1]


def test_without_damping_the_two_curvature_modes_are_one():
    s = np.linspace(0, 1, 17)
    plain, damped = free_rod("curvature", alpha=0.0), free_rod("damped_curvature", alpha=0.0)
    for t in (0.2, 1.7):
        assert np.array_equal(muscle_loads(plain.actuation, plain.body, s, t)[0],
                              muscle_loads(damped.actuation, damped.body, s, t)[0])
    single = make_scene(body={"EI": 13.0, "alpha": 0.3}, actuation={"mode": "damped_curvature", "amplitude": 3.0})
    listed = make_scene(body={"EI": 13.0, "alpha": 0.3},
                        actuation={"components": [{"mode": "damped_curvature", "amplitude": 3.0}]})
    assert np.array_equal(muscle_loads(single.actuation, single.body, s, 0.4)[0],
                          muscle_loads(listed.actuation, listed.body, s, 0.4)[0])


def test_the_out_of_plane_single_wave_is_two_components_3d():
    single = make_scene(dim=3, **NOMINAL, actuation={"amplitude": 66.0, "out_of_plane": 0.3})
    composed = make_scene(dim=3, **NOMINAL, actuation={"components": [
        {"amplitude": 66.0, "axis": "b"}, {"amplitude": 66.0 * 0.3, "axis": "n"}]})
    s = np.linspace(0, 1, 41)
    for got, want in zip(muscle_loads(composed.actuation, composed.body, s, 0.6),
                         muscle_loads(single.actuation, single.body, s, 0.6)):
        assert np.allclose(got, want, rtol=0, atol=1e-12)
    # Two orthogonal waves a quarter period apart: the torque turns about the body axis.
    lagged = make_scene(dim=3, **NOMINAL, actuation={"components": [
        {"amplitude": 10.0, "axis": "b"}, {"amplitude": 10.0, "axis": "n", "phase": -math.pi / 2}]})
    torque = muscle_loads(lagged.actuation, lagged.body, s, 0.25)[1]
    assert np.allclose(np.hypot(torque[:, 1], torque[:, 2]), 10.0, atol=1e-12)


def test_bad_components_are_refused_before_any_solve():
    cases = [
        ({"components": []}, "components is empty"),
        ({"components": [{"mode": "twist"}]}, "mode"),
        ({"components": [{"axis": "t"}]}, "axis"),
        ({"amplitude": 5.0, "components": [{"amplitude": 1.0}]}, "belong to the single wave"),
        ({"components": [{"shape": "table"}]}, "needs a"),
        ({"components": [{"envelope": [[0.5, 1.0], [0.2, 1.0]]}]}, "increase strictly"),
    ]
    for actuation, message in cases:
        with pytest.raises(SceneError, match=message):
            make_scene(actuation=actuation)
    with pytest.raises(SceneError, match="needs dim = 3"):
        make_scene(actuation={"components": [{"axis": "n"}]})


def test_components_survive_the_toml_round_trip():
    from fem_rod.scene.text import scene_to_toml
    from fem_rod.scene.loader import scene_from_toml_text

    scene = make_scene(**NOMINAL, actuation={"components": [{"amplitude": 3.0, "n_w": 2.0, "direction": "head_to_tail"},
                                                            {"shape": "bias", "amplitude": 1.0}]})
    assert scene.period == 0.5 and scene.actuation.direction == "head_to_tail"
    again = scene_from_toml_text(scene_to_toml(scene))
    assert again == scene and again.period == 0.5


def test_the_nominal_scene_is_untouched():
    scene = make_scene(**{**NOMINAL}, actuation={"amplitude": 66.0})
    assert scene.actuation.components is None and scene.actuation.controller is None
    assert (SCENES / "nominal.toml").is_file()
