"""Energy budget of a recorded run (docs/theory/rod.md#theory-energy-budget, "Energy").

With ``E = K + U``, ``K = ½ ∫ (m |V|² + J ω_τ² + I |ω - ω_τ τ|²) ds`` (``J`` the polar
rotary inertia of 3D scenes, ``ω_τ`` the spin about the tangent, ``I`` the rotary inertia
of bending, ``body.bending_inertia``), ``U = ½ ∫ (EI |Ω_bend - Ω0|² + GJ Ω_τ² + EA ε²) ds``
(``Ω0`` the natural curvature, planar scenes), the balance of the standard Kirchhoff form is::

    dE/dt = P_muscle - D_damping + P_ground + P_gravity + P_ends,
    P_muscle = ∫ p ds,  D_damping = ∫ EI α |∂Ω/∂t|² ds (+ EA α_a ε̇²),  P_ground = ∫ F_e·V ds,
    P_gravity = ∫ m g·V ds (g: loads.gravity and the environment's, docs/environment.md),  P_ends = [T·V + M·ω]_{s=0}^{s=L},

with ``p`` the actuation's power density (``ω·Q`` or ``M_act ∂Ω_b/∂t``) and ``P_ends``
the power of the end loads and supports (docs/theory/rod.md#theory-end-loads: the load on the head is
``T(L)``, on the tail ``-T(0)``; a held end at rest does no work), taken from the
sampled end values, so it carries the solver's error there (the FEM's DG0 force is
the end cell's value, first order; the box's nodal force is exact). The residual
``E(t) - E(0) - ∫ (P_muscle - D_damping + P_ground + P_gravity + P_ends) dt``
(trapezoid rule in time, trapezoid in ``s``) is zero up to the scheme's errors.
Tjavaras' ``(1+ε)`` powers break the balance at O(ε): check it with the
Kirchhoff form or an inextensible rod.

The axial Kelvin–Voigt loss ``EA α_a ε̇²`` (``body.alpha_axial``) takes the strain
rate from the sampled fields, ``ε̇ = (T·τ/EA - ε)/α_a`` (the sampled tension is the
whole ``EA (ε + α_a ε̇)``), so it is the solver's own discrete rate, not a
difference quotient of the samples.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import trapezoid

from fem_rod.physics.environment import gravity_vector as environment_gravity
from fem_rod.scene.model import Scene
from fem_rod.trajectory import Trajectory


@dataclass
class EnergyBudget:
    t: np.ndarray
    kinetic: np.ndarray
    elastic: np.ndarray
    muscle_work: np.ndarray
    damping_loss: np.ndarray
    ground_work: np.ndarray
    gravity_work: np.ndarray = field(default=None)
    end_work: np.ndarray = field(default=None)

    def __post_init__(self):
        zeros = np.zeros_like(self.t, dtype=float)
        self.gravity_work = zeros if self.gravity_work is None else self.gravity_work
        self.end_work = zeros.copy() if self.end_work is None else self.end_work

    @property
    def residual(self) -> np.ndarray:
        """E(t) - E(0) - (W_muscle - D_damping + W_ground + W_gravity + W_ends)."""
        energy = self.kinetic + self.elastic
        supplied = self.muscle_work - self.damping_loss + self.ground_work + self.gravity_work + self.end_work
        return energy - energy[0] - supplied

    def relative_residual(self) -> float:
        """max ``|residual|`` over the run, relative to the largest energy flow."""
        scale = max(np.max(np.abs(self.muscle_work)), np.max(self.damping_loss),
                    np.max(np.abs(self.ground_work)), np.max(np.abs(self.gravity_work)),
                    np.max(np.abs(self.end_work)), np.max(self.kinetic + self.elastic), 1e-300)
        return float(np.max(np.abs(self.residual)) / scale)


def energy_budget(traj: Trajectory, scene: Scene) -> EnergyBudget:
    s = traj.s
    body = scene.body
    integrate = lambda density: trapezoid(density, s, axis=1)  # noqa: E731
    dot = lambda a, b: np.einsum("t...i,t...i->t...", a, b)  # noqa: E731
    tangent = traj["tangent"]
    omega_tw = dot(traj["Omega"], tangent)
    omega_bend = traj["Omega"] - omega_tw[..., None] * tangent
    if body.natural_curvature is not None and any(body.natural_curvature):
        if scene.dim != 2:
            raise ValueError("energy_budget: natural curvature in 3D needs the material frames, "
                             "which a trajectory does not record (planar scenes only)")
        omega_bend = omega_bend - body.natural_curvature[2] * np.cross(tangent, traj["normal"])
    rate_tw = dot(traj["Omega_dot"], tangent)
    rate_bend = traj["Omega_dot"] - rate_tw[..., None] * tangent
    kinetic = integrate(0.5 * dot(traj["V"], traj["V"]))
    if scene.run.mode != "static":   # the sections' rotary inertia: J about τ (3D), I about n and b
        spin = dot(traj["omega"], tangent)
        if scene.dim == 3:
            kinetic = kinetic + integrate(0.5 * body.polar_inertia * spin ** 2)
        if body.bending_inertia > 0:
            kinetic = kinetic + integrate(0.5 * body.bending_inertia * (dot(traj["omega"], traj["omega"]) - spin ** 2))
    axial = 0.0 if body.inextensible else 0.5 * body.EA * traj["eps"] ** 2
    elastic = integrate(0.5 * body.EI * dot(omega_bend, omega_bend) + 0.5 * body.torsion_stiffness * omega_tw ** 2
                        + axial)
    damping_rate = integrate(body.alpha * (body.EI * dot(rate_bend, rate_bend)
                                           + body.torsion_stiffness * rate_tw ** 2))
    if body.alpha_axial > 0 and not body.inextensible and scene.run.mode != "static":
        strain_rate = (dot(traj["T"], tangent) / body.EA - traj["eps"]) / body.alpha_axial
        damping_rate = damping_rate + integrate(body.EA * body.alpha_axial * strain_rate ** 2)
    muscle_rate = integrate(traj["muscle_power"])
    ground_rate = integrate(dot(traj["F"], traj["V"]))
    gravity = np.zeros(3) if scene.loads.gravity is None else np.asarray(scene.loads.gravity, dtype=float)
    gravity = gravity + environment_gravity(scene)   # a slope's, or all of it with contact (docs/environment.md)
    gravity_rate = integrate(traj["V"] @ gravity)
    end_power = dot(traj["T"], traj["V"]) + dot(traj["M"], traj["omega"])
    end_rate = np.zeros(traj.t.size)
    for end, node, sign in ((scene.ends.tail, 0, -1.0), (scene.ends.head, -1, 1.0)):
        if not end.is_free:   # a free, unloaded end does no work (its sampled T may carry discretisation error)
            end_rate += sign * end_power[:, node]
    cumulative = lambda rate: np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(traj.t))])  # noqa: E731
    return EnergyBudget(traj.t, kinetic, elastic, cumulative(muscle_rate), cumulative(damping_rate),
                        cumulative(ground_rate), cumulative(gravity_rate), cumulative(end_rate))
