"""The obstacles' candidate lists of the box cells, kept over several steps (docs/obstacles.md §5–§6).

Each cell gets the obstacles that can come into contact range while the list is kept: the pegs
whose surface is within ``a + g_cut + h/2 + margin`` of the cell's midpoint (in the accepted
state the list was built from; ``h`` the cell's length), and every wall, in the order of their
indices (so a list kept or rebuilt sums the same terms in the same order: the same bits). The
``margin`` is ``KEPT_STEPS`` times what a node may move in one step. Before a step the list is
kept while the cells have moved since it was built by less than the margin minus that step's
motion, else rebuilt. They are obstacle indices in extra columns of the cell data (a negative
index ends a list), read by :func:`fem_rod.physics.obstacles.obstacle_loads` in the environment's
law. After the step :meth:`BoxObstacles.missed` says whether a cell came into contact range of an
obstacle that was not among its candidates (the step is then refused and taken again, shorter,
with a fresh list).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from fem_rod.physics.obstacles import _as3, contact_range, law_parameters, obstacle_index, pair_gaps

MARGIN_FLOOR = 0.02     # in L: the least margin, whatever the speeds
FIRST_MARGIN = 0.1      # in L: the margin of the first step (no motion known yet)
KEPT_STEPS = 4          # a list's margin covers this many steps' motion (a rebuild every few steps)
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
        self._columns: Optional[np.ndarray] = None
        self.width = 1
        self.builds = 0

    def forget(self) -> None:
        """Drop the kept list (the next :meth:`columns` builds one)."""
        self._candidate_codes = self._listed_at = self._columns = None

    def _moved(self, mid: np.ndarray, half: np.ndarray) -> float:
        """The most a cell moved since the list was built (its midpoint, plus its half-length's growth)."""
        listed_mid, listed_half, _ = self._listed_at
        return float(np.max(np.linalg.norm(mid - listed_mid, axis=1) + np.maximum(half - listed_half, 0.0)))

    def columns(self, chain: np.ndarray, margin: float) -> np.ndarray:
        """Candidate columns (n_cells, width) for the cells of the node chain (N, 3): obstacle indices, -1 after.

        ``margin``: what a node may move in the coming step (None before the first); the kept list
        serves while the cells moved less than its margin minus this."""
        mid = 0.5 * (chain[1:] + chain[:-1])
        half = 0.5 * np.linalg.norm(chain[1:] - chain[:-1], axis=1)
        step = max(FIRST_MARGIN if margin is None else margin, MARGIN_FLOOR)
        if self._columns is not None and self._moved(mid, half) + step <= self._listed_at[2]:
            return self._columns
        margin = KEPT_STEPS * step
        reach = self.rod_radius + self.g_cut + half + margin
        self._listed_at = (mid, half, margin)
        offsets, indices = self.index.candidates_csr(mid, reach)
        counts = np.diff(offsets)
        n_cells = mid.shape[0]
        rows = np.repeat(np.arange(n_cells), counts)
        codes = rows * len(self.set.records) + indices
        codes.sort()   # each cell's obstacles in the order of their indices (module docstring)
        self._candidate_codes = codes
        self.width = max(1, int(counts.max(initial=0)))
        out = np.full((n_cells, self.width), -1.0)
        out[rows, np.arange(indices.size) - offsets[rows]] = codes % len(self.set.records)
        self._columns = out
        self.builds += 1
        return out

    def missed(self, chain: np.ndarray) -> Optional[str]:
        """After a step: the first cell in contact range of an obstacle not among its candidates (a message), else None."""
        if self._candidate_codes is None:
            return None
        mid = 0.5 * (chain[1:] + chain[:-1])
        half = 0.5 * np.linalg.norm(chain[1:] - chain[:-1], axis=1)
        # an obstacle left out was farther than a + g_cut + h/2 + margin from the listed midpoint: no cell
        # that moved less than the margin (its half-length grown by as little) can have reached it
        if self._moved(mid, half) <= self._listed_at[2]:
            return None
        cells, obstacles = self.index.pairs(mid, self.rod_radius + self.g_cut + half)
        gap, _ = pair_gaps(self.set.records[obstacles], _as3(mid)[cells], self.rod_radius)
        close = gap < self.g_cut + half[cells]
        codes = cells[close] * len(self.set.records) + obstacles[close]
        lost = ~np.isin(codes, self._candidate_codes)
        if not lost.any():
            return None
        k, j = int(cells[close][lost][0]), int(obstacles[close][lost][0])
        self.forget()   # the step is taken again with a fresh list
        return f"cell {k} reached obstacle {self.set.name(j)} that was not among its candidates"
