"""Contact of the rod's tube with rigid obstacles (docs/obstacles.md §1–§5).

The one law. For obstacle ``j`` (record layout of :mod:`fem_rod.scene.obstacles`) and an axis
point ``r`` moving at ``V``, with the gap ``g = d_j(r) - a`` and the outward normal ``ν``::

    p   = N(k δ φ(-g/δ), c_o (ν·V) σ(-g/δ))              normal force per stretched length, ≥ 0
    f   = -μ_j k δ φ(-g/δ) w / sqrt(|w|² + ε_o²),  w = V - (ν·V) ν     contact friction
    F_o = p ν + f

``φ`` the softplus, ``σ = φ'`` the logistic, both clamped at ``±X_CUT`` (exactly zero force
beyond the contact range ``g > X_CUT δ``); ``N(E, D) ≈ max(E - D, 0)`` the spring–dashpot pressure that
cannot pull (:mod:`fem_rod.physics.contact_pressure`). The law parameters are one vector
(``L_STIFFNESS … L_RADIUS``).

Implementations: :func:`contact_force` (numba, one obstacle, complex-step safe), called by
:func:`obstacle_loads` from the environment's law (:mod:`fem_rod.physics.environment`) and by
:meth:`ObstacleIndex.summed_force` (the sampled force); its analytic slopes
:func:`contact_force_slopes` / :func:`obstacle_force_slopes` (the planar box rows; checked against
:func:`force_and_slopes`, the complex step, and finite differences in the tests); :func:`pair_forces`
(numpy over (node, obstacle) pairs: observables, the energy budget) and the UFL twin
:mod:`fem_rod.forms.obstacles`. ``tests/test_obstacles.py`` checks them pointwise.

The spatial index :class:`ObstacleIndex` (``scipy.spatial.cKDTree`` on the peg centres)
selects the obstacles near given points: CSR candidate lists for the box, ``K`` nearest
slots for the FEM.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.special import spence

from fem_rod.constants import (L_DAMPING, L_EPS, L_RADIUS, L_SMOOTHING, L_STIFFNESS, N_LAW, N_RECORD, PEG,
                               R_FRICTION, R_KIND, R_NX, R_NY, R_NZ, R_RADIUS, R_X, R_Y, R_Z, X_CUT)
from fem_rod.physics.contact_pressure import contact_pressure, contact_pressure_slopes
from fem_rod.physics.smooth import softplus_and_logistic
from fem_rod.physics.obstacle_set import ObstacleSet, expand
from fem_rod.scene.obstacles import Obstacles


def law_parameters(obstacles: Obstacles, rod_radius: float) -> np.ndarray:
    """The law vector ``[k, c_o, δ, ε_o, a]`` of a scene's obstacles and the rod's radius."""
    return np.array([obstacles.stiffness, obstacles.damping, obstacles.smoothing, obstacles.contact_eps_v,
                     rod_radius])


def contact_range(law: np.ndarray) -> float:
    """g_cut = X_CUT δ: obstacles farther than this from the tube exert exactly no force."""
    return X_CUT * law[L_SMOOTHING]


# -- the law, one obstacle, numba ------------------------------------------------------------

@numba.njit(cache=True)
def gap_and_normal(rx, ry, rz, record, rod_radius):
    """(g, νx, νy, νz): the tube's gap to the obstacle and the outward normal at the axis point."""
    if record[R_KIND] == PEG:
        dx = rx - record[R_X]
        dy = ry - record[R_Y]
        rho = np.sqrt(dx * dx + dy * dy + 1e-300)   # an axis point on the peg's axis: no division by zero
        return rho - record[R_RADIUS] - rod_radius, dx / rho, dy / rho, 0.0 * rho
    nx, ny, nz = record[R_NX], record[R_NY], record[R_NZ]
    distance = nx * (rx - record[R_X]) + ny * (ry - record[R_Y]) + nz * (rz - record[R_Z])
    return distance - rod_radius, nx + 0.0 * distance, ny + 0.0 * distance, nz + 0.0 * distance


@numba.njit(cache=True)
def contact_force_split(rx, ry, rz, vx, vy, vz, record, law):
    """(p νx, p νy, p νz, fx, fy, fz): the normal force and the contact friction per stretched length of one
    obstacle on an axis point (global components; all zero beyond the contact range)."""
    gap, nx, ny, nz = gap_and_normal(rx, ry, rz, record, law[L_RADIUS])
    delta = law[L_SMOOTHING]
    x = -gap / delta
    if x.real <= -X_CUT:
        zero = 0.0 * (rx + vx)
        return zero, zero, zero, zero, zero, zero
    phi, sigma = softplus_and_logistic(x)
    elastic = law[L_STIFFNESS] * delta * phi
    approach = nx * vx + ny * vy + nz * vz
    pressure = contact_pressure(elastic, law[L_DAMPING] * approach * sigma)
    wx, wy, wz = vx - approach * nx, vy - approach * ny, vz - approach * nz
    slip = np.sqrt(wx * wx + wy * wy + wz * wz + law[L_EPS] * law[L_EPS])
    drag = record[R_FRICTION] * elastic / slip
    return pressure * nx, pressure * ny, pressure * nz, -drag * wx, -drag * wy, -drag * wz


@numba.njit(cache=True)
def contact_force(rx, ry, rz, vx, vy, vz, record, law):
    """(Fx, Fy, Fz) = p ν + f: force per stretched length of one obstacle on an axis point (global)."""
    px, py, pz, fx, fy, fz = contact_force_split(rx, ry, rz, vx, vy, vz, record, law)
    return px + fx, py + fy, pz + fz


@numba.njit(cache=True)
def summed_force(r, v, records, candidates, law):
    """Σ_j F_o,j over ``candidates`` (indices into ``records``) at one point; r, v length-3 (complex ok)."""
    fx = fy = fz = 0.0 * (r[0] + v[0])
    for j in candidates:
        gx, gy, gz = contact_force(r[0], r[1], r[2], v[0], v[1], v[2], records[j], law)
        fx += gx
        fy += gy
        fz += gz
    return fx, fy, fz


@numba.njit(cache=True)
def force_and_slopes(r, v, records, candidates, law, force, d_force_dr, d_force_dv):
    """F_o and its exact slopes ∂F/∂r, ∂F/∂v (3×3, by complex step) at one point; real r, v."""
    f = summed_force(r, v, records, candidates, law)
    force[0], force[1], force[2] = f[0], f[1], f[2]
    h = 1e-30
    rc = r.astype(np.complex128)
    vc = v.astype(np.complex128)
    for i in range(3):
        rc[i] += 1j * h
        f = summed_force(rc, vc, records, candidates, law)
        rc[i] -= 1j * h
        d_force_dr[0, i], d_force_dr[1, i], d_force_dr[2, i] = f[0].imag / h, f[1].imag / h, f[2].imag / h
        vc[i] += 1j * h
        f = summed_force(rc, vc, records, candidates, law)
        vc[i] -= 1j * h
        d_force_dv[0, i], d_force_dv[1, i], d_force_dv[2, i] = f[0].imag / h, f[1].imag / h, f[2].imag / h


@numba.njit(cache=True)
def clearly_out_of_range(rx, ry, rz, data, start, law, slack=0.0):
    """True when the obstacle record at ``data[start:]`` is beyond the contact range of the axis point (of
    every point within ``slack`` of it) by more than round-off (its force is exactly zero): a cheap real test
    before the law (complex-step safe: the real parts decide, as in :func:`contact_force`)."""
    reach = law[L_RADIUS] + X_CUT * law[L_SMOOTHING] + slack
    if data[start + R_KIND] == PEG:
        dx = rx.real - data[start + R_X]
        dy = ry.real - data[start + R_Y]
        bound = data[start + R_RADIUS] + reach
        return dx * dx + dy * dy > bound * bound * (1.0 + 1e-9)
    distance = data[start + R_NX] * (rx.real - data[start + R_X]) + data[start + R_NY] * (ry.real - data[start + R_Y]) \
        + data[start + R_NZ] * (rz.real - data[start + R_Z])
    return distance > reach * (1.0 + 1e-9)


@numba.njit(cache=True)
def contact_force_slopes(r, v, record, law, force, d_force_dr, d_force_dv):
    """Add F_o of one obstacle (:func:`contact_force`) to ``force`` (3) and its analytic slopes ∂F/∂r, ∂F/∂v
    to ``d_force_dr``, ``d_force_dv`` (3×3) at one point (real r, v; nothing beyond the contact range).

    With ``x = -g/δ``, ``∂g/∂r = ν``, ``J = ∂ν/∂r`` (``(I - ν νᵀ)/ρ`` in the plane for a peg, 0 for a wall):
    ``∂E/∂r = -k σ ν``, ``∂(ν·V)/∂r = J V``, ``∂D/∂r = c_o (-σ'/δ (ν·V) ν + σ J V)``, ``∂D/∂V = c_o σ ν``,
    ``p = N(E, D)`` (:func:`fem_rod.physics.contact_pressure.contact_pressure_slopes`), the slip ``w = V - (ν·V) ν``, ``f = -μ E w/s``,
    ``s = sqrt(|w|² + ε_o²)``; ``F = p ν + f``. Checked against the complex step in tests/test_obstacles.py."""
    rod_radius = law[L_RADIUS]
    gap, nx, ny, nz = gap_and_normal(r[0], r[1], r[2], record, rod_radius)
    delta = law[L_SMOOTHING]
    x = -gap / delta
    if x <= -X_CUT:
        return
    inverse_rho = 0.0
    if record[R_KIND] == PEG:
        inverse_rho = 1.0 / np.sqrt((r[0] - record[R_X]) ** 2 + (r[1] - record[R_Y]) ** 2)
    nu = (nx, ny, nz)
    phi, sigma = softplus_and_logistic(x)
    sigma_slope = sigma * (1.0 - sigma)
    stiffness, damping, mu = law[L_STIFFNESS], law[L_DAMPING], record[R_FRICTION]
    elastic = stiffness * delta * phi
    approach = nx * v[0] + ny * v[1] + nz * v[2]
    pressure, dp_de, dp_dd = contact_pressure_slopes(elastic, damping * approach * sigma)
    # J V (J is symmetric, zero outside the plane's 2×2 block for a peg)
    jv0 = inverse_rho * (v[0] - nx * (nx * v[0] + ny * v[1]))
    jv1 = inverse_rho * (v[1] - ny * (nx * v[0] + ny * v[1]))
    jv = (jv0, jv1, 0.0)
    w = (v[0] - approach * nx, v[1] - approach * ny, v[2] - approach * nz)
    slip = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + law[L_EPS] * law[L_EPS])
    drag = mu * elastic / slip
    for i in range(3):
        force[i] += pressure * nu[i] - drag * w[i]
    for j in range(3):
        de_dr = -stiffness * sigma * nu[j]
        dd_dr = damping * (-sigma_slope / delta * approach * nu[j] + sigma * jv[j])
        dp_dr = dp_de * de_dr + dp_dd * dd_dr
        dp_dv = dp_dd * damping * sigma * nu[j]
        # ∂w_i/∂r_j = -(ν_i (J V)_j + (ν·V) J_ij), ∂w_i/∂V_j = δ_ij - ν_i ν_j, and the slip's slopes
        ds_dr = 0.0
        ds_dv = 0.0
        for i in range(3):
            j_ij = inverse_rho * ((1.0 if i == j else 0.0) - nu[i] * nu[j]) if i < 2 and j < 2 else 0.0
            ds_dr -= w[i] * (nu[i] * jv[j] + approach * j_ij)
            ds_dv += w[i] * ((1.0 if i == j else 0.0) - nu[i] * nu[j])
        ds_dr /= slip
        ds_dv /= slip
        for i in range(3):
            j_ij = inverse_rho * ((1.0 if i == j else 0.0) - nu[i] * nu[j]) if i < 2 and j < 2 else 0.0
            dw_dr = -(nu[i] * jv[j] + approach * j_ij)
            dw_dv = (1.0 if i == j else 0.0) - nu[i] * nu[j]
            d_force_dr[i, j] += dp_dr * nu[i] + pressure * j_ij \
                - mu * (de_dr * w[i] + elastic * dw_dr - elastic * w[i] * ds_dr / slip) / slip
            d_force_dv[i, j] += dp_dv * nu[i] - mu * elastic * (dw_dv - w[i] * ds_dv / slip) / slip


@numba.njit(cache=True)
def candidate_forces(r, v, data, cell, first_column, n_slots, force, d_force_dr=None, d_force_dv=None):
    """Add Σ_j F_o,j per stretched length over the candidates of one point to ``force`` (3), and with
    ``d_force_dr``, ``d_force_dv`` (3×3) their analytic slopes (:func:`contact_force_slopes`; real r, v).

    ``data`` is :func:`packed_data` (the law, then the records); the candidates are the obstacle indices in
    ``cell[first_column : first_column + n_slots]``, a negative index ends the list. Candidates clearly out
    of range are skipped (their force is exactly zero). Complex-step safe without slopes."""
    law = data[:N_LAW]
    for slot in range(n_slots):
        j = int(cell[first_column + slot].real)
        if j < 0:
            break
        start = N_LAW + j * N_RECORD
        if clearly_out_of_range(r[0], r[1], r[2], data, start, law):
            continue
        record = data[start:start + N_RECORD]
        if d_force_dr is None:
            fx, fy, fz = contact_force(r[0], r[1], r[2], v[0], v[1], v[2], record, law)
            force[0] += fx
            force[1] += fy
            force[2] += fz
        else:
            contact_force_slopes(r, v, record, law, force, d_force_dr, d_force_dv)


@numba.njit(cache=True)
def obstacle_force_sum(r, v, data, cell, first_column, n_slots, force):
    """Σ_j F_o,j per stretched length into ``force`` (3, overwritten) at one point (:func:`candidate_forces`)."""
    force[0] = force[1] = force[2] = 0.0
    candidate_forces(r, v, data, cell, first_column, n_slots, force)


@numba.njit(cache=True)
def obstacle_force_slopes(r, v, data, cell, first_column, n_slots, force, d_force_dr, d_force_dv):
    """Σ_j F_o,j into ``force`` (3) and its slopes into ``d_force_dr``, ``d_force_dv`` (3×3), all overwritten,
    at one point (:func:`candidate_forces`); real r, v."""
    for i in range(3):
        force[i] = 0.0
        for j in range(3):
            d_force_dr[i, j] = 0.0
            d_force_dv[i, j] = 0.0
    candidate_forces(r, v, data, cell, first_column, n_slots, force, d_force_dr, d_force_dv)


@numba.njit(cache=True)
def obstacle_loads(r, v, e, data, cell, first_column, n_slots, out):
    """Add ``e Σ_j F_o,j`` (force per unstretched length) to ``out[0:3]`` at one point (complex-step safe;
    the candidates as :func:`candidate_forces`)."""
    force = np.zeros(3, out.dtype)
    candidate_forces(r, v, data, cell, first_column, n_slots, force)
    for i in range(3):
        out[i] += e * force[i]


@numba.njit(cache=True)
def summed_forces_at(r, v, records, pegs, n_pegs, law, out):
    """``out[i] = Σ_j F_o,j`` at each point ``r[i]``, ``v[i]``: the pegs of row ``pegs[i]`` (indices, ``n_pegs``
    or more: none), then every wall (records from ``n_pegs`` on)."""
    for i in range(r.shape[0]):
        fx = fy = fz = 0.0
        for slot in range(pegs.shape[1]):
            j = pegs[i, slot]
            if j >= n_pegs:
                continue
            gx, gy, gz = contact_force(r[i, 0], r[i, 1], r[i, 2], v[i, 0], v[i, 1], v[i, 2], records[j], law)
            fx += gx
            fy += gy
            fz += gz
        for j in range(n_pegs, records.shape[0]):
            gx, gy, gz = contact_force(r[i, 0], r[i, 1], r[i, 2], v[i, 0], v[i, 1], v[i, 2], records[j], law)
            fx += gx
            fy += gy
            fz += gz
        out[i, 0], out[i, 1], out[i, 2] = fx, fy, fz


def packed_data(law: np.ndarray, records: np.ndarray) -> np.ndarray:
    """One flat array: the law vector (``N_LAW``), then every record (``N_RECORD`` each), for the kernels."""
    return np.concatenate([np.asarray(law, dtype=float), np.ascontiguousarray(records, dtype=float).ravel()])


# -- the law over (node, obstacle) pairs ----------------------------------------------------

@numba.njit(cache=True)
def _pair_gaps_into(records, points, rod_radius, gaps, normals):
    for i in range(points.shape[0]):
        gaps[i], normals[i, 0], normals[i, 1], normals[i, 2] = gap_and_normal(
            points[i, 0], points[i, 1], points[i, 2], records[i], rod_radius)


def pair_gaps(records: np.ndarray, points: np.ndarray, rod_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(g, ν) for each pair row: ``records`` (n, N_RECORD) and ``points`` (n, 3) side by side
    (:func:`gap_and_normal`)."""
    points = _as3(points)
    gaps, normals = np.empty(points.shape[0]), np.empty((points.shape[0], 3))
    _pair_gaps_into(np.ascontiguousarray(records, dtype=float), points, float(rod_radius), gaps, normals)
    return gaps, normals


@numba.njit(cache=True)
def _pair_forces_into(records, r, V, nodes, obstacles, law, normal_force, friction):
    for i in range(nodes.size):
        n = nodes[i]
        (normal_force[i, 0], normal_force[i, 1], normal_force[i, 2], friction[i, 0], friction[i, 1],
         friction[i, 2]) = contact_force_split(r[n, 0], r[n, 1], r[n, 2], V[n, 0], V[n, 1], V[n, 2],
                                               records[obstacles[i]], law)


@dataclass
class PairForces:
    """Forces per stretched length of each (node, obstacle) pair, global components (n_pairs, 3)."""

    nodes: np.ndarray
    obstacles: np.ndarray
    gap: np.ndarray
    normal_force: np.ndarray     # p ν
    friction: np.ndarray         # f
    potential: np.ndarray        # U = k δ² Φ(-g/δ) per stretched length

    @property
    def total(self) -> np.ndarray:
        return self.normal_force + self.friction


def pair_forces(records: np.ndarray, r: np.ndarray, V: np.ndarray, nodes: np.ndarray, obstacles: np.ndarray,
                law: np.ndarray) -> PairForces:
    """The law (:func:`contact_force_split`) for each pair ``(nodes[i], obstacles[i])``; r, V nodal (N, 3)."""
    records = np.ascontiguousarray(records, dtype=float)
    r3, V3 = _as3(r), _as3(V)
    nodes, obstacles = np.asarray(nodes, dtype=np.int64), np.asarray(obstacles, dtype=np.int64)
    normal_force, friction = np.empty((nodes.size, 3)), np.empty((nodes.size, 3))
    _pair_forces_into(records, r3, V3, nodes, obstacles, np.asarray(law, dtype=float), normal_force, friction)
    gap, _ = pair_gaps(records[obstacles], r3[nodes], law[L_RADIUS])
    delta = law[L_SMOOTHING]
    x = -gap / delta
    potential = np.where(x > -X_CUT, law[L_STIFFNESS] * delta ** 2 * softplus_integral(np.maximum(x, -X_CUT)), 0.0)
    return PairForces(nodes, obstacles, gap, normal_force, friction, potential)


def softplus_integral(x: np.ndarray) -> np.ndarray:
    """Φ(x) = ∫_{-∞}^x ln(1 + e^u) du = -Li₂(-eˣ) (``scipy.special.spence(z) = Li₂(1 - z)``)."""
    x = np.asarray(x, dtype=float)
    small = x < X_CUT
    value = np.empty_like(x)
    value[small] = -spence(1.0 + np.exp(x[small]))
    # beyond the clamp φ(u) = u: Φ(x) = Φ(X_CUT) + (x² - X_CUT²)/2
    value[~small] = -spence(1.0 + math.exp(X_CUT)) + 0.5 * (x[~small] ** 2 - X_CUT ** 2)
    return value


# -- the spatial index -----------------------------------------------------------------------

class ObstacleIndex:
    """``cKDTree`` of the peg centres (x, y): the obstacles near given points, walls always included.

    ``reach`` of a query is how far beyond the obstacle's surface a point may be and still be
    returned (the tube's radius, the contact range and whatever the point may move).

    The pegs are indexed in classes of radius within a factor 2 (``⌊log2 R⌋``), one tree each, and
    each class is asked with its own largest radius: one peg of radius 500 beside 10⁶ pegs of radius
    0.04 does not make every query reach 500 L and return every peg.
    """

    def __init__(self, obstacle_set: ObstacleSet):
        from scipy.spatial import cKDTree

        self.set = obstacle_set
        self.records = np.ascontiguousarray(obstacle_set.records)
        self.n_pegs = obstacle_set.n_pegs
        self.walls = np.arange(self.n_pegs, len(self.records))
        self.max_radius = obstacle_set.max_peg_radius
        self.classes = []   # (peg indices, their tree, their largest radius), largest radii first
        if self.n_pegs:
            radii = self.records[:self.n_pegs, R_RADIUS]
            kinds = np.floor(np.log2(radii)).astype(np.int64)
            for kind in np.unique(kinds)[::-1]:
                members = np.flatnonzero(kinds == kind) if np.any(kinds != kind) else np.arange(self.n_pegs)
                self.classes.append((members, cKDTree(self.records[members, R_X:R_Y + 1]),
                                     float(radii[members].max())))
        self.tree = self.classes[0][1] if len(self.classes) == 1 else None   # one class: its tree
        self._nearest = [4] * len(self.classes)   # pegs summed_force asks each tree for (doubled when short)

    def candidates_csr(self, points: np.ndarray, reach) -> tuple[np.ndarray, np.ndarray]:
        """For each point (M, ≥2), the pegs whose surface is within ``reach`` (scalar or (M,)), nearest first,
        then every wall: CSR arrays ``(offsets (M+1,), indices)`` (vectorised; the numba kernels read them)."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        m = points.shape[0]
        reach = np.broadcast_to(np.asarray(reach, dtype=float), (m,))
        n_walls = self.walls.size
        if not self.classes:
            offsets = np.arange(m + 1, dtype=np.int64) * n_walls
            return offsets, np.tile(self.walls, m).astype(np.int64)
        owners, found = [], []
        for members, tree, largest in self.classes:
            lists = tree.query_ball_point(points[:, :2], reach + largest, return_sorted=False)
            counts = np.fromiter((len(c) for c in lists), dtype=np.int64, count=m)
            owners.append(np.repeat(np.arange(m), counts))
            found.append(members[np.fromiter((j for c in lists for j in c), dtype=np.int64,
                                             count=int(counts.sum()))])
        owner, pegs = np.concatenate(owners), np.concatenate(found)
        distance = np.hypot(self.records[pegs, R_X] - points[owner, 0], self.records[pegs, R_Y] - points[owner, 1]) \
            - self.records[pegs, R_RADIUS]
        keep = distance <= reach[owner]
        owner, pegs, distance = owner[keep], pegs[keep], distance[keep]
        order = np.lexsort((distance, owner))
        owner, pegs = owner[order], pegs[order]
        peg_counts = np.bincount(owner, minlength=m)
        offsets = np.zeros(m + 1, dtype=np.int64)
        offsets[1:] = np.cumsum(peg_counts + n_walls)
        indices = np.empty(offsets[-1], dtype=np.int64)
        starts = offsets[:-1]
        rank = np.arange(owner.size) - np.repeat(np.cumsum(peg_counts) - peg_counts, peg_counts)
        indices[starts[owner] + rank] = pegs
        for w, wall in enumerate(self.walls):
            indices[starts + peg_counts + w] = wall
        return offsets, indices

    def summed_force(self, law: np.ndarray, r: np.ndarray, V: np.ndarray) -> np.ndarray:
        """Σ_j F_o,j per stretched length at each point (r, V (M, 3)): the law (:func:`contact_force`) of the
        pegs in contact range (each class's tree's nearest within a + g_cut of their surface) and of every wall."""
        m = r.shape[0]
        columns = [np.full((m, 1), self.n_pegs, dtype=np.int64)]
        for c, (members, tree, largest) in enumerate(self.classes if m else []):
            bound = (law[L_RADIUS] + contact_range(law) + largest) * (1.0 + 1e-9)
            size = members.size
            k = min(self._nearest[c], size)
            while True:
                _, local = tree.query(r[:, :2], k=k, distance_upper_bound=bound)
                local = local.reshape(m, k)
                if k == size or np.all(local[:, -1] == size):   # a free last slot: none left out
                    break
                k = self._nearest[c] = min(2 * k, size)
            columns.append(np.where(local == size, self.n_pegs, members[np.minimum(local, size - 1)]))
        pegs = np.concatenate(columns, axis=1)
        force = np.zeros((m, 3))
        summed_forces_at(np.ascontiguousarray(r, dtype=float), np.ascontiguousarray(V, dtype=float), self.records,
                         np.ascontiguousarray(pegs), self.n_pegs, law, force)
        return force

    def near(self, points: np.ndarray, reach) -> list[np.ndarray]:
        """:meth:`candidates_csr` as one index array a point."""
        offsets, indices = self.candidates_csr(points, reach)
        return np.split(indices, offsets[1:-1])

    def pairs(self, points: np.ndarray, reach) -> tuple[np.ndarray, np.ndarray]:
        """(point index, obstacle index) of every candidate pair."""
        offsets, indices = self.candidates_csr(points, reach)
        return np.repeat(np.arange(offsets.size - 1), np.diff(offsets)), indices


_CACHE: dict[int, tuple] = {}


def obstacle_index(obstacles: Obstacles) -> ObstacleIndex:
    """The :class:`ObstacleIndex` of a scene's obstacles, built once per obstacles object (lattices of 10⁴
    pegs are expanded and indexed once per run, not per sample)."""
    entry = _CACHE.get(id(obstacles))
    if entry is None or entry[0] is not obstacles:
        if len(_CACHE) > 16:
            _CACHE.clear()
        entry = _CACHE[id(obstacles)] = (obstacles, ObstacleIndex(expand(obstacles)))
    return entry[1]


def cell_means(*arrays: np.ndarray) -> list[np.ndarray]:
    """Means of neighbouring nodes (the box cells' means) of each nodal array."""
    return [0.5 * (a[1:] + a[:-1]) for a in arrays]


def sampled_force(obstacles: Obstacles, rod_radius: float, r: np.ndarray, V: np.ndarray, stretch: np.ndarray,
                  at_cells: bool = False):
    """e Σ_j F_o,j per unstretched length at the nodes (N, 3): the obstacles' part of the sampled force ``F``.

    ``at_cells``: the law at the cell means, as the box rows take it (on a curved contact the chord's
    midpoint lies a sagitta h²/8ρ inside the arc, which a stiff penalty feels), and each node gets the
    mean of its cells (the end nodes their cell's), so that the trapezoidal rule over the nodes gives
    Σ_cells h F_cell, the rows' total."""
    index = obstacle_index(obstacles)
    r3, V3, stretch = _as3(r), _as3(V), np.asarray(stretch, dtype=float)
    law = law_parameters(obstacles, rod_radius)
    if not at_cells:
        return stretch[:, None] * index.summed_force(law, r3, V3)
    rc, Vc, ec = cell_means(r3, V3, stretch)
    return cells_to_nodes(ec[:, None] * index.summed_force(law, rc, Vc))


def cells_to_nodes(cells: np.ndarray) -> np.ndarray:
    """Nodal values whose trapezoidal integral is the cells' midpoint sum: interior nodes the mean of
    their two cells, end nodes their one cell."""
    nodes = np.zeros((cells.shape[0] + 1,) + cells.shape[1:])
    nodes[:-1] += 0.5 * cells
    nodes[1:] += 0.5 * cells
    nodes[0] += 0.5 * cells[0]
    nodes[-1] += 0.5 * cells[-1]
    return nodes


def gaps_near(obstacles: "ObstacleSet | ObstacleIndex", points: np.ndarray, rod_radius: float, reach: float):
    """(node, obstacle, gap) of every pair whose gap is below ``reach`` (an index is used as it is; a set is
    indexed first)."""
    index = obstacles if isinstance(obstacles, ObstacleIndex) else ObstacleIndex(obstacles)
    nodes, obstacles = index.pairs(points, rod_radius + reach)
    gaps, _ = pair_gaps(index.records[obstacles], _as3(points)[nodes], rod_radius)
    keep = gaps < reach
    return nodes[keep], obstacles[keep], gaps[keep]


def _as3(points: np.ndarray) -> np.ndarray:
    points = np.atleast_2d(np.asarray(points, dtype=float))
    if points.shape[1] == 3:
        return np.ascontiguousarray(points)
    out = np.zeros((points.shape[0], 3))
    out[:, :points.shape[1]] = points
    return out


def obstacle_force(index: ObstacleIndex, law: np.ndarray, r: np.ndarray, V: np.ndarray) -> PairForces:
    """Every pair in contact range at nodal positions ``r`` and velocities ``V`` (N, 3): the sampled law."""
    nodes, obstacles = index.pairs(r, law[L_RADIUS] + contact_range(law))
    return pair_forces(index.records, _as3(r), _as3(V), nodes, obstacles, law)


def nodal_force(pairs: PairForces, n_nodes: int) -> np.ndarray:
    """Σ_j F_o,j per node (per stretched length), (N, 3)."""
    force = np.zeros((n_nodes, 3))
    np.add.at(force, pairs.nodes, pairs.total)
    return force


__all__ = ["ObstacleIndex", "obstacle_loads", "packed_data", "PairForces", "contact_force", "force_and_slopes",
           "contact_force_slopes", "obstacle_force_slopes", "obstacle_force_sum", "law_parameters", "pair_forces",
           "obstacle_force", "nodal_force", "obstacle_index", "sampled_force", "softplus_integral", "contact_range"]
