"""Environments against exact answers (issue 12 §5; docs/environment.md), on both solvers.

* incline: slides at a = g (sin φ - μ cos φ) above the friction angle; below, creeps at
  V = ε_v tan φ/sqrt(μ² - tan² φ), linear in ε_v;
* static friction: holds below the static angle, slides above it;
* resistive-force drag: a rigid rod under a uniform force reaches V = F/C_t along, F/C_n
  across, and drifts at atan((C_t/C_n) tan ψ) from its axis at an angle ψ;
* unilateral contact (3D): a rod thrown up leaves the ground (its normal force never negative) and
  lands after 2 v0/g; friction
  follows the actual normal force (an extra load presses it down);
* contact at the surface (3D): a rod sliding sideways ends rolling at v0/(1 + J/(m a²)); without
  rolling it stops after v0²/(2 μ g).

Short runs on coarse bodies (rigid motions: the answers do not depend on N). The FEM runs share
one compiled form per dimension (every feature is a coefficient value).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fem_rod.simulation import simulate
from tests.conftest import SOLVERS, make_scene, needs_dolfinx

GRAVITY = 10.0
STIFF = {"EI": 50.0, "EA": 1.0e4, "alpha": 0.1}


def run(solver, dim=2, periods=1, numerics=None, **sections):
    scene = make_scene([f"dim={dim}"], body=dict(STIFF, **sections.pop("body", {})),
                       numerics={"N": 8, "dt": 0.01, "scheme": "bdf2", **(numerics or {})},
                       run={"periods": periods}, **sections)
    result = simulate(scene, solver)
    assert result.completed, result.message
    return result.trajectory


def mean_velocity(traj) -> np.ndarray:
    return traj["V"].mean(axis=1)


def fitted_acceleration(traj, component, t0):
    keep = traj.t >= t0
    return np.polyfit(traj.t[keep], mean_velocity(traj)[keep, component], 1)[0]


# -- inclines ---------------------------------------------------------------------------------

# The carried 3D ground on the FEM shares the contact variant's form: one 3D FEM incline suffices.
@pytest.mark.parametrize("solver,dim,contact", [
    pytest.param("box", 2, False, marks=pytest.mark.compat), ("box", 3, False), ("box", 3, True),
    pytest.param("fem", 2, False, marks=[pytest.mark.fem, needs_dolfinx, pytest.mark.compat]),
    pytest.param("fem", 3, True, marks=[pytest.mark.fem, needs_dolfinx, pytest.mark.compat])])
def test_a_rod_slides_down_an_incline_at_g_sin_minus_mu_cos(solver, dim, contact):
    mu, slope = 0.3, 30.0
    environment = {"gravity": GRAVITY, "slope": slope}
    if contact:
        environment["contact"] = {}
    traj = run(solver, dim, ground={"kappa1": 1.0, "kappa2": mu * GRAVITY, "eps_v": 1e-4}, environment=environment)
    phi = math.radians(slope)
    expected = GRAVITY * (math.sin(phi) - mu * math.cos(phi))
    # the body faces uphill (+x): it slides towards -x
    assert -fitted_acceleration(traj, 0, 0.3) == pytest.approx(expected, rel=1e-3)
    assert np.abs(mean_velocity(traj)[:, 1]).max() < 1e-6 * expected   # straight down the slope
    if contact:   # it rests on the surface, sunk by N/k = g cos φ/k
        assert traj["r"][-1, :, 2].mean() == pytest.approx(-GRAVITY * math.cos(phi) / 1e4, rel=1e-2)


@pytest.mark.parametrize("solver", SOLVERS)
def test_below_the_friction_angle_a_rod_creeps_at_a_speed_linear_in_eps_v(solver):
    mu, slope = 0.8, 30.0
    tan = math.tan(math.radians(slope))
    speeds = []
    for eps_v in (1e-3, 1e-4):
        traj = run(solver, ground={"kappa1": 1.0, "kappa2": mu * GRAVITY, "eps_v": eps_v},
                   environment={"gravity": GRAVITY, "slope": slope})
        creep = -mean_velocity(traj)[-1, 0]
        assert creep == pytest.approx(eps_v * tan / math.sqrt(mu ** 2 - tan ** 2), rel=1e-3)
        speeds.append(creep)
    assert speeds[0] / speeds[1] == pytest.approx(10.0, rel=1e-3)


@pytest.mark.parametrize("solver", SOLVERS)
def test_static_friction_holds_below_the_static_angle_and_slides_above(solver):
    """μ_k = 0.4, μ_s = 0.6 (ratio 1.5): 27° (tan = 0.51) lies between; the body holds with the static
    coefficient and slides without it; at 35° (tan = 0.70) it slides either way, at
    a = g (sin φ - μ_k cos φ) once faster than the Stribeck speed."""
    mu, eps_v = 0.4, 1e-4
    ground = {"kappa1": 1.0, "kappa2": mu * GRAVITY, "eps_v": eps_v}
    static = {"ratio": 1.5, "stribeck_speed": 0.01}

    def speed(slope, with_static, periods=1):
        environment = {"gravity": GRAVITY, "slope": slope}
        if with_static:
            environment["static_friction"] = static
        return run(solver, ground=ground, environment=environment, periods=periods)

    held = -mean_velocity(speed(27.0, True))[-1, 0]
    assert held < 10 * eps_v   # a creep of order ε_v
    slid = speed(27.0, False)
    phi = math.radians(27.0)
    assert -fitted_acceleration(slid, 0, 0.3) == pytest.approx(GRAVITY * (math.sin(phi) - mu * math.cos(phi)),
                                                              rel=1e-3)
    steep = speed(35.0, True)
    phi = math.radians(35.0)
    assert -fitted_acceleration(steep, 0, 0.5) == pytest.approx(GRAVITY * (math.sin(phi) - mu * math.cos(phi)),
                                                               rel=1e-3)


# -- resistive-force drag -------------------------------------------------------------------------

@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("dim", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_a_rigid_rod_in_a_medium_reaches_f_over_c_and_drifts_at_the_exact_angle(solver, dim):
    c_t, c_n, force = 3.0, 6.0, 1.2   # relaxes over m/C_t = 1/3: e^-24 after 8 time units
    results = {}
    for psi in (0.0, 90.0, 35.0):   # the force's angle from the body axis
        angle = math.radians(psi)
        traj = run(solver, dim, periods=8, loads={"gravity": [force * math.cos(angle), force * math.sin(angle), 0.0]},
                   environment={"medium": {"C_t": c_t, "C_n": c_n}}, numerics={"dt": 0.02})
        results[psi] = mean_velocity(traj)[-1]
    assert results[0.0][0] == pytest.approx(force / c_t, rel=1e-6)
    assert results[90.0][1] == pytest.approx(force / c_n, rel=1e-6)
    drift = math.atan2(results[35.0][1], results[35.0][0])
    assert drift == pytest.approx(math.atan(c_t / c_n * math.tan(math.radians(35.0))), rel=1e-6)


# -- unilateral contact (3D) ------------------------------------------------------------------------

@pytest.mark.parametrize("solver", SOLVERS)
def test_a_rod_thrown_up_leaves_the_ground_and_lands_after_two_v0_over_g(solver):
    v0, dt = 1.0, 1e-3
    traj = run(solver, 3, periods=0.3, numerics={"dt": dt}, environment={"gravity": GRAVITY, "contact": {}},
               initial={"velocity": [0.0, 0.0, v0]})
    height = traj["r"][:, :, 2].mean(axis=1)
    assert height.max() == pytest.approx(v0 ** 2 / (2 * GRAVITY), rel=2e-3)
    airborne = np.flatnonzero(height > 0.0)
    landing = airborne[-1]
    t_land = np.interp(0.0, [height[landing + 1], height[landing]], [traj.t[landing + 1], traj.t[landing]])
    assert t_land == pytest.approx(2 * v0 / GRAVITY, rel=2e-3)
    in_flight = (traj.t > 0.02) & (traj.t < 2 * v0 / GRAVITY - 0.02)
    assert np.abs(traj["F"][in_flight]).max() < 1e-6   # no contact force while airborne
    # the contact never pulls, also at lift-off (the Kelvin–Voigt force went down to -9.9 g~ per length)
    assert traj["F"][:, :, 2].min() >= -1e-12


@pytest.mark.parametrize("solver", SOLVERS)
def test_friction_follows_the_actual_normal_force(solver):
    """A rod sliding sideways on the contact ground decelerates at μ_n N: pressed down by an extra
    load G (loads.gravity), N = g~ + G and the deceleration grows by (g~ + G)/g~."""
    mu, extra = 0.3, 5.0
    decelerations = []
    for press in (0.0, extra):
        traj = run(solver, 3, periods=0.3, numerics={"dt": 0.002}, ground={"kappa1": 1.0, "kappa2": mu * GRAVITY},
                   environment={"gravity": GRAVITY, "contact": {}}, loads={"gravity": [0.0, 0.0, -press]},
                   initial={"velocity": [0.0, 2.0, 0.0]})
        # from t = 0.1: the body starts at z = 0 and settles on the contact over ~10/sqrt(k) = 0.1
        decelerations.append(-fitted_acceleration(traj, 1, 0.1))
    assert decelerations[0] == pytest.approx(mu * GRAVITY, rel=2e-3)
    assert decelerations[1] == pytest.approx(mu * (GRAVITY + extra), rel=2e-3)


# -- contact at the surface (rolling, 3D) --------------------------------------------------------------

@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("rolling", [True, False])
def test_a_sliding_rod_ends_rolling_at_v0_over_1_plus_j_over_m_a2_or_stops_at_the_coulomb_distance(solver, rolling):
    mu, v0, radius = 0.3, 0.5, 0.05
    traj = run(solver, 3, periods=0.4, numerics={"dt": 0.002}, body={"radius": radius},
               ground={"kappa1": 1.0, "kappa2": mu * GRAVITY, "eps_v": 1e-4},
               environment={"gravity": GRAVITY, "contact": {"at_surface": rolling}},
               initial={"velocity": [0.0, v0, 0.0]})
    velocity = mean_velocity(traj)[:, 1]
    if rolling:   # J = a²/2 (a solid section): 2/3 v0, reached at t = v0/(3 μ g) = 0.056
        assert velocity[-1] == pytest.approx(v0 / (1 + 0.5), rel=2e-3)
        spin = traj["omega"][-1, :, 0].mean()
        assert velocity[-1] + radius * spin == pytest.approx(0.0, abs=1e-3 * v0)   # no slip at the contact
    else:         # stops after v²/(2 μ g) (at t ≈ 0.17), counted from t1 = 0.1, when the contact has
        # settled (the body starts at z = 0 and sinks to N = g, critically damped, over ~10/sqrt(k) = 0.1)
        first = np.searchsorted(traj.t, 0.1)
        travel = traj["r"][-1, :, 1].mean() - traj["r"][first, :, 1].mean()
        assert travel == pytest.approx(velocity[first] ** 2 / (2 * mu * GRAVITY), rel=2e-3)
        assert abs(velocity[-1]) < 1e-3 * v0


@pytest.mark.parametrize("solver", SOLVERS)
def test_lifting_one_end_moves_the_weight_off_the_ground_and_friction_follows(solver):
    """The head is lifted and dragged sideways (a prescribed end, velocity (0, 0.5, 0.5)) from a rod lying
    on the contact ground: most of the body leaves the ground, the ground carries a fraction of the
    weight (the end carries the rest), and the friction of the part still on the ground is μ times the
    actual normal force, not μ m g. (As nodes leave, the contact dashpot pulls for a moment, N < 0, and
    friction then acts with |N|: docs/environment.md §6, a limit of the Kelvin–Voigt contact.)"""
    from scipy.integrate import trapezoid

    mu = 0.3
    traj = run(solver, 3, periods=0.4, numerics={"N": 30, "dt": 0.005}, body={"EI": 2.0, "alpha": 0.2},
               ground={"kappa1": 1.0, "kappa2": mu * GRAVITY}, environment={"gravity": GRAVITY, "contact": {}},
               ends={"head": {"kind": "prescribed", "velocity": [0.0, 0.5, 0.5]}})
    later = traj.t >= 0.1
    force = traj["F"][later]
    normal = trapezoid(force[:, :, 2], traj.s, axis=1)
    pressing = trapezoid(np.abs(force[:, :, 2]), traj.s, axis=1)
    friction = trapezoid(np.linalg.norm(force[:, :, :2], axis=2), traj.s, axis=1)
    assert np.all(normal < 0.5 * GRAVITY) and np.all(normal > 0.1 * GRAVITY)   # the lifted end carries the rest
    np.testing.assert_allclose(friction, mu * pressing, rtol=1e-2)
    lifted = np.mean(force[:, :, 2] < 0.01 * GRAVITY, axis=1)
    assert lifted.min() > 0.5
