"""Contact observables of a run on a ground that can be left (docs/environment.md §2).

From the recorded environment force ``F`` (friction, contact, drag: the sampled law) and the
positions, with ``ν`` the surface normal under each node: the normal force per unstretched
length ``N = F·ν`` (friction lies in the tangent plane, so it adds nothing), and a node is in
contact when ``N`` exceeds :data:`CONTACT_THRESHOLD` of the weight's normal part
``g~ cos φ`` per length. Over the whole run (sample-weighted):

* ``lifted_fraction``: the mean fraction of the body not in contact, and its maximum;
* ``contact_time_fraction``: the fraction of the run each node spends in contact, averaged over
  the nodes (trapezoidal weights along s), and its minimum over the nodes;
* ``normal_force``: mean, maximum and minimum of ``N`` over nodes and samples, and the mean
  total ``∫ N ds`` over the weight ``g~ cos φ`` (1 at rest on the ground).

Only scenes with ``[environment.contact]`` have them (:func:`contact_observables` returns ``{}``
otherwise, so other runs' JSON is unchanged).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import trapezoid

from fem_rod.physics import environment as law
from fem_rod.physics.fields import evaluate_field

CONTACT_THRESHOLD = 0.01


def surface_normals(scene, positions: np.ndarray) -> np.ndarray:
    """ν at the ground points under ``positions`` (..., 3)."""
    flat = positions.reshape(-1, 3)
    normals = np.zeros_like(flat)
    normals[:, 2] = 1.0
    par, program = law.environment_parameters(scene)
    if par[law.EP_FIELD_HEIGHT] >= 0:
        _, gradients, _ = evaluate_field(program, int(par[law.EP_FIELD_HEIGHT]), flat)
        normals[:, :2] = -gradients
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals.reshape(positions.shape)


def contact_observables(traj, scene) -> dict:
    env = scene.environment
    if env is None or env.contact is None or len(traj) == 0:
        return {}
    angle, _ = law.tilt(scene)
    weight = law.gravity_value(scene) * math.cos(angle)
    normal = np.einsum("tni,tni->tn", traj["F"], surface_normals(scene, traj["r"]))
    touching = normal > CONTACT_THRESHOLD * weight
    s = traj.s
    length = s[-1] - s[0]
    lifted = 1.0 - trapezoid(touching.astype(float), s, axis=1) / length
    per_node = touching.mean(axis=0)
    total = trapezoid(normal, s, axis=1)
    finite = lambda x: float(x) if math.isfinite(x) else None  # noqa: E731
    return {"contact": {
        "lifted_fraction": finite(lifted.mean()), "max_lifted_fraction": finite(lifted.max()),
        "contact_time_fraction": finite(trapezoid(per_node, s) / length), "min_contact_time_fraction":
        finite(per_node.min()), "normal_force_mean": finite(normal.mean()), "normal_force_max": finite(normal.max()),
        "normal_force_min": finite(normal.min()), "normal_load_over_weight": finite(total.mean() / (weight * length)),
        "threshold": CONTACT_THRESHOLD, "window": [float(traj.t[0]), float(traj.t[-1])]}}
