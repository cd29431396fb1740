"""Sampled fields: what every solver records, from the primal fields it returns (docs/theory/rod.md, docs/theory/environment.md, docs/theory/actuation.md).

A solver's :meth:`~fem_rod.solvers.base.RodSolver.sample` builds a :class:`PrimalFields`
(position, material frames, velocity, internal force and moment, curvature, its rate,
angular velocity, strain: global components at the nodes) and hands it to
:func:`complete_sample`, which derives the rest the same way for every solver:

* the in-plane contact normal ``n̂`` (the frame's ``n`` in a planar scene, ``k × τ/|k × τ|`` in 3D);
* the force of the surroundings per unstretched length (the ground's friction, contact, drag,
  obstacles: :mod:`fem_rod.physics.environment`, docs/environment.md §5) without the slope's gravity,
  plus the user force laws' (:mod:`fem_rod.physics.user_laws`) when the solver gives them;
* the muscle torque ``Q = (1+ε)^pQ R Q_loc`` and active moment ``R M_act`` of the wave
  (:func:`fem_rod.physics.actuation.muscle_loads`), and the actuation's power density
  (:func:`fem_rod.physics.actuation.muscle_power`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from fem_rod.physics.actuation import muscle_loads, muscle_power
from fem_rod.physics.environment import (environment_loads_at_nodes, environment_of, environment_parameters,
                                         gravity_vector)
from fem_rod.physics.friction import in_plane_normal
from fem_rod.physics.obstacles import sampled_force
from fem_rod.scene.model import Scene
from fem_rod.trajectory import Sample


@dataclass
class PrimalFields:
    """Nodal fields a solver knows at one time; vectors (N, 3) in global components."""

    t: float
    s: np.ndarray
    r: np.ndarray
    frames: np.ndarray      # (N, 3, 3): rows τ, n, b of the material frame
    V: np.ndarray
    T: np.ndarray
    M: np.ndarray
    Omega: np.ndarray
    Omega_dot: np.ndarray
    omega: np.ndarray
    eps: np.ndarray         # (N,)
    at_cells: bool = False  # the solver takes position-dependent contact at cell means (box; docs/obstacles.md §6)
    obstacle_force: Optional[np.ndarray] = None   # the obstacles' part of F (N, 3) if the solver has it, else computed
    law_force: Optional[np.ndarray] = None        # the user force laws' force (N, 3) (fem_rod.physics.user_laws), or None


def planar_frames(theta: np.ndarray) -> np.ndarray:
    """Material frames (N, 3, 3) of tangent angles θ: τ = (cos θ, sin θ, 0), n = k × τ, b = k."""
    frames = np.zeros((theta.size, 3, 3))
    cos, sin = np.cos(theta), np.sin(theta)
    frames[:, 0, 0], frames[:, 0, 1] = cos, sin
    frames[:, 1, 0], frames[:, 1, 1] = -sin, cos
    frames[:, 2, 2] = 1.0
    return frames


def to_global(frames: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Σ_i v_i e_i with e_i the frame's rows: local components (N, 3) to global ones."""
    return np.einsum("nij,ni->nj", frames, local)


@dataclass(frozen=True)
class Surroundings:
    """What sampling reads of the scene's surroundings, worked out once per solver: ``on`` (the scene has
    surroundings), their law's parameters without the obstacles and field programs
    (:func:`fem_rod.physics.environment.environment_parameters`) and the gravity vector."""

    on: bool
    par: np.ndarray
    fields: np.ndarray
    gravity: np.ndarray


def surroundings_of(scene: Scene) -> Surroundings:
    """The :class:`Surroundings` of a scene (a solver keeps it: a sample every step would otherwise build them)."""
    par, fields = environment_parameters(scene, with_obstacles=False)   # the obstacles' forces are added apart
    return Surroundings(environment_of(scene) is not None, par, fields, gravity_vector(scene))


def environment_force(primal: PrimalFields, scene: Scene, static: bool = False,
                      surroundings: Optional[Surroundings] = None) -> np.ndarray:
    """The environment's force per unstretched length at the nodes (:mod:`fem_rod.physics.environment`),
    without the slope's gravity (the energy budget's gravity work), from the sampled fields."""
    surroundings = surroundings_of(scene) if surroundings is None else surroundings
    velocity = np.zeros_like(primal.V) if static else primal.V
    force, _ = environment_loads_at_nodes(primal.r, velocity, primal.omega, primal.frames[:, 0], 1.0 + primal.eps,
                                          surroundings.par, surroundings.fields)
    if scene.obstacles is not None:   # with the obstacles' contact forces (docs/obstacles.md §4)
        force = force + (primal.obstacle_force if primal.obstacle_force is not None and not static else
                         sampled_force(scene.obstacles, scene.body.radius, primal.r, velocity, 1.0 + primal.eps,
                                       primal.at_cells))
    return force - surroundings.gravity


def complete_sample(primal: PrimalFields, scene: Scene, static: bool = False, muscles=None,
                    surroundings: Optional[Surroundings] = None) -> Sample:
    """The full :class:`Sample` (every name of ``SAMPLE_FIELDS``) from a solver's primal fields;
    ``muscles``: the local (M_act, Q) at the nodes when Python hooks add to the scene's (else computed);
    ``surroundings``: the solver's :func:`surroundings_of` the scene (else worked out here)."""
    surroundings = surroundings_of(scene) if surroundings is None else surroundings
    frames, velocity = primal.frames, primal.V
    tangent = frames[:, 0]
    normal = frames[:, 1] if scene.dim == 2 else in_plane_normal(tangent)
    stretch = 1.0 + primal.eps
    force = (environment_force(primal, scene, static, surroundings) if surroundings.on
             else np.zeros_like(velocity))
    if primal.law_force is not None:   # the user force laws, sampled at the nodes (docs/theory/environment.md)
        force = force + primal.law_force
    active_local, torque_local = (muscle_loads(scene.actuation, scene.body, primal.s, primal.t) if muscles is None
                                  else muscles)
    torque = stretch[:, None] ** scene.body.moment_powers[1] * to_global(frames, torque_local)
    active = to_global(frames, active_local)
    fields = {
        "r": primal.r,
        "tangent": tangent,
        "normal": normal,
        "V": np.zeros_like(velocity) if static else velocity,
        "T": primal.T,
        "M": primal.M,
        "Omega": primal.Omega,
        "Omega_dot": primal.Omega_dot,
        "omega": primal.omega,
        "Q": torque,
        "F": force,
        "eps": primal.eps,
        "muscle_power": muscle_power(primal.omega, torque, active, primal.Omega_dot),
    }
    return Sample(primal.t, fields)
