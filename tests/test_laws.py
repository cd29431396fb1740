"""Each law has one equation and two implementations (numba for the box rows and the sampled
fields, UFL for the FEM residual): here they meet pointwise, values and derivatives.

The UFL expressions are evaluated by UFL itself on literal arguments (``expr(())``): the
same expression trees the FEM compiles, without a mesh. Derivatives come from ``ufl.diff``
(as ``ufl.derivative`` builds the FEM Jacobian) against the numba kernels' analytic slopes.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import ufl
from ufl.algorithms.apply_derivatives import apply_derivatives

from fem_rod.forms import laws
from fem_rod.forms import smooth as ufl_smooth
from fem_rod.forms.coefficients import Material
from fem_rod.physics import material
from fem_rod.physics import smooth
from fem_rod.physics.friction import friction_and_slopes, in_plane_normal
from fem_rod.physics.rotations import C_matrix

GROUNDS = [(7.8, 0.3, 0.3, 1e-3), (2.0, 0.1, 0.9, 0.05), (1.0, 0.0, 0.0, 0.1), (7.8, 0.9, 0.2, 1e-6)]


def evaluate(expression) -> float:
    return float(expression(()))


def ufl_friction(v_t, v_n, kappa2, kf, kb, eps):
    """(F_τ, F_n) of the UFL law and the variables they depend on."""
    vt, vn = ufl.variable(ufl.as_ufl(float(v_t))), ufl.variable(ufl.as_ufl(float(v_n)))
    return laws.coulomb_friction(vt, vn, *(ufl.as_ufl(float(p)) for p in (kappa2, kf, kb, eps))), (vt, vn)


@pytest.mark.parametrize("kappa2,kf,kb,eps", GROUNDS)
def test_friction_ufl_and_numba_agree_in_value_and_slope(kappa2, kf, kb, eps):
    rng = np.random.default_rng(3)
    for v_t, v_n in np.concatenate([rng.normal(size=(15, 2)) * 3 * eps, rng.normal(size=(5, 2))]):
        kernel = friction_and_slopes(v_t, v_n, kappa2, kf, kb, eps)
        (f_t, f_n), (vt, vn) = ufl_friction(v_t, v_n, kappa2, kf, kb, eps)
        values = [evaluate(f_t), evaluate(f_n)]
        slopes = [evaluate(apply_derivatives(ufl.diff(f, v))) for f in (f_t, f_n) for v in (vt, vn)]
        scale = kappa2 / eps
        np.testing.assert_allclose(values, kernel[:2], rtol=1e-12, atol=1e-14 * kappa2)
        np.testing.assert_allclose(slopes, [kernel[2], kernel[3], kernel[4], kernel[5]], rtol=1e-9,
                                   atol=1e-12 * scale)


@pytest.mark.parametrize("x", [-1e6, -800.0, -20.0, -19.9, 0.0, 3.0, 19.9, 20.0, 355.0, 800.0, 1e6])
def test_the_tanh_switch_has_a_finite_value_and_slope_for_every_argument(x):
    """UFL differentiates tanh through cosh(2x): unclamped it overflows past |x| ≈ 355 (the FEM
    failed with DIVERGED_FNORM_NAN at small ε_v). The clamp changes no value: tanh(±20) is ±1 in double."""
    variable = ufl.variable(ufl.as_ufl(x))
    switch = ufl_smooth.tanh_step(variable)
    value, slope = evaluate(switch), evaluate(apply_derivatives(ufl.diff(switch, variable)))
    kernel_value, kernel_slope = smooth.tanh_step(x)
    assert math.isfinite(value) and math.isfinite(slope)
    assert value == pytest.approx(0.5 * (1 + math.tanh(x)), abs=1e-15) and value == pytest.approx(kernel_value)
    assert slope == pytest.approx(kernel_slope, rel=1e-9, abs=1e-15)   # the largest slope is 1/2
    if abs(x) > 400:   # the negative control: the plain tanh's UFL derivative
        with pytest.raises(OverflowError):
            evaluate(apply_derivatives(ufl.diff(ufl.tanh(variable), variable)))


def test_clamp_is_exact_where_it_acts():
    assert math.tanh(20.0) == 1.0 and math.tanh(-20.0) == -1.0


def test_axial_law_strain_from_tension_solves_the_ufl_residual():
    rng = np.random.default_rng(4)
    for tension, history, compliance, alpha_axial, c0 in rng.uniform(0.1, 2.0, size=(10, 5)):
        eps = material.strain_from_tension(tension, history, compliance, alpha_axial, c0)
        coefficients = Material(None, None, ufl.as_ufl(compliance), ufl.as_ufl(alpha_axial), None)
        residual = laws.strain_law(ufl.as_ufl(eps), ufl.as_ufl(c0 * eps + history), ufl.as_ufl(tension), coefficients)
        assert abs(evaluate(residual)) < 1e-14 * max(1.0, tension * compliance)
        variable = ufl.variable(ufl.as_ufl(tension))
        slope = evaluate(apply_derivatives(ufl.diff(
            laws.strain_law(ufl.as_ufl(eps), ufl.as_ufl(c0 * eps + history), variable, coefficients), variable)))
        # d(residual)/dT = -1/EA, d(residual)/dε = 1 + α_a c0: the strain slope is their ratio
        assert material.strain_slope(compliance, alpha_axial, c0) == pytest.approx(-slope / (1 + alpha_axial * c0))


def test_moment_law_agrees_component_by_component():
    stiffness, curvature, rate, natural, alpha, active = 2.5, 0.7, -1.3, 0.2, 0.4, 0.9
    kernel = material.moment_component(stiffness, curvature - natural, rate, alpha, active)
    ufl_value = evaluate(laws.elastic_moment(ufl.as_ufl(stiffness), ufl.as_ufl(curvature), ufl.as_ufl(rate),
                                             ufl.as_ufl(natural), ufl.as_ufl(alpha))) - active
    assert kernel == pytest.approx(ufl_value, rel=1e-15)
    vector = laws.elastic_moment(ufl.as_vector((1.0, 2.0, 3.0)), ufl.as_vector((0.1, 0.2, 0.3)),
                                 ufl.as_vector((1.0, 1.0, 1.0)), ufl.as_vector((0.0, 0.1, 0.0)), ufl.as_ufl(0.5))
    expected = [material.moment_component(k, w - w0, 1.0, 0.5, 0.0) for k, w, w0 in
                zip((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.0, 0.1, 0.0))]
    np.testing.assert_allclose([evaluate(vector[i]) for i in range(3)], expected, rtol=1e-15)


def test_in_plane_normal_of_numpy_and_ufl():
    rng = np.random.default_rng(5)
    for beta in rng.normal(size=(10, 4)):
        beta /= np.linalg.norm(beta)
        C = C_matrix(beta)                     # rows τ, n, b
        glob = in_plane_normal(C[:1])[0]
        tangent = ufl.as_vector(tuple(float(v) for v in C[0]))
        np.testing.assert_allclose([evaluate(laws.in_plane_normal(tangent)[i]) for i in range(3)], glob, atol=1e-14)
        assert abs(glob @ C[0]) < 1e-14 and abs(glob[2]) < 1e-15


# -- the contact pressure that cannot pull (fem_rod.physics.contact_pressure) ------------------------

def _pressure_points():
    """(E, D) over the whole range: no contact, light touch, deep contact; approaching (D < 0), leaving
    slowly and fast (D up to 10 E), each branch of the clamp."""
    elastic = np.array([0.0, 1e-300, 1e-99, 1e-12, 3e-4, 0.7, 1.0, 250.0, 4e4])
    ratio = np.array([-50.0, -1.0, 0.0, 0.19, 0.2, 0.21, 0.3, 0.79, 0.8, 0.81, 0.95, 0.99, 1.0, 1.01, 1.05, 1.2, 1.79, 1.81, 10.0])
    E, R = np.meshgrid(elastic, ratio)
    return E.ravel(), (R * E).ravel()


def test_contact_pressure_never_pulls_and_is_the_elastic_part_without_damping():
    from fem_rod.physics.contact_pressure import E_FLOOR, NO_PULL_WIDTH, contact_pressure

    E, D = _pressure_points()
    N = np.array([contact_pressure(e, d) for e, d in zip(E, D)])
    assert np.all(N >= 0.0)
    assert np.all(N[E <= E_FLOOR] == 0.0)                       # no elastic part, no force
    assert np.all(N[D >= 1.81 * E] == 0.0)                       # fast separation: exactly no force
    clear = (D <= 0.2 * E) & (E > E_FLOOR)
    assert np.all(N[clear] == E[clear] - D[clear])                # clearly pressing: the Kelvin–Voigt force itself
    assert np.all(N <= np.maximum(E - D, 0.0) + NO_PULL_WIDTH * math.log(2.0) * E * (1 + 1e-15))
    assert np.all(N[E > E_FLOOR] >= (E - D - 1e-15 * E)[E > E_FLOOR])   # softplus ≥ its argument
    no_damping = np.array([contact_pressure(e, 0.0) for e in E])
    touching = E > E_FLOOR
    np.testing.assert_allclose(no_damping[touching], E[touching], rtol=1e-12, atol=0.0)
    assert np.all(no_damping[touching] == E[touching])                                # in fact to the bit (the clamp's branch)


def test_contact_pressure_numba_and_ufl_agree_in_value_and_slope():
    from fem_rod.forms.contact_pressure import contact_pressure as ufl_pressure
    from fem_rod.physics.contact_pressure import contact_pressure, contact_pressure_slopes

    E, D = _pressure_points()
    for e, d in zip(E, D):
        h = 1e-20 * e if e > 0 else 1e-30     # a complex step small against the scale of (E, D)
        value, d_elastic, d_damping = contact_pressure_slopes(e, d)
        assert value == pytest.approx(contact_pressure(e, d), rel=1e-15, abs=0.0)
        # the complex step of the complex-safe kernel (what the box rows use) meets the analytic slopes
        scale = abs(d_elastic) + abs(d_damping) + 1.0
        assert contact_pressure(complex(e, h), d).imag / h == pytest.approx(d_elastic, rel=1e-12, abs=1e-14 * scale)
        assert contact_pressure(e, complex(d, h)).imag / h == pytest.approx(d_damping, rel=1e-12, abs=1e-14 * scale)
        ev, dv = ufl.variable(ufl.as_ufl(float(e))), ufl.variable(ufl.as_ufl(float(d)))
        n = ufl_pressure(ev, dv)
        slopes = [evaluate(apply_derivatives(ufl.diff(n, variable))) for variable in (ev, dv)]
        assert np.all(np.isfinite(slopes))
        assert evaluate(n) == pytest.approx(value, rel=1e-14, abs=1e-300)
        np.testing.assert_allclose(slopes, [d_elastic, d_damping], rtol=1e-12, atol=1e-14 * scale)
    # Euler's relation of a degree-1 homogeneous function, and the slopes' bounds
    for e, d in zip(E, D):
        value, d_elastic, d_damping = contact_pressure_slopes(e, d)
        assert e * d_elastic + d * d_damping == pytest.approx(value, rel=1e-12, abs=1e-12 * e)
        assert -1.0 <= d_damping <= 0.0
