"""Checks of a scene's obstacles before any solve (docs/obstacles.md §1): they must not overlap each other
or the initial body, and a planar scene's walls stand upright."""
from __future__ import annotations

import math

import numpy as np

from fem_rod.constants import R_NX, R_NZ, R_RADIUS, R_X, R_Y
from fem_rod.physics.initial import initial_positions
from fem_rod.physics.obstacle_set import ObstacleSet, expand
from fem_rod.physics.obstacles import gaps_near


def overlap_problems(obstacle_set: ObstacleSet) -> list[str]:
    """Pegs whose discs overlap each other, or that reach behind a wall (at most 5 reported)."""
    from scipy.spatial import cKDTree

    problems = []
    pegs = obstacle_set.records[:obstacle_set.n_pegs]
    if len(pegs) > 1:
        tree = cKDTree(pegs[:, R_X:R_Y + 1])
        largest = pegs[:, R_RADIUS].max()
        for i, j in sorted(tree.query_pairs(2.0 * largest)):
            distance = float(np.hypot(*(pegs[i, R_X:R_Y + 1] - pegs[j, R_X:R_Y + 1])))
            if distance < pegs[i, R_RADIUS] + pegs[j, R_RADIUS]:
                problems.append(f"{obstacle_set.name(i)} and {obstacle_set.name(j)} overlap "
                                f"(centres {distance:.4g} apart, radii {pegs[i, R_RADIUS]:g} + "
                                f"{pegs[j, R_RADIUS]:g}): pegs must be disjoint")
                if len(problems) >= 5:
                    return problems
    for w, wall in enumerate(obstacle_set.walls):
        wall_index = obstacle_set.n_pegs + w
        normal = wall[R_NX:R_NZ + 1]
        horizontal = math.hypot(normal[0], normal[1])
        if horizontal == 0.0:
            continue     # a floor or ceiling: pegs are vertical, they stand on it
        # distance of the peg's axis from the wall plane, measured in the horizontal plane
        reach = ((pegs[:, R_X] - wall[R_X]) * normal[0] + (pegs[:, R_Y] - wall[R_Y]) * normal[1]) / horizontal
        for i in np.flatnonzero(reach < pegs[:, R_RADIUS])[:5]:
            problems.append(f"{obstacle_set.name(i)} and {obstacle_set.name(wall_index)} overlap "
                            f"(the peg's surface reaches {pegs[i, R_RADIUS] - reach[i]:.4g} L behind the wall)")
    return problems


def penetration_problems(obstacle_set: ObstacleSet, positions: np.ndarray, s: np.ndarray, rod_radius: float,
                         limit: int = 5) -> list[str]:
    """Nodes of the initial state whose tube penetrates an obstacle (gap < 0), obstacle and node named."""
    problems = []
    nodes, obstacles, gaps = gaps_near(obstacle_set, positions, rod_radius, 0.0)
    order = np.argsort(gaps)
    for pair in order[gaps[order] < 0.0][:limit]:
        node, obstacle = int(nodes[pair]), int(obstacles[pair])
        problems.append(f"the initial state penetrates obstacle {obstacle_set.name(obstacle)} at node {node} "
                        f"(s = {s[node]:.4g}): gap {gaps[pair]:.3g} L with body.radius = {rod_radius:g}; the "
                        f"initial state may not penetrate an obstacle (move the obstacle or the body)")
    return problems


def obstacle_problems(scene) -> list[str]:
    """Checks before the solve of a scene with obstacles: initial penetration (node and obstacle named),
    and walls of a planar scene that are not vertical. Empty without obstacles."""
    obstacles = scene.obstacles
    if obstacles is None:
        return []
    obstacle_set = expand(obstacles)
    problems = [f"environment.obstacles: {p}" for p in overlap_problems(obstacle_set)]
    if scene.dim == 2:
        for index, wall in enumerate(obstacles.walls):
            if len(wall.normal) == 3 and wall.normal[2] != 0.0:
                problems.append(f"environment.obstacles.walls[{index}].normal: a planar scene (dim = 2) needs "
                                f"a wall normal in the x–y plane (nz = 0), got {wall.normal}")
    s = np.linspace(0.0, 1.0, scene.numerics.N)
    problems += [f"environment.obstacles: {p}" for p in
                 penetration_problems(obstacle_set, initial_positions(scene, s), s, scene.body.radius)]
    return problems
