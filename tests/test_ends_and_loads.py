"""End conditions, loads, static solves and natural curvature (docs/theory/rod.md#theory-boundary-conditions, docs/theory/rod.md#theory-reference-solutions), with numbers.

Every reference below is computed here, independently of the solvers, or quoted
with its source:

* clamped rod under an end moment ``M0``: a circular arc of radius ``EI/M0``, a full
  circle at ``M0 = 2π EI/L`` (docs/theory/rod.md#theory-reference-solutions);
* planar cantilever with a dead tip load: the elastica ``EI θ'' = -P cos θ``, shot here
  with scipy, checked against the table of Mattiasson (1981), "Numerical results from
  large deflection beam and frame problems analysed by means of elliptic integrals",
  Int. J. Numer. Meth. Eng. 17, 145–153 (``u/L``, ``w/L`` at ``P L²/EI = 1, 2, 5, 10``);
* 45° bend cantilever of Bathe & Bolourchi (1979), "Large displacement analysis of
  three-dimensional beam structures", IJNME 14, 961–986: the same Kirchhoff rod shot
  here, and the published tip displacements of Bathe–Bolourchi (their shearable beam) and
  of the Kynema documentation (docs/sphinx/testing/curved.rst, Legendre spectral element,
  converged to 1e-14: (-23.646, 13.721, 53.578) in their frame);
* helix under a follower end moment (τ and b components): constant twist ``M_τ/GJ`` and
  curvature ``M_b/EI``; with ``GJ = EI`` the Darboux vector is constant, so the shape is
  the constant-Darboux helix;
* pinned–pinned beam: ``ω_k = (kπ)² sqrt(EI/m L⁴)``; pinned–free string under a dead
  axial end force ``T0`` with bending: ``a³ tan a = b³ tanh b``, ``b² - a² = T0/EI``,
  ``ω = sqrt(EI/m) a b`` (derived in :func:`tensioned_frequencies`);
* a prescribed oscillating end: the energy balance with the end's work closes at second
  order;
* gravity: free fall ``g t²/2``; a cantilever under its own weight ``q L⁴/(8 EI)``.

Solvers: the planar and 3D box methods everywhere, the planar FEM (marked ``fem``)
wherever the case is planar, and the 3D FEM when it exists. Planar cases run in
3D reproduce the planar box to round-off.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp, trapezoid
from scipy.optimize import brentq, curve_fit, fsolve

from fem_rod.cli import main
from fem_rod.observables import energy_budget
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.scene import SceneError, scene_from_dict
from fem_rod.solvers.box import planar_equations as eq2
from fem_rod.solvers.box import spatial_equations as eq3
from tests.conftest import SCENES, box_jacobians, make_scene, needs_dolfinx

FEM = pytest.param(("fem", 2), marks=[pytest.mark.fem, needs_dolfinx], id="fem-2d")
FEM_3D = pytest.param(("fem", 3), marks=[pytest.mark.fem, needs_dolfinx], id="fem-3d")
PLANAR = [pytest.param(("box", 2), id="box-2d"), pytest.param(("box", 3), id="box-3d"), FEM, FEM_3D]
SPATIAL = [pytest.param(("box", 3), id="box-3d"), FEM_3D]
# Static nodal convergence order: the box method is second order; the FEM (P1 with the
# geodesic rotation between nodes, DG0 force) is superconvergent at the nodes, fourth order.
NODAL_ORDER = {"box": 2.0, "fem": 4.0}


def solve(case, overrides=(), **sections):
    """Run a scene (dict sections) with ``case = (solver, dim)``; the trajectory and the scene."""
    solver, dim = case
    scene = make_scene([*overrides, f"dim={dim}"], **sections)
    result = simulate(scene, solver)
    assert result.completed, result.message
    return result.trajectory, scene


def fitted_order(sizes, errors):
    return -np.polyfit(np.log(sizes), np.log(errors), 1)[0]


# -- the new box rows: Jacobians --------------------------------------------------------------

def fd_jacobian_error(assemble, y, args, par, bands):
    """max |J - J_fd| / max |J_fd| of a box assembly (LAPACK band layout)."""
    jac, fd = box_jacobians(assemble, y, args, par, bands)
    return np.abs(jac - fd).max() / np.abs(fd).max()


@pytest.mark.parametrize("kinematic", [0.0, 1.0])
@pytest.mark.parametrize("static", [0.0, 1.0])
def test_end_gravity_and_static_rows_have_exact_jacobians(kinematic, static):
    """Planar (analytic) and 3D (complex step) Jacobians of end rows, gravity and static rows vs differences."""
    rng = np.random.default_rng(7)
    n = 6
    for eq in (eq2, eq3):
        y = rng.normal(size=(n, eq.N_FIELDS))
        if eq is eq3:
            y[:, eq.BETA] += [1.5, 0.0, 0.0, 0.0]
            args = (rng.normal(size=(n, eq.N_FIELDS)), 0.01 * rng.normal(size=n),
                    y[None, :, eq.BETA] + 0.1 * rng.normal(size=(2, n, 4)), np.array([-60.0, 15.0]),
                    rng.normal(size=n), rng.normal(size=(n, 3)), rng.normal(size=(n - 1, 3)))
        else:
            args = (rng.normal(size=(n, eq.N_FIELDS)), 0.01 * rng.normal(size=n), rng.normal(size=n),
                    rng.normal(size=n - 1))
        par = np.zeros(eq.N_PARAMS)
        par[[eq.P_DS, eq.P_C0, eq.P_MASS]] = 1 / (n - 1), 37.0, 1.0
        par[[eq.P_COMPLIANCE, eq.P_EI, eq.P_ALPHA]] = 0.02, 2.0, 0.3
        par[[eq.P_PT, eq.P_PQ, eq.P_STATIC, eq.P_GRAVITY, eq.P_GX, eq.P_GY]] = 3, 2, static, 1.0, 0.4, -1.3
        if eq is eq3:
            par[[eq.P_GJ, eq.P_ROTARY, eq.P_GZ]] = 1.3, 0.05, 0.7
        for hold, base in ((0.0, eq.P_TAIL), (1.0, eq.P_HEAD)):
            spec = par[base:base + eq.N_END]
            spec[:] = rng.normal(size=eq.N_END)
            spec[eq.E_KINEMATIC], spec[eq.E_GLOBAL] = kinematic, 1.0
            if eq is eq3:
                spec[eq.E_HOLD], spec[eq.E_MOMENT_GLOBAL] = hold, 1.0
            else:
                spec[eq.E_HOLD_ANGLE] = hold
        assert fd_jacobian_error(eq.assemble, y, args, par, eq.BANDS) < 1e-8, eq.__name__


# -- clamped rod under an end moment: circular arcs -------------------------------------------

@pytest.mark.compat
@pytest.mark.parametrize("load", ["follower", "dead"])
@pytest.mark.parametrize("case", PLANAR)
def test_end_moment_rolls_a_clamped_rod_into_arcs_up_to_a_full_circle(case, load):
    """M0 = 2π EI/L in 20 load steps: every recorded λ is an arc of radius EI/(λ M0); tip error vs exact.

    Box: second order in N (the arc's curvature is exact; the position rows of the static
    solve carry O(Δs²)). FEM: fourth order at the nodes (the curvature is exact, only the
    quadrature of τ(θ) errs).
    """
    errors, tips = [], []
    sizes = np.array([11, 21, 41])
    for n_nodes in sizes:
        traj, _ = solve(case, body={"EI": 1.0, "inextensible": True},
                        ends={"tail": "clamped", "head": {"moment": [0.0, 0.0, 2 * np.pi], "load": load}},
                        run={"mode": "static", "load_steps": 20}, numerics={"N": int(n_nodes)})
        curvature = 2 * np.pi * traj.t[1:]
        exact = np.column_stack([np.sin(curvature) / curvature, (1 - np.cos(curvature)) / curvature])
        errors.append(np.abs(traj["r"][1:, -1, :2] - exact).max())
        tips.append(traj["r"][-1, -1])
        assert np.allclose(traj["r"][:, :, 2], 0.0, atol=1e-12)
        assert np.abs(traj["r"][:, 0]).max() < 1e-15          # the clamp holds the tail at the origin
    order = fitted_order(sizes - 1, errors)
    if case[0] == "box":
        assert errors[-1] < 2.5e-3 and order == pytest.approx(2.0, abs=0.1), (errors, order)
    else:   # measured in 3D: 2.9e-6, 1.8e-7, 1.1e-8
        assert errors[-1] < 2e-8 and order == pytest.approx(4.0, abs=0.2), (errors, order)


# -- planar cantilever with a tip load: the elastica --------------------------------------------

MATTIASSON = {1.0: (0.05643, 0.30172), 2.0: (0.16064, 0.49346), 5.0: (0.38763, 0.71379), 10.0: (0.55500, 0.81061)}


def elastica_tip(load):
    """(u/L, w/L) of a clamped inextensible cantilever under a dead tip load P L²/EI = ``load`` (shooting)."""
    def rhs(s, y):   # θ, θ', x, y with θ measured downwards
        return [y[1], -load * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    def shoot(slope):
        return solve_ivp(rhs, (0.0, 1.0), [0.0, slope, 0.0, 0.0], rtol=1e-12, atol=1e-12).y[:, -1]

    slope = brentq(lambda c: shoot(c)[1], 0.0, load)
    _, _, x, y = shoot(slope)
    return 1.0 - x, y


def test_elastica_shooting_reproduces_mattiassons_table():
    for load, published in MATTIASSON.items():
        assert elastica_tip(load) == pytest.approx(published, abs=5e-6)


@pytest.mark.parametrize("case", PLANAR)
def test_cantilever_tip_load_matches_the_elastica(case):
    """Load steps λ = 0.1 … 1 of P L²/EI = 10; compared at P L²/EI = 1, 2, 5, 10 (N = 41).

    Tolerance: 2e-4 L for the box (measured 1.5e-4 at P L²/EI = 10, second order in N),
    2e-5 L for the FEM (measured 4e-6).
    """
    traj, _ = solve(case, body={"EI": 1.0, "inextensible": True},
                    ends={"tail": "clamped", "head": {"force": [0.0, -10.0, 0.0]}},
                    run={"mode": "static", "load_steps": 10}, numerics={"N": 41})
    tolerance = 2e-4 if case[0] == "box" else 2e-5
    for load in MATTIASSON:
        k = int(round(load))
        tip = traj["r"][k, -1]
        assert traj.t[k] == pytest.approx(load / 10)
        u, w = elastica_tip(load)
        assert abs(1.0 - tip[0] - u) < tolerance and abs(-tip[1] - w) < tolerance, (load, tip, u, w)


# -- 3D cantilevers: the Bathe–Bolourchi bend and a helix ---------------------------------------

def skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def clamped_rod(stiffness, natural, force=np.zeros(3), moment=np.zeros(3), follower=False, compliance=0.0,
                tip_guess=np.array([1.0, 0.0, 0.0])):
    """Tip of a clamped Kirchhoff rod (length 1, tail frame = identity) by shooting on the tail moment.

    Balance with a dead tip force ``F`` (global, so the internal force is ``F`` everywhere):
    ``r' = (1 + F·τ compliance) τ``, ``R' = R [K⁻¹ Rᵀ m + Ω0]×``, ``m' = -r' × F``, and at the tip
    ``m = M`` (dead) or ``Rᵀ m = M`` (follower). The first guess of the tail moment is the
    rigid-body balance ``M + r_tip × F`` with the tip at ``tip_guess``.
    """
    def rhs(s, y):
        rotation, m = y[3:12].reshape(3, 3), y[12:]
        darboux = rotation.T @ m / stiffness + natural
        tangent = rotation[:, 0]
        dr = (1.0 + compliance * force @ tangent) * tangent
        return np.concatenate([dr, (rotation @ skew(darboux)).ravel(), -np.cross(dr, force)])

    def end(m0):
        return solve_ivp(rhs, (0.0, 1.0), np.concatenate([np.zeros(3), np.eye(3).ravel(), m0]),
                         rtol=1e-12, atol=1e-12).y[:, -1]

    def mismatch(m0):
        y = end(m0)
        tip_moment = y[3:12].reshape(3, 3).T @ y[12:] if follower else y[12:]
        return tip_moment - moment

    m0 = fsolve(mismatch, moment + np.cross(tip_guess, force), xtol=1e-13)
    assert np.abs(mismatch(m0)).max() < 1e-9
    return end(m0)[:3]


BEND_RADIUS, BEND_LENGTH = 100.0, 100.0 * np.pi / 4          # inches
BEND_EI, BEND_EA, BEND_LOAD = 1e7 / 12, 1e7, 600.0            # lb in², lb, lb
BEND_PUBLISHED = {   # tip displacement, inches, in our frame (bend along x turning to +y, load +z)
    "Kynema LSFE": np.array([-23.646, -13.721, 53.578]),     # their (u1, u2, u3) = (x, -y, z) here
    "Bathe-Bolourchi 1979": np.array([-23.5, -13.4, 53.4]),  # as quoted, (-13.4, 53.4, -23.5) = our (y, z, x)
}


@pytest.mark.parametrize("case", SPATIAL)
def test_bathe_bolourchi_bend_tip(case):
    """45° bend, GJ = EI, 600 lb out of plane (demos/scenes/bent_cantilever_3d.toml).

    Against the same rod shot here (Kirchhoff's moment balance): 2e-4 of the tip displacement
    at N = 41 (measured: box 1.2e-4, second order; FEM 4e-8, fourth order). Against the literature, whose beams are shearable and
    discretised differently: Kynema's converged value differs from the unshearable rod
    by 0.2 % (0.09, 0.12, 0.11 in), more than shear accounts for (kGA = 4.17e6 moves our
    shooting by < 0.01 in), so the honest tolerance is 0.25 in per component; likewise
    for Bathe–Bolourchi's 1979 numbers (three digits, shearable).
    """
    scene = load_scene(SCENES / "bent_cantilever_3d.toml")
    force = np.array(scene.ends.head.force)
    start = BEND_RADIUS / BEND_LENGTH * np.array([np.sin(np.pi / 4), 1 - np.cos(np.pi / 4), 0.0])
    exact = clamped_rod(np.array([1.0, 1.0, 1.0]), np.array(scene.body.natural_curvature), force=force,
                        compliance=1.0 / scene.body.EA, tip_guess=start)
    exact_inches = (exact - start) * BEND_LENGTH
    errors = []
    for n_nodes in (21, 41):
        # the shooting integrates Kirchhoff's balance m' = -r' × F (the scene's default, Tjavaras's
        # (1+ε)³, moves the converged tip by 1.6e-3 in at this EA)
        traj, _ = solve(case, [f"N={n_nodes}", "body.moment_balance=kirchhoff"], **_scene_sections(scene))
        assert np.allclose(traj["r"][0, -1], start, atol=1e-12)
        tip_inches = (traj["r"][-1, -1] - traj["r"][0, -1]) * BEND_LENGTH
        errors.append(np.abs(tip_inches - exact_inches).max())
    assert errors[-1] < 2e-4 * np.linalg.norm(exact_inches)
    assert np.log2(errors[0] / errors[1]) == pytest.approx(NODAL_ORDER[case[0]], abs=0.3), errors
    for source, published in BEND_PUBLISHED.items():
        assert np.abs(tip_inches - published).max() < 0.25, (source, tip_inches)


def _scene_sections(scene):
    data = scene.model_dump(exclude={"scales"})
    data.pop("dim")
    return data


@pytest.mark.parametrize("case", SPATIAL)
@pytest.mark.parametrize("torsion", [1.0, 0.6])
def test_follower_end_moment_rolls_a_helix(case, torsion):
    """Follower moment (M_τ, 0, M_b) = (2, 0, 4): twist M_τ/GJ and curvature M_b/EI along the whole rod.

    The tip against the shooting of the same rod (second order in N for the box, fourth for
    the FEM). Twist and curvature magnitude are exactly constant (m is constant, and
    (KΩ)·(Ω × τ) = 0): the box method keeps them to round-off; the FEM's sampled values
    (DG0 curvature averaged at the nodes) to round-off when GJ = EI (then Ω is constant)
    and to second order otherwise.
    """
    twist, bend = 2.0, 4.0
    exact = clamped_rod(np.array([torsion, 1.0, 1.0]), np.zeros(3), moment=np.array([twist, 0.0, bend]),
                        follower=True)
    errors, strain_errors = [], []
    for n_nodes in (11, 21, 41):
        traj, _ = solve(case, body={"EI": 1.0, "GJ": torsion, "inextensible": True},
                        ends={"tail": "clamped", "head": {"moment": [twist, 0.0, bend], "load": "follower"}},
                        run={"mode": "static", "load_steps": 10}, numerics={"N": n_nodes})
        tangent, darboux = traj["tangent"][-1], traj["Omega"][-1]
        along = np.einsum("ij,ij->i", darboux, tangent)
        across = np.linalg.norm(darboux - along[:, None] * tangent, axis=1)
        strain_errors.append(max(np.abs(along - twist / torsion).max(), np.abs(across - bend).max()))
        errors.append(np.abs(traj["r"][-1, -1] - exact).max())
    if case[0] == "box" or torsion == 1.0:
        assert max(strain_errors) < 1e-10, strain_errors
    else:   # the FEM's sampled twist and curvature converge at second order
        assert strain_errors[-1] < 1e-3 and fitted_order([10, 20, 40], strain_errors) == pytest.approx(
            2.0, abs=0.1), strain_errors
    assert errors[-1] < 2e-3 and fitted_order([10, 20, 40], errors) == pytest.approx(
        NODAL_ORDER[case[0]], abs=0.15), errors
    if case[0] == "fem":   # measured: 9.0e-9 (GJ = EI, the exact helix), 8.6e-7 (GJ = 0.6 EI)
        assert errors[-1] < (2e-8 if torsion == 1.0 else 2e-6), errors


# -- pinned and prescribed ends ----------------------------------------------------------------

def modal_frequency(traj, shape, guess):
    """Angular frequency of the lateral velocity projected on ``shape`` (a damped-cosine fit)."""
    modal = trapezoid(traj["V"][:, :, 1] * shape, traj.s, axis=1)
    damped = lambda t, a, rate, w, phase: a * np.exp(-rate * t) * np.cos(w * t + phase)  # noqa: E731
    (_, _, w, _), _ = curve_fit(damped, traj.t[2:], modal[2:], p0=[np.abs(modal).max(), 0.0, guess, 0.0])
    return w


@pytest.mark.parametrize("case", PLANAR)
@pytest.mark.parametrize("mode", [1, 2])
def test_pinned_pinned_beam_frequencies(case, mode):
    """ω_k = (kπ)² sqrt(EI/m) (N = 51, dt = T/100, BDF2; measured errors ≤ 1.3e-3); the ends stay put.

    The free–free mode profile starts it (its ends are cut to rest on the first step);
    the projection on sin(kπ s) isolates mode k. EA = 1e4: an inextensible straight rod
    between two pins has an undetermined tension (a singular system, correctly).
    """
    omega = (mode * np.pi) ** 2
    period = 2 * np.pi / omega
    traj, _ = solve(case, body={"EI": 1.0, "EA": 1e4}, ends={"tail": "pinned", "head": "pinned"},
                    initial={"mode": mode, "mode_velocity": 1e-4}, numerics={"N": 51, "dt": period / 100},
                    run={"periods": 3 * period})
    assert modal_frequency(traj, np.sin(mode * np.pi * traj.s), omega) == pytest.approx(omega, rel=3e-3)
    for node, where in ((0, 0.0), (-1, 1.0)):
        assert np.abs(traj["r"][:, node] - [where, 0.0, 0.0]).max() < 1e-9


def tensioned_frequencies(EI, T0, count):
    """(a_k, b_k, ω_k) of a rod pinned at s = 0, free at s = 1 under a dead axial end force T0.

    m w_tt = T0 w'' - EI w''''; w = w'' = 0 at 0; w'' = 0 and T0 w' - EI w''' = 0 (no lateral
    end force) at 1. Modes w = sin(a x) + C sinh(b x) with b² - a² = T0/EI and ω² = EI a² b²;
    the end conditions give a³ sin a cosh b = b³ cos a sinh b.
    """
    def characteristic(a):
        b = np.sqrt(a * a + T0 / EI)
        return a ** 3 * np.sin(a) - b ** 3 * np.cos(a) * np.tanh(b)

    grid = np.linspace(1e-3, 4 * np.pi * count, 20000)
    values = characteristic(grid)
    roots = [brentq(characteristic, grid[i], grid[i + 1]) for i in np.flatnonzero(np.diff(np.sign(values)))]
    a = np.array(roots[:count])
    b = np.sqrt(a * a + T0 / EI)
    return a, b, np.sqrt(EI) * a * b


@pytest.mark.parametrize("case", PLANAR)
def test_string_under_a_dead_end_force(case):
    """Pinned tail, dead force T0 = 20 EI/L² along the rod at the free head (inextensible).

    The tension is T0 everywhere (to 1e-7); the first two lateral frequencies are the
    tensioned beam's of :func:`tensioned_frequencies` (7.266 and 27.44; the string alone
    would give 7.025 and 21.07) within 2e-3 (measured ≤ 1.3e-3).
    """
    EI, T0 = 1.0, 20.0
    a, b, omegas = tensioned_frequencies(EI, T0, 2)
    for k in range(2):
        period = 2 * np.pi / omegas[k]
        traj, _ = solve(case, body={"EI": EI, "inextensible": True},
                        ends={"tail": "pinned", "head": {"force": [T0, 0.0, 0.0]}},
                        initial={"mode": 1, "mode_velocity": 1e-4}, numerics={"N": 51, "dt": period / 100},
                        run={"periods": 3 * period})
        shape = np.sin(a[k] * traj.s) + a[k] ** 2 * np.sin(a[k]) / (b[k] ** 2 * np.sinh(b[k])) * np.sinh(b[k] * traj.s)
        assert modal_frequency(traj, shape, omegas[k]) == pytest.approx(omegas[k], rel=2e-3)
        tension = np.einsum("ij,ij->i", traj["T"][-1], traj["tangent"][-1])
        assert np.abs(tension[1:-1] - T0).max() < 1e-7


DRIVE_AMPLITUDE, DRIVE_FREQUENCY = 0.05, 1.5


def driven_rod(case, n_nodes, hold):
    """Tail prescribed at 0.05 sin(2π 1.5 t) across the rod (a moving clamp or pin), head free, one period.

    The rod starts with the tail's initial velocity (so the start is smooth); α = 0.05,
    inextensible, Kirchhoff moment balance (whose energy balance is exact).
    """
    return solve(case, body={"EI": 1.0, "inextensible": True, "alpha": 0.05, "moment_balance": "kirchhoff"},
                 initial={"velocity": [0.0, 2 * np.pi * DRIVE_FREQUENCY * DRIVE_AMPLITUDE]},
                 ends={"tail": {"kind": "prescribed", "amplitude": [0.0, DRIVE_AMPLITUDE, 0.0],
                                "frequency": DRIVE_FREQUENCY, "hold_orientation": hold}},
                 numerics={"N": n_nodes, "dt": 0.044 / (n_nodes - 1), "scheme": "bdf2"}, run={"periods": 1.0})


@pytest.mark.compat
@pytest.mark.parametrize("case", [pytest.param(("box", 2), id="box-2d"), pytest.param(("box", 3), id="box-3d")])
@pytest.mark.parametrize("hold", [True, False])
def test_prescribed_end_drives_the_rod_and_the_energy_balance_closes(case, hold):
    """Work of the moving end = ΔE + damping, to second order under joint refinement (N, Δt).

    Measured residuals 2.5e-3, 6.4e-4, 1.6e-4 (clamp) of an end work 0.089; the end
    follows its prescription exactly.
    """
    residuals = []
    for n_nodes in (11, 21, 41):
        traj, scene = driven_rod(case, n_nodes, hold)
        tail = DRIVE_AMPLITUDE * np.sin(2 * np.pi * DRIVE_FREQUENCY * traj.t)
        assert np.abs(traj["r"][:, 0, 1] - tail).max() < 1e-12 and np.abs(traj["r"][:, 0, 0]).max() < 1e-12
        budget = energy_budget(traj, scene)
        assert budget.end_work[-1] > 0.08
        residuals.append(budget.residual[-1])
    assert abs(residuals[-1]) < 3e-3 * budget.end_work[-1]
    assert fitted_order([10, 20, 40], np.abs(residuals)) == pytest.approx(2.0, abs=0.1), residuals


@needs_dolfinx
@pytest.mark.fem
def test_fem_and_box_agree_on_the_driven_rod():
    """No exact solution: the two planar solvers' tips converge to one limit (gap shrinking ≥ 3× per halving)."""
    gaps = []
    for n_nodes in (21, 41):
        tips = [driven_rod((solver, 2), n_nodes, True)[0]["r"][:, -1] for solver in ("box", "fem")]
        gaps.append(np.abs(tips[0] - tips[1]).max())
    assert gaps[1] < 1e-3 and gaps[0] / gaps[1] > 3.0, gaps


# -- gravity ---------------------------------------------------------------------------------

@pytest.mark.parametrize("case", PLANAR)
def test_free_rod_falls_with_g_t_squared_over_two(case):
    """No ground: the centre of mass moves as v0 t + g t²/2 and the rod stays straight and unloaded.

    The velocity is exact; the position error is the backward-Euler start of BDF2,
    ``3/4 |g| Δt²`` (BE puts ``g Δt²`` where ``g Δt²/2`` belongs; BDF2 carries 3/2 of it).
    """
    gravity = [0.0, -2.0, 0.0] if case[1] == 2 else [0.0, 0.3, -2.0]
    dt = 0.01
    traj, _ = solve(case, body={"EI": 1.0}, loads={"gravity": gravity}, initial={"velocity": [0.5, 0.2]},
                    numerics={"N": 21, "dt": dt}, run={"periods": 1.0})
    v0 = np.array([0.5, 0.2, 0.0])
    centre = trapezoid(traj["r"], traj.s, axis=1)
    velocity = trapezoid(traj["V"], traj.s, axis=1)
    assert np.abs(velocity - (v0 + np.outer(traj.t, gravity))).max() < 1e-12
    error = np.abs(centre - centre[0] - np.outer(traj.t, v0) - 0.5 * np.outer(traj.t ** 2, gravity)).max()
    assert error == pytest.approx(0.75 * np.abs(gravity).max() * dt ** 2, rel=1e-6)
    assert np.abs(traj["Omega"]).max() < 1e-10 and np.abs(traj["T"]).max() < 1e-10


@pytest.mark.compat
@pytest.mark.parametrize("case", PLANAR)
def test_cantilever_under_its_own_weight(case):
    """q L⁴/(8 EI) = 1e-3: the tip deflection within 1e-5 (box, N = 21: measured 8e-7, the
    nonlinear correction) or 5e-4 (FEM, N = 41: measured 2.1e-4, second order)."""
    q = 8e-3
    relative = []
    for n_nodes in (21, 41):
        traj, _ = solve(case, body={"EI": 1.0, "inextensible": True}, loads={"gravity": [0.0, -q, 0.0]},
                        ends={"tail": "clamped"}, run={"mode": "static", "load_steps": 1}, numerics={"N": n_nodes})
        relative.append(-traj["r"][-1, -1, 1] / (q / 8) - 1)
    if case[0] == "box":
        assert abs(relative[0]) < 1e-5
    else:
        assert abs(relative[1]) < 5e-4 and relative[0] / relative[1] == pytest.approx(4.0, rel=0.1)


# -- natural curvature ------------------------------------------------------------------------

@pytest.mark.parametrize("case", PLANAR)
def test_natural_shape_is_a_state_of_rest(case):
    """A free rod started in its stress-free shape (an arc of 3 rad) stays there with no force or moment (to
    round-off in the box, whose discrete arc is an exact equilibrium; to 1e-5 in the FEM)."""
    kappa0 = [0.0, 0.0, 3.0]
    traj, scene = solve(case, body={"EI": 1.0, "natural_curvature": kappa0}, initial={"shape": "natural"},
                        numerics={"N": 21, "dt": 0.01}, run={"periods": 0.5})
    tolerance = 1e-12 if case[0] == "box" else 1e-5
    assert np.abs(traj["V"]).max() < tolerance and np.abs(traj["M"]).max() < tolerance
    assert np.abs(traj["r"][-1] - traj["r"][0]).max() < tolerance
    # The box's centreline is its chord polygon (O(Δs²): 6e-4 here), the FEM's the nodes of the exact arc.
    tip = traj["r"][0, -1]
    exact = [np.sin(3.0) / 3.0, (1 - np.cos(3.0)) / 3.0]
    assert tip[:2] == pytest.approx(exact, abs=1e-3 if case[0] == "box" else 1e-12)


@pytest.mark.parametrize("case", PLANAR)
def test_natural_curvature_and_end_moment_add(case):
    """Straight clamped start, Ω0 = 2 and an end moment 1.5 EI: the static shape is an arc of curvature 3.5."""
    traj, _ = solve(case, body={"EI": 1.0, "natural_curvature": [0.0, 0.0, 2.0], "inextensible": True},
                    ends={"tail": "clamped", "head": {"moment": [0.0, 0.0, 1.5]}},
                    run={"mode": "static", "load_steps": 5}, numerics={"N": 41})
    for k, lam in enumerate(traj.t[1:], start=1):
        curvature = 2.0 + 1.5 * lam
        # the 3D FEM's Newton stops at a relative residual of 1e-9: 2e-9 measured
        assert np.abs(np.einsum("ij,j->i", traj["Omega"][k], [0, 0, 1]) - curvature).max() < (
            1e-8 if case == ("fem", 3) else 1e-9)
        exact = [np.sin(curvature) / curvature, (1 - np.cos(curvature)) / curvature]
        assert traj["r"][k, -1, :2] == pytest.approx(exact, abs=1e-3 if case[0] == "box" else 1e-7)


@pytest.mark.parametrize("case", SPATIAL)
def test_natural_helix_released_from_a_straight_clamped_start(case):
    """Ω0 = (1.5, -0.5, 2.5): a clamped straight rod curls into its constant-Darboux helix (static solve)."""
    natural = np.array([1.5, -0.5, 2.5])
    exact = clamped_rod(np.array([0.8, 1.0, 1.0]), natural)
    errors = []
    for n_nodes in (21, 41):
        traj, _ = solve(case, body={"EI": 1.0, "GJ": 0.8, "natural_curvature": list(natural), "inextensible": True},
                        ends={"tail": "clamped"}, run={"mode": "static", "load_steps": 4}, numerics={"N": n_nodes})
        errors.append(np.abs(traj["r"][-1, -1] - exact).max())
        assert np.abs(np.linalg.norm(traj["Omega"][-1], axis=1) - np.linalg.norm(natural)).max() < 1e-9
    assert errors[1] < 1e-3 and np.log2(errors[0] / errors[1]) == pytest.approx(NODAL_ORDER[case[0]], abs=0.15), errors


# -- planar scenes in 3D ----------------------------------------------------------------------

PLANAR_CASES = {
    "end moment": dict(body={"EI": 1.0, "inextensible": True}, run={"mode": "static", "load_steps": 8},
                       ends={"tail": "clamped", "head": {"moment": [0.0, 0.0, 5.0], "load": "follower"}}),
    "tip load": dict(body={"EI": 1.0, "EA": 300.0}, run={"mode": "static", "load_steps": 5},
                     ends={"tail": "clamped", "head": {"force": [1.0, -4.0, 0.0], "load": "follower"}}),
    "pinned pair, static": dict(body={"EI": 1.0, "EA": 50.0}, run={"mode": "static", "load_steps": 4},
                                ends={"tail": {"kind": "pinned", "moment": [0.0, 0.0, -0.5]},
                                      "head": {"kind": "pinned", "position": [0.9, 0.2, 0.0]}}),
    "string": dict(body={"EI": 1.0, "EA": 1e3, "alpha": 0.01}, initial={"mode": 2, "mode_velocity": 0.1},
                   ends={"tail": "pinned", "head": {"force": [5.0, 1.0, 0.0]}}, run={"periods": 0.3}),
    "moving clamp": dict(body={"EI": 2.0, "alpha": 0.1}, run={"periods": 0.3},
                         ends={"head": {"kind": "prescribed", "velocity": [0.0, 0.5, 0.0],
                                        "amplitude": [0.1, 0.0, 0.0], "frequency": 2.0}}),
    "free fall": dict(body={"EI": 1.0}, loads={"gravity": [0.0, -2.0, 0.0]}, initial={"velocity": [0.5, 0.2]},
                      run={"periods": 0.3}),
    "own weight": dict(body={"EI": 1.0, "inextensible": True}, loads={"gravity": [0.2, -3.0, 0.0]},
                       ends={"tail": "clamped"}, run={"mode": "static", "load_steps": 3}),
    "pinned pair, vibrating": dict(body={"EI": 1.0, "EA": 1e4}, ends={"tail": "pinned", "head": "pinned"},
                                   initial={"mode": 1, "mode_velocity": 0.05}, run={"periods": 0.3}),
    "moving pin": dict(body={"EI": 1.0, "inextensible": True, "alpha": 0.05},
                       ends={"tail": {"kind": "prescribed", "amplitude": [0.0, 0.05, 0.0], "frequency": 1.5,
                                      "hold_orientation": False}}, run={"periods": 0.3}),
    "heavy natural arc": dict(body={"EI": 1.0, "natural_curvature": [0.0, 0.0, 2.0]}, initial={"shape": "natural"},
                              loads={"gravity": [0.3, -1.0, 0.0]}, ends={"tail": "clamped"}, run={"periods": 0.3}),
}


SOLVERS = ["box", pytest.param("fem", marks=[pytest.mark.fem, needs_dolfinx])]


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("name", PLANAR_CASES)
def test_planar_cases_run_in_3d_reproduce_the_planar_solver(name, solver):
    """Same solver, dim = 2 against dim = 3: every sampled field to Newton's tolerance.

    1e-9 relative. Both Newton tests leave the state an order of convergence below newton_tol
    (the box tests the step it took, the FEM takes the step it tested), so positions agree far
    better (FEM measured ≤ 7e-11); the FEM's velocity (a BDF rate, × 1/Δt), force (× EA) and
    moment carry that up to 1.5e-8 (measured), so they get 5e-8.
    """
    sections = {"numerics": {"N": 21, "dt": 0.01}, **PLANAR_CASES[name]}
    planar, _ = solve((solver, 2), **sections)
    spatial, _ = solve((solver, 3), **sections)
    for field in ("r", "V", "T", "M", "Omega"):
        tolerance = 5e-8 if solver == "fem" and field != "r" else 1e-9
        assert np.abs(planar[field] - spatial[field]).max() < tolerance * max(1.0, np.abs(planar[field]).max()), field


PLANAR_DEMOS = {"nominal": ("stride", "efficiency", "shape_ratio", "max_curvature"),
                "cantilever_end_moment": ("tip_position",), "cantilever_tip_load": ("tip_position",)}


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("name", PLANAR_DEMOS)
def test_planar_demo_scenes_run_with_dim_3_give_the_planar_results(name, solver, capsys):
    """``fem-rod run SCENE --set dim=3`` against the same command in 2D (the crawler for two periods)."""
    results = {}
    for dim in (2, 3):
        args = ["run", str(SCENES / f"{name}.toml"), "--solver", solver, "--json", "--set", f"dim={dim}"]
        if name == "nominal":
            args += ["--periods", "2", "--set", "run.measure_periods=1"]
        assert main(args) == 0
        results[dim] = json.loads(capsys.readouterr().out)
    for key in PLANAR_DEMOS[name]:
        assert np.asarray(results[3][key]) == pytest.approx(np.asarray(results[2][key]), rel=1e-9, abs=1e-11), key
    if name == "nominal":
        assert results[3]["stride_per_period"] == pytest.approx(results[2]["stride_per_period"], rel=1e-9)


def test_two_pinned_ends_in_a_static_solve_hold_both_positions():
    """Static: the velocity slots carry the position, so both pins are exact (and the rod is stretched)."""
    traj, _ = solve(("box", 2), numerics={"N": 21}, **PLANAR_CASES["pinned pair, static"])
    assert np.abs(traj["r"][-1, 0]).max() < 1e-12
    assert traj["r"][-1, -1] == pytest.approx([0.9, 0.2, 0.0], abs=1e-12)
    assert np.all(traj["r"][:, -1, 0] <= 1.0 + 1e-12)   # the head moves in from s = 1 with λ


# -- refusals and the command line ---------------------------------------------------------------

@pytest.mark.parametrize("sections,field", [
    (dict(ground={"kappa2": 1.0}, run={"mode": "static"}), "ground"),
    (dict(actuation={"amplitude": 1.0}, run={"mode": "static"}), "actuation"),
    (dict(initial={"velocity": [1.0, 0.0]}, run={"mode": "static"}, ends={"tail": "clamped"}), "initial"),
    (dict(ends={"tail": {"kind": "prescribed", "amplitude": [0, 0.1, 0], "frequency": 1.0}},
          run={"mode": "static"}), "ends.tail.amplitude"),
    (dict(ends={"head": {"kind": "pinned", "position": [2.0, 0.0, 0.0]}}), "ends.head.position"),
    (dict(ends={"head": {"force": [0.0, 0.0, 1.0]}}), "ends.head.force"),
    (dict(ends={"head": {"moment": [1.0, 0.0, 0.0]}}), "ends.head.moment"),
    (dict(loads={"gravity": [0.0, 0.0, -1.0]}), "loads.gravity"),
    (dict(loads={"gravity": [0.0, -1.0, 0.0]}, ground={"kappa2": 1.0}, dim=3), "loads.gravity"),
])
@pytest.mark.parametrize("solver", SOLVERS)
def test_impossible_combinations_are_refused_naming_the_field(sections, field, solver):
    """Refused on every path: by the loader, and by the solver for a scene built without it."""
    dim = sections.pop("dim", 2)
    table = {"units": "dimensionless", "dim": dim, **sections}
    with pytest.raises(SceneError, match=field.replace(".", r"\.")):
        make_scene([f"dim={dim}"], **sections)
    with pytest.raises(SceneError, match=field.replace(".", r"\.")):
        make_solver(solver, scene_from_dict(table))


@pytest.mark.parametrize("name,tip", [("cantilever_end_moment", [0.0, 0.0, 0.0]),
                                      ("cantilever_tip_load", [1 - 0.55500, -0.81061, 0.0]),
                                      ("bent_cantilever_3d", None)])
def test_demo_scenes_run_from_the_command_line(name, tip, tmp_path, capsys):
    scene = str(SCENES / f"{name}.toml")
    assert main(["run", scene, "--json", "--out", str(tmp_path), "--vtk"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["mode"] == "static" and data["load_factor"] == 1.0 and data["stride"] is None
    assert data["efficiency"] is None and data["steady"] is False and (tmp_path / "vtk" / "body.pvd").exists()
    if tip is not None:
        assert data["tip_position"] == pytest.approx(tip, abs=2.5e-3)
    else:
        inches = np.array(data["tip_displacement"]) * BEND_LENGTH
        assert np.abs(inches - BEND_PUBLISHED["Bathe-Bolourchi 1979"]).max() < 0.25
    assert main(["run", scene, "--quiet"]) == 0
    assert "static solve" in capsys.readouterr().out
