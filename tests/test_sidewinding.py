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


@pytest.mark.slow
def test_the_phase_lag_carries_the_body_sideways_and_its_sign_the_direction():
    lag, lag_axis, lag_contact = _sidewind(-math.pi / 2)
    opposite, _, _ = _sidewind(math.pi / 2)
    in_phase, _, in_phase_contact = _sidewind(0.0)
    speed = np.linalg.norm(lag)
    assert speed > 0.3                                           # L per period (T = 1)
    assert abs(lag @ lag_axis) < 0.3 * speed and lag[1] < 0      # across the body's own axis (measured 82°)
    # the mirror image (about the x-z plane: κ_b -> -κ_b, that is the opposite lag half a period
    # later, so the start differs and the two agree only as the start is forgotten)
    assert opposite[1] == pytest.approx(-lag[1], rel=0.05)
    assert opposite[0] == pytest.approx(lag[0], abs=0.1 * speed)
    assert 0.2 < lag_contact["lifted_fraction"] < 0.9            # it lifts part of itself
    assert np.linalg.norm(in_phase) < 0.1 * speed                # no lag: hardly any motion
    assert in_phase_contact["lifted_fraction"] < 0.05            # and it stays on the ground
