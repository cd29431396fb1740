"""A crawler over a curved terrain stays on the ground (issue 12; docs/environment.md §2.1).

The nominal gait in 3D on the contact ground over a sine valley ``h = -A sin(π x)``. Without the
contact's roll friction the sections roll freely about their axis (only the rotary inertia J ~ a²/2
opposes it): on a curved terrain the Kelvin–Voigt bending moment ``α EI ∂Ω/∂t`` is not parallel to
the curvature ``Ω`` and its twist part ``α EI (Ω × ∂Ω/∂t)·τ`` spins the whole body about its axis
(tens of rad per period), so the muscle couple about the rolled binormal bends the body out of the
ground and throws it up to 0.1 L into the air. With the roll friction (the default) the sections
hold their roll and the body stays on the ground, sunk by the contact's static sink ``g~/k``.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.observables.contact import contact_observables
from fem_rod.physics import environment as law
from fem_rod.physics.fields import evaluate_field
from fem_rod.simulation import simulate
from tests.conftest import make_scene, needs_dolfinx

GRAVITY, STIFFNESS = 10.0, 1e4
SINK = GRAVITY / STIFFNESS


def valley_crawler(amplitude, contact=None, periods=3.0):
    return make_scene(["dim=3"], body={"EI": 13.0, "EA": 1e4, "alpha": 0.1},
                      ground={"kappa1": 0.0, "kappa2": 7.8, "eps_v": 1e-3},
                      actuation={"mode": "torque", "amplitude": 66.0, "n_w": 1.0},
                      environment={"gravity": GRAVITY, "contact": {"stiffness": STIFFNESS, **(contact or {})},
                                   "height": {"components": [{"kind": "sine", "amplitude": -amplitude,
                                                              "wavelength": 2.0}]}},
                      numerics={"N": 30, "dt": 0.02}, run={"periods": periods, "measure_periods": 1})


def gaps_and_roll(scene, traj):
    """(gap z - h at every node and sample, the roll angle ∫ ω·τ dt of every node)."""
    par, program = law.environment_parameters(scene)
    r = traj["r"]
    height = evaluate_field(program, int(par[law.EP_FIELD_HEIGHT]), r.reshape(-1, 3))[0].reshape(r.shape[:2])
    spin = np.einsum("tni,tni->tn", traj["omega"], traj["tangent"])
    roll = np.concatenate([np.zeros((1, r.shape[1])), np.cumsum(0.5 * (spin[1:] + spin[:-1]) * np.diff(traj.t)[:, None],
                                                                  axis=0)])
    return r[..., 2] - height, roll


def stays_on_the_ground(scene, solver):
    result = simulate(scene, solver)
    assert result.completed, result.message
    traj = result.trajectory
    gap, roll = gaps_and_roll(scene, traj)
    settled = traj.t >= 0.25   # the body starts straight at z = 0, above the valley, and drops in
    contact = contact_observables(traj, scene)["contact"]
    return gap[settled], roll, contact, traj


@pytest.mark.parametrize("amplitude", [0.002, 0.01])
def test_a_crawler_over_a_sine_valley_stays_on_the_ground(amplitude):
    gap, roll, contact, traj = stays_on_the_ground(valley_crawler(amplitude), "box")
    assert np.abs(roll).max() < 0.02               # the sections hold their roll (rad)
    assert gap.max() < 1.5 * SINK                  # never in the air (bouncing: up to 0.1 L)
    assert gap.min() > -5.0 * SINK                 # nor pressed deep into the ground
    assert contact["normal_load_over_weight"] == pytest.approx(1.0, abs=0.01)
    if amplitude == 0.002:   # the body follows this shallow valley: all of it on the ground, at the sink
        assert contact["lifted_fraction"] < 0.02   # of the whole run, with the first drop into the valley
        assert (gap > 0.0).mean() < 0.01           # once settled: (nodes x samples) above the surface
        assert np.median(gap) == pytest.approx(-SINK, rel=0.1)
    assert traj["r"][-1, :, 0].mean() < 0.5 - 0.2   # and it crawls (towards -x)


def test_without_the_roll_friction_the_sections_spin_and_the_crawler_takes_off():
    """The cause, shown: roll_friction = 0 (the free roll of a round section with friction at its axis)."""
    gap, roll, _, _ = stays_on_the_ground(valley_crawler(0.01, {"roll_friction": 0.0}, periods=1.0), "box")
    assert np.abs(roll).max() > 1.0
    assert gap.max() > 0.05


@pytest.mark.fem
@pytest.mark.slow
@needs_dolfinx
def test_the_fem_crawler_over_a_sine_valley_stays_on_the_ground():
    gap, roll, contact, _ = stays_on_the_ground(valley_crawler(0.002, periods=2.0), "fem")
    assert np.abs(roll).max() < 0.02
    assert gap.max() < 1.5 * SINK
    assert contact["lifted_fraction"] < 0.02
    assert (gap > 0.0).mean() < 0.01


@pytest.mark.slow
def test_animate_draws_the_terrain_relief(tmp_path):
    """fem-rod animate: the height contours of the valley lie on the terrain (z = h), and the picture shows
    them; --vtk writes the terrain as ground.vts with z = h."""
    import imageio.v3 as iio
    import pyvista as pv

    from fem_rod.cli import main
    from fem_rod.viz.animate import COLOURS, TERRAIN_CONTOURS, terrain_contours
    from fem_rod.viz.environment import ground_surface

    scene = valley_crawler(0.01)
    par, program = law.environment_parameters(scene)
    contours = terrain_contours(ground_surface(scene, ((-1.0, -0.5), (1.5, 0.5)), 0.02))
    heights = evaluate_field(program, int(par[law.EP_FIELD_HEIGHT]), contours.points)[0]
    np.testing.assert_allclose(contours.points[:, 2], heights, atol=2e-4)   # on the surface (linear in a cell)
    assert len(np.unique(np.round(contours.points[:, 2], 6))) >= TERRAIN_CONTOURS // 2
    flat = make_scene(["dim=3"], environment={"gravity": GRAVITY, "contact": {}})
    assert terrain_contours(ground_surface(flat, ((-1.0, -0.5), (1.5, 0.5)), 0.02)) is None

    path = tmp_path / "valley.toml"
    path.write_text(
        'units = "dimensionless"\ndim = 3\n[body]\nEI = 13.0\nalpha = 0.1\n[ground]\nkappa1 = 0.0\nkappa2 = 7.8\n'
        '[actuation]\namplitude = 66.0\n[environment]\ngravity = 10.0\n[environment.contact]\n'
        '[[environment.height.components]]\nkind = "sine"\namplitude = -0.01\nwavelength = 2.0\n'
        '[numerics]\nN = 20\ndt = 0.02\n[run]\nperiods = 1\nmeasure_periods = 1\n')
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path), "--vtk", "--vtk-every", "25"]) == 0
    ground = pv.read(tmp_path / "vtk" / "ground.vts")
    expected = evaluate_field(program, int(par[law.EP_FIELD_HEIGHT]), ground.points)[0]
    np.testing.assert_allclose(ground.points[:, 2], expected, atol=1e-12)
    assert np.ptp(ground.points[:, 2]) > 0.015
    assert main(["animate", str(tmp_path / "result.npz"), "--frames", "2"]) == 0
    frames = iio.imread(tmp_path / "body.gif", index=None)
    pixels = frames[..., :3].reshape(-1, 3).astype(int)
    near = np.abs(pixels - np.array(COLOURS["contour"])).max(axis=1) <= 12
    assert near.sum() > 100   # the contour lines are in the picture
