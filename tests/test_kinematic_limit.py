"""Kinematic limit (issue 12 §5): a very stiff rod driven by a preferred-curvature wave on very strong
ground friction moves like the rigid, inertia-free body of the independent oracle
(tests/kinematic_oracle.py, scipy: zero net force and torque at each instant).

The box run's displacement of the centre of mass over its third period (after a one-period ramp)
must match the oracle's, integrated over the same period from the box's centre and heading,
within 0.5 %. Measured (N = 150, Δt = 0.005, EI~ = 1e5, κ2 = 1e4): 0.05 % at κ1 = 0, 0.17 % at κ1 = 0.5
(the remainder is the box's O(h²) discretisation: 1.8 % at N = 50, 0.43 % at N = 100). At κ2 = 1e3
inertia adds 0.4 % at κ1 = 0, where nothing resists the tangential motion but the body's bends.
The same with resistive-force drag (C_n/C_t = 2, no ground; the medium of docs/environment.md §4):
measured 0.14 %.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.simulation import simulate
from tests.conftest import make_scene
from tests.kinematic_oracle import Coulomb, CurvatureWave, Drag, body_frame_heading, rigid_motion

AMPLITUDE = 6.0      # κ0 L


def _centre_and_heading(trajectory, i):
    s = trajectory.s
    tangent = trajectory["tangent"][i]
    angles = np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))
    return trapezoid(trajectory["r"][i][:, :2], s, axis=0), body_frame_heading(angles, s)


def _run_and_compare(ground: dict, law, environment: dict | None = None):
    sections = dict(body={"EI": 1e5, "EA": 1e6, "alpha": 0.0},
                    actuation={"mode": "curvature", "amplitude": AMPLITUDE, "n_w": 1.0, "ramp_periods": 1.0},
                    numerics={"N": 150, "dt": 0.005, "scheme": "bdf2"},
                    run={"periods": 3, "measure_periods": 1, "protocol": "finite"})
    if ground is not None:
        sections["ground"] = ground
    if environment is not None:
        sections["environment"] = environment
    result = simulate(make_scene(**sections), "box")
    assert result.completed, result.message
    trajectory = result.trajectory
    start, end = (int(np.argmin(np.abs(trajectory.t - t))) for t in (2.0, 3.0))
    assert trajectory.t[start] == pytest.approx(2.0) and trajectory.t[end] == pytest.approx(3.0)
    centre0, heading0 = _centre_and_heading(trajectory, start)
    centre1, heading1 = _centre_and_heading(trajectory, end)
    oracle = rigid_motion(CurvatureWave(AMPLITUDE, n_w=1.0, ramp_periods=1.0), law, [2.0, 3.0], centre0=centre0,
                          heading0=heading0, n_points=1001, rtol=1e-8)
    return centre1 - centre0, oracle.centre[-1] - oracle.centre[0], heading1 - heading0, \
        oracle.heading[-1] - oracle.heading[0]


@pytest.mark.slow
@pytest.mark.parametrize("kappa1", [0.0, 0.5])
def test_stiff_rod_on_strong_coulomb_friction_moves_like_the_rigid_oracle(kappa1):
    moved, expected, turned, expected_turn = _run_and_compare(
        {"kappa1": kappa1, "kappa2": 1e4, "eps_v": 1e-3}, Coulomb(kappa1, kappa1, 1e-3))
    assert np.linalg.norm(expected) > 0.1           # a real displacement, against the wave (towards the tail)
    assert expected[0] < 0 and moved[0] < 0
    assert np.linalg.norm(moved - expected) < 5e-3 * np.linalg.norm(expected)
    assert abs(turned - expected_turn) < 1e-3


@pytest.mark.slow
def test_stiff_rod_in_a_strong_resistive_medium_moves_like_the_rigid_oracle():
    """RFT drag with C_n/C_t = 2 (C_t = 1e3: inertia is 1e-3 of the drag), no ground."""
    moved, expected, turned, expected_turn = _run_and_compare(
        None, Drag(1.0, 2.0), {"medium": {"C_t": 1e3, "C_n": 2e3}})
    assert np.linalg.norm(expected) > 0.05 and expected[0] < 0 and moved[0] < 0
    assert np.linalg.norm(moved - expected) < 5e-3 * np.linalg.norm(expected)
    assert abs(turned - expected_turn) < 1e-3
