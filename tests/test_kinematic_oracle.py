"""Sanity of the independent quasi-static oracle (tests/kinematic_oracle.py) before it judges the solver."""
from __future__ import annotations

import numpy as np
import pytest

from tests.kinematic_oracle import (Coulomb, CurvatureWave, Drag, body_shape, net_load, rigid_motion,
                                    rigid_velocity)


def test_shape_is_centred_unit_length_and_has_the_prescribed_curvature():
    wave = CurvatureWave(amplitude=6.0, n_w=1.0, phase=0.3)
    shape = body_shape(wave, 0.37)
    from scipy.integrate import trapezoid

    assert np.allclose(trapezoid(shape.X, shape.s, axis=0), 0.0, atol=1e-12)
    assert abs(trapezoid(shape.psi, shape.s)) < 1e-12
    tangent = np.gradient(shape.X, shape.s, axis=0)
    assert np.allclose(np.hypot(*tangent.T), 1.0, atol=1e-4)
    curvature = np.gradient(shape.psi, shape.s)
    expected, _ = wave.curvature_and_rate(shape.s, 0.37)
    assert np.allclose(curvature[5:-5], expected[5:-5], atol=1e-3)
    # the rates are the time derivatives (central difference in t)
    dt = 1e-6
    up, down = body_shape(wave, 0.37 + dt), body_shape(wave, 0.37 - dt)
    assert np.allclose((up.X - down.X) / (2 * dt), shape.X_dot, atol=1e-6)
    assert np.allclose((up.psi - down.psi) / (2 * dt), shape.psi_dot, atol=1e-6)


@pytest.mark.parametrize("law", [Coulomb(0.5, 0.5), Drag(1.0, 2.0)])
def test_straight_unactuated_body_stays_put(law):
    shape = body_shape(CurvatureWave(amplitude=0.0), 0.0)
    assert np.allclose(rigid_velocity(law, shape), 0.0, atol=1e-10)


def test_net_load_is_zero_at_the_solution_and_opposes_a_push():
    law = Coulomb(0.5, 0.5)
    shape = body_shape(CurvatureWave(amplitude=6.0), 0.2)
    velocity = rigid_velocity(law, shape)
    assert np.max(np.abs(net_load(law, shape, velocity[:2], velocity[2]))) < 1e-9
    pushed = net_load(law, shape, velocity[:2] + [0.05, 0.0], velocity[2])
    assert pushed[0] < 0.0


def test_isotropic_drag_gives_no_net_motion_over_a_period():
    """C_n = C_t: no anisotropy, no locomotion (the displacement per period is zero)."""
    motion = rigid_motion(CurvatureWave(amplitude=6.0), Drag(1.0, 1.0), [0.0, 1.0], rtol=1e-9, n_points=801)
    assert np.hypot(*(motion.centre[-1] - motion.centre[0])) < 1e-6


def test_mirror_symmetric_wave_gives_the_mirrored_motion():
    """Phase π flips the shape (κ → -κ): the motion is its mirror image in the heading axis."""
    law = Drag(1.0, 2.0)
    times = np.linspace(0.0, 1.0, 5)
    plain = rigid_motion(CurvatureWave(amplitude=6.0), law, times, centre0=(0.0, 0.0), n_points=801)
    flipped = rigid_motion(CurvatureWave(amplitude=6.0, phase=np.pi), law, times, centre0=(0.0, 0.0), n_points=801)
    assert np.allclose(plain.centre[:, 0], flipped.centre[:, 0], atol=1e-8)
    assert np.allclose(plain.centre[:, 1], -flipped.centre[:, 1], atol=1e-8)
    assert np.allclose(plain.heading, -flipped.heading, atol=1e-8)


def test_anisotropic_drag_swims_against_the_wave():
    """C_n > C_t: the body moves opposite to the wave (the classic undulatory result)."""
    law = Drag(1.0, 2.0)
    motion = rigid_motion(CurvatureWave(amplitude=6.0), law, [0.0, 1.0], centre0=(0.0, 0.0), n_points=801)
    shift = motion.centre[-1] - motion.centre[0]
    # the body-frame x axis points from the tail (s = 0) to the head (s = 1); the wave travels along +s,
    # and an anisotropic (C_n > C_t) body moves opposite to the wave: towards the tail, -x
    assert shift[0] < -1e-3
    assert abs(shift[1]) < 0.5 * abs(shift[0])
