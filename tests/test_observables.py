"""The gait observables (fem_rod.observables.gait) on synthetic motions whose answers are known."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from fem_rod.observables import kymographs, measure_gait
from fem_rod.trajectory import SAMPLE_FIELDS
from fem_rod.trajectory import Trajectory

S = np.linspace(0.0, 1.0, 201)


def empty(t):
    return {name: np.zeros((t.size, S.size, 3) if c == 3 else (t.size, S.size)) for name, c in SAMPLE_FIELDS.items()}


def rigid_translation(velocity, periods=4, samples=50):
    t = np.linspace(0.0, periods, periods * samples + 1)
    f = empty(t)
    f["r"][..., 0] = S[None, :] + velocity * t[:, None]
    f["tangent"][..., 0] = 1.0
    f["normal"][..., 1] = 1.0
    f["V"][..., 0] = velocity
    f["F"][..., 0] = -0.5 * np.sign(velocity)
    f["muscle_power"][:] = 1.0
    return Trajectory(S, t, f)


@pytest.mark.parametrize("velocity", [0.3, -0.2])
def test_rigid_translation(velocity):
    gait = measure_gait(rigid_translation(velocity), period=1.0, measure_periods=2)
    # Body axis is +x (tail to head): moving along +x is with the torque wave, so positive.
    assert gait.stride == pytest.approx(velocity, rel=1e-12)
    assert gait.stride_per_period == pytest.approx([velocity] * 2, rel=1e-12)
    assert gait.travel_direction == pytest.approx([np.sign(velocity), 0.0, 0.0])
    assert gait.thrust == pytest.approx(0.0, abs=1e-15) and gait.drag == pytest.approx(-0.5)
    assert gait.muscle_power == pytest.approx(1.0) and gait.efficiency == pytest.approx(0.0, abs=1e-15)
    assert gait.shape_ratio is None                   # no lateral excursion at either end
    assert gait.periodic == 1 and gait.steady and gait.periodicity_residual == pytest.approx(0.0, abs=1e-12)


def serpentine(amplitude=0.04, wavelength=0.8, periods=4, samples=200):
    """A body sliding tail-first along the fixed curve y = A sin(2π x/λ), one wave per period."""
    x_fine = np.linspace(-6.0, 3.0, 90001)
    slope = amplitude * 2 * np.pi / wavelength * np.cos(2 * np.pi * x_fine / wavelength)
    arc = np.concatenate([[0.0], np.cumsum(np.sqrt(1 + 0.25 * (slope[1:] + slope[:-1]) ** 2) * np.diff(x_fine))])
    arc -= np.interp(0.0, x_fine, arc)
    arc_per_wave = np.interp(wavelength, x_fine, arc)
    t = np.linspace(0.0, periods, periods * samples + 1)
    sigma = S[None, :] - arc_per_wave * t[:, None]          # material s sits at arc σ = s - ℓ t/T
    x = np.interp(sigma, arc, x_fine)
    f = empty(t)
    f["r"][..., 0] = x
    f["r"][..., 1] = amplitude * np.sin(2 * np.pi * x / wavelength)
    angle = np.arctan(amplitude * 2 * np.pi / wavelength * np.cos(2 * np.pi * x / wavelength))
    f["tangent"][..., 0], f["tangent"][..., 1] = np.cos(angle), np.sin(angle)
    f["normal"][..., 0], f["normal"][..., 1] = -np.sin(angle), np.cos(angle)
    curvature = np.gradient(angle, S, axis=1)
    f["Omega"][..., 2] = curvature
    f["V"] = -arc_per_wave * f["tangent"]
    return Trajectory(S, t, f), arc_per_wave


def test_travelling_wave_along_its_own_path():
    amplitude, wavelength = 0.04, 0.8
    traj, _ = serpentine(amplitude, wavelength)
    gait = measure_gait(traj, period=1.0, measure_periods=2)
    # Tail-first, one wavelength per period: stride -λ; both ends trace the same curve.
    assert gait.stride == pytest.approx(-wavelength, rel=1e-4)
    assert gait.travel_direction == pytest.approx([-1.0, 0.0, 0.0], abs=1e-4)
    assert gait.shape_ratio == pytest.approx(1.0, rel=1e-3)
    assert gait.amplitude_to_wavelength == pytest.approx(amplitude / wavelength, rel=0.03)
    assert gait.max_curvature == pytest.approx(amplitude * (2 * np.pi / wavelength) ** 2, rel=0.02)
    assert gait.curvature_wave_direction == 1          # the curvature wave runs tail to head
    assert gait.periodic == 1 and gait.steady
    assert gait.efficiency is None                      # no muscle power in this synthetic motion


def test_period_doubling_is_detected():
    t = np.linspace(0.0, 6.0, 601)
    f = empty(t)
    f["r"][..., 0] = S
    f["tangent"][..., 0] = 1.0
    f["normal"][..., 1] = 1.0
    f["Omega"][..., 2] = np.cos(2 * np.pi * (S[None, :] - t[:, None] / 2))   # period 2 T
    gait = measure_gait(Trajectory(S, t, f), period=1.0, measure_periods=2, steady_tol=1e-6)
    assert gait.periodic == 2 and not gait.steady
    assert gait.periodicity_residuals[1] > 0.5 and gait.periodicity_residuals[2] < 1e-12


def curvature_wave(periods=4, samples=50):
    """A body whose curvature is the travelling wave κ(s, t) = A(t) cos 2π(s - t), A(t) = 4 (1 + t/10)
    growing so that each period differs: tangent angle θ = ∫ κ ds exact at the nodes, positions its
    integral, Ω = (dθ/ds) b by second-order differences along s (a solver's discrete curvature: error
    h²/6 |θ'''| inside, h²/3 |θ'''| at the ends, θ''' = -A (2π)² cos); the ground force
    F = (cos 2π(s - t), 1/2, 0)."""
    t = np.linspace(0.0, periods, periods * samples + 1)
    amplitude = 4.0 * (1.0 + 0.1 * t)[:, None]
    phase = 2 * np.pi * (S[None, :] - t[:, None])
    angle = amplitude / (2 * np.pi) * (np.sin(phase) + np.sin(2 * np.pi * t)[:, None])
    f = empty(t)
    f["tangent"][..., 0], f["tangent"][..., 1] = np.cos(angle), np.sin(angle)
    f["normal"][..., 0], f["normal"][..., 1] = -np.sin(angle), np.cos(angle)
    f["r"][..., :2] = cumulative_trapezoid(f["tangent"][..., :2], S, axis=1, initial=0.0)
    f["Omega"][..., 2] = np.gradient(angle, S, axis=1, edge_order=2)
    f["F"][..., 0], f["F"][..., 1] = np.cos(phase), 0.5
    return Trajectory(S, t, f)


def test_kymographs_reproduce_a_prescribed_curvature_wave_over_the_last_period():
    traj = curvature_wave()
    k = kymographs(traj, period=1.0, direction=[-1.0, 0.0, 0.0])
    assert k.t[0] == pytest.approx(3.0) and k.t[-1] == pytest.approx(4.0) and k.t.size == 51
    amplitude = 4.0 * (1.0 + 0.1 * k.t)[:, None]
    phase = 2 * np.pi * (k.s[None, :] - k.t[:, None])
    assert k.curvature.shape == (k.t.size, S.size) and k.ground_force.shape == k.curvature.shape
    h = S[1] - S[0]
    bound = h ** 2 / 2 * amplitude.max() * (2 * np.pi) ** 2     # 2.8e-3, 5e-4 of A; measured 1.84e-3 (the ends)
    np.testing.assert_allclose(k.curvature, amplitude * np.cos(phase), rtol=0, atol=bound)
    np.testing.assert_allclose(k.ground_force, -np.cos(phase), rtol=0, atol=1e-14)   # F along -x
    sideways = kymographs(traj, period=1.0, direction=[0.0, 1.0, 0.0])
    np.testing.assert_allclose(sideways.ground_force, 0.5, rtol=0, atol=1e-14)


def test_too_short_a_record_is_an_error():
    with pytest.raises(ValueError, match="less than one period"):
        measure_gait(rigid_translation(0.1, periods=1, samples=10).window(0.0, 0.5), period=1.0, measure_periods=1)


def test_slow_drift_is_not_steady_although_each_period_repeats():
    """A crawler speeding up by 1e-4 per period passes the periodicity test but not the drift test."""
    t = np.linspace(0.0, 6.0, 601)
    f = empty(t)
    speed = 0.3 * (1.0 + 1e-4 * t)
    f["r"][..., 0] = S[None, :] + (0.3 * (t + 0.5e-4 * t * t))[:, None]
    f["tangent"][..., 0] = 1.0
    f["normal"][..., 1] = 1.0
    f["V"][..., 0] = speed[:, None]
    gait = measure_gait(Trajectory(S, t, f), period=1.0, measure_periods=2)
    assert gait.periodicity_residual < 1e-3
    assert abs(gait.drift_estimate) > 1e-3 * abs(gait.stride) and not gait.steady
    steady = measure_gait(rigid_translation(0.3), period=1.0, measure_periods=2)
    assert steady.steady and abs(steady.drift_estimate) < 1e-12
