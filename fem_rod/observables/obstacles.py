"""Contact observables of the obstacles (docs/obstacles.md §8), from a recorded trajectory.

For each recorded sample the contact law is evaluated where the solver takes it (the box at the
cell means, the FEM at the nodes; the numpy version :func:`fem_rod.physics.obstacles.obstacle_force`,
only the obstacles in contact range), and
the force of obstacle ``j`` on the body is integrated along it with the trapezoidal rule:
``F_j = ∫ e F_o,j ds`` (per unstretched length times ``ds``). An obstacle is *in contact* at
a sample when some node's tube is within ``TOUCH δ`` of it (``g < 2δ``: the smooth penalty carries
the load at gaps of a few δ, so a loaded contact need not penetrate). Over the recorded samples:

* ``fraction_in_contact``: the share of sampling time with any obstacle in contact;
* per touched obstacle (the ``limit`` most loaded, by peak force): its name, the time in
  contact, the mean (over the run) and peak magnitudes of ``F_j``, of its normal part and of
  its friction part.

Time weights are the trapezoidal weights of the sample times, so unevenly spaced samples
(adaptive steps) count by the time they stand for.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from fem_rod.physics.obstacles import L_SMOOTHING, cell_means, law_parameters, obstacle_force, obstacle_index


TOUCH = 2.0


def _trapezoid_weights(x: np.ndarray) -> np.ndarray:
    weights = np.zeros_like(x, dtype=float)
    if x.size > 1:
        steps = np.diff(x)
        weights[:-1] += 0.5 * steps
        weights[1:] += 0.5 * steps
    return weights


def obstacle_contacts(scene, trajectory, at_cells: bool = False, limit: int = 20) -> Optional[dict]:
    """The ``obstacles`` object of the run JSON (module docstring), or None without obstacles.

    ``at_cells``: evaluate the law at the cell means (the box's rows), weights Δs (1 + ε̄) a cell;
    else at the nodes (the FEM's vertex rule), trapezoidal weights."""
    obstacles = scene.obstacles
    if obstacles is None:
        return None
    index = obstacle_index(obstacles)
    obstacle_set = index.set
    law = law_parameters(obstacles, scene.body.radius)
    n_obstacles = len(obstacle_set.records)
    s_weights = _trapezoid_weights(np.asarray(trajectory.s, dtype=float))
    t = np.asarray(trajectory.t, dtype=float)
    t_weights = _trapezoid_weights(t)
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    r, V, eps = trajectory["r"], trajectory["V"], trajectory["eps"]
    # Per sample, only the obstacles in contact range (a few near the body): the cost and the memory are
    # those of the pairs and of the obstacles touched, never of every peg (10⁶ pegs, thousands of samples).
    rows, ids, parts_total, parts_normal, parts_friction, near = [], [], [], [], [], []
    any_contact = np.zeros(t.size, dtype=bool)
    for i in range(t.size):
        if at_cells:
            points, velocities, stretch = cell_means(r[i], V[i], 1.0 + eps[i])
            weights = np.diff(trajectory.s) * stretch
        else:
            points, velocities, weights = r[i], V[i], s_weights * (1.0 + eps[i])
        pairs = obstacle_force(index, law, points, velocities)
        if pairs.nodes.size == 0:
            continue
        weight = weights[pairs.nodes][:, None]
        present, slot = np.unique(pairs.obstacles, return_inverse=True)
        sums = []
        for parts in (pairs.total, pairs.normal_force, pairs.friction):
            vectors = np.zeros((present.size, 3))
            np.add.at(vectors, slot, weight * parts)
            sums.append(np.linalg.norm(vectors, axis=1))
        touching = np.zeros(present.size, dtype=bool)
        touching[slot[pairs.gap < TOUCH * law[L_SMOOTHING]]] = True
        any_contact[i] = touching.any()
        rows.append(np.full(present.size, i))
        ids.append(present)
        parts_total.append(sums[0])
        parts_normal.append(sums[1])
        parts_friction.append(sums[2])
        near.append(touching)
    if ids:
        rows, ids, near = np.concatenate(rows), np.concatenate(ids), np.concatenate(near)
        parts_total, parts_normal, parts_friction = (np.concatenate(parts_total), np.concatenate(parts_normal),
                                                     np.concatenate(parts_friction))
    else:
        rows = ids = np.zeros(0, dtype=np.int64)
        near = np.zeros(0, dtype=bool)
        parts_total = parts_normal = parts_friction = np.zeros(0)
    touched = np.unique(ids[near])
    # (samples × touched obstacles) tables: the touched are few
    column = np.minimum(np.searchsorted(touched, ids), max(touched.size - 1, 0))
    keep = touched[column] == ids if touched.size else np.zeros(ids.size, dtype=bool)
    total = np.zeros((t.size, touched.size))
    normal = np.zeros((t.size, touched.size))
    friction = np.zeros((t.size, touched.size))
    touching = np.zeros((t.size, touched.size), dtype=bool)
    for out, values in ((total, parts_total), (normal, parts_normal), (friction, parts_friction),
                        (touching, near)):
        out[rows[keep], column[keep]] = values[keep]
    order = np.argsort(-total.max(axis=0), kind="stable")[:limit] if touched.size else np.zeros(0, dtype=int)

    def mean(values: np.ndarray) -> float:
        return float(values @ t_weights / duration) if duration > 0 else float(values.mean())

    return {
        "count": n_obstacles,
        "touched": int(touched.size),
        "fraction_in_contact": mean(any_contact.astype(float)),
        "contacts": [{
            "obstacle": obstacle_set.name(int(touched[k])),
            "index": int(touched[k]),
            "time_in_contact": float(touching[:, k].astype(float) @ t_weights),
            "mean_force": mean(total[:, k]),
            "peak_force": float(total[:, k].max()),
            "mean_normal_force": mean(normal[:, k]),
            "peak_normal_force": float(normal[:, k].max()),
            "mean_friction_force": mean(friction[:, k]),
            "peak_friction_force": float(friction[:, k].max()),
        } for k in order],
    }
