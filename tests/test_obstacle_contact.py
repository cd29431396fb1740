"""Rigid obstacles in the solvers (issue 12 §3, §5): wall impact (elastic: the energy the scheme loses
shrinks at its order; with contact damping the restitution of the spring–dashpot formula), the capstan
relation T1/T2 = exp(μθ), the run's contact observables, the checks before the solve and the overrides."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fem_rod.observables.obstacles import obstacle_contacts
from fem_rod.scene import SceneError, load_scene
from fem_rod.simulation import simulate
from tests.conftest import SCENES, make_scene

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


def test_elastic_wall_impact_loses_energy_only_at_the_schemes_order():
    """α = 0, no contact damping: the continuous bounce is perfectly elastic; BDF2's numerical
    dissipation over the contact shrinks as Δt³ (measured 1 - e = 6.3e-4, 8.2e-5, 1.0e-5 at
    Δt = 1e-3, 5e-4, 2.5e-4; contact time π/ω0 = 0.031)."""
    losses = []
    for dt in (1e-3, 5e-4):
        e, depth, result = _wall_impact(0.0, dt, 1e-3)
        losses.append(1.0 - e ** 2)            # the share of kinetic energy lost
        assert depth == pytest.approx(1.0 / math.sqrt(1e4), rel=0.03)   # v0/ω0, and the δ-smoothing
    assert 0 < losses[1] < 3e-4
    assert losses[0] / losses[1] > 6.0       # order ≥ 2.6


@pytest.mark.parametrize("damping", [20.0, 60.0])
def test_damped_wall_impact_restitution_matches_the_spring_dashpot(damping):
    zeta = damping / (2.0 * math.sqrt(1e4))
    expected = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta ** 2))
    e, _, result = _wall_impact(damping, 5e-4, 1e-4)
    assert e == pytest.approx(expected, rel=0.01)      # measured: 0.04 % at ζ = 0.1, 0.25 % at ζ = 0.3
    contacts = obstacle_contacts(result.scene, result.trajectory)
    assert contacts["count"] == 1 and contacts["touched"] == 1
    contact = contacts["contacts"][0]
    assert contact["obstacle"] == "walls[0] through [0, -0.1]"
    contact_time = math.pi / (math.sqrt(1e4) * math.sqrt(1.0 - zeta ** 2))
    assert contact["time_in_contact"] == pytest.approx(contact_time, rel=0.03)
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
