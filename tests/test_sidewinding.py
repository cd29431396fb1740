"""Sidewinding (demos/scenes/sidewinding_3d.toml): two orthogonal curvature waves on a ground that
can be left. The quarter-period lag between the lateral (about b) and the vertical (about n) wave
is what carries the body sideways: with the lag it moves across its own axis and lifts part of
itself; with the opposite lag it moves the other way at the same speed (mirror symmetry of the
scene about the x-z plane); without the lag it stays down and hardly moves."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fem_rod.observables.contact import contact_observables
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

SCENE = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "sidewinding_3d.toml"


def _sidewind(phase: float) -> tuple[np.ndarray, dict]:
    data = tomllib.loads(SCENE.read_text())
    data["actuation"]["components"][1]["phase"] = phase          # the vertical wave's lag
    scene = load_scene(data, ["periods=4", "N=30"])
    result = simulate(scene, "box")
    assert result.completed, result.message
    traj = result.trajectory
    t = traj.t
    last = t >= t[-1] - 2.0 * scene.period                       # the last two periods
    centre = traj["r"][:, :, :2].mean(axis=1)
    velocity = (centre[last][-1] - centre[last][0]) / (t[last][-1] - t[last][0])
    axes = []   # the body's own axis: the principal direction of its points in the plane
    for k in np.flatnonzero(last)[::10]:
        points = traj["r"][k, :, :2] - centre[k]
        axes.append(np.linalg.svd(points, full_matrices=False)[2][0])
    axes = np.array(axes)
    axes *= np.sign(axes @ axes[0])[:, None]
    axis = axes.mean(axis=0) / np.linalg.norm(axes.mean(axis=0))
    return velocity, axis, contact_observables(traj, scene)["contact"]


# References: the box at N = 30, 60, 120 with dt = T/50, T/100, T/200 (4 periods, measured over the last
# two), extrapolated (Richardson, with the observed order); the tolerance is 1.5 times the measured
# error of the test's own discretisation (N = 30, T/50) against that reference.
#                               N = 30, T/50   60, T/100   120, T/200   reference (order)   error at 30
#   speed, lag -π/2 (L/T)          0.63411      0.63662     0.63728      0.6375 (1.9)       -0.0034
#   speed, lag +π/2                0.63333      0.63577     0.63639      0.6366 (2.0)       -0.0033
#   v_y, lag -π/2                 -0.54849     -0.54227    -0.53990     -0.5384 (1.4)       -0.0101
#   lifted fraction, lag -π/2      0.71993      0.73025     0.73153      0.7317 (3.0)       -0.0118
#   speed, no lag                  0.02051      0.01391     0.01239      0.0119 (2.1)       +0.0086
#   lifted fraction, no lag        0.01604      0.01699     0.01717      0.0172 (2.4)       -0.0012
# (At N = 30 the speed alone moves by 0.4 % from T/50 to T/200, the direction of the velocity by about 2°.)


@pytest.mark.slow
def test_the_phase_lag_carries_the_body_sideways_and_its_sign_the_direction():
    lag, lag_axis, lag_contact = _sidewind(-math.pi / 2)
    opposite, _, _ = _sidewind(math.pi / 2)
    in_phase, _, in_phase_contact = _sidewind(0.0)
    speed = np.linalg.norm(lag)
    assert speed == pytest.approx(0.6375, abs=0.005)             # L per period (T = 1)
    assert lag[1] == pytest.approx(-0.5384, abs=0.015)
    assert abs(lag @ lag_axis) < 0.3 * speed                     # across the body's own axis (measured 82°)
    # the mirror image (about the x-z plane: κ_b -> -κ_b, that is the opposite lag half a period
    # later, so the start differs and the two agree only as the start is forgotten: 1.7 % in v_y
    # at N = 30, 1.5 % at N = 120, T/200)
    assert np.linalg.norm(opposite) == pytest.approx(0.6366, abs=0.005)
    assert opposite[1] == pytest.approx(-lag[1], rel=0.03)
    assert opposite[0] == pytest.approx(lag[0], abs=0.1 * speed)
    assert lag_contact["lifted_fraction"] == pytest.approx(0.7317, abs=0.018)     # it lifts part of itself
    assert np.linalg.norm(in_phase) == pytest.approx(0.0119, abs=0.013)          # no lag: hardly any motion
    assert in_phase_contact["lifted_fraction"] == pytest.approx(0.0172, abs=0.002)   # and it stays down
