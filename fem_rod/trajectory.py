"""Nodal fields at one time (a :class:`Sample`) and their recorded time series (a :class:`Trajectory`).

A sample holds, for every name of :data:`SAMPLE_FIELDS`, an array of shape (N, 3) or (N,) in
global components; a :class:`Trajectory` holds ``t`` (n,), the material points ``s`` (N,) and
each field over time, (n, N, 3) or (n, N). They are what observers, energy checks and writers read.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import math

import numpy as np

# Nodal fields of a sample: name -> components per node (1 = scalar).
SAMPLE_FIELDS: dict[str, int] = {
    "r": 3,           # position
    "tangent": 3,     # τ
    "normal": 3,      # n (in-plane normal of the centreline for ground contact)
    "V": 3,           # velocity ∂r/∂t
    "T": 3,           # internal force
    "M": 3,           # internal moment (elastic + viscous - active)
    "Omega": 3,       # Darboux vector (curvature, torsion)
    "Omega_dot": 3,   # its time rate
    "omega": 3,       # angular velocity
    "Q": 3,           # applied torque density per unstretched length
    "F": 3,           # ground force per unstretched length
    "eps": 1,         # axial strain
    "muscle_power": 1,  # power density of the actuation (ω·Q, or M_a ∂Ω_b/∂t)
}


@dataclass
class Sample:
    """Nodal fields at one time, global components, shape (N, 3) or (N,)."""

    t: float
    fields: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]


@dataclass
class Trajectory:
    s: np.ndarray
    t: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def __len__(self) -> int:
        return self.t.size

    def window(self, t_start: float, t_end: float, tol: float = 1e-9) -> "Trajectory":
        """The samples with ``t_start - tol <= t <= t_end + tol``."""
        keep = (self.t >= t_start - tol) & (self.t <= t_end + tol)
        return Trajectory(self.s, self.t[keep], {k: v[keep] for k, v in self.fields.items()})


class Recorder:
    """Collects samples into preallocated arrays (grown by doubling if needed)."""

    def __init__(self, s: np.ndarray, capacity: int):
        self.s = s
        self._capacity = max(2, capacity)
        self._count = 0
        self._t = np.empty(self._capacity)
        self._fields = {
            name: np.empty((self._capacity, s.size, comps) if comps > 1 else (self._capacity, s.size))
            for name, comps in SAMPLE_FIELDS.items()
        }

    @classmethod
    def resume(cls, trajectory: "Trajectory", capacity: int) -> "Recorder":
        """A recorder holding ``trajectory`` already (a resumed run)."""
        recorder = cls(trajectory.s, max(capacity, trajectory.t.size + 2))
        n = trajectory.t.size
        recorder._t[:n] = trajectory.t
        for name, array in recorder._fields.items():
            array[:n] = trajectory.fields[name]
        recorder._count = n
        return recorder

    def record(self, sample: Sample) -> None:
        if self._count == self._capacity:
            self._grow()
        i = self._count
        self._t[i] = sample.t
        for name, array in self._fields.items():
            array[i] = sample.fields[name]
        self._count += 1

    def discard_last(self) -> None:
        """Forget the newest sample (one that is no state of a rod is not kept as a result)."""
        self._count = max(0, self._count - 1)

    @property
    def capacity(self) -> int:
        return self._capacity

    def last_problem(self) -> str | None:
        """Why the newest sample is not a state of a rod, or None: a non-finite field (named), or a
        section compressed through zero length (``1 + eps <= 0``: the discrete rod has turned inside out)."""
        i = self._count - 1
        total = 0.0
        for array in self._fields.values():   # one sum a field: a NaN or inf anywhere makes it non-finite
            total += float(np.add.reduce(array[i], axis=None))
        if not math.isfinite(total):
            for name, array in self._fields.items():
                if not np.all(np.isfinite(array[i])):
                    return f"non-finite field {name}"
        stretch = 1.0 + self._fields["eps"][i]
        k = int(np.argmin(stretch))
        if stretch[k] <= 0.0:
            return (f"non-physical state: the rod is compressed through zero length at node {k} (s = {self.s[k]:.4g}): "
                    f"1 + eps = {stretch[k]:.3g} (allowed: 1 + eps > 0); the loads are too large for body.EA, or "
                    f"numerics.dt too large to follow them")
        return None

    def _grow(self) -> None:
        self._capacity *= 2
        self._t = np.resize(self._t, self._capacity)
        self._fields = {k: np.resize(v, (self._capacity,) + v.shape[1:]) for k, v in self._fields.items()}

    def trajectory(self) -> Trajectory:
        n = self._count
        return Trajectory(self.s.copy(), self._t[:n].copy(), {k: v[:n].copy() for k, v in self._fields.items()})
