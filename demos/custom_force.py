# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Python hooks: a custom force, a magnetic torque and an actuation callable
#
# Scenes stay pure data; a Python caller adds its own physics through
# `fem_rod.solvers.hooks` (docs/actuation.md §7), in both solvers:
#
# * `ExplicitLoads(force=f, couple=q)`: a distributed force and couple per unstretched
#   length, global components, `f(s, t, sample)` with `sample` the last accepted state
#   (applied explicitly, from that state);
# * `ActuationHook(a, mode, axis)`: an actuation `a(s, t)` that adds to the scene's;
# * a controller (`fem_rod.physics.control`).
#
# This demo pushes the nominal crawler sideways with a localised push near its head,
# then puts a "magnetic" torque on a soft robot: a body whose tail half carries a
# magnetisation m along its axis feels q = m τ × B in a uniform field B; a rotating field
# steers it. A run records the names of its hooks (`summary(...)["hooks"]`).
# Run it with `.venv/bin/python demos/custom_force.py` (about 10 s).

# +
import numpy as np

from fem_rod.observables.gait import centre_of_mass
from fem_rod.report import summary
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.hooks import ExplicitLoads, Hooks


def localised_push(s, t, sample, centre=0.8, width=0.05, strength=20.0):
    """A sideways (+y) push of a Gaussian profile near the head, during the third period only."""
    on = 1.0 if 2.0 <= t < 3.0 else 0.0
    force = np.zeros((s.size, 3))
    force[:, 1] = on * strength * np.exp(-0.5 * ((s - centre) / width) ** 2)
    return force


def magnetic_torque(s, t, sample, magnetisation=2.0, field_turns=0.25):
    """q = m τ(s) × B(t) on the tail half: B turns about z by field_turns per time unit."""
    tangent = np.array([np.interp(s, sample.s, sample["tangent"][:, k]) for k in range(3)]).T
    angle = 2 * np.pi * field_turns * t
    field = np.array([np.cos(angle), np.sin(angle), 0.0])
    couple = magnetisation * np.cross(tangent, field)
    couple[s > 0.5] = 0.0
    return couple


if __name__ == "__main__":
    scene = load_scene("demos/scenes/nominal.toml", ["periods=5", "run.measure_periods=2"])
    plain = simulate(scene, "box")
    pushed = simulate(scene, make_solver("box", scene, hooks=Hooks(loads=ExplicitLoads(force=localised_push,
                                                                                        name="localised push"))))
    for label, result in (("plain", plain), ("pushed", pushed)):
        rc = centre_of_mass(result.trajectory)[-1]
        print(f"{label:>7}: centre of mass at ({rc[0]:+.4f}, {rc[1]:+.4f}), hooks {summary(result, None)['hooks']}")

    robot = load_scene({"units": "dimensionless", "body": {"EI": 2.0, "alpha": 0.2},
                        "numerics": {"N": 31, "dt": 0.01}, "run": {"periods": 4}})
    steered = simulate(robot, make_solver("box", robot, hooks=Hooks(loads=ExplicitLoads(couple=magnetic_torque,
                                                                                         name="magnetic torque"))))
    heading = steered.trajectory["tangent"][:, robot.numerics.N // 4]
    angles = np.degrees(np.unwrap(np.arctan2(heading[:, 1], heading[:, 0])))
    print(f"magnetic robot: the tail half turned by {angles[-1] - angles[0]:+.1f} degrees following the field "
          f"(which turned {360 * 0.25 * steered.trajectory.t[-1]:.0f})")
# -
