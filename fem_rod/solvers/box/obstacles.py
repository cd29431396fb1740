"""The obstacles' candidate lists of the box cells, refreshed before each step (docs/obstacles.md §5–§6).

Before a step, each cell gets the obstacles that can come into contact range within it:
the pegs whose surface is within ``a + g_cut + h/2 + margin`` of the cell's midpoint (from
the last accepted state; ``h`` the cell's length, ``margin`` what a node may move in the step),
nearest first, and every wall. They are obstacle indices in extra columns of the cell data
(a negative index ends a list), read by :func:`fem_rod.physics.obstacles.obstacle_loads` in
the environment's law. After the step :meth:`BoxObstacles.missed` says whether a cell came into
contact range of an obstacle that was not among its candidates (the step is then refused and
taken again, shorter, with a fresh list).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from fem_rod.physics.obstacles import _as3, contact_range, law_parameters, obstacle_index, pair_gaps

MARGIN_FLOOR = 0.02     # in L: the least margin, whatever the speeds
FIRST_MARGIN = 0.1      # in L: the margin of the first step (no motion known yet)
MISSED_OBSTACLE = "an obstacle came into contact range that the step's candidate lists did not hold"


def scene_obstacles(scene):
    """The scene's :class:`~fem_rod.scene.obstacles.Obstacles`, or None."""
    environment = getattr(scene, "environment", None)
    return getattr(environment, "obstacles", None) if environment is not None else None


class BoxObstacles:
    """Index, law and per-step candidate columns of one box solver's obstacles (``on`` False without)."""

    def __init__(self, scene):
        obstacles = scene_obstacles(scene)
        self.on = obstacles is not None
        if not self.on:
            return
        self.index = obstacle_index(obstacles)
        self.set = self.index.set
        self.law = law_parameters(obstacles, scene.body.radius)
        self.rod_radius = scene.body.radius
        self.g_cut = contact_range(self.law)
        self._candidate_codes: Optional[np.ndarray] = None
        self._listed_at = None
        self.width = 1

    def columns(self, chain: np.ndarray, margin: float) -> np.ndarray:
        """Candidate columns (n_cells, width) for the cells of the node chain (N, 3): obstacle indices, -1 after."""
        mid = 0.5 * (chain[1:] + chain[:-1])
        half = 0.5 * np.linalg.norm(chain[1:] - chain[:-1], axis=1)
        margin = max(FIRST_MARGIN if margin is None else margin, MARGIN_FLOOR)
        reach = self.rod_radius + self.g_cut + half + margin
        self._listed_at = (mid, half, margin)
        offsets, indices = self.index.candidates_csr(mid, reach)
        counts = np.diff(offsets)
        n_cells = mid.shape[0]
        self._candidate_codes = np.repeat(np.arange(n_cells), counts) * len(self.set.records) + indices
        self.width = max(1, int(counts.max(initial=0)))
        out = np.full((n_cells, self.width), -1.0)
        rows = np.repeat(np.arange(n_cells), counts)
        out[rows, np.arange(indices.size) - offsets[rows]] = indices
        return out

    def missed(self, chain: np.ndarray) -> Optional[str]:
        """After a step: the first cell in contact range of an obstacle not among its candidates (a message), else None."""
        if self._candidate_codes is None:
            return None
        mid = 0.5 * (chain[1:] + chain[:-1])
        half = 0.5 * np.linalg.norm(chain[1:] - chain[:-1], axis=1)
        listed_mid, listed_half, margin = self._listed_at
        # an obstacle left out was farther than a + g_cut + h/2 + margin from the listed midpoint: no cell
        # that moved less than the margin (its half-length grown by as little) can have reached it
        moved = np.linalg.norm(mid - listed_mid, axis=1) + np.maximum(half - listed_half, 0.0)
        if moved.max() <= margin:
            return None
        cells, obstacles = self.index.pairs(mid, self.rod_radius + self.g_cut + half)
        gap, _ = pair_gaps(self.set.records[obstacles], _as3(mid)[cells], self.rod_radius)
        close = gap < self.g_cut + half[cells]
        codes = cells[close] * len(self.set.records) + obstacles[close]
        lost = ~np.isin(codes, self._candidate_codes)
        if not lost.any():
            return None
        k, j = int(cells[close][lost][0]), int(obstacles[close][lost][0])
        return f"cell {k} reached obstacle {self.set.name(j)} that was not among its candidates"
