"""The obstacles of the FEM solvers: the slot function refreshed from the cKDTree (docs/obstacles.md §6).

:class:`FemObstacles` holds the :class:`~forms.obstacles.ObstacleCoefficients` (constants of
the law, the same numbers the box kernel reads, and one vector P1 function of
``N_RECORD * OBSTACLE_SLOTS`` components) and, before every residual and Jacobian assembly,
fills each node's slots with its nearest obstacles whose surface is within
``a + g_cut + SLOT_MARGIN`` of the node at the current Newton iterate (walls included,
nearest first). Unused slots hold a peg ``FAR_AWAY``: exactly no force. The slots change
only between assemblies and an obstacle outside them is beyond the contact range, so the
residual is the law of every obstacle. A node with more than ``K`` obstacles in contact range
stops the run with a clear error (:class:`TooManyContacts`).
"""
from __future__ import annotations

import numpy as np

from fem_rod.constants import (FAR_AWAY, L_DAMPING, L_EPS, L_RADIUS, L_SMOOTHING, L_STIFFNESS, N_RECORD,
                               OBSTACLE_SLOTS, PEG, R_KIND, R_X)
from fem_rod.forms.obstacles import ObstacleCoefficients
from fem_rod.physics.obstacles import contact_range, law_parameters, obstacle_index, pair_gaps
from fem_rod.solvers.fem import compat

SLOT_MARGIN = 0.05      # in L: how far beyond the contact range a node still lists an obstacle


class TooManyContacts(RuntimeError):
    """More obstacles in contact range of one node than the FEM has slots."""


def unused_slot() -> np.ndarray:
    record = np.zeros(N_RECORD)
    record[R_KIND] = PEG
    record[R_X] = FAR_AWAY
    return record


class FemObstacles:
    """Obstacle coefficients of one FEM solver and their per-iterate refresh (``on`` False without obstacles)."""

    def __init__(self, solver):
        scene = solver.scene
        obstacles = scene.obstacles
        self.on = obstacles is not None
        law = law_parameters(obstacles, scene.body.radius) if self.on else np.array([1.0, 0.0, 1.0, 1.0, 0.0])
        self.law = law
        mesh = solver.mesh
        constant = solver._constant
        space = compat.function_space(mesh, compat.element(mesh, "Lagrange", 1, (N_RECORD * OBSTACLE_SLOTS,)))
        self.slots = compat.function(space)
        self.coefficients = ObstacleCoefficients(
            stiffness=constant(law[L_STIFFNESS]), damping=constant(law[L_DAMPING]),
            smoothing=constant(law[L_SMOOTHING]), eps_v=constant(law[L_EPS]), rod_radius=constant(law[L_RADIUS]),
            slots=self.slots)
        n_nodes = solver.s.size
        self._slot_nodes = np.rint(space.tabulate_dof_coordinates()[:, 0] * (n_nodes - 1)).astype(int)
        self._position_nodes = np.rint(solver.position_space.tabulate_dof_coordinates()[:, 0]
                                       * (n_nodes - 1)).astype(int)
        self._position_dofs = np.asarray(solver.position_dofs)
        self._dim = solver.dim
        self._n_nodes = n_nodes
        self._empty = np.tile(unused_slot(), OBSTACLE_SLOTS)
        self.slots.x.array[:] = np.tile(self._empty, space.tabulate_dof_coordinates().shape[0])
        self._last = None
        if self.on:
            self.index = obstacle_index(obstacles)
            self.set = self.index.set
            self._g_cut = contact_range(law)

    def nodal_positions(self, array: np.ndarray) -> np.ndarray:
        positions = array[self._position_dofs].reshape(-1, self._dim)
        r = np.zeros((self._n_nodes, 3))
        r[self._position_nodes, :self._dim] = positions
        return r

    def update(self, array: np.ndarray) -> None:
        """Fill the slots from the node positions of the iterate ``array`` (skipped if unchanged)."""
        if not self.on:
            return
        r = self.nodal_positions(array)
        if self._last is not None and np.array_equal(r, self._last):
            return
        self._last = r.copy()
        rod_radius = self.law[L_RADIUS]
        offsets, indices = self.index.candidates_csr(r, rod_radius + self._g_cut + SLOT_MARGIN)
        counts = np.diff(offsets)
        records = self.set.records
        for node in np.flatnonzero(counts > OBSTACLE_SLOTS):   # rare: keep the K nearest, refuse a (K+1)-th contact
            candidates = indices[offsets[node]:offsets[node + 1]]
            gaps, _ = pair_gaps(records[candidates], np.repeat(r[[node]], candidates.size, axis=0), rod_radius)
            order = np.argsort(gaps, kind="stable")
            if gaps[order[OBSTACLE_SLOTS]] < self._g_cut:
                raise TooManyContacts(
                    f"node {node} is within contact range of {np.count_nonzero(gaps < self._g_cut)} obstacles; "
                    f"the FEM has {OBSTACLE_SLOTS} obstacle slots a node (a lattice this dense needs the box "
                    f"solver)")
            indices[offsets[node]:offsets[node + 1]] = candidates[order]
        kept = np.minimum(counts, OBSTACLE_SLOTS)
        rows = np.repeat(np.arange(self._n_nodes), kept)
        rank = np.arange(rows.size) - np.repeat(np.cumsum(kept) - kept, kept)
        chosen = indices[offsets[rows] + rank]
        table = np.tile(self._empty, (self._n_nodes, 1)).reshape(self._n_nodes, OBSTACLE_SLOTS, N_RECORD)
        table[rows, rank] = records[chosen]
        table = table.reshape(self._n_nodes, -1)
        self.slots.x.array[:] = table[self._slot_nodes].ravel()
