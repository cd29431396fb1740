"""The 3D FEniCSx solver (docs/theory/rod.md, docs/theory/environment.md, docs/theory/fem.md#theory-fem-3d), with numbers.

* Planar scenes run with dim = 3 give the planar FEM's results to solver tolerance
  (the geodesic rotation of a cell is exactly the planar P1 angle).
* Against the 3D box method on 3D cases (out-of-plane bending modes, a torsion mode,
  a rod spinning about an in-plane axis, a crawler with an out-of-plane torque): both
  converge to one limit, the gap shrinking at second order in N.
* A free rod in general 3D motion: linear momentum exactly, angular momentum and
  energy to the scheme's order.
* The element pair: the static Jacobian of a free straight rod has exactly the six
  rigid modes; the dynamic one none, and one (the twist gauge) without the polar
  rotary inertia J.
* Ends and loads run on every solver in tests/test_ends_and_loads.py (a clamped rod rolled
  into a circle, a helix under a follower end moment, the Bathe–Bolourchi bend, …).
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.optimize import curve_fit

from fem_rod.observables import energy_budget, measure_gait
from fem_rod.physics.modes import free_free_frequency, free_free_shape
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.base import UnsupportedScene
from tests.conftest import REPO, SCENES, make_scene, needs_dolfinx

pytestmark = [pytest.mark.fem, needs_dolfinx]


def run(solver, dim=3, overrides=(), **sections):
    scene = make_scene([*overrides, f"dim={dim}"], **sections)
    result = simulate(scene, solver)
    assert result.completed, result.message
    return result.trajectory


def fitted_order(sizes, errors):
    return -np.polyfit(np.log(sizes), np.log(errors), 1)[0]


def fitted_oscillation(t, signal, omega):
    """(angular frequency, decay rate) of a exp(-rate t) cos(w t + phase) fitted to ``signal``."""
    damped = lambda t, a, rate, w, phase: a * np.exp(-rate * t) * np.cos(w * t + phase)  # noqa: E731
    (_, rate, w, _), _ = curve_fit(damped, t, signal, p0=[signal[0], 0.0, omega, 0.0])
    return w, rate


# -- the solver object ------------------------------------------------------------------------

@pytest.mark.compat
def test_registry_returns_the_spatial_fem_solver_and_a_failed_step_changes_nothing():
    from fem_rod.solvers.fem.spatial import FemSpatialSolver

    scene = load_scene(SCENES / "nominal.toml", ["dim=3", "numerics.newton_max_iter=1"])
    solver = make_solver("fem", scene)
    assert isinstance(solver, FemSpatialSolver) and solver.name == "fem"
    before = solver.sample()
    report = solver.try_step(0.02)   # one Newton iteration cannot converge from rest
    assert not report.converged
    after = solver.sample()
    assert solver.time == 0.0 and after.t == 0.0
    for name, value in before.fields.items():
        np.testing.assert_array_equal(after[name], value, err_msg=name)


@pytest.mark.compat
def test_a_saved_state_continues_to_round_off():
    """get_state/set_state (checkpoints, adaptive steps): the levels, the cell curvatures and the spin.
    (Not bit-identical: a fresh LU orders its row swaps on the restored matrix; measured at most
    3.3e-13 relative over the sampled fields.)"""
    scene = make_scene(["dim=3"], body={"EI": 1.0, "alpha": 0.1}, numerics={"N": 11, "dt": 0.01},
                       initial={"spin": 2.0, "spin_axis": [0.3, 1.0, 0.5], "twist_mode": 1, "twist_velocity": 3.0})
    solver = make_solver("fem", scene)
    for n in range(1, 6):
        assert solver.try_step(0.01 * n).converged
    saved = solver.get_state()
    for n in range(6, 9):
        assert solver.try_step(0.01 * n).converged
    first = solver.sample()
    fresh = make_solver("fem", scene)
    fresh.set_state(saved)
    for n in range(6, 9):
        assert fresh.try_step(0.01 * n).converged
    second = fresh.sample()
    assert second.t == first.t and np.abs(first["Omega_dot"]).max() > 0.0
    for name, value in first.fields.items():
        assert np.abs(second[name] - value).max() <= 1e-12 * max(np.abs(value).max(), 1.0), name


@pytest.mark.slow
def test_adaptive_steps_reach_the_fixed_step_gait():
    """The predictor-change proxy (position and quaternions) drives the adaptive step of fem_rod.simulation."""
    reference = simulate(load_scene(SCENES / "nominal.toml", ["dim=3", "periods=3", "dt=0.005"]), "fem")
    adaptive = simulate(load_scene(SCENES / "nominal.toml", ["dim=3", "periods=3", "numerics.adaptive=true",
                                                             "numerics.step_tol=1e-3"]), "fem")
    assert reference.completed and adaptive.completed, adaptive.message
    assert adaptive.trajectory.t[-1] == pytest.approx(3.0, abs=1e-12)
    strides = [measure_gait(result.trajectory, 1.0, 2).stride for result in (reference, adaptive)]
    assert strides[1] == pytest.approx(strides[0], rel=2e-3), strides    # measured 5.4e-4 (133 steps)


@pytest.mark.compat
def test_a_dropped_solver_is_released():
    """PETSc holds the SNES callbacks out of sight of the garbage collector; held strongly they kept
    every solver alive, and a DOLFINx 0.11 process crashed after some 150 3D solvers."""
    import gc
    import weakref

    solver = make_solver("fem", make_scene(["dim=3"], numerics={"N": 11, "dt": 0.01}, ends={"tail": "clamped"}))
    assert solver.try_step(0.01).converged
    alive = weakref.ref(solver)
    del solver
    gc.collect()
    assert alive() is None


@pytest.mark.compat
def test_p2_dg1_is_refused_in_3d():
    with pytest.raises(UnsupportedScene, match="fem_elements"):
        make_solver("fem", make_scene(["dim=3", 'numerics.fem_elements="P2-DG1"']))


# -- planar scenes in 3D ----------------------------------------------------------------------

@pytest.mark.compat
def test_nominal_crawler_in_3d_reproduces_the_planar_fem():
    gaits, trajectories = {}, {}
    for dim in (2, 3):
        scene = load_scene(SCENES / "nominal.toml", [f"dim={dim}", "periods=4"])
        result = simulate(scene, "fem")
        assert result.completed, result.message
        gaits[dim] = measure_gait(result.trajectory, scene.period, 2)
        trajectories[dim] = result.trajectory
    # measured: stride 2.6e-12 relative, positions 2.6e-11 (Newton iterates differ, each converged)
    assert gaits[3].stride == pytest.approx(gaits[2].stride, rel=1e-9)
    assert gaits[3].shape_ratio == pytest.approx(gaits[2].shape_ratio, rel=1e-9)
    assert gaits[3].efficiency == pytest.approx(gaits[2].efficiency, rel=1e-9)
    assert np.abs(trajectories[3]["r"] - trajectories[2]["r"]).max() < 1e-9
    assert np.abs(trajectories[3]["r"][..., 2]).max() == 0.0   # the planar subspace is invariant


PLANAR_SCENES = {
    "free-free mode 2": dict(body={"EI": 1.0, "inextensible": True, "alpha": 1e-3},
                             initial={"mode": 2, "mode_velocity": 0.05}, numerics={"N": 31, "dt": 0.005},
                             run={"periods": 0.5}),
    "active moment, envelope, directional friction, heading 150°, spin": dict(
        body={"EI": 5.0, "alpha": 0.5},
        ground={"kappa1_forward": 0.2, "kappa1_backward": 0.8, "kappa2": 5.0, "eps_v": 0.01},
        actuation={"mode": "active_moment", "amplitude": 3.0, "envelope": [[0.0, 0.2], [1.0, 1.0]],
                   "ramp_periods": 0.5},
        initial={"heading": 150.0, "velocity": [0.2, -0.1], "spin": 0.5},
        numerics={"N": 21, "dt": 0.02}, run={"periods": 1.5}),
    "preferred curvature, Kirchhoff, axial damping": dict(
        body={"EI": 5.0, "alpha": 0.2, "moment_balance": "kirchhoff", "EA": 300.0, "alpha_axial": 0.05},
        ground={"kappa1": 0.5, "kappa2": 5.0, "eps_v": 0.01},
        actuation={"mode": "curvature", "amplitude": 6.0, "n_w": 1.5}, numerics={"N": 21, "dt": 0.02},
        run={"periods": 1.5}),
}


@pytest.mark.parametrize("name", list(PLANAR_SCENES))
def test_planar_scenes_in_3d_reproduce_the_planar_fem(name):
    planar = run("fem", 2, **PLANAR_SCENES[name])
    spatial = run("fem", 3, **PLANAR_SCENES[name])
    for field, value in planar.fields.items():
        scale = max(np.abs(value).max(), 1e-12)
        # Newton's tolerance: the state (position, frames, curvature) to 1e-8; the multipliers and
        # what rates carry (T, M, V, ...) to 5e-8 (measured 2.2e-8 for T and 1.8e-8 for M, relative, in
        # the crawler with directional friction: the force is fixed only to the saddle point's conditioning).
        tolerance = 1e-8 if field in ("r", "tangent", "normal", "Omega") else 5e-8
        assert np.abs(spatial[field] - value).max() <= tolerance * scale, field


# -- against the 3D box method ----------------------------------------------------------------

REFINEMENT = (26, 51, 101)


def bending_frequency_error(solver, mode, n_nodes):
    """Relative error of the out-of-plane free–free mode ``mode`` (velocity along z), dt = T/100."""
    omega = free_free_frequency(mode, EI=1.0)
    period = 2 * np.pi / omega
    traj = run(solver, body={"EI": 1.0, "inextensible": True},
               initial={"mode": mode, "mode_velocity": 1e-4, "mode_direction": [0.0, 0.0, 1.0]},
               numerics={"N": n_nodes, "dt": period / 100}, run={"periods": 2 * period})
    assert np.abs(traj["V"][..., 1]).max() == 0.0
    modal = trapezoid(traj["V"][..., 2] * free_free_shape(mode, traj.s), traj.s, axis=1)
    return fitted_oscillation(traj.t, modal, omega)[0] / omega - 1


@pytest.mark.slow
@pytest.mark.parametrize("mode", [1, 2])
def test_out_of_plane_bending_frequencies_converge_with_the_box_method(mode):
    """The BDF2 time error is common to both; the gap is the space error and falls at second order.

    Measured gaps (fem - box) for mode 1: -4.1e-3, -1.0e-3, -2.6e-4; mode 2: -1.1e-2, -2.6e-3,
    -6.4e-4. FEM errors at N = 51: -9.0e-4 (mode 1), 2.2e-4 (mode 2) against (β_k L)² sqrt(EI/m L⁴).
    """
    fem = np.array([bending_frequency_error("fem", mode, n) for n in REFINEMENT])
    box = np.array([bending_frequency_error("box", mode, n) for n in REFINEMENT])
    gaps = np.abs(fem - box)
    assert fitted_order(np.array(REFINEMENT) - 1, gaps) == pytest.approx(2.0, abs=0.15), gaps
    assert abs(fem[1]) < 2e-3 and gaps[-1] < 1e-3


def torsion_mode(solver, n_nodes, alpha=0.0):
    """(frequency error, decay rate) of the twist mode cos(π s), GJ = 1, J = 0.01: ω = π sqrt(GJ/J)."""
    omega = np.pi * np.sqrt(1.0 / 0.01)
    period = 2 * np.pi / omega
    traj = run(solver, body={"EI": 1.0, "GJ": 1.0, "rotary_inertia": 0.01, "inextensible": True, "alpha": alpha},
               initial={"twist_mode": 1, "twist_velocity": 1e-3}, numerics={"N": n_nodes, "dt": period / 100},
               run={"periods": 2 * period})
    assert np.abs(traj["r"] - traj["r"][0]).max() < 1e-12   # pure twist: the centreline does not move
    twist = np.einsum("tni,tni->tn", traj["omega"], traj["tangent"])
    w, rate = fitted_oscillation(traj.t, trapezoid(twist * np.cos(np.pi * traj.s), traj.s, axis=1), omega)
    return w / omega - 1, rate, omega


@pytest.mark.slow
def test_torsion_mode_converges_with_the_box_method_and_decays_at_the_kelvin_voigt_rate():
    """Measured gaps -2.6e-3, -6.6e-4, -1.6e-4; FEM error -1.6e-3 at N = 51; decay rate -0.44 % off α ω²/2."""
    fem = np.array([torsion_mode("fem", n)[0] for n in REFINEMENT])
    box = np.array([torsion_mode("box", n)[0] for n in REFINEMENT])
    gaps = np.abs(fem - box)
    assert fitted_order(np.array(REFINEMENT) - 1, gaps) == pytest.approx(2.0, abs=0.15), gaps
    assert abs(fem[1]) < 3e-3
    _, undamped, omega = torsion_mode("fem", 51)
    _, damped, _ = torsion_mode("fem", 51, alpha=1e-3)
    assert damped - undamped == pytest.approx(1e-3 * omega ** 2 / 2, rel=1e-2)


def test_rod_spinning_about_an_in_plane_axis():
    """Spin about y: T(x) = m ω² (L²/4 - x²)/2 at second order (the DG0 force at the vertices),
    the body turning in the x–z plane as the box method's."""
    omega, errors = 3.0, []
    for n_nodes in (21, 41):
        sections = dict(body={"EI": 1.0, "inextensible": True}, initial={"spin": omega, "spin_axis": [0.0, 1.0, 0.0]},
                        numerics={"N": n_nodes, "dt": 1e-3}, run={"periods": 0.05})
        fem, box = run("fem", **sections), run("box", **sections)
        x = fem.s - 0.5
        tension = np.einsum("ij,ij->i", fem["T"][-1], fem["tangent"][-1])
        errors.append(np.abs(tension - omega ** 2 * (0.25 - x ** 2) / 2)[1:-1].max())
        assert errors[-1] <= omega ** 2 / (n_nodes - 1) ** 2 / 4               # measured 3.8e-3, 9.6e-4
        assert np.abs(fem["tangent"][-1] - box["tangent"][-1]).max() < 1e-5     # measured 2.1e-6 (time steps)
        assert np.abs(fem["r"][-1] - box["r"][-1]).max() < 1e-5
        assert np.abs(fem["V"][..., 1]).max() < 1e-12 and np.abs(fem["r"][..., 2]).max() > 0.07
    assert np.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.1)


@pytest.mark.slow
def test_crawler_with_an_out_of_plane_torque_converges_with_the_box_method():
    """Nominal crawler with a torque 0.3 w about n (J = 0.01; at the default J the run is too
    sensitive to compare, docs/box_method.md), without the plane's vertical support (stiff,
    c = 1000: the two solvers' time errors in it differ by 5e-5 at Δt = 0.0025). After half a
    period the centrelines' gap falls at second order once N ≥ 51 (measured 1.5e-3, 1.8e-4,
    4.1e-5: orders 3.1, 2.1); the FEM keeps the vertical momentum (κ1 = 0 and no support: no
    vertical force) to round-off, the box to O(Δt²)."""
    gaps = []
    for n_nodes in REFINEMENT:
        overrides = ["periods=0.5", f"N={n_nodes}", "dt=0.005", "actuation.out_of_plane=0.3",
                     "actuation.ramp_periods=0.5", "body.rotary_inertia=0.01", "ground.support_damping=0.0"]
        trajectories = {}
        for solver in ("fem", "box"):
            scene = load_scene(SCENES / "nominal.toml", ["dim=3", *overrides])
            result = simulate(scene, solver)
            assert result.completed, result.message
            trajectories[solver] = result.trajectory
        gaps.append(np.abs(trajectories["fem"]["r"][-1] - trajectories["box"]["r"][-1]).max())
    fem = trajectories["fem"]
    assert np.abs(fem["r"][..., 2]).max() > 3e-3                              # it left the plane
    assert np.abs(trapezoid(fem["V"][..., 2], fem.s, axis=1)).max() < 1e-12
    orders = np.log2(np.array(gaps[:-1]) / gaps[1:])
    assert orders[0] > 1.8 and orders[1] == pytest.approx(2.0, abs=0.25), gaps


@pytest.mark.slow
def test_tumbling_demo_agrees_with_the_box_method_at_second_order():
    """demos/scenes/tumbling_rod_3d.toml for half a time unit, N and Δt refined together
    (N = 21, 41, 81, Δt = 0.2/(N-1)): the centrelines' gap falls as 5.7e-4, 1.6e-4, 4.1e-5
    (orders 1.83, 1.98) and the tangents' as 1.2e-3, 3.9e-4, 1.0e-4 (measured)."""
    gaps, tangent_gaps = [], []
    for n_nodes in (21, 41, 81):
        trajectories = {}
        for solver in ("fem", "box"):
            scene = load_scene(SCENES / "tumbling_rod_3d.toml", ["periods=0.5", f"N={n_nodes}", f"dt={0.2 / (n_nodes - 1)}"])
            result = simulate(scene, solver)
            assert result.completed, result.message
            trajectories[solver] = result.trajectory
        fem, box = trajectories["fem"], trajectories["box"]
        gaps.append(np.abs(fem["r"][-1] - box["r"][-1]).max())
        tangent_gaps.append(np.abs(fem["tangent"][-1] - box["tangent"][-1]).max())
    assert np.abs(fem["r"][..., 2]).max() > 0.05                  # out of the plane
    for series in (gaps, tangent_gaps):
        orders = np.log2(np.array(series[:-1]) / series[1:])
        assert orders[0] > 1.5 and orders[1] == pytest.approx(2.0, abs=0.2), series
    assert gaps[-1] < 1e-4


def test_the_plane_carries_the_body():
    """The plane's support -c V_z per length (c = 1000, the default): a vertical velocity dies out
    as exp(-c t/m) (fitted rate 0.36 % above c at Δt = 1e-4), and the body sinks back as in the
    box method (its mean height agrees to 1e-12 relative)."""
    c = 1000.0
    sections = dict(body={"EI": 1.0}, ground={"kappa1": 0.5, "kappa2": 1.0, "eps_v": 1e-2},
                    initial={"velocity": [0.0, 0.0, 0.5]}, numerics={"N": 11, "dt": 1e-4}, run={"periods": 0.003})
    fem, box = run("fem", **sections), run("box", **sections)
    v_z = fem["V"][:, :, 2].mean(axis=1)
    rate = -np.polyfit(fem.t[5:20], np.log(v_z[5:20]), 1)[0]
    assert rate == pytest.approx(c, rel=1e-2)
    height = fem["r"][:, :, 2].mean(axis=1)
    assert np.abs(height - box["r"][:, :, 2].mean(axis=1)).max() < 1e-9 * height.max()


# -- conservation -----------------------------------------------------------------------------

FREE_ROTARY_INERTIA = 0.01


def invariants(traj):
    """Linear momentum, angular momentum about the origin (with J ω_τ τ) and energy (EI = GJ = 1)."""
    s, V, r, tau = traj.s, traj["V"], traj["r"], traj["tangent"]
    J = FREE_ROTARY_INERTIA
    spin = np.einsum("tni,tni->tn", traj["omega"], tau)
    twist = np.einsum("tni,tni->tn", traj["Omega"], tau)
    bending = np.einsum("tni,tni->tn", traj["Omega"], traj["Omega"]) - twist ** 2
    momentum = trapezoid(V, s, axis=1)
    angular = trapezoid(np.cross(r, V) + J * spin[..., None] * tau, s, axis=1)
    energy = trapezoid(0.5 * np.einsum("tni,tni->tn", V, V) + 0.5 * J * spin ** 2 + 0.5 * bending + 0.5 * twist ** 2,
                       s, axis=1)
    return momentum, angular, energy


def free_rod_drifts(scheme):
    """Max drifts of (P, L, E) for a tilted spin + translation + out-of-plane bending mode, α = 0,
    with N and Δt refined together from (21, 0.01)."""
    drifts = []
    for n_nodes, dt in ((21, 0.01), (41, 0.005), (81, 0.0025)):
        traj = run("fem", body={"EI": 1.0, "inextensible": True, "rotary_inertia": FREE_ROTARY_INERTIA},
                   initial={"velocity": [0.3, -0.2, 0.5], "spin": 2.0, "spin_axis": [0.3, 1.0, 0.5], "mode": 1,
                            "mode_velocity": 0.3, "mode_direction": [0.0, 0.6, 0.8]},
                   numerics={"N": n_nodes, "dt": dt, "scheme": scheme}, run={"periods": 0.5})
        momentum, angular, energy = invariants(traj)
        drifts.append([np.abs(q - q[0]).max() for q in (momentum, angular, energy)])
    assert np.abs(traj["r"][..., 2]).max() > 0.3 and np.abs(traj["Omega"]).max() > 0.1   # genuinely 3D, bent
    return np.array(drifts), energy[0]


def test_free_rod_in_3d_conserves_momenta_and_energy_at_second_order_with_bdf2():
    """Measured: P drifts ≤ 7e-14 (Σ m a = 0 holds exactly); L orders 2.00, 2.01; E 2.15, 2.14."""
    drifts, energy = free_rod_drifts("bdf2")
    assert drifts[:, 0].max() < 1e-12
    orders = np.log2(drifts[:-1, 1:] / drifts[1:, 1:])
    np.testing.assert_allclose(orders, 2.0, atol=0.25, err_msg=str(drifts))
    assert drifts[-1, 2] < 3e-4 * energy                                     # measured 2.6e-4


@pytest.mark.slow
def test_free_rod_in_3d_conserves_angular_momentum_at_first_order_with_backward_euler():
    """Measured L orders 0.96, 0.97. (The energy drift's orders, 0.55 and 0.70, are pre-asymptotic:
    backward Euler damps the fast twist waves strongly; as for the box method, not asserted.)"""
    drifts, _ = free_rod_drifts("backward_euler")
    assert drifts[:, 0].max() < 1e-12
    np.testing.assert_allclose(np.log2(drifts[:-1, 1] / drifts[1:, 1]), 1.0, atol=0.1, err_msg=str(drifts))


ENERGY_SCENE = dict(body={"EI": 13.0, "alpha": 0.1, "moment_balance": "kirchhoff", "EA": 1e4, "rotary_inertia": 0.01},
                    ground={"kappa1": 0.3, "kappa2": 7.8, "eps_v": 0.05},
                    actuation={"amplitude": 66.0, "ramp_periods": 0.5, "out_of_plane": 0.3}, run={"periods": 0.5})


@pytest.mark.slow
@pytest.mark.parametrize("scheme,order", [("backward_euler", 1.0), ("bdf2", 2.0)])
def test_energy_balance_with_an_out_of_plane_torque_closes_at_scheme_order(scheme, order):
    """Muscle work = ΔE + damping + friction (docs/theory/rod.md#theory-energy-budget) on the ground, the body leaving the plane.

    N = 51, Δt halved from 0.01: the residual's successive differences fall at the scheme's
    order (BDF2 measured 2.05, 2.03); what is left as Δt → 0 (0.47 % of the muscle work) is
    the O(Δs²) of the sampled budget, as for the planar FEM (docs/fem_solver.md). The ground
    work includes the plane's vertical support."""
    residuals = []
    for dt in (0.01, 0.005, 0.0025, 0.00125):
        scene = make_scene(["dim=3"], numerics={"N": 51, "dt": dt, "scheme": scheme}, **ENERGY_SCENE)
        result = simulate(scene, "fem")
        assert result.completed, result.message
        budget = energy_budget(result.trajectory, scene)
        residuals.append(budget.residual[-1])
        assert budget.relative_residual() < 0.05
    assert np.abs(result.trajectory["r"][..., 2]).max() > 0.01
    differences = np.abs(np.diff(residuals))
    np.testing.assert_allclose(np.log2(differences[:-1] / differences[1:]), order, atol=0.2)


# -- the gauges -------------------------------------------------------------------------------

def test_the_sign_of_a_nodal_quaternion_does_not_matter():
    """q and -q are one rotation: flipping every other node changes no sampled field (geodesic
    interpolation and rotation vectors see rotations only, so a cell never takes the long way round)."""
    scene = make_scene(["dim=3"], body={"EI": 1.0, "alpha": 0.05, "rotary_inertia": 0.01},
                       initial={"velocity": [0.1, 0.0, 0.2], "spin": 2.0, "spin_axis": [0.3, 1.0, 0.5], "mode": 1,
                                "mode_velocity": 3.0, "mode_direction": [0.0, 0.6, 0.8], "twist_mode": 1,
                                "twist_velocity": 5.0}, numerics={"N": 11, "dt": 0.01})
    plain, flipped = make_solver("fem", scene), make_solver("fem", scene)
    dofs = flipped.quaternion_dofs.reshape(-1, 4)[1::2].ravel()
    for function in (flipped.u, flipped.u_now, flipped.u_old):
        function.x.array[dofs] *= -1.0
    for n in range(1, 31):
        assert plain.try_step(0.01 * n).converged and flipped.try_step(0.01 * n).converged
    a, b = plain.sample(), flipped.sample()
    assert np.abs(a["Omega"]).max() > 0.02 and np.abs(np.einsum("ij,ij->i", a["omega"], a["tangent"])).max() > 0.3
    for name, value in a.fields.items():
        assert np.abs(b[name] - value).max() <= 1e-9 * max(np.abs(value).max(), 1.0), name


# -- the element pair: null modes -------------------------------------------------------------

def jacobian_at_rest(inextensible, a0, rotary_inertia=None):
    """Dense Jacobian at the straight state of a free rod (no ground), with ``a0`` = a0/Δt (BE)."""
    from fem_rod.solvers.fem import compat
    from fem_rod.solvers.fem.spatial import FemSpatialSolver

    scene = make_scene(["dim=3"], body={"EI": 1.0, "GJ": 0.7, "inextensible": inextensible, "alpha": 0.1},
                       numerics={"N": 9})
    solver = FemSpatialSolver(scene)
    solver.c.scheme.a0.value = a0
    solver.c.scheme.omega_coefficients[0].value = -a0
    if rotary_inertia is not None:
        solver.c.inertia.polar.value = rotary_inertia
    compat.assemble_matrix_into(solver._A, solver._jacobian_form)
    return solver, solver._A.convert("dense").getDenseArray()


def rigid_modes(solver):
    """The three translations and three rotations about the origin as vectors of the mixed space."""
    positions = solver.u.x.array[solver.position_dofs].reshape(-1, 3)
    quaternions = solver.u.x.array[solver.quaternion_dofs].reshape(-1, 4)
    modes = []
    for axis in np.eye(3):
        translation = np.zeros(solver.u.x.array.size)
        translation[solver.position_dofs] = np.tile(axis, positions.shape[0])
        rotation = np.zeros(solver.u.x.array.size)
        rotation[solver.position_dofs] = np.cross(axis, positions).ravel()
        spin = np.concatenate([[0.0], axis])            # δq = ½ (0, a) ⊗ q: a global rotation
        rotation[solver.quaternion_dofs] = 0.5 * np.array([quat_product(spin, q) for q in quaternions]).ravel()
        modes += [translation, rotation]
    return np.array(modes).T


def quat_product(p, q):
    return np.array([p[0] * q[0] - p[1:] @ q[1:], *(p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:]))])


def zero_singular_values(dense):
    singular = np.linalg.svd(dense, compute_uv=False)
    return int(np.sum(singular < 1e-9 * singular.max()))


@pytest.mark.compat
@pytest.mark.parametrize("inextensible", [True, False])
def test_static_jacobian_has_exactly_the_six_rigid_modes(inextensible):
    solver, dense = jacobian_at_rest(inextensible, a0=0.0)
    modes = rigid_modes(solver)
    assert zero_singular_values(dense) == 6                # nothing from the quaternion scale or gauge
    assert np.linalg.matrix_rank(modes) == 6
    assert np.abs(dense @ modes).max() < 1e-12 * np.abs(dense).max()


@pytest.mark.parametrize("inextensible", [True, False])
def test_dynamic_jacobian_is_regular_and_needs_the_polar_inertia(inextensible):
    """With inertia every rigid mode costs something except the spin about τ, which only J resists."""
    assert zero_singular_values(jacobian_at_rest(inextensible, a0=50.0)[1]) == 0
    assert zero_singular_values(jacobian_at_rest(inextensible, a0=50.0, rotary_inertia=0.0)[1]) == 1


@pytest.mark.slow
def test_the_3d_demo_runs_and_its_solvers_agree(tmp_path):
    """demos/rods_3d.py (quick: without its finest tumbling run, which test_tumbling_demo_agrees_with_the_box_
    method_at_second_order covers): every table row printed, the VTK series and the animation written;
    the two solvers' bend-cantilever tips at N = 81 within 2e-3 in (measured 1.4e-3)."""
    completed = subprocess.run([sys.executable, str(REPO / "demos" / "rods_3d.py")], capture_output=True, text=True,
                               env={**os.environ, "FEM_ROD_DEMO_OUT": str(tmp_path), "FEM_ROD_DEMO_QUICK": "1"},
                               timeout=900)
    assert completed.returncode == 0, completed.stderr
    tips = {}
    for line in completed.stdout.splitlines():
        words = line.replace("[", " ").replace("]", " ").split()
        if len(words) == 6 and words[0] in ("box", "fem") and words[1] == "81":
            tips[words[0]] = np.array([float(w) for w in words[2:5]])
    assert np.abs(tips["box"] - tips["fem"]).max() < 2e-3, completed.stdout
    tumbling = [line.split()[:3] for line in completed.stdout.splitlines() if line.split()[2:3] in (["0.01"], ["0.005"])]
    assert tumbling == [[solver, n, dt] for solver in ("box", "fem") for n, dt in (("21", "0.01"), ("41", "0.005"))]
    for name in ("bent_cantilever", "tumbling_rod", "crawler_out_of_plane"):
        for solver in ("box", "fem"):
            assert (tmp_path / f"{name}_{solver}" / "body.pvd").is_file()
    assert (tmp_path / "crawler_out_of_plane.gif").stat().st_size > 0


@pytest.mark.compat
def test_a_fine_mesh_starts_without_exhausting_mumps_workspace():
    """N = 801 in 3D (about 12k unknowns): at the straight start the zero pivots are delayed and
    MUMPS's default workspace (+20 %) runs out (INFOG(1) = -9); the solvers give it +200 %."""
    solver = make_solver("fem", load_scene(SCENES / "nominal.toml", ["dim=3", "N=801", "dt=0.01",
                                                                     'numerics.linear_solver="mumps"']))
    report = solver.try_step(0.01)
    assert report.converged, report.reason
    factor = solver.snes.getKSP().getPC().getFactorMatrix()
    assert factor.getMumpsIcntl(14) == 200 and factor.getMumpsInfog(1) == 0
