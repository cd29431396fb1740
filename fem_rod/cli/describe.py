"""``fem-rod describe``: a scene in dimensionless groups and SI units, its numerics and its surroundings."""
from __future__ import annotations

import math
from typing import Optional

from fem_rod.cli.common import add_set_option, load_from_args
from fem_rod.constants import X_CUT
from fem_rod.physics import environment as law
from fem_rod.physics.obstacle_set import expand, lattice_centres
from fem_rod.scene import dimensionless_groups, physical_values
from fem_rod.scene.model import Actuation
from fem_rod.scene.obstacles import Obstacles
from fem_rod.validation.resolution import MIN_STEPS_PER_PERIOD


def register(sub) -> None:
    parser = sub.add_parser("describe", help="print a scene in dimensionless groups and SI units, with the "
                                             "--set name and unit of each value")
    parser.add_argument("scene")
    add_set_option(parser)
    parser.set_defaults(handler=describe)


def describe(args) -> int:
    """Print the scene: its groups, its SI values, the numerics and the surroundings."""
    scene = load_from_args(args)
    si = scene.scales.units == "SI"
    print(f"scene {scene.name!r} ({scene.scales.units} file): {scene.description}")
    print(f"  dim {scene.dim}, ground {'yes' if scene.ground else 'no'}, "
          f"actuation {describe_actuation(scene.actuation)}, ends {scene.ends.tail.kind}/{scene.ends.head.kind}")
    print("  dimensionless groups (docs/theory/rod.md#theory-groups; --set NAME=VALUE with these short names is always in these units):")
    for name, value in dimensionless_groups(scene).items():
        print(f"    {name:16s} {value:.6g}")
    print("  SI values" + (" (unit scales L = m = c = 1)" if not si else " (--set with the dotted key of the file, "
                                                                          "e.g. numerics.dt, is in these units)") + ":")
    for name, (value, unit) in physical_values(scene).items():
        print(f"    {name:16s} {value:.6g} {unit}")
    n = scene.numerics
    step = scene.time_step
    shown = f"{step * scene.scales.time:.6g} s = {step:.6g} L/c" if si else f"{step:g}"
    rounded = "" if abs(step - n.dt) <= 1e-12 * n.dt else f" (numerics.dt {n.dt:g} rounded to a whole number of steps)"
    print(f"  numerics: N = {n.N}, dt = {shown} (T/{scene.period / step:.4g}){rounded}, {n.scheme}, "
          f"{scene.n_steps} steps")
    print(f"  run: {scene.run.periods:g} periods, measured over the last {scene.run.measure_periods}, "
          f"protocol {scene.run.protocol}")
    print("\n".join("  " + line for line in environment_summary(scene)))
    print("  defaults: numerics.dt = 0.005 L/c when a file gives none (a step for unforced reference cases; a "
          f"forced run needs T/{MIN_STEPS_PER_PERIOD} or finer and the demo scenes set T/50, the convergence "
          "study's choice); EA~ = 1e4 (nearly inextensible) in both kinds of file, so an SI file without EA gets "
          "EA = 1e4 m c^2")
    return 0


def describe_actuation(actuation: Optional[Actuation]) -> str:
    """One line for ``fem-rod describe``: the mode of the single wave, or the components and the controller."""
    if actuation is None:
        return "none"
    if actuation.components is None and actuation.controller is None:
        return actuation.mode
    parts = [f"{c.mode} {c.shape} about {c.axis}" for c in actuation.components or ()]
    if actuation.controller is not None:
        parts.append(f"proprioceptive controller ({actuation.controller.mode} about {actuation.controller.axis})")
    return "; ".join(parts)


def environment_summary(scene) -> list[str]:
    """Lines for ``fem-rod describe``: what the ``[environment]`` adds (docs/environment.md), in scene units."""
    env = scene.environment
    if env is None:
        return ["environment: the flat, uniform ground of docs/theory/environment.md#theory-env-default" if scene.ground is not None
                else "environment: none (no ground, no medium)"]
    lines = ["environment (docs/environment.md):"]
    gravity = law.gravity_value(scene)
    if env.gravity is not None:
        mu = f", ground friction μ_n = κ2/g~ = {scene.ground.kappa2 / gravity:.4g}" if scene.ground else ""
        lines.append(f"  gravity g~ = {gravity:g}{mu}")
    angle, uphill = law.tilt(scene)
    if angle != 0.0:
        heading = math.degrees(math.atan2(uphill[1], uphill[0]))
        lines.append(f"  slope {math.degrees(angle):.4g} deg, uphill towards {heading:.4g} deg from x "
                     f"(in-plane gravity {gravity * math.sin(angle):.4g} per length)")
    if env.contact is not None:
        c = env.contact
        lines.append(f"  unilateral contact: k = {c.stiffness:g}, c = {c.damping_value:g}, smoothing {c.smoothing:g} "
                     f"(sinks {gravity * math.cos(angle) / c.stiffness:.3g} at rest); friction from the actual normal "
                     f"force; at the surface (rolling): {'yes' if c.at_surface else 'no'}; roll friction arm "
                     f"{c.roll_arm(scene.body.radius):g}")
    elif scene.ground is not None:
        lines.append("  the ground carries the weight (normal load κ2 (1+ε) cos φ)"
                     + (f", 3D support -{scene.ground.support_damping:g} V_z" if scene.dim == 3 else ""))
    if env.height is not None:
        kind = (f"gridded {len(env.height.grid.x)} x {len(env.height.grid.y)} (bicubic spline)"
                if env.height.grid is not None else
                " + ".join(part.kind for part in env.height.components))
        lines.append(f"  terrain z = h(x, y): {kind}")
    if env.friction_map is not None:
        fm = env.friction_map
        if fm.patches is not None:
            kind = f"{len(fm.patches)} patch(es)"
        elif fm.stripes is not None:
            kind = f"stripes, period {fm.stripes.period:g}, fraction {fm.stripes.fraction:g}"
        else:
            kind = f"grid {len(fm.grid.x)} x {len(fm.grid.y)} (bicubic spline)"
        lines.append(f"  friction map: {kind}, edge width {fm.edge:g}")
    if env.static_friction is not None and scene.ground is not None:
        sf = env.static_friction
        effective = law.effective_static_ratio(sf.ratio, sf.stribeck_speed, scene.ground.eps_v)
        lines.append(f"  static friction: μ_s/μ_k = {sf.ratio:g} over the Stribeck speed {sf.stribeck_speed:g} "
                     f"(the regularised law reaches {effective:.4g})")
    if env.medium is not None:
        c_t, c_n = law.medium_coefficients(scene)
        source = "given" if env.medium.C_t is not None else f"{env.medium.formula} formula, viscosity {env.medium.viscosity:g}"
        lines.append(f"  resistive-force medium: C_t = {c_t:.4g}, C_n = {c_n:.4g} ({source})")
    if env.obstacles is not None:
        lines += obstacle_summary(env.obstacles, scene.body.radius)
    return lines


def obstacle_summary(obstacles: Obstacles, rod_radius: float) -> list[str]:
    """Lines for ``fem-rod describe``: the obstacles and their contact law (docs/obstacles.md)."""
    obstacle_set = expand(obstacles)
    walls = len(obstacle_set.records) - obstacle_set.n_pegs
    lattices = ", ".join(f"{lattice.kind} spacing {lattice.spacing:g} radius {lattice.radius:g} "
                         f"({len(lattice_centres(lattice))} pegs)"
                         for lattice in obstacles.lattices)
    contact_range = X_CUT * obstacles.smoothing
    return [f"  obstacles (docs/obstacles.md): {obstacle_set.n_pegs} pegs ({len(obstacles.pegs)} single"
            + (f"; lattices: {lattices}" if lattices else "") + f"), {walls} wall(s)",
            f"    contact with the tube of radius {rod_radius:g}: k = {obstacles.stiffness:g}, "
            f"c = {obstacles.damping:g}, smoothing δ = {obstacles.smoothing:g} (no force beyond a gap of "
            f"{contact_range:.3g}), friction μ = {obstacles.friction:g} (ε = {obstacles.contact_eps_v:g})"]
