"""SI scene files with components, tables and the controller (docs/actuation.md §9).

Each SI feature is compared with its dimensionless twin. The scales are powers of two
(L = 0.5 m, m = 2 kg/m, c = 0.25 m/s, g = 8 m/s²), so every conversion is exact, the two
scenes have the same groups, and a box run of each gives the same trajectory to the bit.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.scene import SceneError

from fem_rod.io.scenes import load_scene
from fem_rod.scene.units import dimensionless_groups
from fem_rod.simulation import simulate
from tests.conftest import make_scene

L, M, C, G = 0.5, 2.0, 0.25, 8.0
TIME, TORQUE, MOMENT, CURVATURE = L / C, M * C ** 2, M * L * C ** 2, 1.0 / L   # SI per dimensionless unit

TWIN = dict(body={"EI": 13.0, "alpha": 0.1}, ground={"kappa1": 0.0, "kappa2": 7.8, "eps_v": 1e-3},
            numerics={"N": 30, "dt": 0.02}, run={"periods": 1.0, "measure_periods": 1})
SI = dict(units="SI", body={"length": L, "mass_per_length": M, "EI": 13.0 * M * L ** 2 * C ** 2, "alpha": 0.1 * TIME},
          ground={"mu_n": 7.8 * C ** 2 / (G * L), "mu_t": 0.0, "g": G, "eps_v": 1e-3 * C},
          numerics={"N": 30, "dt": 0.02 * TIME}, run={"periods": 1.0, "measure_periods": 1})


def twins(si_actuation: dict, actuation: dict, compare_actuation: bool = True):
    si = load_scene({**SI, "actuation": si_actuation})
    twin = make_scene(**TWIN, actuation=actuation)
    assert dimensionless_groups(si) == dimensionless_groups(twin)
    assert si.period == twin.period and si.duration == twin.duration and si.numerics.dt == twin.numerics.dt
    if compare_actuation:
        assert si.actuation.model_dump() == twin.actuation.model_dump()
    return si, twin


def assert_same_run(si, twin):
    got, want = simulate(si, "box"), simulate(twin, "box")
    assert got.completed and want.completed
    assert np.array_equal(got.trajectory["r"], want.trajectory["r"])
    assert np.abs(want.trajectory["r"][-1] - want.trajectory["r"][0]).max() > 1e-3   # it moved


def test_si_components_equal_their_dimensionless_twin():
    si, twin = twins(
        {"components": [
            {"shape": "wave", "mode": "torque", "amplitude": 66.0 * TORQUE, "speed": C, "n_w": 1.0,
             "ramp_periods": 0.25},
            {"shape": "bias", "mode": "active_moment", "amplitude": 2.0 * MOMENT},
            {"shape": "wave", "mode": "curvature", "amplitude": 0.5 * CURVATURE, "speed": 2 * C, "n_w": 2.0,
             "direction": "head_to_tail", "envelope": [[0.0, 0.0], [1.0, 1.0]]}]},
        {"components": [
            {"shape": "wave", "mode": "torque", "amplitude": 66.0, "speed": 1.0, "n_w": 1.0, "ramp_periods": 0.25},
            {"shape": "bias", "mode": "active_moment", "amplitude": 2.0},
            {"shape": "wave", "mode": "curvature", "amplitude": 0.5, "speed": 2.0, "n_w": 2.0,
             "direction": "head_to_tail", "envelope": [[0.0, 0.0], [1.0, 1.0]]}]})
    assert si.scales.speed == C and si.actuation.n_w == 1.0   # c and the period from the first wave
    assert_same_run(si, twin)


def write_kymograph(path, s, t, values):
    np.savez(path, s=s, t=t, a=values)
    return str(path)


@pytest.mark.parametrize("time_units", ["s", "periods"])
def test_an_si_table_equals_its_dimensionless_twin(tmp_path, time_units):
    """A curvature kymograph in 1/m over seconds (or periods) against the same one in κ0 L over L/c."""
    s, t = np.linspace(0.0, 1.0, 21), np.linspace(0.0, 1.0, 17)   # t: one period (T = 1 L/c = 2 s)
    shape = 6.0 * np.cos(2 * np.pi * (s[None, :] - t[:, None]))      # κ0 L
    si_time = t * TIME if time_units == "s" else t
    si_file = write_kymograph(tmp_path / "si.npz", s, si_time, shape * CURVATURE)
    twin_file = write_kymograph(tmp_path / "twin.npz", s, t, shape)
    si, twin = twins(
        {"wave_speed": C, "components": [{"shape": "table", "mode": "curvature", "table": {
            "file": si_file, "periodic": True, "units": "1/m", "time_units": time_units}}]},
        {"components": [{"shape": "table", "mode": "curvature", "table": {
            "file": twin_file, "periodic": True, "units": "scene",
            "time_units": "time" if time_units == "s" else "periods"}}]}, compare_actuation=False)
    assert si.actuation.components[0].amplitude == L   # the 1/m of the file's values
    assert_same_run(si, twin)


def test_an_si_table_of_a_shape_takes_the_amplitude_in_the_modes_unit(tmp_path):
    s, t = np.linspace(0.0, 1.0, 21), np.linspace(0.0, 1.0, 17)
    file = write_kymograph(tmp_path / "shape.npz", s, t, np.cos(2 * np.pi * (s[None, :] - t[:, None])))
    si = load_scene({**SI, "actuation": {"wave_speed": C, "components": [{"shape": "table", "mode": "torque",
                     "amplitude": 66.0 * TORQUE, "table": {"file": file, "periodic": True, "units": "1",
                                                           "time_units": "periods"}}]}})
    assert si.actuation.components[0].amplitude == 66.0


CONTROLLER = {"mode": "curvature", "amplitude": 6.0, "segments": 20, "field_offset": 0.05, "field_length": 0.1,
              "threshold": 1.0, "head": "self", "head_fraction": 0.1, "head_threshold": 3.0, "muscle_time": 0.1}


def test_an_si_controller_equals_its_dimensionless_twin():
    si_controller = {**CONTROLLER, "amplitude": 6.0 * CURVATURE, "field_offset": 0.05 * L, "field_length": 0.1 * L,
                     "threshold": 1.0 * CURVATURE, "head_fraction": 0.1 * L, "head_threshold": 3.0 * CURVATURE,
                     "muscle_time": 0.1 * TIME}
    si, twin = twins({"wave_speed": C, "n_w": 1.0, "direction": "head_to_tail", "controller": si_controller},
                     {"n_w": 1.0, "direction": "head_to_tail", "controller": CONTROLLER})
    assert_same_run(si, twin)
    pacemaker = load_scene({**SI, "actuation": {"wave_speed": C, "controller": {
        **si_controller, "head": "pacemaker", "head_frequency": 2.0 / TIME}}})
    assert pacemaker.actuation.controller.head_frequency == 2.0   # Hz → per L/c


def test_si_errors_are_told_in_the_files_units(tmp_path):
    def problems(actuation):
        with pytest.raises(SceneError) as caught:
            load_scene({**SI, "actuation": actuation})
        return "\n".join(caught.value.problems)

    wave = {"shape": "wave", "mode": "torque", "amplitude": 1.0, "speed": C}
    text = problems({"components": [wave, {**wave, "speed": 30.0}]})   # 120 c: above the 100 c allowed
    assert "actuation.components.1.speed = 30.0 m/s: must be <= 25 m/s" in text
    text = problems({"wave_speed": C, "controller": {**CONTROLLER, "field_length": 0.8}})   # 1.6 L
    assert "actuation.controller.field_length = 0.8 m: must be <= 0.5 m" in text
    text = problems({"components": [{**wave, "speed": -1.0}]})
    assert "actuation.components.0.speed = -1.0 m/s" in text and "(allowed: 0 <= value" in text
    text = problems({"components": [{"shape": "table", "mode": "curvature", "table": {
        "file": "k.npz", "periodic": True, "units": "N m", "time_units": "s"}}]})
    assert "'N m' does not fit mode = 'curvature'" in text and "'1/m'" in text
    s, t = np.linspace(0.0, 1.0, 11), np.linspace(0.0, 1.5, 7)   # seconds: 0.75 L/c of a 1 L/c run
    short = write_kymograph(tmp_path / "short.npz", s, t, np.outer(t, s))
    text = problems({"wave_speed": C, "components": [{"shape": "table", "mode": "curvature", "table": {
        "file": short, "periodic": False, "units": "1/m", "time_units": "s"}}]})
    assert "its t grid covers [0, 1.5] (time units s), the run needs [0, 2]" in text
    assert "amplitude: required" in problems({"components": [{"shape": "wave", "speed": C}]})
    assert "belong to the single wave" in problems({"amplitude": 1.0, "components": [wave]})
    assert "amplitude: required for the single wave" in problems({"wave_speed": C})
