"""Kinematic limit (issue 12 §5): a very stiff rod driven by a preferred-curvature wave on very strong
ground friction moves like the rigid, inertia-free body of the independent oracle
(tests/kinematic_oracle.py, scipy: zero net force and torque at each instant).

The box run's displacement of the centre of mass over its third period (after a one-period ramp)
must match the oracle's, integrated over the same period from the box's centre and heading,
within 0.5 %. Measured (N = 150, Δt = 0.005, EI~ = 1e5, κ2 = 1e4): 0.05 % at κ1 = 0, 0.17 % at κ1 = 0.5
(the remainder is the box's O(h²) discretisation: 1.8 % at N = 50, 0.43 % at N = 100). At κ2 = 1e3
inertia adds 0.4 % at κ1 = 0, where nothing resists the tangential motion but the body's bends.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.simulation import simulate
from tests.conftest import make_scene
from tests.kinematic_oracle import Coulomb, CurvatureWave, body_frame_heading, rigid_motion

AMPLITUDE = 6.0      # κ0 L


def _centre_and_heading(trajectory, i):
    s = trajectory.s
    tangent = trajectory["tangent"][i]
    angles = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
    return trapezoid(trajectory["r"][i][:, :2], s, axis=0), body_frame_heading(angles, s)


@pytest.mark.slow
@pytest.mark.parametrize("kappa1", [0.0, 0.5])
def test_stiff_rod_on_strong_coulomb_friction_moves_like_the_rigid_oracle(kappa1):
    scene = make_scene(body={"EI": 1e5, "EA": 1e6, "alpha": 0.0},
                       ground={"kappa1": kappa1, "kappa2": 1e4, "eps_v": 1e-3},
                       actuation={"mode": "curvature", "amplitude": AMPLITUDE, "n_w": 1.0, "ramp_periods": 1.0},
                       numerics={"N": 150, "dt": 0.005, "scheme": "bdf2"},
                       run={"periods": 3, "measure_periods": 1, "protocol": "finite"})
    result = simulate(scene, "box")
    assert result.completed, result.message
    trajectory = result.trajectory
    start, end = (int(np.argmin(np.abs(trajectory.t - t))) for t in (2.0, 3.0))
    assert trajectory.t[start] == pytest.approx(2.0) and trajectory.t[end] == pytest.approx(3.0)
    centre0, heading0 = _centre_and_heading(trajectory, start)
    centre1, heading1 = _centre_and_heading(trajectory, end)

    oracle = rigid_motion(CurvatureWave(AMPLITUDE, n_w=1.0, ramp_periods=1.0), Coulomb(kappa1, kappa1, 1e-3),
                          [2.0, 3.0], centre0=centre0, heading0=heading0, n_points=1001, rtol=1e-8)
    expected = oracle.centre[-1] - oracle.centre[0]
    moved = centre1 - centre0
    assert np.linalg.norm(expected) > 0.1           # a real displacement, against the wave (towards the tail)
    assert expected[0] < 0 and moved[0] < 0
    assert np.linalg.norm(moved - expected) < 5e-3 * np.linalg.norm(expected)
    assert abs((heading1 - heading0) - (oracle.heading[-1] - oracle.heading[0])) < 1e-3
