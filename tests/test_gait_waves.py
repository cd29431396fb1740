"""Body-wave observables (issue 13 §5, docs/actuation.md §8) on cases with known answers.

``wavelength`` (body lengths), ``frequency``, ``wave_speed_body``, ``slip``, ``cost_of_transport``:
a synthetic kymograph of known λ and f; a body sliding along its own path (its slip: the path's
wavelength over the arc length of one wave); a free rod
whose damped preferred curvature imposes the wave (λ = 1/n_w, f = n_w, speed c = 1); the JSON.
"""
from __future__ import annotations

import json
import numpy as np
import pytest

from fem_rod.observables import measure_gait
from fem_rod.observables.waves import body_wave
from fem_rod.simulation import simulate
from tests.conftest import SCENES, make_scene
from tests.test_observables import serpentine

KEYS = ("wavelength", "frequency", "wave_speed_body", "slip", "cost_of_transport")


@pytest.mark.parametrize("direction", [1, -1])
def test_a_kymograph_of_known_wavelength_and_frequency(direction):
    s = np.linspace(0.0, 1.0, 81)
    t = np.linspace(0.0, 3.37, 1001)            # not a whole number of periods
    wavelength, frequency = 0.7, 1.3
    curvature = 2.0 * np.cos(2 * np.pi * (direction * s / wavelength - frequency * t[:, None]) + 0.4)
    wave = body_wave(s, t, curvature, speed=0.1, muscle_power=2.0, gravity=4.0, wave_direction=1)
    assert wave.frequency == pytest.approx(frequency, rel=2e-3)
    assert wave.wavelength == pytest.approx(wavelength, rel=2e-3)
    assert wave.wave_speed_body == pytest.approx(direction * frequency * wavelength, rel=3e-3)
    assert wave.slip == pytest.approx(0.1 / (frequency * wavelength), rel=3e-3)
    assert wave.cost_of_transport == pytest.approx(2.0 / (4.0 * 0.1))
    # a body that does not undulate has no wave, and a body that does not move no cost per distance
    still = body_wave(s, t, np.zeros_like(curvature), speed=0.0, muscle_power=0.0, gravity=1.0)
    assert still.frequency is None and still.wavelength is None and still.cost_of_transport is None


def test_a_body_sliding_along_its_path_does_not_slip():
    traj, arc_per_wave = serpentine(0.04, 0.8)
    traj.fields["muscle_power"][:] = 3.0
    gait = measure_gait(traj, period=1.0, measure_periods=2, gravity=2.0)
    assert gait.frequency == pytest.approx(1.0, rel=1e-3)
    assert gait.wavelength == pytest.approx(arc_per_wave, rel=2e-3)   # the path's wave, in arc length
    assert gait.wave_speed_body == pytest.approx(arc_per_wave, rel=2e-3)   # travels tail to head, like the wave
    # it advances one path wavelength (0.8, in x) while a wave of arc length arc_per_wave passes
    assert gait.speed == pytest.approx(0.8, rel=1e-6)
    assert gait.slip == pytest.approx(0.8 / arc_per_wave, rel=3e-3)
    assert gait.cost_of_transport == pytest.approx(3.0 / (2.0 * gait.speed), rel=1e-9)


def test_an_imposed_curvature_wave_has_its_wavelength_and_frequency():
    scene = make_scene(body={"EI": 13.0, "alpha": 0.3}, numerics={"N": 61, "dt": 0.01},
                       run={"periods": 4, "measure_periods": 2},
                       actuation={"components": [{"mode": "damped_curvature", "amplitude": 3.0, "n_w": 1.5,
                                                  "ramp_periods": 1.0}]})
    result = simulate(scene, "box")
    gait = measure_gait(result.trajectory, scene.period, 2, gravity=1.0)
    assert gait.frequency == pytest.approx(1.5, rel=1e-3)
    assert gait.wavelength == pytest.approx(1 / 1.5, rel=1e-2)
    assert gait.wave_speed_body == pytest.approx(1.0, rel=1e-2)


def test_the_json_has_the_body_wave(capsys):
    from fem_rod.cli import main

    assert main(["run", str(SCENES / "nominal.toml"), "--periods", "3", "--json", "--set", "run.measure_periods=2",
                 "--set", "N=30"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert all(isinstance(data[key], float) for key in KEYS)
    assert data["slip"] == pytest.approx(data["speed"] / (data["frequency"] * data["wavelength"]), rel=1e-9)
    assert data["cost_of_transport"] == pytest.approx(data["muscle_power"] / data["speed"], rel=1e-9)  # g~ = 1
    # the forcing frequency, to the leakage of a 2-period window after a 1-period transient
    assert data["frequency"] == pytest.approx(1.0, rel=5e-3)
