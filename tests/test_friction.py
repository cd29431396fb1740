"""Regularised anisotropic Coulomb friction (docs/theory/environment.md#theory-friction): limits and slopes of the kernel
(its UFL twin is checked against it in tests/test_laws.py)."""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.physics.friction import friction_and_slopes

PARAMS = [(7.8, 0.3, 0.3, 1e-3), (2.0, 0.1, 0.9, 0.05), (1.0, 0.0, 0.0, 0.1)]


@pytest.mark.parametrize("kappa2,kf,kb,eps", PARAMS)
def test_slopes_match_finite_differences(kappa2, kf, kb, eps):
    rng = np.random.default_rng(2)
    for vt, vn in rng.normal(size=(20, 2)) * 3 * eps:
        f = np.array(friction_and_slopes(vt, vn, kappa2, kf, kb, eps))
        h = 1e-6 * eps
        dvt = (np.array(friction_and_slopes(vt + h, vn, kappa2, kf, kb, eps)[:2]) -
               np.array(friction_and_slopes(vt - h, vn, kappa2, kf, kb, eps)[:2])) / (2 * h)
        dvn = (np.array(friction_and_slopes(vt, vn + h, kappa2, kf, kb, eps)[:2]) -
               np.array(friction_and_slopes(vt, vn - h, kappa2, kf, kb, eps)[:2])) / (2 * h)
        scale = kappa2 / eps
        np.testing.assert_allclose(f[[2, 4]], dvt, rtol=1e-5, atol=1e-7 * scale)
        np.testing.assert_allclose(f[[3, 5]], dvn, rtol=1e-5, atol=1e-7 * scale)


def test_coulomb_limit_far_from_rest():
    # |V| >> ε_v: the force is κ2 times the friction ratio, against the motion.
    ft, fn = friction_and_slopes(2.0, 0.0, 7.8, 0.4, 0.4, 1e-6)[:2]
    assert ft == pytest.approx(-7.8 * 0.4, rel=1e-9) and fn == 0.0
    ft, fn = friction_and_slopes(0.0, -3.0, 7.8, 0.4, 0.4, 1e-6)[:2]
    assert fn == pytest.approx(7.8, rel=1e-9)


def test_forward_backward_selection():
    forward = friction_and_slopes(1.0, 0.0, 1.0, 0.2, 0.8, 1e-4)[0]
    backward = friction_and_slopes(-1.0, 0.0, 1.0, 0.2, 0.8, 1e-4)[0]
    assert forward == pytest.approx(-0.2, rel=1e-6) and backward == pytest.approx(0.8, rel=1e-6)
