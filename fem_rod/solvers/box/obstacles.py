"""The obstacles' candidate lists of the box cells, refreshed before each step (docs/obstacles.md §5–§6).

Before a step, each cell gets the obstacles that can come into contact range within it: the
pegs whose surface is within ``a + g_cut + h/2 + margin`` of the cell's midpoint (from the last
accepted state; ``h`` the cell's length, ``margin`` what a node may move in the step), and every
wall, in the order of their indices (so the same terms are summed in the same order whichever
list they come from). They are pruned in numba (:func:`step_candidates`) from a kept list that the
tree built with ``KEPT_STEPS`` times the margin; the kept list serves while the cells moved less
than its margin minus the step's. They are obstacle indices in extra columns of the cell data (a
negative index ends a list), read by :func:`fem_rod.physics.obstacles.obstacle_loads` in the
environment's law and by the rows' analytic obstacle terms. After the step
:meth:`BoxObstacles.missed` says whether a cell came into contact range of an obstacle that was
not among its candidates (the step is then refused and taken again, shorter, with a fresh list).
"""
from __future__ import annotations

from typing import Optional

import numba
import numpy as np

from fem_rod.physics.obstacles import (_as3, cells_to_nodes, contact_range, law_parameters, obstacle_force_sum,
                                       obstacle_index, packed_data, pair_gaps)
from fem_rod.constants import R_RADIUS, R_X, R_Y

MARGIN_FLOOR = 0.02     # in L: the least margin, whatever the speeds
FIRST_MARGIN = 0.1      # in L: the margin of the first step (no motion known yet)
KEPT_STEPS = 4          # a list's margin covers this many steps' motion (a rebuild every few steps)
MISSED_OBSTACLE = "an obstacle came into contact range that the step's candidate lists did not hold"


@numba.njit(cache=True)
def step_candidates(kept, mid, half, records, n_pegs, reach, out):
    """The obstacles of each cell's kept list (``kept`` (n_cells, w), -1 after) within ``reach + h/2`` of its
    midpoint (a peg's surface; every wall) into ``out`` (same shape, -1 after), in the kept order; the widest
    list's length."""
    width = 0
    for k in range(kept.shape[0]):
        count = 0
        for slot in range(kept.shape[1]):
            j = int(kept[k, slot])
            if j < 0:
                break
            if j < n_pegs:
                dx, dy = mid[k, 0] - records[j, R_X], mid[k, 1] - records[j, R_Y]
                if np.sqrt(dx * dx + dy * dy) - records[j, R_RADIUS] > reach + half[k]:
                    continue
            out[k, count] = j
            count += 1
        for slot in range(count, kept.shape[1]):
            out[k, slot] = -1.0
        width = max(width, count)
    return width


@numba.njit(cache=True)
def cell_midpoints(chain, mid, half):
    """Each cell's midpoint ``mid`` (n_cells, 3) and half-length ``half`` of the node chain (N, 3)."""
    for k in range(mid.shape[0]):
        length2 = 0.0
        for i in range(3):
            mid[k, i] = 0.5 * (chain[k + 1, i] + chain[k, i])
            d = chain[k + 1, i] - chain[k, i]
            length2 += d * d
        half[k] = 0.5 * np.sqrt(length2)


@numba.njit(cache=True)
def largest_motion(mid, half, listed_mid, listed_half):
    """The most a cell moved since it was listed: its midpoint's distance plus its half-length's growth."""
    moved = 0.0
    for k in range(mid.shape[0]):
        d2 = 0.0
        for i in range(3):
            d = mid[k, i] - listed_mid[k, i]
            d2 += d * d
        moved = max(moved, np.sqrt(d2) + max(half[k] - listed_half[k], 0.0))
    return moved


@numba.njit(cache=True)
def cell_obstacle_forces(mid, velocity, stretch, data, columns, out):
    """``out[k] = e_k Σ_j F_o,j`` at each cell's mean position and velocity, its candidates ``columns[k]``."""
    force = np.empty(3)
    for k in range(mid.shape[0]):
        obstacle_force_sum(mid[k], velocity[k], data, columns[k], 0, columns.shape[1], force)
        for i in range(3):
            out[k, i] = stretch[k] * force[i]


class BoxObstacles:
    """Index, law and per-step candidate columns of one box solver's obstacles (``on`` False without)."""

    def __init__(self, scene):
        obstacles = scene.obstacles
        self.on = obstacles is not None
        if not self.on:
            return
        self.index = obstacle_index(obstacles)
        self.set = self.index.set
        self.law = law_parameters(obstacles, scene.body.radius)
        self.rod_radius = scene.body.radius
        self.g_cut = contact_range(self.law)
        self._packed = packed_data(self.law, self.set.records)
        self._coarse: Optional[np.ndarray] = None      # the kept list and where it was built (mid, half, margin)
        self._coarse_at = None
        self._listed_at = None                         # this step's list: (mid, half, margin)
        self._columns: Optional[np.ndarray] = None
        self.width = 1
        self.builds = 0
        self._kept_geometry = None

    def forget(self) -> None:
        """Drop the kept list (the next :meth:`columns` builds one)."""
        self._coarse = self._coarse_at = self._listed_at = self._columns = None

    @staticmethod
    def _moved(mid: np.ndarray, half: np.ndarray, listed_at) -> float:
        """The most a cell moved since ``listed_at`` (its midpoint, plus its half-length's growth)."""
        listed_mid, listed_half, _ = listed_at
        return largest_motion(mid, half, listed_mid, listed_half)

    def _geometry(self, chain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(midpoints, half-lengths) of the chain's cells, kept for the last chain asked (a step asks for the
        new level's three times: :meth:`missed`, :meth:`sampled_force`, then the next step's :meth:`columns`)."""
        kept = self._kept_geometry
        if kept is not None and kept[0] is chain:
            return kept[1], kept[2]
        mid = np.empty((chain.shape[0] - 1, 3))
        half = np.empty(chain.shape[0] - 1)
        cell_midpoints(np.ascontiguousarray(chain, dtype=float), mid, half)
        self._kept_geometry = (chain, mid, half)
        return mid, half

    def columns(self, chain: np.ndarray, margin: float) -> np.ndarray:
        """Candidate columns (n_cells, width) for the cells of the node chain (N, 3): obstacle indices, -1 after.

        ``margin``: what a node may move in the coming step (None before the first). The step's list is
        the kept list's obstacles within ``a + g_cut + h/2 + margin`` of each midpoint; the kept list
        serves while the cells moved less than its margin minus this, else it is built again."""
        mid, half = self._geometry(chain)
        step = max(FIRST_MARGIN if margin is None else margin, MARGIN_FLOOR)
        if self._coarse is None or self._moved(mid, half, self._coarse_at) + step > self._coarse_at[2]:
            self._build(mid, half, KEPT_STEPS * step)
        fine = np.empty_like(self._coarse)
        width = step_candidates(self._coarse, mid, half, self.set.records, self.set.n_pegs,
                                self.rod_radius + self.g_cut + step, fine)
        self._listed_at = (mid, half, step)
        self.width = max(1, width)
        self._columns = fine[:, :self.width]
        return self._columns

    def _build(self, mid: np.ndarray, half: np.ndarray, margin: float) -> None:
        """The kept list: the tree's pegs within ``a + g_cut + h/2 + margin`` of each midpoint, then the walls,
        each cell's in index order."""
        offsets, indices = self.index.candidates_csr(mid, self.rod_radius + self.g_cut + half + margin)
        counts = np.diff(offsets)
        n_cells = mid.shape[0]
        rows = np.repeat(np.arange(n_cells), counts)
        codes = rows * len(self.set.records) + indices
        codes.sort()   # each cell's obstacles in the order of their indices (module docstring)
        coarse = np.full((n_cells, max(1, int(counts.max(initial=0)))), -1.0)
        coarse[rows, np.arange(indices.size) - offsets[rows]] = codes % len(self.set.records)
        self._coarse, self._coarse_at = coarse, (mid, half, margin)
        self.builds += 1

    def _candidate_codes(self) -> np.ndarray:
        """``cell * n_obstacles + obstacle`` of this step's candidates."""
        rows, slots = np.nonzero(self._columns >= 0)
        return rows * len(self.set.records) + self._columns[rows, slots].astype(np.int64)

    def sampled_force(self, chain: np.ndarray, velocity: np.ndarray, stretch: np.ndarray) -> Optional[np.ndarray]:
        """e Σ_j F_o,j per unstretched length at the nodes (N, 3), the law at the cell means and each node the
        mean of its cells (:func:`fem_rod.physics.obstacles.sampled_force` with ``at_cells``), from this step's
        candidates; None when they may not cover the chain (it moved more than their margin since)."""
        if self._listed_at is None:
            return None
        mid, half = self._geometry(chain)
        if self._moved(mid, half, self._listed_at) > self._listed_at[2]:
            return None
        cells = np.empty_like(mid)
        cell_obstacle_forces(mid, np.ascontiguousarray(0.5 * (velocity[1:] + velocity[:-1])),
                             0.5 * (stretch[1:] + stretch[:-1]), self._packed, self._columns, cells)
        return cells_to_nodes(cells)

    def missed(self, chain: np.ndarray) -> Optional[str]:
        """After a step: the first cell in contact range of an obstacle not among its candidates (a message), else None."""
        if self._listed_at is None:
            return None
        mid, half = self._geometry(chain)
        # an obstacle left out was farther than a + g_cut + h/2 + margin from the listed midpoint: no cell
        # that moved less than the margin (its half-length grown by as little) can have reached it
        if self._moved(mid, half, self._listed_at) <= self._listed_at[2]:
            return None
        cells, obstacles = self.index.pairs(mid, self.rod_radius + self.g_cut + half)
        gap, _ = pair_gaps(self.set.records[obstacles], _as3(mid)[cells], self.rod_radius)
        close = gap < self.g_cut + half[cells]
        codes = cells[close] * len(self.set.records) + obstacles[close]
        lost = ~np.isin(codes, self._candidate_codes())
        if not lost.any():
            return None
        k, j = int(cells[close][lost][0]), int(obstacles[close][lost][0])
        self.forget()   # the step is taken again with a fresh list
        return f"cell {k} reached obstacle {self.set.name(j)} that was not among its candidates"
