"""Combinations of a scene's sections that no solver can honour (docs/theory/rod.md#theory-boundary-conditions):
ends, loads, static solves, and what the periodic steady state (``run.protocol = "steady"``, docs/theory/steady_states.md#theory-steady-limits) cannot define."""
from __future__ import annotations

import numpy as np

from fem_rod.physics.initial import end_positions
from fem_rod.scene.model import Scene


def combination_problems(scene: Scene) -> list[str]:
    """What no solver can do with this scene (docs/theory/rod.md#theory-boundary-conditions): one line per problem, naming the field."""
    problems = []
    static = scene.run.mode == "static"
    init = scene.initial
    if init.shape == "natural" and init.mode > 0:
        problems.append("initial.mode: a free–free mode profile needs initial.shape = 'straight'")
    contact = scene.environment is not None and scene.environment.contact is not None   # N from contact
    if scene.loads.gravity is not None and scene.ground is not None and not contact:
        problems.append("loads.gravity: the ground already carries the weight (κ2 holds g); "
                        "gravity needs a scene without [ground]")
    if static:
        if scene.ground is not None:
            problems.append("ground: friction is not allowed in a static solve (run.mode = 'static')")
        if scene.actuation is not None:
            problems.append("actuation: muscles are not allowed in a static solve (run.mode = 'static')")
        moving = any(init.velocity) or init.spin != 0.0 or init.mode != 0 or init.twist_mode != 0
        if moving:
            problems.append("initial: a static solve starts at rest (velocity, spin and modes must be zero)")
    starts = end_positions(scene)
    for name, end in (("tail", scene.ends.tail), ("head", scene.ends.head)):
        field_name = f"ends.{name}"
        if static and end.amplitude is not None:
            problems.append(f"{field_name}.amplitude: an oscillating end has no static meaning")
        if not static and end.kind != "free" and end.position is not None and not np.allclose(
                end.position, starts[name], rtol=0.0, atol=1e-12):
            problems.append(f"{field_name}.position: a dynamic run holds an end where it starts "
                            f"({_xyz(starts[name])}); move it with kind = 'prescribed' and a velocity, "
                            "or use run.mode = 'static'")
        if scene.dim == 2:
            problems += _planar_end_problems(field_name, end)
    if scene.dim == 2 and scene.loads.gravity is not None and scene.loads.gravity[2] != 0.0:
        problems.append("loads.gravity: a planar scene (dim = 2) moves in the x–y plane; gz must be 0")
    if scene.run.protocol == "steady":
        problems += steady_problems(scene)
    return problems


def steady_problems(scene: Scene) -> list[str]:
    """Why the limit cycle of ``scene`` is not defined by the steady protocol's state (empty when it is).

    The cycle state (:mod:`fem_rod.protocols.steady`) is the body's time levels with the rigid motion
    removed, over one forcing period. It holds no position or heading, so the surroundings must look
    the same from everywhere (obstacles, friction maps, terrain and a slope do not); it holds no
    controller state (switches with hysteresis, muscle activations), and a self-oscillating controller
    sets a period of its own, so a proprioceptive controller has no fixed point of the period map;
    and it is planar, with nothing but the rod and its ground.
    """
    problems = []
    if scene.dim != 2:
        problems.append(f"run.protocol = 'steady': implemented for planar scenes only (dim = {scene.dim}); "
                        f"use run.protocol = 'finite'")
    if scene.run.mode == "static":
        problems.append("run.protocol = 'steady': a static solve (run.mode = 'static') has no cycle")
    if scene.actuation is not None and scene.actuation.controller is not None:
        problems.append("run.protocol = 'steady': actuation.controller (a feedback with its own state and, with "
                        "a self-oscillating head, its own period) has no limit cycle of the forcing period that "
                        "the cycle state can hold: use run.protocol = 'finite'")
    env = scene.environment
    if env is not None:
        varying = [name for name, present in (("obstacles", env.obstacles is not None),
                                              ("friction_map", env.friction_map is not None),
                                              ("height", env.height is not None), ("slope", env.tilted))
                   if present]
        if varying:
            problems.append(f"run.protocol = 'steady': environment.{', environment.'.join(varying)} depends on "
                            f"where the body is or which way it faces, and the limit-cycle state holds neither "
                            f"(a shifted or turned crawler is the same state): use run.protocol = 'finite'")
    return problems


def _planar_end_problems(field_name: str, end) -> list[str]:
    """In a planar scene forces lie in the x–y plane and moments are about z (b in the local frame)."""
    problems = []
    for name in ("position", "velocity", "amplitude", "force"):
        value = getattr(end, name)
        if value is not None and value[2] != 0.0:
            frame = "b" if (name == "force" and end.load == "follower") else "z"
            problems.append(f"{field_name}.{name}: a planar scene (dim = 2) needs the {frame} component 0")
    if end.moment is not None and (end.moment[0] != 0.0 or end.moment[1] != 0.0):
        axes = "τ and n" if end.load == "follower" else "x and y"
        problems.append(f"{field_name}.moment: a planar scene (dim = 2) has moments about z only "
                        f"(the {axes} components must be 0)")
    return problems


def _xyz(vector) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in vector) + "]"
