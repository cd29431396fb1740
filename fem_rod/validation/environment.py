"""Checks of a scene's surroundings before any solve (docs/environment.md): what an ``[environment]`` asks
that the rest of the scene cannot give, and the initial body against its fields (a gridded map covers it,
a terrain does not rise above it)."""
from __future__ import annotations

import math

import numpy as np

from fem_rod.physics.environment import height_program
from fem_rod.physics.fields import evaluate_field
from fem_rod.physics.initial import initial_positions
from fem_rod.validation.obstacles import obstacle_problems

# docs/environment.md §3.3: the Stribeck speed must exceed this many ε_v, so that the
# regularised curve reaches (within 6 %) the static coefficient.
MIN_STRIBECK_OVER_EPS = 3.0
# Terrain may not rise above the initial body by more than this (lengths in L).
PENETRATION_TOLERANCE = 1e-9
# A gridded map must reach this far beyond the initial body (in L).
GRID_MARGIN = 0.0


def environment_problems(scene) -> list[str]:
    """One line per thing the ``[environment]`` asks that the rest of ``scene`` cannot give (before any solve)."""
    env = scene.environment
    if env is None:
        return []
    problems = []
    planar = scene.dim == 2
    for name in ("contact", "height"):
        if planar and getattr(env, name) is not None:
            problems.append(f"environment.{name}: a planar scene (dim = 2) has no normal direction; "
                            f"contact and terrain need dim = 3")
    if env.height is not None and env.contact is None:
        problems.append("environment.height: a terrain needs environment.contact (unilateral contact carries "
                        "the body over it)")
    if env.gravity is None and (env.tilted or env.contact is not None):
        what = "a slope" if env.tilted else "contact"
        problems.append(f"environment.gravity: {what} needs the gravity g~ = g L/c² (allowed: 0 < gravity; the "
                        f"ground's friction coefficient is then μ_n = κ2/g~)")
    ground = scene.ground
    for name in ("friction_map", "static_friction"):
        if getattr(env, name) is not None and ground is None:
            problems.append(f"environment.{name}: needs a [ground] (its friction is what the map or the static "
                            f"coefficient modifies)")
    if env.static_friction is not None and ground is not None:
        needed = MIN_STRIBECK_OVER_EPS * ground.eps_v
        if env.static_friction.stribeck_speed < needed:
            problems.append(f"environment.static_friction.stribeck_speed = {env.static_friction.stribeck_speed:g}: "
                            f"must be >= {MIN_STRIBECK_OVER_EPS:g} ground.eps_v = {needed:g} (the regularised "
                            f"friction must reach the static value; allowed: {needed:g} <= value <= 10)")
    if env.medium is not None and env.medium.viscosity is not None:
        problems += _formula_problems(env.medium, scene)
    if scene.run.mode == "static":
        problems.append("environment: not allowed in a static solve (run.mode = 'static'): its terms need "
                        "the motion")
    if scene.numerics.fem_elements != "P1-DG0":
        problems.append(f"environment: numerics.fem_elements = {scene.numerics.fem_elements!r}: the FEM's "
                        f"environment terms need 'P1-DG0' (the vertex rule)")
    problems += _coverage_problems(scene)
    problems += obstacle_problems(scene)
    return problems


def _formula_problems(medium, scene) -> list[str]:
    radius = scene.body.radius
    wavelength = medium.wavelength or (scene.actuation.period if scene.actuation is not None else 1.0)
    ratio = 2.0 * (0.09 if medium.formula == "lighthill" else 1.0) * wavelength / radius
    low = 1.0 if medium.formula == "lighthill" else math.exp(0.5)
    if ratio <= low * 1.0001:
        return [f"environment.medium: the {medium.formula} formula needs a slender body "
                f"(2{'q' if medium.formula == 'lighthill' else 'λ'}/a = {ratio:.3g} must exceed {low:.3g}; "
                f"body.radius = {radius:g}, wavelength = {wavelength:g}); give C_t and C_n instead"]
    return []


def _coverage_problems(scene) -> list[str]:
    """A gridded map must cover the initial body; a terrain may not rise above it."""
    env = scene.environment
    s = np.linspace(0.0, 1.0, max(scene.numerics.N, 2))
    positions = initial_positions(scene, s)
    problems = []
    grid = env.friction_map.grid if env.friction_map is not None else None
    if grid is not None:
        outside = [k for k, (x, y) in enumerate(positions[:, :2])
                   if not (grid.x[0] - GRID_MARGIN <= x <= grid.x[-1] + GRID_MARGIN
                           and grid.y[0] - GRID_MARGIN <= y <= grid.y[-1] + GRID_MARGIN)]
        if outside:
            k = outside[0]
            problems.append(f"environment.friction_map.grid: does not cover the region of the body: node {k} "
                            f"(s = {s[k]:.4g}) starts at ({positions[k, 0]:.4g}, {positions[k, 1]:.4g}), outside "
                            f"x = [{grid.x[0]:g}, {grid.x[-1]:g}], y = [{grid.y[0]:g}, {grid.y[-1]:g}] "
                            f"({len(outside)} nodes outside)")
    if env.height is not None and scene.dim == 3:
        heights = evaluate_field(np.asarray(height_program(env), float), 0, positions)[0]
        above = np.flatnonzero(heights > positions[:, 2] + PENETRATION_TOLERANCE)
        if above.size:
            k = int(above[np.argmax(heights[above] - positions[above, 2])])
            problems.append(f"environment.height: the terrain rises above the initial body (an initial "
                            f"penetration): at node {k} (s = {s[k]:.4g}, x = {positions[k, 0]:.4g}, "
                            f"y = {positions[k, 1]:.4g}) h = {heights[k]:.4g} > z = {positions[k, 2]:.4g} "
                            f"({above.size} nodes); lower the terrain under the start (allowed: h <= z)")
    return problems
