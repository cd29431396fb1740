"""Rigid obstacles (docs/obstacles.md): the scene model and lattices, the contact law (numba and
numpy versions against each other, against its potential and against finite differences), the
cKDTree index against brute force, and the checks before the solve (overlap, initial penetration)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from fem_rod.physics import obstacles as law_module
from fem_rod.constants import N_RECORD, PEG, R_FRICTION, R_KIND, R_RADIUS, WALL, X_CUT
from fem_rod.physics.obstacles import (ObstacleIndex, contact_force, contact_range, force_and_slopes,
                                       law_parameters, nodal_force, obstacle_force, pair_forces,
                                       softplus_integral)
from fem_rod.physics.obstacle_set import expand, lattice_centres
from fem_rod.scene.obstacles import Lattice, Obstacles
from fem_rod.validation.obstacles import overlap_problems, penetration_problems

ROD_RADIUS = 0.02


def _obstacles(**fields):
    base = dict(stiffness=1e4, damping=3.0, smoothing=1e-3, friction=0.4, contact_eps_v=1e-2)
    base.update(fields)
    return Obstacles.model_validate(base)


def _scene_set():
    return _obstacles(pegs=[{"center": [0.5, 0.1], "radius": 0.05, "friction": 0.7}],
                      walls=[{"point": [0.0, -0.3], "normal": [0.0, 2.0]}])


# -- scene model and lattices ----------------------------------------------------------------

def test_square_lattice_fills_its_region_with_the_right_count():
    lattice = Lattice(kind="square", spacing=0.25, radius=0.05, region=[[-1.0, -0.5], [1.0, 0.5]])
    centres = lattice_centres(lattice)
    assert len(centres) == 9 * 5
    assert np.all((centres >= [-1.0, -0.5]) & (centres <= [1.0, 0.5]))
    assert np.allclose(np.sort(np.unique(centres[:, 0])), np.linspace(-1.0, 1.0, 9))


def test_hex_lattice_gives_every_inner_peg_six_neighbours_at_the_spacing():
    from scipy.spatial import cKDTree

    a = 0.3
    lattice = Lattice(kind="hex", spacing=a, radius=0.05, offset=[0.1, 0.05], region=[[-2.0, -2.0], [2.0, 2.0]])
    centres = lattice_centres(lattice)
    tree = cKDTree(centres)
    inner = np.all(np.abs(centres) < 1.0, axis=1)
    distances, _ = tree.query(centres[inner], k=8)
    assert np.allclose(distances[:, 1:7], a, rtol=1e-12)
    assert np.all(distances[:, 7] > 1.7 * a)          # the next shell is at √3 a
    # the offset is a lattice point, and rows are √3/2 a apart
    assert np.min(np.hypot(*(centres - [0.1, 0.05]).T)) < 1e-12
    assert np.allclose(np.diff(np.unique(np.round(centres[:, 1], 12))), math.sqrt(3) / 2 * a)


def test_expand_orders_pegs_then_walls_with_their_own_friction():
    obstacle_set = expand(_obstacles(pegs=[{"center": [0.5, 0.1], "radius": 0.05, "friction": 0.7}],
                                     lattices=[{"spacing": 0.5, "radius": 0.1, "region": [[2.0, 0.0], [3.0, 0.0]]}],
                                     walls=[{"point": [0.0, -0.3], "normal": [0.0, 2.0]}]))
    assert obstacle_set.n_pegs == 4 and len(obstacle_set.records) == 5
    assert list(obstacle_set.records[:, R_KIND]) == [PEG] * 4 + [WALL]
    assert list(obstacle_set.records[:, R_FRICTION]) == [0.7, 0.4, 0.4, 0.4, 0.4]
    assert list(obstacle_set.records[1:4, R_RADIUS]) == [0.1] * 3
    assert np.allclose(obstacle_set.walls[0, 4:7], [0.0, 1.0, 0.0])          # normalised
    assert obstacle_set.names[2] == "lattices[0] peg at [2.5, 0]"
    assert obstacle_set.names[4] == "walls[0] through [0, -0.3]"


@pytest.mark.parametrize("fields, message", [
    (dict(pegs=[{"center": [0.0, 0.0], "radius": 0.1}, {"center": [0.15, 0.0], "radius": 0.1}]),
     "pegs[0] at [0, 0] and pegs[1] at [0.15, 0] overlap"),
    (dict(pegs=[{"center": [0.0, 0.05], "radius": 0.1}], walls=[{"point": [0, 0], "normal": [0, 1]}]),
     "pegs[0] at [0, 0.05] and walls[0] through [0, 0] overlap"),
])
def test_overlapping_obstacles_are_refused_naming_them(fields, message):
    assert any(message in problem for problem in overlap_problems(expand(_obstacles(**fields))))


@pytest.mark.parametrize("fields, message", [
    (dict(lattices=[{"spacing": 0.2, "radius": 0.1, "region": [[0, 0], [1, 1]]}]), "spacing = 0.2 must be > 2 radius"),
    (dict(pegs=[{"center": [0.0, 0.0], "radius": -0.1}]), "radius"),
    (dict(pegs=[{"center": [0.0, float("nan")], "radius": 0.1}]), "center"),
    (dict(walls=[{"point": [0, 0], "normal": [0, 0]}]), "normal must not be the zero vector"),
    (dict(lattices=[{"spacing": 1e-3, "radius": 1e-4, "region": [[0, 0], [10, 10]]}]), "at most 1000000"),
    (dict(), "give at least one of pegs, lattices, walls"),
    (dict(pegs=[{"center": [0, 0], "radius": 0.1}], stiffness=-1.0), "stiffness"),
])
def test_bad_obstacles_are_refused_naming_the_field(fields, message):
    with pytest.raises(ValidationError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _obstacles(**fields)


def test_initial_penetration_names_the_obstacle_and_the_node():
    obstacle_set = expand(_scene_set())
    s = np.linspace(0.0, 1.0, 11)
    straight = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    problems = penetration_problems(obstacle_set, straight, s, ROD_RADIUS)
    # the axis y = 0 passes 0.1 - 0.05 - 0.02 = 0.03 clear of the peg and 0.3 - 0.02 above the wall
    assert problems == []
    problems = penetration_problems(obstacle_set, straight + [0.0, 0.04, 0.0], s, ROD_RADIUS)
    assert len(problems) == 1
    assert "obstacle pegs[0] at [0.5, 0.1] at node 5 (s = 0.5): gap -0.01 L" in problems[0]
    problems = penetration_problems(obstacle_set, straight - [0.0, 0.29, 0.0], s, ROD_RADIUS)
    assert len(problems) == 5 and all("walls[0] through [0, -0.3]" in p for p in problems)


# -- the contact law ----------------------------------------------------------------------------

def _law():
    return law_parameters(_obstacles(pegs=[{"center": [0, 0], "radius": 0.1}]), ROD_RADIUS)


def _random_pairs(obstacle_set, count=200, seed=1):
    """Axis points near the obstacles of :func:`_scene_set` (both sides of contact), random velocities."""
    rng = np.random.default_rng(seed)
    law = _law()
    points, velocities, obstacles = [], [], []
    for _ in range(count):
        j = int(rng.integers(len(obstacle_set.records)))
        gap = rng.uniform(-5, 45) * law[2]
        if j == 0:
            angle = rng.uniform(0, 2 * np.pi)
            rho = 0.05 + ROD_RADIUS + gap
            point = [0.5 + rho * math.cos(angle), 0.1 + rho * math.sin(angle), rng.uniform(-1, 1)]
        else:
            point = [rng.uniform(-1, 1), -0.3 + ROD_RADIUS + gap, rng.uniform(-1, 1)]
        points.append(point)
        velocities.append(rng.normal(size=3) * 0.1)
        obstacles.append(j)
    return np.array(points), np.array(velocities), np.array(obstacles)


def test_numba_and_numpy_laws_agree_pointwise():
    obstacle_set = expand(_scene_set())
    law = _law()
    r, V, obstacles = _random_pairs(obstacle_set)
    pairs = pair_forces(obstacle_set.records, r, V, np.arange(len(r)), obstacles, law)
    for i in range(len(r)):
        expected = contact_force(*r[i], *V[i], obstacle_set.records[obstacles[i]], law)
        assert np.allclose(pairs.total[i], expected, rtol=1e-12, atol=1e-14 * law[0] * law[2])
    assert np.count_nonzero(pairs.gap < 0) > 10 and np.count_nonzero(np.abs(pairs.total).sum(1) == 0) > 5


def test_the_pressure_never_pulls_and_numba_numpy_and_ufl_agree_when_leaving_fast():
    """docs/obstacles.md §2: p = N(E, D) ≥ 0 also where the Kelvin–Voigt E - D is negative (velocities up to a
    few c_o-scales: fast approach and fast separation); the UFL twin (forms/obstacles.py) meets the kernel."""
    import ufl

    from scipy.special import expit

    from fem_rod.forms import obstacles as uobs

    obstacle_set = expand(_scene_set())
    law = _law()
    r, V, obstacles = _random_pairs(obstacle_set, count=40, seed=4)
    V = V * 100.0          # |V| ~ 10: D = c_o σ ġ up to a few E
    pairs = pair_forces(obstacle_set.records, r, V, np.arange(len(r)), obstacles, law)
    normal = pairs.normal_force
    gap, nu = law_module.pair_gaps(obstacle_set.records[obstacles], r, ROD_RADIUS)
    pressure = np.einsum("ij,ij->i", normal, nu)
    x = -gap / law[2]
    kelvin_voigt = law[0] * law[2] * np.logaddexp(0.0, x) - law[1] * np.einsum("ij,ij->i", nu, V) * expit(x)
    inside = x > -X_CUT
    assert np.count_nonzero(kelvin_voigt[inside] < 0) > 3 and np.count_nonzero(kelvin_voigt[inside] > 0) > 3
    assert pressure.min() >= 0.0
    constants = [ufl.as_ufl(float(value)) for value in law]     # k, c_o, δ, ε_o, a
    for i in range(len(r)):
        expected = contact_force(*r[i], *V[i], obstacle_set.records[obstacles[i]], law)
        assert np.allclose(pairs.total[i], expected, rtol=1e-12, atol=1e-14 * law[0] * law[2])
        record = obstacle_set.records[obstacles[i]]
        slots = ufl.as_vector([float(record[j]) for j in range(N_RECORD)])
        f = uobs.slot_force(ufl.as_vector([float(a) for a in r[i]]), ufl.as_vector([float(a) for a in V[i]]),
                            uobs.ObstacleCoefficients(*constants, slots), 0)
        np.testing.assert_allclose([float(f[k](())) for k in range(3)], expected, rtol=1e-11,
                                   atol=1e-12 * law[0] * law[2])


def test_normal_force_is_minus_the_gradient_of_the_potential():
    obstacle_set = expand(_scene_set())
    law = _law()
    r, _, obstacles = _random_pairs(obstacle_set, count=60, seed=2)
    still = np.zeros_like(r)
    pairs = pair_forces(obstacle_set.records, r, still, np.arange(len(r)), obstacles, law)
    h = 1e-7
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        up = pair_forces(obstacle_set.records, r + step, still, np.arange(len(r)), obstacles, law).potential
        down = pair_forces(obstacle_set.records, r - step, still, np.arange(len(r)), obstacles, law).potential
        assert np.allclose(-(up - down) / (2 * h), pairs.normal_force[:, axis], rtol=1e-5,
                           atol=1e-7 * law[0] * law[2])
    assert np.all(pairs.friction == 0.0)      # at rest: no slip, no friction


def test_penalty_limits_spring_for_deep_contact_and_zero_beyond_the_range():
    law = _law()
    k, delta = law[0], law[2]
    wall = expand(_obstacles(walls=[{"point": [0, 0], "normal": [0, 1]}])).records[0]
    for depth in (0.05 * X_CUT * delta, 2.0 * X_CUT * delta):
        _, fy, _ = contact_force(0.0, ROD_RADIUS - depth, 0.0, 0.0, 0.0, 0.0, wall, law)
        if depth > X_CUT * delta:
            assert fy == k * depth                      # beyond the clamp: exactly the linear spring
        else:
            assert fy == pytest.approx(k * delta * math.log1p(math.exp(depth / delta)), rel=1e-14)
    at_touch = contact_force(0.0, ROD_RADIUS, 0.0, 0.0, 0.0, 0.0, wall, law)[1]
    assert at_touch == pytest.approx(k * delta * math.log(2.0), rel=1e-14)
    assert contact_force(0.0, ROD_RADIUS + 1.0001 * contact_range(law), 0.0, 0.0, -5.0, 0.0, wall, law) == (0, 0, 0)


def test_dashpot_and_friction_signs_and_magnitudes():
    law = _law()
    k, c, delta, eps = law[0], law[1], law[2], law[3]
    wall = expand(_obstacles(walls=[{"point": [0, 0], "normal": [0, 1]}], friction=0.5)).records[0]
    y = ROD_RADIUS - 3 * delta
    elastic = k * delta * math.log1p(math.exp(3.0))
    sigma = 1.0 / (1.0 + math.exp(-3.0))
    fx, fy, fz = contact_force(0.0, y, 0.0, 0.2, -0.1, 0.0, wall, law)   # sliding +x, approaching
    assert fy == pytest.approx(elastic + c * 0.1 * sigma, rel=1e-13)
    assert fx == pytest.approx(-0.5 * elastic * 0.2 / math.hypot(0.2, eps), rel=1e-13)
    assert fz == 0.0
    # friction never exceeds μ times the elastic load, and opposes the slip
    _, _, fz = contact_force(0.0, y, 0.0, 0.0, 0.0, -3.0, wall, law)
    assert 0 < fz < 0.5 * elastic


def test_complex_step_slopes_match_finite_differences():
    obstacle_set = expand(_scene_set())
    law = _law()
    r, V, obstacles = _random_pairs(obstacle_set, count=40, seed=3)
    force, dr, dv = np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3))
    h = 1e-8
    checked = 0
    for i in range(len(r)):
        candidates = np.array([obstacles[i]], dtype=np.int64)
        force_and_slopes(r[i], V[i], obstacle_set.records, candidates, law, force, dr, dv)
        assert np.allclose(force, contact_force(*r[i], *V[i], obstacle_set.records[obstacles[i]], law), rtol=1e-13)
        if not np.any(force):
            continue
        checked += 1
        for axis in range(3):
            step = np.zeros(3)
            step[axis] = h
            f_up = np.array(contact_force(*(r[i] + step), *V[i], obstacle_set.records[obstacles[i]], law))
            f_dn = np.array(contact_force(*(r[i] - step), *V[i], obstacle_set.records[obstacles[i]], law))
            scale = np.abs(dr).max() + 1.0
            assert np.allclose((f_up - f_dn) / (2 * h), dr[:, axis], rtol=1e-4, atol=1e-6 * scale)
            f_up = np.array(contact_force(*r[i], *(V[i] + step), obstacle_set.records[obstacles[i]], law))
            f_dn = np.array(contact_force(*r[i], *(V[i] - step), obstacle_set.records[obstacles[i]], law))
            scale = np.abs(dv).max() + 1.0
            assert np.allclose((f_up - f_dn) / (2 * h), dv[:, axis], rtol=1e-4, atol=1e-6 * scale)
    assert checked > 20


def test_analytic_slopes_match_the_complex_step_to_round_off():
    """obstacle_force_slopes (the box rows' slopes) against force_and_slopes (complex step): one obstacle and the
    sum over a peg and a wall, on both sides of contact."""
    from fem_rod.physics.obstacles import obstacle_force_slopes, packed_data

    obstacle_set = expand(_scene_set())
    records = obstacle_set.records
    law = _law()
    data = packed_data(law, records)
    r, V, obstacles = _random_pairs(obstacle_set, count=200, seed=7)
    reference = np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3))
    analytic = np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3))
    checked = 0
    for i in range(len(r)):
        for candidates in ([obstacles[i]], [0, 1]):
            force_and_slopes(r[i], V[i], records, np.array(candidates, dtype=np.int64), law, *reference)
            cell = np.array([7.0] + [float(j) for j in candidates] + [-1.0])
            obstacle_force_slopes(r[i], V[i], data, cell, 1, len(candidates) + 1, *analytic)
            np.testing.assert_allclose(analytic[0], reference[0], rtol=1e-14, atol=1e-300)
            for mine, exact in zip(analytic[1:], reference[1:]):
                np.testing.assert_allclose(mine, exact, rtol=0, atol=1e-12 * (np.abs(exact).max() + 1e-300))
            checked += bool(np.any(reference[1]))
    assert checked > 150


def test_planar_rows_take_the_obstacles_slopes_by_the_chain_rule():
    """planar_cell_terms (analytic obstacle slopes through r = (V - h_r)/c0, the frame and the stretch) against the
    complex step of planar_cell_loads in each input, a cell pressed on a peg (with the wall in its list)."""
    from fem_rod.physics import environment as env_law
    from fem_rod.physics.obstacles import packed_data
    from fem_rod.solvers.box.environment import PLANAR_INPUTS, planar_cell_loads, planar_cell_terms, planar_is_uniform

    obstacle_set = expand(_scene_set())
    law = _law()
    fields = packed_data(law, obstacle_set.records)
    par = np.zeros(env_law.N_ENV_PARAMS)
    par[env_law.EP_ON] = par[env_law.EP_STATIC_RATIO] = par[env_law.EP_SLOPE_COS] = 1.0
    for slot in (env_law.EP_FIELD_HEIGHT, env_law.EP_FIELD_KAPPA2, env_law.EP_FIELD_KF, env_law.EP_FIELD_KB):
        par[slot] = -1.0
    par[env_law.EP_OBSTACLES], par[env_law.EP_OBSTACLE_SLOTS] = 0.0, 2.0
    compliance, alpha_axial, c0, strain_history = 1e-3, 0.1, 75.0, 0.02
    rng = np.random.default_rng(11)
    for _ in range(20):
        u = np.array([rng.normal(), rng.normal(), 0.3 * rng.normal(), 0.3 * rng.normal(), rng.uniform(-3, 3),
                      rng.normal()])
        cos_t, sin_t = math.cos(u[4]), math.sin(u[4])
        v = np.array([u[2] * cos_t - u[3] * sin_t, u[2] * sin_t + u[3] * cos_t, 0.0])
        angle = rng.uniform(0, 2 * np.pi)
        rho = 0.05 + ROD_RADIUS + rng.uniform(-2, 3) * law[2]
        target = np.array([0.5 + rho * math.cos(angle), 0.1 + rho * math.sin(angle), 0.0])
        cell = np.concatenate([v - c0 * target, [0.0, 1.0]])
        out, slopes = np.zeros(3), np.zeros((3, 6))
        uniform, cells = planar_is_uniform(par), cell[None, :]
        assert uniform   # ground friction and obstacles: the analytic path
        planar_cell_terms(u, strain_history, 0.0, compliance, alpha_axial, c0, par, uniform, fields, cells, 0, out,
                          slopes, True, np.zeros((4, 3)), np.zeros(6), np.zeros((3, 6)))
        assert np.abs(out).max() > 1e-3   # in contact
        residual_only = np.zeros(3)       # the rows' residual pass: the same loads, to the bit
        planar_cell_terms(u, strain_history, 0.0, compliance, alpha_axial, c0, par, uniform, fields, cells, 0,
                          residual_only, slopes.copy(), False, np.zeros((4, 3)), np.zeros(6), np.zeros((3, 6)))
        assert np.array_equal(residual_only, out)
        general = np.zeros(3)             # the environment's law (its obstacle term): the same to round-off
        planar_cell_loads(u, strain_history, 0.0, compliance, alpha_axial, c0, par, fields, cell, general,
                          np.zeros((4, 3)), np.zeros(6))
        np.testing.assert_allclose(out, general, rtol=1e-13, atol=1e-13 * np.abs(general).max())
        for j in PLANAR_INPUTS:
            u_c = u.astype(np.complex128)
            u_c[j] += 1e-30j
            out_c = np.zeros(3, np.complex128)
            planar_cell_loads(u_c, strain_history, 0.0, compliance, alpha_axial, c0, par, fields,
                              cell.astype(np.complex128), out_c, np.zeros((4, 3), np.complex128),
                              np.zeros(6, np.complex128))
            np.testing.assert_allclose(slopes[:, j], out_c.imag / 1e-30, rtol=0,
                                       atol=1e-12 * np.abs(out_c.imag / 1e-30).max() + 1e-300)
        assert np.all(slopes[:, [1, 5]] == 0.0)


def test_softplus_integral_is_the_antiderivative():
    x = np.linspace(-30.0, 60.0, 9001)
    from scipy.integrate import cumulative_trapezoid

    phi = np.where(x >= X_CUT, x, np.log1p(np.exp(np.minimum(x, X_CUT))))
    integral = softplus_integral(x[0]) + cumulative_trapezoid(phi, x, initial=0.0)
    assert np.allclose(softplus_integral(x), integral, rtol=1e-5, atol=1e-12)
    assert softplus_integral(np.array([0.0]))[0] == pytest.approx(math.pi ** 2 / 12, rel=1e-14)


# -- the spatial index --------------------------------------------------------------------------

def test_index_finds_exactly_the_pegs_brute_force_finds_nearest_first():
    obstacles = _obstacles(lattices=[{"kind": "hex", "spacing": 0.2, "radius": 0.03, "region": [[-3, -3], [3, 3]]}],
                           walls=[{"point": [0, -5], "normal": [0, 1]}])
    obstacle_set = expand(obstacles)
    index = ObstacleIndex(obstacle_set)
    rng = np.random.default_rng(4)
    points = rng.uniform(-2.5, 2.5, size=(50, 2))
    reach = 0.07
    found = index.near(points, reach)
    centres, radii = obstacle_set.centres, obstacle_set.records[:obstacle_set.n_pegs, R_RADIUS]
    for point, candidates in zip(points, found):
        surface = np.hypot(*(centres - point).T) - radii
        assert set(candidates[:-1]) == set(np.flatnonzero(surface <= reach))
        assert candidates[-1] == obstacle_set.n_pegs           # the wall, always a candidate
        assert np.all(np.diff(surface[candidates[:-1]]) >= 0)
    offsets, indices = index.candidates_csr(points, reach)
    assert offsets[-1] == len(indices) == sum(len(c) for c in found)


def test_sampled_force_ignores_far_pegs_and_sums_per_node():
    """The sampled force of a lattice equals the brute-force sum over every peg (far ones give exactly 0)."""
    obstacle_set = expand(_obstacles(lattices=[{"spacing": 0.3, "radius": 0.05, "region": [[-2, -2], [2, 2]]}]))
    law = _law()
    index = ObstacleIndex(obstacle_set)
    s = np.linspace(0.0, 1.0, 41)
    # a wavy axis that cuts the peg surfaces at a few nodes
    r = np.column_stack([s - 0.4, 0.075 + 0.001 * np.sin(7 * s), np.zeros_like(s)])
    V = np.column_stack([np.full_like(s, 0.3), 0.1 * np.cos(3 * s), np.zeros_like(s)])
    pairs = obstacle_force(index, law, r, V)
    every = np.repeat(np.arange(len(s)), len(obstacle_set.records))
    each = np.tile(np.arange(len(obstacle_set.records)), len(s))
    brute = pair_forces(obstacle_set.records, r, V, every, each, law)
    assert np.allclose(nodal_force(pairs, len(s)), nodal_force(brute, len(s)), rtol=0, atol=0)
    assert 0 < len(pairs.nodes) < 0.05 * len(every)
    assert np.count_nonzero(np.abs(nodal_force(pairs, len(s))).sum(1)) > 3


def test_module_exports_resolve():
    for name in law_module.__all__:
        assert hasattr(law_module, name)


# -- the kernel the box rows call, the candidate columns and the contact observables ----------

def test_obstacle_loads_reads_the_candidate_columns_and_scales_by_the_stretch():
    from fem_rod.physics.obstacles import obstacle_loads, packed_data

    obstacle_set = expand(_scene_set())
    law = _law()
    data = packed_data(law, obstacle_set.records)
    r, V, obstacles = _random_pairs(obstacle_set, count=30, seed=5)
    for i in range(len(r)):
        cell = np.array([7.0, 7.0, 7.0, float(obstacles[i]), 1.0 - obstacles[i], -1.0, 0.0])
        out = np.zeros(6)
        obstacle_loads(r[i], V[i], 1.25, data, cell, 3, 4, out)
        expected = sum(np.array(contact_force(*r[i], *V[i], obstacle_set.records[j], law)) for j in (0, 1))
        assert np.allclose(out[:3], 1.25 * expected, rtol=1e-13, atol=1e-300)
        assert np.all(out[3:] == 0.0)
    # complex step through the kernel (how the box rows differentiate it)
    cell = np.array([0.0, 1.0, -1.0])
    point = np.array([0.5 + 0.05 + ROD_RADIUS - 2e-3, 0.1, 0.0], dtype=np.complex128)
    velocity = np.array([0.1, 0.2, 0.0], dtype=np.complex128)
    point[0] += 1e-30j
    out = np.zeros(3, dtype=np.complex128)
    obstacle_loads(point, velocity, 1.0, data, cell.astype(np.complex128), 0, 3, out)
    h = 1e-8
    up, down = np.zeros(3), np.zeros(3)
    obstacle_loads(point.real + [h, 0, 0], velocity.real, 1.0, data, cell, 0, 3, up)
    obstacle_loads(point.real - [h, 0, 0], velocity.real, 1.0, data, cell, 0, 3, down)
    assert np.allclose(out.imag / 1e-30, (up - down) / (2 * h), rtol=1e-5)


def _lattice_scene(**obstacle_fields):
    from types import SimpleNamespace

    obstacles = _obstacles(lattices=[{"spacing": 0.3, "radius": 0.05, "region": [[-2, -1], [2, 2]]}],
                           walls=[{"point": [0, -1.5], "normal": [0, 1]}], **obstacle_fields)
    return SimpleNamespace(environment=SimpleNamespace(obstacles=obstacles), obstacles=obstacles,
                           body=SimpleNamespace(radius=ROD_RADIUS))


def test_box_candidate_columns_cover_the_contacts_and_missed_catches_a_jump():
    from fem_rod.solvers.box.obstacles import BoxObstacles

    box = BoxObstacles(_lattice_scene())
    s = np.linspace(0.0, 1.0, 51)
    chain = np.column_stack([s - 0.4, np.full_like(s, 0.3 - 0.05 - ROD_RADIUS - 1e-3), np.zeros_like(s)])
    columns = box.columns(chain, margin=0.0)
    assert columns.shape[0] == 50 and box.width >= 2
    n_pegs = box.set.n_pegs
    for row in columns:
        listed = row[row >= 0].astype(int)
        assert listed[-1] == n_pegs                     # the wall ends every list
        assert len(listed) == np.count_nonzero(row >= 0) and np.all(row[len(listed):] == -1)
    assert box.missed(chain) is None
    far = chain + [0.0, 0.3, 0.0]                      # onto the next row of pegs, 0.3 away: beyond the margin
    message = box.missed(far)
    assert message is not None and "lattices[0] peg at" in message


def test_box_cell_geometry_kernels_equal_the_numpy_formulas_to_the_bit():
    from fem_rod.solvers.box.obstacles import cell_midpoints, largest_motion

    rng = np.random.default_rng(3)
    chain = np.cumsum(rng.normal(size=(51, 3)) * 0.02, axis=0)
    mid, half = np.empty((50, 3)), np.empty(50)
    cell_midpoints(chain, mid, half)
    assert np.array_equal(mid, 0.5 * (chain[1:] + chain[:-1]))
    assert np.array_equal(half, 0.5 * np.linalg.norm(chain[1:] - chain[:-1], axis=1))
    moved_chain = chain + rng.normal(size=chain.shape) * 1e-3
    mid2, half2 = np.empty((50, 3)), np.empty(50)
    cell_midpoints(moved_chain, mid2, half2)
    expected = np.max(np.linalg.norm(mid2 - mid, axis=1) + np.maximum(half2 - half, 0.0))
    assert largest_motion(mid2, half2, mid, half) == expected > 0.0


def test_contact_observables_integrate_the_force_per_obstacle():
    from fem_rod.observables.obstacles import obstacle_contacts
    from fem_rod.trajectory import Trajectory

    scene = _lattice_scene(friction=0.0, damping=0.0)
    law = _law()
    k = law[0]
    s = np.linspace(0.0, 1.0, 101)
    depth = 0.01                                       # ≫ δ: the spring k depth
    y = -1.5 + ROD_RADIUS - depth                      # the whole body pressed into the wall, in the 2nd sample
    r = np.zeros((3, 101, 3))
    r[:, :, 0] = s - 0.4 + 0.15
    r[0, :, 1], r[1, :, 1], r[2, :, 1] = -1.2, y, -1.2
    trajectory = Trajectory(s, np.array([0.0, 1.0, 2.0]), {"r": r, "V": np.zeros_like(r), "eps": np.zeros((3, 101))})
    result = obstacle_contacts(scene, trajectory)
    assert result["touched"] == 1 and result["count"] == len(expand(scene.environment.obstacles).records)
    contact = result["contacts"][0]
    assert contact["obstacle"] == "walls[0] through [0, -1.5]"
    spring = k * 1e-3 * np.log1p(np.exp(depth / 1e-3))
    assert contact["peak_force"] == pytest.approx(spring * 1.0, rel=1e-12)
    assert contact["mean_force"] == pytest.approx(spring * 1.0 / 2.0, rel=1e-12)   # trapezoid weights 0.5, 1, 0.5 over 2
    assert contact["time_in_contact"] == pytest.approx(1.0)
    assert result["fraction_in_contact"] == pytest.approx(0.5)
    assert contact["peak_friction_force"] == 0.0


def test_obstacle_mesh_draws_only_the_pegs_near_the_path_and_the_walls(tmp_path):
    from fem_rod.trajectory import Trajectory
    from fem_rod.viz.obstacles import obstacle_mesh, write_obstacles

    scene = _lattice_scene()
    mesh = obstacle_mesh(scene, np.array([[-0.5, -0.5], [0.5, 0.5]]), height=0.1)
    drawn = set(np.unique(mesh.cell_data["obstacle"]).tolist())
    obstacle_set = expand(scene.environment.obstacles)
    near = {j for j, (x, y) in enumerate(obstacle_set.centres) if abs(x) <= 0.55 and abs(y) <= 0.55}
    assert drawn == near | {obstacle_set.n_pegs}
    wall = mesh.extract_cells(np.flatnonzero(mesh.cell_data["kind"] == 1))
    assert np.allclose(wall.points[:, 1], -1.5) and np.ptp(wall.points[:, 2]) == pytest.approx(0.1)
    peg = mesh.extract_cells(np.flatnonzero(mesh.cell_data["obstacle"] == min(near)))
    centre = obstacle_set.centres[min(near)]
    assert np.allclose(np.hypot(*(peg.points[:, :2] - centre).T).max(), 0.05, rtol=1e-6)
    s = np.linspace(0, 1, 5)
    r = np.zeros((1, 5, 3))
    r[0, :, 0] = s
    path = write_obstacles(tmp_path, scene, Trajectory(s, np.zeros(1), {"r": r}))
    assert path.exists() and path.name == "obstacles.vtp"


def test_cell_offset_scales_with_the_spacing():
    for a in (0.15, 0.3):
        lattice = Lattice(kind="hex", spacing=a, radius=0.04, cell_offset=[0.0, 0.5], region=[[-1, -1], [1, 1]])
        rows = np.unique(np.round(lattice_centres(lattice)[:, 1], 12))
        assert np.min(np.abs(rows)) == pytest.approx(math.sqrt(3) / 4 * a, rel=1e-12)



def test_box_samples_the_obstacle_force_from_its_candidate_lists_as_the_tree_does():
    """The box's sampled F takes the obstacles' part from its step lists (valid after the step's missed-obstacle
    check); the tree's sum (sampled_force at the cell means) gives the same to round-off, also in contact."""
    from pathlib import Path

    from fem_rod.io.scenes import load_scene
    from fem_rod.simulation import RunStats, advance
    from fem_rod.solvers import make_solver

    scene = load_scene(Path(__file__).resolve().parents[1] / "demos" / "scenes" / "peg_array.toml", ["periods=1"])
    rod = make_solver("box", scene)
    stats = RunStats()
    compared = touched = 0
    for n in range(1, 41):
        advance(rod, (n - 1) * scene.numerics.dt, n * scene.numerics.dt, 4, stats, False, "t")
        level = rod._levels[0]
        theta = level.y[:, 4]
        velocity = level.y[:, 2, None] * np.column_stack([np.cos(theta), np.sin(theta), 0 * theta]) + \
            level.y[:, 3, None] * np.column_stack([-np.sin(theta), np.cos(theta), 0 * theta])
        from_lists = rod._sampled_obstacle_force(level, velocity)
        if from_lists is None:
            continue
        from_tree = law_module.sampled_force(scene.environment.obstacles, scene.body.radius, rod.positions(level),
                                             velocity, 1.0 + level.eps, at_cells=True)
        np.testing.assert_allclose(from_lists, from_tree, rtol=1e-12, atol=1e-12 * (np.abs(from_tree).max() + 1e-300))
        compared += 1
        touched += bool(np.any(from_tree))
    assert compared >= 35 and touched >= 5
