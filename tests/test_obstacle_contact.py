"""Rigid obstacles in the solvers (issue 12 §3, §5): wall impact (elastic: the energy the scheme loses
shrinks at its order; with contact damping the restitution of the spring–dashpot that cannot pull), the capstan
relation T1/T2 = exp(μθ), the run's contact observables, the checks before the solve and the overrides."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fem_rod.observables.obstacles import obstacle_contacts
from fem_rod.scene import SceneError
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from tests.conftest import REPO, SCENES, assert_names, make_scene, needs_dolfinx

WALL_Y = -0.1
ROD_RADIUS = 0.02


def _wall_impact(damping: float, dt: float, smoothing: float, solver: str = "box"):
    """A straight rod (unit mass per length) flying at unit speed onto a wall parallel to it; the
    restitution e = v_out/v_in of its centre of mass, and the deepest penetration."""
    scene = make_scene(body={"EI": 1.0, "EA": 1e4, "alpha": 0.0, "radius": ROD_RADIUS},
                       environment={"obstacles": {"stiffness": 1e4, "damping": damping, "smoothing": smoothing,
                                                  "friction": 0.0,
                                                  "walls": [{"point": [0.0, WALL_Y], "normal": [0.0, 1.0]}]}},
                       initial={"velocity": [0.0, -1.0]},
                       numerics={"N": 11, "dt": dt, "scheme": "bdf2"},
                       run={"periods": 0.2, "measure_periods": 1})
    result = simulate(scene, solver)
    assert result.completed, result.message
    trajectory = result.trajectory
    velocity = trajectory["V"][:, :, 1].mean(axis=1)
    height = trajectory["r"][:, :, 1].mean(axis=1)
    return -velocity[-1] / -1.0, WALL_Y + ROD_RADIUS - height.min(), result


def _restitution_and_contact_time(damping: float, smoothing: float, gap0: float, t_end: float):
    """The oracle: the 1-DOF contact ODE of the rod's centre, g'' = N(k δ φ(-g/δ), c_o σ(-g/δ) g') (unit mass,
    no stretch: a rigid translation), from gap ``g0`` at g' = -1, by scipy's DOP853 at rtol 1e-11 within 50 δ
    of the wall (beyond, the force is below k δ e^-50: free flight); the restitution g'(t_end) and the time
    with g < TOUCH δ (the observable's contact)."""
    from scipy.integrate import solve_ivp

    from fem_rod.observables.obstacles import TOUCH
    from fem_rod.physics.contact_pressure import contact_pressure

    reach = 50.0 * smoothing

    def rhs(t, y):
        x = -y[0] / smoothing
        softplus = max(x, 0.0) + math.log1p(math.exp(-abs(x)))
        logistic = 0.5 * (1.0 + math.tanh(0.5 * x))
        return [y[1], contact_pressure(1e4 * smoothing * softplus, damping * logistic * y[1])]

    def leaves(t, y):
        return y[0] - reach
    leaves.terminal, leaves.direction = True, 1.0

    arrival = (gap0 - reach) / 1.0
    solution = solve_ivp(rhs, (arrival, t_end), [reach, -1.0], method="DOP853", rtol=1e-11, atol=1e-13,
                         max_step=1e-4, events=leaves, dense_output=True)
    t = np.linspace(arrival, solution.t[-1], 100001)
    return solution.y[1, -1], np.count_nonzero(solution.sol(t)[0] < TOUCH * smoothing) * (t[1] - t[0])


def no_tension_kelvin_voigt_restitution(zeta: float) -> float:
    """e of m x'' + c x' + k x = 0 while k x + c x' > 0 (the contact lets go when its force reaches zero, before
    the spring is relaxed), ζ < 1/√2: it leaves at ω_d t = π - atan(2ζ sqrt(1 - ζ²)/(1 - 2ζ²)) at the speed
    v0 exp(-ζ ω0 t) (Schwager & Pöschel, Granular Matter 9 (2007) 465)."""
    root = math.sqrt(1.0 - zeta ** 2)
    return math.exp(-zeta / root * (math.pi - math.atan(2.0 * zeta * root / (1.0 - 2.0 * zeta ** 2))))


def test_elastic_wall_impact_loses_energy_only_at_the_schemes_order():
    """α = 0, no contact damping: the continuous bounce is perfectly elastic; BDF2's numerical
    dissipation over the contact shrinks as Δt³ (measured 1 - e = 6.3e-4, 8.2e-5, 1.0e-5 at
    Δt = 1e-3, 5e-4, 2.5e-4; contact time π/ω0 = 0.031)."""
    from fem_rod.observables import energy_budget

    losses, residuals = [], []
    for dt in (1e-3, 5e-4):
        e, depth, result = _wall_impact(0.0, dt, 1e-3)
        losses.append(1.0 - e ** 2)            # the share of kinetic energy lost
        assert depth == pytest.approx(1.0 / math.sqrt(1e4), rel=0.03)   # v0/ω0, and the δ-smoothing
        # the energy budget counts the contact force's work in the ground work (it is part of F)
        budget = energy_budget(result.trajectory, result.scene)
        assert budget.ground_work.min() == pytest.approx(-0.5, rel=0.01)   # all the kinetic energy, stored
        residuals.append(budget.relative_residual())
    assert 0 < losses[1] < 3e-4
    assert losses[0] / losses[1] > 6.0       # order ≥ 2.6
    assert residuals[1] < 2e-3 and residuals[0] / residuals[1] > 3.0     # measured 5.2e-3, 1.3e-3


@pytest.mark.parametrize("damping", [20.0, 60.0])
def test_damped_wall_impact_restitution_matches_the_contact_ode(damping):
    """The pressure cannot pull (docs/obstacles.md §2): the rod leaves when the spring–dashpot force reaches
    zero, faster than the linear spring–dashpot's exp(-πζ/sqrt(1 - ζ²)) (0.729, 0.372 at ζ = 0.1, 0.3)."""
    zeta = damping / (2.0 * math.sqrt(1e4))
    e, _, result = _wall_impact(damping, 5e-4, 1e-4)
    gap0 = result.trajectory["r"][0, :, 1].mean() - WALL_Y - ROD_RADIUS
    expected, contact_time = _restitution_and_contact_time(damping, 1e-4, gap0, result.trajectory.t[-1])
    # the oracle's limit δ, η → 0 is the no-tension Kelvin–Voigt contact's closed form (ODE: -0.014 %, +0.007 %)
    assert expected == pytest.approx(no_tension_kelvin_voigt_restitution(zeta), rel=1e-3)
    assert e == pytest.approx(expected, rel=0.01)      # measured: 0.04 % at ζ = 0.1, 0.14 % at ζ = 0.3
    contacts = obstacle_contacts(result.scene, result.trajectory, at_cells=True)
    assert contacts["count"] == 1 and contacts["touched"] == 1
    contact = contacts["contacts"][0]
    assert contact["obstacle"] == "walls[0] through [0, -0.1]"
    assert contact["time_in_contact"] == pytest.approx(contact_time, rel=0.03)   # measured -0.1 %, +0.9 %
    assert contacts["fraction_in_contact"] == pytest.approx(contact_time / result.trajectory.t[-1], rel=0.03)
    assert contact["peak_friction_force"] == 0.0 and contact["peak_force"] > 0.5 * 1e4 * 0.01 * math.exp(-zeta)


def test_peg_overrides_set_every_lattice():
    scene = load_scene(SCENES / "peg_array.toml", ["peg_spacing=0.3", "peg_radius=0.05"])
    lattice = scene.environment.obstacles.lattices[0]
    assert (lattice.spacing, lattice.radius) == (0.3, 0.05)
    with pytest.raises(SceneError, match="spacing = 0.05 must be > 2 radius"):
        load_scene(SCENES / "peg_array.toml", ["peg_spacing=0.05"])
    with pytest.raises(SceneError, match="the scene has no environment.obstacles.lattices"):
        load_scene(SCENES / "nominal.toml", ["peg_spacing=0.3"])


def test_initial_penetration_is_refused_before_the_solve_naming_obstacle_and_node():
    lattice = {"kind": "square", "spacing": 0.3, "radius": 0.05, "region": [[-1, -1], [2, 1]], "offset": [0.3, 0.06]}
    with pytest.raises(SceneError, match=r"penetrates obstacle lattices\[0\] peg at \[0.3, 0.06\] at node 15 "
                                         r"\(s = 0.3\): gap -0.01 L with body.radius = 0.02"):
        make_scene(body={"radius": 0.02}, numerics={"N": 51}, environment={"obstacles": {"lattices": [lattice]}})


def test_planar_wall_must_be_vertical():
    with pytest.raises(SceneError, match=r"walls\[0\].normal: a planar scene"):
        make_scene(body={"radius": 0.02},
                   environment={"obstacles": {"walls": [{"point": [0, 0, -1], "normal": [0, 0, 1]}]}})


def _capstan_scene(wrap: float, friction: float = 0.3, speed: float = 0.03):
    """A nearly flexible rod (EI~ 1e-5) lying on a peg as a circular arc (its natural shape, so bending
    stores nothing on the arc) that wraps ``wrap + 1.2`` rad; the head is pulled with a dead force
    T2 = 1 along the direction at angle ``wrap`` from the tail's tangent, so that 1.2 rad peel off as a
    straight head leg, and the tail is drawn backwards along its tangent at ``speed``: the rod slides
    over the peg with the wrap angle ``wrap`` between its legs. A normal drag (C_n = 10, C_t ≈ 0) damps
    the legs' swing without loading them along their axis."""
    radius = 1.0 / (wrap + 1.2)                      # the arc's radius: the peg's, plus the tube and a gap
    tube, gap = 0.01, 2e-4
    return make_scene(
        body={"EI": 1e-5, "EA": 1e3, "alpha": 0.0, "alpha_axial": 0.05, "radius": tube,
              "natural_curvature": [0.0, 0.0, 1.0 / radius]},
        environment={"medium": {"C_t": 1e-6, "C_n": 10.0},
                     "obstacles": {"stiffness": 1e5, "damping": 30.0, "smoothing": 1e-4, "friction": friction,
                                   "contact_eps_v": 1e-3,
                                   "pegs": [{"center": [0.0, radius], "radius": radius - tube - gap}]}},
        initial={"shape": "natural"},
        ends={"tail": {"kind": "prescribed", "velocity": [-speed, 0.0, 0.0], "hold_orientation": False},
              "head": {"kind": "free", "force": [math.cos(wrap), math.sin(wrap), 0.0]}},
        numerics={"N": 60, "dt": 0.02, "scheme": "bdf2"},
        run={"periods": 5.0, "measure_periods": 1})


@pytest.mark.slow
@pytest.mark.parametrize("wrap", [0.5 * math.pi, math.pi, 1.5 * math.pi])
def test_capstan_tension_ratio_is_exp_mu_theta(wrap):
    """Euler–Eytelwein: sliding over the peg, the drawn tail carries T1 = T2 exp(μθ) (within 1 %; measured
    -0.04 %, -0.09 %, -0.02 % at θ = π/2, π, 3π/2 after 5 time units, N = 60, Δt = 0.02)."""
    mu = 0.3
    result = simulate(_capstan_scene(wrap, mu), "box")
    assert result.completed, result.message
    trajectory = result.trajectory
    tension = np.linalg.norm(trajectory["T"][:, [0, -1]], axis=2)
    late = trajectory.t >= 4.0
    ratio = tension[late, 0] / tension[late, 1]
    assert np.allclose(tension[late, 1], 1.0, rtol=1e-6)        # the head's dead load
    assert np.ptp(ratio) < 2e-3 * ratio.mean()                   # steady sliding
    assert ratio.mean() == pytest.approx(math.exp(mu * wrap), rel=0.01)
    # the legs: the tail's tangent is along x, the head's at the wrap angle
    tangents = trajectory["tangent"][-1, [0, -1]]
    angles = np.arctan2(tangents[:, 1], tangents[:, 0])
    assert abs(angles[0]) < 0.01 and abs(math.remainder(angles[1] - wrap, 2 * math.pi)) < 0.05
    contacts = obstacle_contacts(result.scene, trajectory, at_cells=True)
    assert contacts["touched"] == 1 and contacts["fraction_in_contact"] == pytest.approx(1.0, abs=0.01)
    # the peg holds the rod against its two leg pulls, T1 along -x and T2 along the head leg
    expected = math.hypot(math.cos(wrap) - ratio[-1], math.sin(wrap))
    assert contacts["contacts"][0]["peak_force"] > 0.97 * expected
    # the sampled force F holds the contact (and the legs' drag): ∫ F ds balances the end loads
    load = np.trapz(trajectory["F"][-1], trajectory.s, axis=0)
    assert load[:2] == pytest.approx([ratio[-1] - math.cos(wrap), -math.sin(wrap)], abs=0.01 * expected)


def test_frictionless_peg_transmits_the_tension():
    """μ = 0: the same set-up carries T1 = T2 (within 0.3 %)."""
    result = simulate(_capstan_scene(math.pi, friction=0.0).model_copy(
        update={"run": make_scene(run={"periods": 3.0}).run}), "box")
    assert result.completed, result.message
    tension = np.linalg.norm(result.trajectory["T"][-1, [0, -1]], axis=1)
    assert tension[0] / tension[1] == pytest.approx(1.0, abs=3e-3)


@pytest.mark.slow
def test_run_json_reports_contacts_and_vtk_writes_the_obstacles(tmp_path, capsys):
    import json

    from fem_rod.cli import main

    out = tmp_path / "run"
    assert main(["run", str(SCENES / "peg_array.toml"), "--periods", "2", "--json", "--out", str(out), "--vtk"]) == 0
    data = json.loads(capsys.readouterr().out)
    contacts = data["obstacles"]
    assert contacts["count"] == 1960 and 0 < contacts["touched"] < 50
    assert 0 < contacts["fraction_in_contact"] <= 1
    first = contacts["contacts"][0]
    assert first["obstacle"].startswith("lattices[0] peg at [")
    assert first["peak_force"] >= max(c["peak_force"] for c in contacts["contacts"]) and first["time_in_contact"] > 0
    assert first["peak_normal_force"] > 0 and first["peak_friction_force"] > 0      # μ = 0.1 at the pegs
    # the pegs drawn: the lattice's, where the body went; the contacts reported: the ones the run shows
    from fem_rod.io.results import read_result

    _, trajectory, _ = read_result(out / "result.npz")
    drawn = _assert_pegs_drawn_where_the_body_went(out / "vtk" / "obstacles.vtp", trajectory["r"])
    assert len(drawn) < 1960
    weights = _time_weights(trajectory.t)
    touching = {j: _touching(trajectory["r"], centre) for j, centre in drawn.items()}
    assert sum(flags.any() for flags in touching.values()) == contacts["touched"]
    assert contacts["fraction_in_contact"] == pytest.approx(
        np.any(list(touching.values()), axis=0) @ weights / trajectory.t[-1], rel=1e-9)
    for contact in contacts["contacts"]:
        centre = drawn[contact["index"]]
        named = contact["obstacle"].removeprefix("lattices[0] peg at [").removesuffix("]").split(", ")
        assert [float(x) for x in named] == pytest.approx(centre, abs=1e-5)
        assert contact["time_in_contact"] == pytest.approx(touching[contact["index"]] @ weights, rel=1e-9)


@pytest.mark.slow
def test_peg_array_scene_locks_to_the_lattice():
    """The scene's crawler ends on a regular orbit, 3 spacings a period (docs/obstacles.md §9), which
    is what makes its stride converge in N and dt; on flat ground it makes 0.6958."""
    from fem_rod.observables import measure_gait

    scene = load_scene(SCENES / "peg_array.toml")
    result = simulate(scene, "box")
    assert result.completed
    gait = measure_gait(result.trajectory, scene.period, scene.run.measure_periods)
    lock = -3.0 * scene.environment.obstacles.lattices[0].spacing
    assert gait.stride == pytest.approx(lock, rel=1e-3)            # measured: 4e-5 (box, default numerics)
    contacts = obstacle_contacts(scene, result.trajectory, at_cells=True)
    assert contacts["fraction_in_contact"] > 0.5 and contacts["touched"] > 50


PEG_SPACING, PEG_RADIUS, PEG_HEIGHT = 0.25, 0.04, 0.1      # demos/scenes/peg_array.toml; obstacles.vtp's height


def _drawn_pegs(path) -> dict:
    """{obstacle index: (centre x, y; radius)} of the cylinders in ``obstacles.vtp``, from their vertices:
    each must stand on z = 0 with the height of the drawing, every vertex on one circle."""
    import pyvista as pv

    mesh = pv.read(path)
    pegs = {}
    for j in np.unique(mesh.cell_data["obstacle"]):
        cylinder = mesh.extract_cells(np.flatnonzero(mesh.cell_data["obstacle"] == j))
        points = np.asarray(cylinder.points, dtype=float)
        centre = 0.5 * (points[:, :2].min(axis=0) + points[:, :2].max(axis=0))
        distances = np.hypot(*(points[:, :2] - centre).T)
        assert np.ptp(distances) < 1e-6 and set(np.round(points[:, 2], 6)) == {0.0, PEG_HEIGHT}, j
        pegs[int(j)] = (centre, float(distances.mean()))
    return pegs


def _hex_lattice(bounds, spacing=PEG_SPACING, region=((-32.0, -1.5), (3.0, 1.5))) -> np.ndarray:
    """The peg_array lattice written out: rows y = (j + 1/2) a √3/2 (cell_offset [0, 0.5]: the x axis midway
    between two rows), x = (j + 1/2) a/2 + i a, inside ``region``; the centres whose peg meets ``bounds``."""
    (x0, y0), (x1, y1) = bounds
    height = spacing * math.sqrt(3) / 2
    centres = []
    for j in range(-20, 21):
        y = (j + 0.5) * height
        for i in range(-200, 40):
            x = (j + 0.5) * spacing / 2 + i * spacing
            inside = region[0][0] <= x <= region[1][0] and region[0][1] <= y <= region[1][1]
            meets = x0 - PEG_RADIUS <= x <= x1 + PEG_RADIUS and y0 - PEG_RADIUS <= y <= y1 + PEG_RADIUS
            if inside and meets:
                centres.append((x, y))
    return np.array(centres)


def _assert_pegs_drawn_where_the_body_went(path, positions):
    """obstacles.vtp holds every peg of the lattice within 0.25 L of the body's path (the drawing's
    margin), and no other, each at its centre with the scene's radius; returns {index: centre}."""
    pegs = _drawn_pegs(path)
    xy = positions[..., :2].reshape(-1, 2)
    expected = _hex_lattice((xy.min(axis=0) - 0.25, xy.max(axis=0) + 0.25))
    centres = np.array([centre for centre, _ in pegs.values()])
    assert len(pegs) == len(expected) > 10
    order = np.lexsort(centres.T), np.lexsort(expected.T)
    np.testing.assert_allclose(centres[order[0]], expected[order[1]], rtol=0, atol=1e-6)   # float32 vertices
    assert [radius for _, radius in pegs.values()] == pytest.approx([PEG_RADIUS] * len(pegs), abs=1e-6)
    return {j: centre for j, (centre, _) in pegs.items()}


def _touching(positions, centre, smoothing=1e-3, body_radius=0.02):
    """Per sample: whether some cell mean of the body (the box's contact points) is within TOUCH δ of the
    peg's surface (the contact observables' definition of contact, docs/obstacles.md §8)."""
    from fem_rod.observables.obstacles import TOUCH

    cells = 0.5 * (positions[:, 1:, :2] + positions[:, :-1, :2])
    gaps = np.hypot(*(cells - centre).transpose(2, 0, 1)) - PEG_RADIUS - body_radius
    return gaps.min(axis=1) < TOUCH * smoothing


def _time_weights(t):
    return np.concatenate([[0.0], 0.5 * np.diff(t)]) + np.concatenate([0.5 * np.diff(t), [0.0]])


# -- the FEM solver: the same law through the UFL twin (one compiled planar variant with obstacles) ----

@pytest.mark.fem
@pytest.mark.compat
@needs_dolfinx
def test_fem_wall_impact_matches_the_box_and_the_formula():
    e_box, _, _ = _wall_impact(20.0, 5e-4, 1e-4, "box")
    e_fem, _, result = _wall_impact(20.0, 5e-4, 1e-4, "fem")
    gap0 = result.trajectory["r"][0, :, 1].mean() - WALL_Y - ROD_RADIUS
    expected, _ = _restitution_and_contact_time(20.0, 1e-4, gap0, result.trajectory.t[-1])
    assert e_fem == pytest.approx(expected, rel=0.01)
    assert e_fem == pytest.approx(e_box, rel=1e-6)      # a rigid translation: both solvers see one contact
    contacts = obstacle_contacts(result.scene, result.trajectory)
    assert contacts["touched"] == 1


@pytest.mark.fem
@pytest.mark.slow
@needs_dolfinx
def test_fem_capstan_at_half_a_turn():
    """The FEM's obstacle slots (K nearest a node, refreshed at every Newton iterate): T1/T2 = exp(μπ)
    within 1 % (measured -0.09 %), and ∫ F ds balances the end loads."""
    result = simulate(_capstan_scene(math.pi), "fem")
    assert result.completed, result.message
    trajectory = result.trajectory
    tension = np.linalg.norm(trajectory["T"][:, [0, -1]], axis=2)
    late = trajectory.t >= 4.0
    ratio = tension[late, 0] / tension[late, 1]
    assert ratio.mean() == pytest.approx(math.exp(0.3 * math.pi), rel=0.01)
    load = np.trapz(trajectory["F"][-1], trajectory.s, axis=0)
    assert load[:2] == pytest.approx([ratio[-1] + 1.0, 0.0], abs=0.03)


@pytest.mark.slow
def test_environments_demo_runs_and_writes_its_files(tmp_path):
    """demos/environments.py (box only, 2 periods, no GIFs): every table row printed, the VTK series written."""
    import os
    import subprocess
    import sys

    from tests.conftest import REPO

    env = {**os.environ, "FEM_ROD_DEMO_OUT": str(tmp_path), "FEM_ROD_DEMO_PERIODS": "2",
           "FEM_ROD_DEMO_SOLVERS": "box", "FEM_ROD_DEMO_NO_GIF": "1"}
    completed = subprocess.run([sys.executable, str(REPO / "demos" / "environments.py")], capture_output=True,
                               text=True, env=env, timeout=600)
    assert completed.returncode == 0, completed.stderr
    from scipy.integrate import trapezoid

    from fem_rod.io.vtk import read_pvd

    lines, strides = completed.stdout.splitlines(), {}
    for name in ("nominal", "slope", "friction_patch", "swimming_rft", "peg_array", "sidewinding_3d"):
        (row,) = [line.split() for line in lines if line.startswith(name + " ") and " box " in line]
        # the series: every 5th sample of 2 periods; its body's centre moved over the last period by the stride
        dt = load_scene(SCENES / f"{name}.toml").numerics.dt
        series = read_pvd(tmp_path / name / "body.pvd")
        times = np.array([t for t, _ in series])
        np.testing.assert_allclose(times, 5 * dt * np.arange(int(round(2 / dt)) // 5 + 1), rtol=0, atol=1e-9)
        centre = {round(t, 9): trapezoid(mesh.points, mesh.point_data["s"], axis=0) for t, mesh in series}
        assert float(row[2]) == pytest.approx(-np.linalg.norm(centre[2.0] - centre[1.0]), abs=6e-5), name
        if name == "peg_array":
            positions = np.array([mesh.points for _, mesh in series])
            _assert_pegs_drawn_where_the_body_went(tmp_path / name / "obstacles.vtp", positions)
        strides[name] = row[2]
    spacings = {row[0]: row for row in (line.split() for line in lines) if row[0] in ("0.20", "0.25", "0.40")}
    assert len(spacings) == 3 and spacings["0.25"][1] == strides["peg_array"]     # the scene's own spacing
    in_contact = {spacing: float(row[3].rstrip("%")) for spacing, row in spacings.items()}
    assert int(spacings["0.20"][2]) > int(spacings["0.25"][2]) > 0 and in_contact["0.20"] > in_contact["0.25"] > 0
    # 0.4 L apart the pegs stand clear of the body's path: no contact, and the flat ground's stride
    assert spacings["0.40"][2:4] == ["0", "0.0%"] and spacings["0.40"][1] == strides["nominal"]


@pytest.mark.slow
def test_wall_impact_in_3d_matches_the_planar_run():
    """The spatial box rows take the same law (a vertical wall and a peg the body never reaches)."""
    scene = make_scene(dim=3, body={"EI": 1.0, "EA": 1e4, "alpha": 0.0, "radius": ROD_RADIUS},
                       environment={"obstacles": {"stiffness": 1e4, "damping": 20.0, "smoothing": 1e-4,
                                                  "friction": 0.0,
                                                  "walls": [{"point": [0, WALL_Y, 0], "normal": [0, 1, 0]}],
                                                  "pegs": [{"center": [0.5, 0.3], "radius": 0.05}]}},
                       initial={"velocity": [0.0, -1.0, 0.0]},
                       numerics={"N": 11, "dt": 5e-4, "scheme": "bdf2"},
                       run={"periods": 0.2, "measure_periods": 1})
    result = simulate(scene, "box")
    assert result.completed, result.message
    e_3d = result.trajectory["V"][-1, :, 1].mean()
    e_planar, _, _ = _wall_impact(20.0, 5e-4, 1e-4)
    assert e_3d == pytest.approx(e_planar, rel=1e-8)
    assert np.abs(result.trajectory["r"][:, :, 2]).max() < 1e-12


@pytest.mark.parametrize("obstacles, names", [   # the obstacles, where they are, what is wrong with the body
    ({"pegs": [{"center": [0.5, 0.5], "radius": 0.1}, {"center": [0.6, 0.5], "radius": 0.1}]},
     ["environment.obstacles", "pegs[0]", "pegs[1]", "[0.5, 0.5]", "[0.6, 0.5]", "0.1"]),
    ({"pegs": [{"center": [0.5, 0.05], "radius": 0.1}]}, ["pegs[0]", "[0.5, 0.05]", "body.radius"]),
    ({"walls": [{"point": [0, 0.01], "normal": [0, 1]}]}, ["walls[0]", "[0, 0.01]", "node 0", "body.radius"]),
])
def test_bad_obstacles_exit_2_before_any_solve(tmp_path, capsys, obstacles, names):
    import tomli_w

    from fem_rod.cli import main

    path = tmp_path / "scene.toml"
    path.write_bytes(tomli_w.dumps({"units": "dimensionless", "body": {"radius": 0.02},
                                    "environment": {"obstacles": obstacles}}).encode())
    assert main(["run", str(path)]) == 2
    assert_names(capsys.readouterr().err, path, *names)


def test_peg_spacing_study_validates_every_point():
    from fem_rod.studies.sweep_spec import load_sweep_spec

    spec = load_sweep_spec(REPO / "demos" / "sweeps" / "peg_spacing.toml")
    assert spec.size == 10
    spacings = [spec.scenes[flat].environment.obstacles.lattices[0].spacing for flat in range(spec.size)]
    assert spacings == pytest.approx(np.linspace(0.15, 0.6, 10))


def test_describe_lists_the_obstacles(capsys):
    from fem_rod.cli import main

    assert main(["describe", str(SCENES / "peg_array.toml")]) == 0
    text = capsys.readouterr().out
    assert "obstacles (docs/obstacles.md): 1960 pegs (0 single; lattices: hex spacing 0.25 radius 0.04 (1960 pegs))" \
        in text
    assert "no force beyond a gap of 0.04" in text


def test_a_step_that_jumps_past_its_candidate_lists_is_refused_and_retaken(monkeypatch):
    """With no margin for motion (patched to 0), the first step carries the body into contact range of a peg
    it did not list: the step is refused and taken again with fresh lists, and the body bounces off."""
    from fem_rod.solvers.box import obstacles as box_obstacles

    monkeypatch.setattr(box_obstacles, "MARGIN_FLOOR", 0.0)
    monkeypatch.setattr(box_obstacles, "FIRST_MARGIN", 0.0)
    peg_radius, gap, smoothing = 0.05, 0.0068, 1e-4       # listed within a + 40 δ + h/2 = a + 0.0065
    scene = make_scene(body={"EI": 1.0, "EA": 1e4, "radius": ROD_RADIUS},
                       environment={"obstacles": {"stiffness": 1e4, "damping": 0.0, "smoothing": smoothing,
                                                  "pegs": [{"center": [0.5, -(ROD_RADIUS + peg_radius + gap)],
                                                            "radius": peg_radius}]}},
                       initial={"velocity": [0.0, -1.0]},
                       numerics={"N": 201, "dt": 5e-4, "scheme": "bdf2"},
                       run={"periods": 0.06, "measure_periods": 1})
    result = simulate(scene, "box")
    assert result.completed, result.message
    assert result.stats.rejected_steps >= 1 and box_obstacles.MISSED_OBSTACLE in result.stats.outcomes
    trajectory = result.trajectory
    assert trajectory["V"][-1, 100, 1] > 0.0              # the body's middle bounced off the peg
    gaps = np.hypot(trajectory["r"][:, :, 0] - 0.5,
                    trajectory["r"][:, :, 1] + ROD_RADIUS + peg_radius + gap) - peg_radius - ROD_RADIUS
    assert -peg_radius < gaps.min() < 0.0                 # it pressed in (0.025 measured), nothing tunnelled
