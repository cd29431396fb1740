"""Rotary inertia of bending, ``body.bending_inertia`` (a Rayleigh rod), in the FEM solvers.

Checks with numbers:

* pinned–pinned Rayleigh beam: ``ω_k² = EI (kπ)⁴ / (m + I (kπ)²)`` (Rayleigh, *Theory of
  Sound* §186), in-plane (planar and 3D solvers) and out of the plane (3D);
* a planar scene with ``I > 0`` gives the same numbers in 3D;
* a free rod in 3D motion (α = 0) keeps ``L = ∫ r × V + R diag(J, I, I) Rᵀ ω`` and
  ``E = ½ ∫ m|V|² + J ω_τ² + I |ω_⊥|² + elastic`` at second order with BDF2;
* the box method refuses the field.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.optimize import curve_fit

from fem_rod.observables import energy_budget
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.base import UnsupportedScene
from tests.conftest import SCENES, make_scene, needs_dolfinx

BENDING_INERTIA = 0.005


def run(dim, overrides=(), **sections):
    scene = make_scene([*overrides, f"dim={dim}"], **sections)
    result = simulate(scene, "fem")
    assert result.completed, result.message
    return result.trajectory, scene


def fitted_frequency(traj, component, shape, guess):
    """Angular frequency of the velocity component projected on ``shape`` (a damped-cosine fit)."""
    modal = trapezoid(traj["V"][:, :, component] * shape, traj.s, axis=1)
    damped = lambda t, a, rate, w, phase: a * np.exp(-rate * t) * np.cos(w * t + phase)  # noqa: E731
    (_, _, w, _), _ = curve_fit(damped, traj.t[2:], modal[2:], p0=[np.abs(modal).max(), 0.0, guess, 0.0])
    return w


@pytest.mark.fem
@needs_dolfinx
@pytest.mark.parametrize("mode", [1, 2])
@pytest.mark.parametrize("dim,direction", [(2, "y"), (3, "y"), (3, "z")])
def test_pinned_pinned_rayleigh_beam_frequencies(dim, direction, mode):
    """I = 0.005, N = 51, dt = T/100 (BDF2): within 1.0e-3 of Rayleigh's frequency (measured,
    the same error as without I), where Euler–Bernoulli's is 2.5 % (mode 1) and 8.7 % (mode 2) higher."""
    wavenumber = mode * np.pi
    omega = np.sqrt(wavenumber ** 4 / (1.0 + BENDING_INERTIA * wavenumber ** 2))
    period = 2 * np.pi / omega
    initial = {"mode": mode, "mode_velocity": 1e-4}
    component = {"y": 1, "z": 2}[direction]
    if dim == 3:
        initial["mode_direction"] = [0.0, 1.0, 0.0] if direction == "y" else [0.0, 0.0, 1.0]
    traj, _ = run(dim, body={"EI": 1.0, "EA": 1e4, "bending_inertia": BENDING_INERTIA},
                  ends={"tail": "pinned", "head": "pinned"}, initial=initial,
                  numerics={"N": 51, "dt": period / 100}, run={"periods": 3 * period})
    measured = fitted_frequency(traj, component, np.sin(wavenumber * traj.s), omega)
    assert measured == pytest.approx(omega, rel=2e-3)
    assert abs(measured / wavenumber ** 2 - 1.0) > 0.02      # the term acts: not the Euler–Bernoulli beam


@pytest.mark.fem
@needs_dolfinx
def test_rayleigh_beam_with_p2_elements():
    """P2-DG1 (the inertia on the Gauss rule, N = 26, dt = T/100): mode 2 within 1.3e-3 (measured)."""
    wavenumber = 2 * np.pi
    omega = np.sqrt(wavenumber ** 4 / (1.0 + BENDING_INERTIA * wavenumber ** 2))
    period = 2 * np.pi / omega
    traj, _ = run(2, ['numerics.fem_elements="P2-DG1"'], body={"EI": 1.0, "EA": 1e4, "bending_inertia": BENDING_INERTIA},
                  ends={"tail": "pinned", "head": "pinned"}, initial={"mode": 2, "mode_velocity": 1e-4},
                  numerics={"N": 26, "dt": period / 100}, run={"periods": 3 * period})
    assert fitted_frequency(traj, 1, np.sin(wavenumber * traj.s), omega) == pytest.approx(omega, rel=2e-3)


@pytest.mark.fem
@needs_dolfinx
def test_planar_crawler_with_bending_inertia_is_the_same_in_3d():
    """The nominal crawler (N = 21, two periods) with I = 0.01: every field of dim = 3 within Newton's
    tolerance of dim = 2 (as without I, tests/test_ends_and_loads.py), and I changes the gait."""
    def crawl(dim, inertia):
        scene = load_scene(SCENES / "nominal.toml", ["N=21", "periods=2", f"body.bending_inertia={inertia}", f"dim={dim}"])
        result = simulate(scene, "fem")
        assert result.completed, result.message
        return result.trajectory

    planar, spatial = crawl(2, 0.01), crawl(3, 0.01)
    for field in ("r", "V", "T", "M", "Omega", "omega"):
        tolerance = 1e-9 if field == "r" else 5e-8
        assert np.abs(planar[field] - spatial[field]).max() < tolerance * max(1.0, np.abs(planar[field]).max()), field
    assert np.abs(crawl(2, 0.0)["r"][-1] - planar["r"][-1]).max() > 1e-4


def invariants(traj, scene):
    """Linear momentum, angular momentum about the origin (with the sections' spin) and energy."""
    J, I = scene.body.polar_inertia, scene.body.bending_inertia
    tangent, omega = traj["tangent"], traj["omega"]
    spin = np.einsum("tni,tni->tn", omega, tangent)
    section_momentum = J * spin[..., None] * tangent + I * (omega - spin[..., None] * tangent)
    momentum = trapezoid(traj["V"], traj.s, axis=1)
    angular = trapezoid(np.cross(traj["r"], traj["V"]) + section_momentum, traj.s, axis=1)
    budget = energy_budget(traj, scene)
    return momentum, angular, budget.kinetic + budget.elastic


@pytest.mark.fem
@needs_dolfinx
def test_free_rod_with_bending_inertia_conserves_momenta_and_energy_at_second_order():
    """Spin about a tilted axis + translation + an out-of-plane mode, α = 0, I = 0.01, BDF2, N and Δt
    refined together from (21, 0.01): P to round-off, L and E drifts at second order."""
    drifts = []
    for n_nodes, dt in ((21, 0.01), (41, 0.005), (81, 0.0025)):
        traj, scene = run(3, body={"EI": 1.0, "inextensible": True, "rotary_inertia": 0.01, "bending_inertia": 0.01},
                          initial={"velocity": [0.3, -0.2, 0.5], "spin": 2.0, "spin_axis": [0.3, 1.0, 0.5],
                                   "mode": 1, "mode_velocity": 0.3, "mode_direction": [0.0, 0.6, 0.8]},
                          numerics={"N": n_nodes, "dt": dt, "scheme": "bdf2"}, run={"periods": 0.5})
        momentum, angular, energy = invariants(traj, scene)
        drifts.append([np.abs(q - q[0]).max() for q in (momentum, angular, energy)])
    drifts = np.array(drifts)
    assert drifts[:, 0].max() < 1e-11
    orders = np.log2(drifts[:-1, 1:] / drifts[1:, 1:])
    np.testing.assert_allclose(orders, 2.0, atol=0.3, err_msg=str(drifts))


def test_the_box_method_refuses_bending_inertia_naming_the_field():
    for dim in (2, 3):
        scene = make_scene([f"dim={dim}"], body={"bending_inertia": 0.01})
        with pytest.raises(UnsupportedScene, match=r"body\.bending_inertia"):
            make_solver("box", scene)
