"""Quaternion kinematics of docs/theory/rod.md#theory-kinematics against independent constructions and finite differences.

* C(β) is the rotation of Rodrigues' formula for the axis–angle of β (C = Rᵀ), and
  R(p ⊗ q) = R(p) R(q); G Gᵀ = |β|² I, G β = 0, β ⊗ (0, w) = Gᵀ w.
* ∂C/∂β, Ω = 2 G ∂β/∂s, ω = 2 G ∂β/∂t, ∂C/∂s = -[Ω]× C, ∂C/∂t = -[ω]× C and
  ∂β/∂s = ½ Gᵀ Ω against central differences of a smooth unit-quaternion field.
* exp/log of rotation vectors: inverse of each other, analytic through φ = 0 (the
  complex-step derivative there is exact), and exact on planar frames.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.physics import rotations as rot


def rodrigues(axis, angle):
    """Active rotation by ``angle`` about the unit ``axis`` (independent of quaternions)."""
    K = rot.skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def unit_quaternion(axis, angle):
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis)])


def field(x):
    """A smooth unit-quaternion field β(x) (x is s or t), and its exact derivative by complex step."""
    u = np.array([0.7 + 0.3 * np.sin(1.3 * x), 0.2 * np.cos(2.1 * x + 0.3), -0.4 + 0.5 * np.sin(0.9 * x),
                  0.6 * np.cos(1.7 * x - 0.2)])
    return u / np.sqrt(np.sum(u * u))


def field_derivative(x, h=1e-30):
    return field(x + 1j * h).imag / h


RNG = np.random.default_rng(7)
AXES = [v / np.linalg.norm(v) for v in RNG.normal(size=(4, 3))]
ANGLES = [0.3, 1.7, -2.4, 3.0]


@pytest.mark.parametrize("axis,angle", list(zip(AXES, ANGLES)))
def test_C_is_the_transpose_of_the_rodrigues_rotation(axis, angle):
    beta = unit_quaternion(axis, angle)
    C = rot.C_matrix(beta)
    np.testing.assert_allclose(C, rodrigues(axis, angle).T, atol=1e-14)
    np.testing.assert_allclose(rot.R_matrix(beta), rodrigues(axis, angle), atol=1e-14)
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(C) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(rot.C_matrices(np.array([2.5 * beta, -beta]))[1], C, atol=1e-14)  # normalised


def test_planar_frame_of_model_section_2():
    theta = 0.8
    C = rot.C_matrix(rot.quat_about_z(theta))
    np.testing.assert_allclose(C[0], [np.cos(theta), np.sin(theta), 0.0], atol=1e-15)   # τ
    np.testing.assert_allclose(C[2], [0.0, 0.0, 1.0], atol=1e-15)                        # b = k
    # The paper's initial frame (i, -j, -k) is β = (0, 1, 0, 0).
    np.testing.assert_allclose(rot.C_matrix(np.array([0.0, 1.0, 0.0, 0.0])), np.diag([1.0, -1.0, -1.0]))


def test_product_composes_rotations_and_G_identities():
    p, q = RNG.normal(size=4), RNG.normal(size=4)
    p, q = p / np.linalg.norm(p), q / np.linalg.norm(q)
    np.testing.assert_allclose(rot.R_matrix(rot.quat_product(p, q)), rot.R_matrix(p) @ rot.R_matrix(q), atol=1e-14)
    beta = 1.3 * p   # G is linear: the identities hold with |β|² for any β
    G = rot.G_matrix(beta)
    np.testing.assert_allclose(G @ G.T, (beta @ beta) * np.eye(3), atol=1e-14)
    np.testing.assert_allclose(G @ beta, 0.0, atol=1e-15)
    w = RNG.normal(size=3)
    np.testing.assert_allclose(rot.quat_product(beta, np.concatenate([[0.0], w])), G.T @ w, atol=1e-14)


def test_C_beta_matches_central_differences():
    beta = RNG.normal(size=4)
    h = 1e-6
    fd = np.stack([(rot.C_matrix(beta + h * e) - rot.C_matrix(beta - h * e)) / (2 * h) for e in np.eye(4)],
                  axis=-1)
    np.testing.assert_allclose(rot.C_matrix_beta(beta), fd, atol=1e-9)


@pytest.mark.parametrize("x", [0.0, 0.7, 2.3])
def test_darboux_and_angular_velocity_against_finite_differences(x):
    """Ω = 2 G β' satisfies ∂C/∂s = -[Ω]× C; the same identity gives ω from ∂β/∂t."""
    h = 1e-5
    beta, beta_x = field(x), field_derivative(x)
    C_x = (rot.C_matrix(field(x + h)) - rot.C_matrix(field(x - h))) / (2 * h)
    for vector in (rot.darboux(beta, beta_x), rot.angular_velocity(beta, beta_x)):
        np.testing.assert_allclose(C_x, -rot.skew(vector) @ rot.C_matrix(beta), atol=1e-9)
    # and its inverse ∂β/∂s = ½ Gᵀ Ω (unit β: β·β' = 0)
    np.testing.assert_allclose(rot.beta_s_from_darboux(beta, rot.darboux(beta, beta_x)), beta_x, atol=1e-14)
    # and its size: |∂C/∂s|²_F = |[Ω]×|²_F = 2 |Ω|²
    assert np.sum(rot.darboux(beta, beta_x) ** 2) == pytest.approx(0.5 * np.sum(C_x ** 2), rel=1e-8)


@pytest.mark.parametrize("phi", [np.array([0.3, -0.2, 0.5]), np.array([1e-9, 0.0, 2e-9]), np.array([-2.0, 1.0, 0.5])])
def test_exp_and_log_of_rotation_vectors(phi):
    angle = np.linalg.norm(phi)
    q = rot.quat_exp(phi)
    np.testing.assert_allclose(rot.R_matrix(q), rodrigues(phi / angle, angle), atol=1e-14)
    np.testing.assert_allclose(rot.quat_log(q), phi, rtol=1e-13, atol=1e-20)
    np.testing.assert_allclose(rot.quat_log(-3.0 * q), phi, rtol=1e-13, atol=1e-20)   # scale and sign free


def test_log_is_analytic_at_zero_and_exact_on_planar_frames():
    # Complex-step derivative of log(exp(φ)) at φ = 0 is the identity (no branch point there).
    h = 1e-30
    jac = np.stack([rot.quat_log(rot.quat_exp(1j * h * e)).imag / h for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(jac, np.eye(3), atol=1e-15)
    # Between two planar frames the relative rotation vector is exactly (θ_o - θ) k.
    for theta, other in ((0.3, 0.9), (3.0, -3.1), (-1.2, -1.25)):
        phi = rot.relative_rotation_vector(rot.quat_about_z(theta), rot.quat_about_z(other))
        wrapped = (other - theta + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(phi, [0.0, 0.0, wrapped], atol=1e-14)


@pytest.mark.parametrize("function,exact", [(rot.tan_over_x, lambda x: np.tan(x) / x),
                                            (rot.atan_over_x, lambda x: np.arctan(x) / x)])
def test_series_and_closed_forms_agree_at_the_switch(function, exact):
    for x2 in (0.5 * rot.SERIES_LIMIT, rot.SERIES_LIMIT * (1 - 1e-12), rot.SERIES_LIMIT, 0.3):
        assert function(x2) == pytest.approx(exact(np.sqrt(x2)), rel=1e-15)
    # derivative on both sides by complex step, against central differences of the closed form
    for x2 in (0.5 * rot.SERIES_LIMIT, 2.0 * rot.SERIES_LIMIT):
        slope = function(x2 + 1e-30j).imag / 1e-30
        h = 1e-6
        assert slope == pytest.approx((exact(np.sqrt(x2 + h)) - exact(np.sqrt(x2 - h))) / (2 * h), rel=1e-8)
