"""Checks of a scene's obstacles before any solve (docs/obstacles.md §1): they must not overlap each other
or the initial body, and a planar scene's walls stand upright."""
from __future__ import annotations

import math

import numpy as np

from fem_rod.constants import R_NX, R_NZ, R_RADIUS, R_X, R_Y
from fem_rod.physics.initial import initial_positions
from fem_rod.physics.obstacle_set import ObstacleSet
from fem_rod.physics.obstacles import ObstacleIndex, gaps_near, obstacle_index


def overlapping_pegs(index: ObstacleIndex, limit: int = 5) -> list[tuple[int, int]]:
    """Up to ``limit`` pairs ``(i, j)``, ``i < j``, of pegs whose discs overlap (centre distance < R_i + R_j).

    Linear in the number of pegs whatever their radii, on the index's classes of radius within a
    factor 2 (:class:`~fem_rod.physics.obstacles.ObstacleIndex`). Within a class a disjoint disc has
    a bounded number of neighbours within twice the class's largest radius (``query_pairs``); between
    two classes each disc of the larger class asks the smaller class's tree for the centres within its
    own radius plus that class's largest (the candidates not overlapping lie in a ring of that width).
    One peg of radius 500 beside a lattice of 10⁶ small pegs costs one query, not 10¹² pairs."""
    records = index.records
    centres, radii = records[:index.n_pegs, R_X:R_Y + 1], records[:index.n_pegs, R_RADIUS]
    found: set[tuple[int, int]] = set()

    def check(i: np.ndarray, j: np.ndarray) -> bool:
        overlap = np.hypot(*(centres[i] - centres[j]).T) < radii[i] + radii[j]
        for a, b in zip(i[overlap], j[overlap]):
            found.add((int(min(a, b)), int(max(a, b))))
            if len(found) >= limit:
                return True
        return False

    for c, (big, tree, largest) in enumerate(index.classes):
        pairs = tree.query_pairs(2.0 * largest, output_type="ndarray")
        if pairs.size and check(big[pairs[:, 0]], big[pairs[:, 1]]):
            return sorted(found)
        for small, small_tree, reach in index.classes[c + 1:]:
            for start in range(0, big.size, 65536):   # bounded memory for the lists of neighbours
                block = big[start:start + 65536]
                lists = small_tree.query_ball_point(centres[block], radii[block] + reach)
                counts = np.fromiter((len(item) for item in lists), dtype=np.int64, count=block.size)
                if not counts.any():
                    continue
                near = np.fromiter((k for item in lists for k in item), dtype=np.int64, count=int(counts.sum()))
                if check(np.repeat(block, counts), small[near]):
                    return sorted(found)
    return sorted(found)


def overlap_problems(obstacles: ObstacleSet | ObstacleIndex) -> list[str]:
    """Pegs whose discs overlap each other, or that reach behind a wall (at most 5 reported)."""
    index = obstacles if isinstance(obstacles, ObstacleIndex) else ObstacleIndex(obstacles)
    obstacle_set = index.set
    problems = []
    pegs = obstacle_set.records[:obstacle_set.n_pegs]
    for i, j in overlapping_pegs(index):
        distance = float(np.hypot(*(pegs[i, R_X:R_Y + 1] - pegs[j, R_X:R_Y + 1])))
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


def penetration_problems(obstacles: ObstacleSet | ObstacleIndex, positions: np.ndarray, s: np.ndarray, rod_radius: float,
                         limit: int = 5) -> list[str]:
    """Nodes of the initial state whose tube penetrates an obstacle (gap < 0), obstacle and node named."""
    problems = []
    obstacle_set = obstacles.set if isinstance(obstacles, ObstacleIndex) else obstacles
    nodes, obstacles, gaps = gaps_near(obstacles, positions, rod_radius, 0.0)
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
    built = obstacle_index(obstacles)   # built once per run: the solver and the report use the same
    problems = [f"environment.obstacles: {p}" for p in overlap_problems(built)]
    if scene.dim == 2:
        for index, wall in enumerate(obstacles.walls):
            if len(wall.normal) == 3 and wall.normal[2] != 0.0:
                problems.append(f"environment.obstacles.walls[{index}].normal: a planar scene (dim = 2) needs "
                                f"a wall normal in the x–y plane (nz = 0), got {wall.normal}")
    s = np.linspace(0.0, 1.0, scene.numerics.N)
    problems += [f"environment.obstacles: {p}" for p in
                 penetration_problems(built, initial_positions(scene, s), s, scene.body.radius)]
    return problems
