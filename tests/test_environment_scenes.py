"""Environments through the scene files and the command line (issue 12 §5–§7; docs/environment.md).

* bad input: each case exits with code 2 before any solve, naming the field, the value and the bound
  (the names are checked, not the wording);
* ``--set slope``, ``C_t``, ``C_n``; ``fem-rod describe`` lists the environment; the run JSON
  has the contact observables of a ground that can be left;
* the box's node-local cell positions (docs/environment.md §5) stay within a small, step-order
  distance of the chain;
* the two solvers agree to 1 % in stride on the demo scenes slope, friction_patch and
  swimming_rft at their own numerics, and on a 3D crawler over a terrain.
"""
from __future__ import annotations

import json
import math

import numpy as np
from scipy.integrate import trapezoid
import pytest

from fem_rod.cli import main
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from tests.conftest import SCENES, SOLVERS, assert_names, make_scene, needs_dolfinx

BODY = "[body]\nEI = 13.0\n"
GROUND = "[ground]\nkappa2 = 7.8\n"
GRID = "x = [0.0, 1.0, 2.0, 3.0]\ny = [-1.0, 0.0, 1.0, 2.0]\n"
BAD_ENVIRONMENTS = {
    "negative gravity": ("[environment]\ngravity = -1.0\n", ["environment.gravity", "-1.0"]),
    "nan slope": ("[environment]\ngravity = 1.0\nslope = nan\n", ["environment.slope", "nan"]),
    "slope of 90 degrees": ("[environment]\ngravity = 1.0\nslope = 90.0\n", ["environment.slope", "90.0", "90"]),
    "ground normal pointing down": ("dim = 3\n[environment]\ngravity = 1.0\nnormal = [1.0, 0.0, -0.1]\n",
                                    ["environment", "normal", "nz"]),
    "slope without gravity": ("[environment]\nslope = 10.0\n", ["environment.gravity"]),
    "contact in a planar scene": ("[environment]\ngravity = 1.0\n[environment.contact]\n",
                                  ["environment.contact", "dim = 2", "dim = 3"]),
    "negative contact stiffness": ("dim = 3\n[environment]\ngravity = 1.0\n[environment.contact]\nstiffness = -5.0\n",
                                   ["environment.contact.stiffness", "-5.0"]),
    "medium with zero C_n": ("[environment.medium]\nC_t = 1.0\nC_n = 0.0\n", ["environment.medium.C_n", "0.0"]),
    "medium with negative C_t": ("[environment.medium]\nC_t = -1.0\nC_n = 2.0\n", ["environment.medium.C_t", "-1.0"]),
    "medium with one coefficient": ("[environment.medium]\nC_t = 1.0\n", ["environment.medium", "C_t", "C_n"]),
    "static below kinetic": (GROUND + "[environment.static_friction]\nratio = 0.5\nstribeck_speed = 0.1\n",
                             ["environment.static_friction.ratio", "0.5", "1"]),
    "stribeck speed below the regularisation": (
        GROUND + "[environment.static_friction]\nratio = 1.5\nstribeck_speed = 0.001\n",
        ["environment.static_friction.stribeck_speed", "0.001", "ground.eps_v", "0.003"]),
    "friction patch with a negative value": (
        GROUND + "[[environment.friction_map.patches]]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\nkappa2 = -1.0\n",
        ["environment.friction_map.patches.0.kappa2", "-1.0"]),
    "friction grid that misses the body": (
        GROUND + "[environment.friction_map.grid]\nx = [2.0, 3.0, 4.0, 5.0]\ny = [-1.0, 0.0, 1.0, 2.0]\n"
        "kappa2 = [[1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0]]\n",
        ["environment.friction_map.grid", "node 0"]),
    "friction grid of the wrong shape": (
        GROUND + "[environment.friction_map.grid]\n" + GRID + "kappa2 = [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]\n",
        ["environment.friction_map.grid", "kappa2", "4"]),
    "height grid with a nan": (
        "dim = 3\n[environment]\ngravity = 1.0\n[environment.contact]\n[environment.height.grid]\n" + GRID +
        "z = [[0.0, 0.0, 0.0, 0.0], [0.0, nan, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n",
        ["environment.height.grid.z.1.1", "nan"]),
    "height grid not increasing": (
        "dim = 3\n[environment]\ngravity = 1.0\n[environment.contact]\n[environment.height.grid]\n"
        "x = [0.0, 2.0, 1.0, 3.0]\ny = [-1.0, 0.0, 1.0, 2.0]\nz = [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], "
        "[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]\n", ["environment.height.grid", "x"]),
    "terrain above the initial body": (
        "dim = 3\n[environment]\ngravity = 1.0\n[environment.contact]\n[[environment.height.components]]\n"
        "kind = \"bump\"\namplitude = 0.1\ncentre = [0.5, 0.0]\nwidth = 0.2\n",
        ["environment.height", "node 24"]),
    "terrain without contact": (
        "dim = 3\n[environment]\ngravity = 1.0\n[[environment.height.components]]\nkind = \"plane\"\n"
        "gradient = [0.0, 0.0]\n", ["environment.height", "environment.contact"]),
    "unknown environment key": ("[environment]\nfloor = 1.0\n", ["floor", "[environment]"]),
}


@pytest.mark.parametrize("case", list(BAD_ENVIRONMENTS))
def test_bad_environment_is_refused_before_any_solve(case, tmp_path, capsys):
    text, names = BAD_ENVIRONMENTS[case]
    head = "".join(line + "\n" for line in text.splitlines() if line.startswith("dim"))
    rest = "".join(line + "\n" for line in text.splitlines() if not line.startswith("dim"))
    path = tmp_path / "scene.toml"
    path.write_text(head + BODY + rest)
    assert main(["run", str(path), "--quiet"]) == 2
    assert_names(capsys.readouterr().err, path, *names)


def test_set_short_names_tilt_the_ground_and_add_the_medium():
    scene = load_scene(SCENES / "slope.toml", ["slope=3.5"])
    assert scene.environment.slope == 3.5
    swim = load_scene(SCENES / "nominal.toml", ["C_t=2.0", "C_n=4.5", "ground=none"])
    assert (swim.environment.medium.C_t, swim.environment.medium.C_n) == (2.0, 4.5) and swim.ground is None
    with pytest.raises(Exception, match="environment.slope = 95"):
        load_scene(SCENES / "slope.toml", ["slope=95"])


def test_describe_lists_the_environment(capsys):
    assert main(["describe", str(SCENES / "swimming_rft.toml")]) == 0
    out = capsys.readouterr().out
    assert "resistive-force medium: C_t = 5.719, C_n = 9.318 (lighthill formula, viscosity 2)" in out
    assert main(["describe", str(SCENES / "slope.toml")]) == 0
    out = capsys.readouterr().out
    assert "slope 0.5 deg, uphill towards 180 deg" in out and "μ_n = κ2/g~ = 0.5" in out
    assert main(["describe", str(SCENES / "nominal.toml")]) == 0
    assert "environment: the flat, uniform ground of docs/theory/environment.md#theory-env-default" in capsys.readouterr().out


def test_run_json_has_the_contact_observables_of_a_flight(tmp_path, capsys):
    """A rod thrown up at v0 = 1 under g~ = 10 is airborne for 0.2 of a 0.3 run."""
    path = tmp_path / "throw.toml"
    path.write_text("dim = 3\n[body]\nEI = 50.0\n[environment]\ngravity = 10.0\n[environment.contact]\n"
                    "[initial]\nvelocity = [0.0, 0.0, 1.0]\n[numerics]\nN = 8\ndt = 0.001\n[run]\nperiods = 0.3\n")
    assert main(["run", str(path), "--json"]) == 0
    contact = json.loads(capsys.readouterr().out)["contact"]
    assert contact["lifted_fraction"] == pytest.approx(0.2 / 0.3, abs=0.01)
    assert contact["max_lifted_fraction"] == 1.0
    assert contact["contact_time_fraction"] == pytest.approx(0.1 / 0.3, abs=0.01)
    assert main(["run", str(SCENES / "slope.toml"), "--json", "--set", "periods=1"]) == 0
    assert "contact" not in json.loads(capsys.readouterr().out)   # a carried ground has none


def cell_drift(dt: float, periods: float = 2.0) -> np.ndarray:
    """max over the cells of |r_c - chain midpoint|/Δs after each step of the friction_patch crawler."""
    scene = load_scene(SCENES / "friction_patch.toml", [f"dt={dt}"])
    solver = make_solver("box", scene)
    drift = []
    for step in range(1, int(round(periods / dt)) + 1):
        assert solver.try_step(step * dt).converged
        sample = solver.sample()
        velocity = 0.5 * (sample["V"][1:] + sample["V"][:-1])
        local = solver._environment.cell_positions(solver._environment.cells, velocity, solver_c0(solver, dt, step))
        chain = solver._chain(solver._levels[0])
        drift.append(np.abs(local - 0.5 * (chain[1:] + chain[:-1])).max() / solver.ds)
    return np.array(drift)


def test_the_node_local_cell_positions_stay_near_the_chain():
    """docs/environment.md §5: inside a step the box reads the cell positions r_c = (R V̄ - h̄_r)/c0 from
    the cell's own velocity unknowns; after the step they differ from the chain's cell midpoints by the
    step's inconsistency between R V and the BDF rate of the chain, which does not accumulate (the
    history restarts from the chain every step). Measured on the friction_patch crawler (N = 50, two
    periods from rest): at dt = T/50 at most 7.2e-3 Δs (the impulsive first step, backward Euler) and
    2.1e-3 Δs afterwards; at T/100 1.9e-3 and 2.5e-4 Δs."""
    coarse, fine = cell_drift(0.02), cell_drift(0.01)
    print(f"cell drift / Δs: T/50 first {coarse[0]:.3g}, later max {coarse[1:].max():.3g}; "
          f"T/100 first {fine[0]:.3g}, later max {fine[1:].max():.3g}")
    assert coarse.max() < 1e-2 and coarse[1:].max() < 3e-3
    assert fine[0] < coarse[0] / 3 and fine[1:].max() < coarse[1:].max() / 4   # order >= 2 in dt after the start
    assert coarse[-50:].max() < 2 * coarse[1:51].max()                         # no accumulation


def solver_c0(solver, dt, step):
    """c0 = a0/Δt of the step just taken (backward Euler on the first step, then BDF2)."""
    a0 = solver.scheme.coefficients(dt, None if step == 1 else dt)[0]
    return a0 / dt


# -- the two solvers agree ------------------------------------------------------------------------

@pytest.mark.fem
@pytest.mark.slow
@needs_dolfinx
@pytest.mark.parametrize("name", ["slope", "friction_patch", "swimming_rft"])
def test_the_solvers_agree_on_the_environment_demo_scenes(name):
    scene = load_scene(SCENES / f"{name}.toml")
    strides = {}
    for solver in ("box", "fem"):
        result = simulate(scene, solver)
        assert result.completed, result.message
        from fem_rod.observables import measure_gait

        strides[solver] = measure_gait(result.trajectory, scene.period, scene.run.measure_periods).stride
    assert strides["fem"] == pytest.approx(strides["box"], rel=1e-2)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_rod_slides_down_a_planar_terrain_as_down_the_equal_slope(solver):
    """The terrain h = -y tan φ (a height field, contact; the body lies along x on it) is the incline of
    slope φ: it slides sideways at a = g (sin φ - μ cos φ) along the terrain, with the surface normal ν
    from ∇h (docs/environment.md §2)."""
    mu, phi, gravity = 0.3, math.radians(30.0), 10.0
    scene = make_scene(["dim=3"], body={"EI": 50.0}, ground={"kappa1": 1.0, "kappa2": mu * gravity, "eps_v": 1e-4},
                       environment={"gravity": gravity, "contact": {},
                                    "height": {"components": [{"kind": "plane", "gradient": [0.0, -math.tan(phi)]}]}},
                       numerics={"N": 8, "dt": 0.01}, run={"periods": 1.0})
    result = simulate(scene, solver)
    assert result.completed, result.message
    traj = result.trajectory
    keep = traj.t >= 0.3
    velocity = traj["V"].mean(axis=1)[keep]
    along = velocity @ np.array([0.0, math.cos(phi), -math.sin(phi)])   # downhill along the terrain is +y
    acceleration = np.polyfit(traj.t[keep], along, 1)[0]
    assert acceleration == pytest.approx(gravity * (math.sin(phi) - mu * math.cos(phi)), rel=1e-3)
    assert np.abs(velocity[:, 0]).max() < 1e-9


@pytest.mark.fem
@pytest.mark.compat
@needs_dolfinx
def test_the_solvers_agree_on_a_rod_resting_in_a_sine_valley():
    """A soft rod dropped into a sine valley h = -0.05 sin(π x) (a curved height field: the FEM reads it
    through its second-order Taylor coefficients) settles with the vertical ground force equal to its
    weight; both solvers agree on the resting shape."""
    scene = make_scene(["dim=3"], body={"EI": 0.5, "alpha": 0.5}, ground={"kappa1": 1.0, "kappa2": 5.0},
                       environment={"gravity": 10.0, "contact": {"stiffness": 1e3},
                                    "height": {"components": [{"kind": "sine", "amplitude": -0.05,
                                                               "wavelength": 2.0}]}},
                       numerics={"N": 40, "dt": 0.01}, run={"periods": 2})
    shapes = {}
    for solver in ("box", "fem"):
        result = simulate(scene, solver)
        assert result.completed, result.message
        traj = result.trajectory
        # the weight g~ m L; the box applies the contact at the cell midpoints, which lie on the chords
        # above the curved terrain (a sagitta h'' Δs²/8 = 1.9e-5 of a 1e-2 sink): its nodal samples
        # overestimate the load by 0.25 % here, O(Δs²). The FEM's vertex rule samples what it applies.
        vertical = trapezoid(traj["F"][-1, :, 2], traj.s)
        assert vertical == pytest.approx(10.0, rel=5e-3 if solver == "box" else 1e-5)
        shapes[solver] = traj["r"][-1]
    assert shapes["box"][:, 2].min() < -0.04   # it lies in the valley
    np.testing.assert_allclose(shapes["fem"], shapes["box"], atol=1e-3 * 0.05 + 2e-4)


def test_vtk_writes_the_ground_with_the_friction_map(tmp_path):
    """--vtk: ground.vts beside the body series, with the map's κ2 (3.9 on the ground, 15.6 beyond x = -3)."""
    import pyvista as pv

    from fem_rod.viz.environment import ground_surface

    scene = load_scene(SCENES / "friction_patch.toml")
    surface = ground_surface(scene, ((-4.0, -0.5), (0.0, 0.5)), 0.05)
    x, kappa2 = surface.points[:, 0], surface.point_data["kappa2"]
    np.testing.assert_allclose(kappa2[x < -3.5], 15.6, rtol=1e-7)
    np.testing.assert_allclose(kappa2[x > -2.5], 3.9, rtol=1e-7)
    assert main(["run", str(SCENES / "friction_patch.toml"), "--set", "periods=1", "--out", str(tmp_path),
                 "--vtk", "--vtk-every", "25", "--quiet"]) == 0
    ground = pv.read(tmp_path / "vtk" / "ground.vts")
    assert ground.n_points > 100 and np.allclose(ground.point_data["kappa2"], 3.9)   # one period: not there yet
