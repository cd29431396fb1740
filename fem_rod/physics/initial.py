"""The initial state every solver starts from (docs/theory/rod.md#theory-initial-state): straight or in its natural shape.

The tail is at the origin and the tail frame is the planar frame of ``heading``
(``τ = (cos h, sin h, 0)``, ``b = k``). A straight body lies along ``heading``.
With ``initial.shape = "natural"`` the body starts in the stress-free shape of its
constant natural Darboux vector ``Ω0`` (local components): the frames follow
``∂R/∂s = R [Ω0]×`` from the tail frame, ``R(s) = R_tail exp(s [Ω0]×)``, and the
centreline ``∂r/∂s = τ`` integrates in closed form to a helix (an arc when
``Ω0 ∥ b``, a straight line when ``Ω0 ∥ τ``).

The velocity is a rigid translation, plus a rigid spin about the centre (about z
unless ``spin_axis`` says otherwise), plus, for a straight body, an optional
free–free mode profile (docs/theory/rod.md#theory-reference-solutions) along the in-plane normal or
``mode_direction``, all in global components. In 3D the angular velocity about
the body axis is also a state (the rotary inertia of the torsion gauge): the
spin's axial part plus an optional free–free torsion mode ``cos(kπ s)``.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import trapezoid

from fem_rod.physics.modes import free_free_shape, free_free_slope
from fem_rod.scene.model import Scene


def initial_frame(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangent and in-plane normal of the tail frame (3 components)."""
    heading = np.deg2rad(scene.initial.heading)
    tangent = np.array([np.cos(heading), np.sin(heading), 0.0])
    normal = np.array([-np.sin(heading), np.cos(heading), 0.0])
    return tangent, normal


def is_natural(scene: Scene) -> bool:
    return scene.initial.shape == "natural"


def natural_curvature(scene: Scene) -> np.ndarray:
    """Ω0 (local components); zero when the body has none."""
    kappa0 = scene.body.natural_curvature
    return np.zeros(3) if kappa0 is None else np.asarray(kappa0, dtype=float)


def _tail_rotation(scene: Scene) -> np.ndarray:
    """R of the tail frame: columns τ, n, b in global components."""
    tangent, normal = initial_frame(scene)
    return np.column_stack([tangent, normal, np.array([0.0, 0.0, 1.0])])


def _axis_and_rate(scene: Scene) -> tuple[np.ndarray, float]:
    omega0 = natural_curvature(scene)
    rate = float(np.linalg.norm(omega0))
    return (omega0 / rate if rate > 0 else np.array([1.0, 0.0, 0.0])), rate


def initial_quaternions(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Euler parameters β (n, 4) of the initial frames: β_tail ⊗ exp(s Ω0) (docs/theory/rod.md#theory-euler-parameters)."""
    s = np.asarray(s, dtype=float)
    half = 0.5 * np.deg2rad(scene.initial.heading)
    tail = np.array([np.cos(half), 0.0, 0.0, np.sin(half)])
    if not is_natural(scene):
        return np.tile(tail, (s.size, 1))
    axis, rate = _axis_and_rate(scene)
    angle = 0.5 * rate * s
    local = np.column_stack([np.cos(angle), np.sin(angle)[:, None] * axis])
    p0, p1, p2, p3 = tail            # tail ⊗ local, the Hamilton product
    q0, q1, q2, q3 = local.T
    return np.column_stack([p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
                            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
                            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
                            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0])


def initial_angles(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Planar tangent angle θ(s) = heading + Ω0_b s (radians)."""
    s = np.asarray(s, dtype=float)
    return np.deg2rad(scene.initial.heading) + (natural_curvature(scene)[2] * s if is_natural(scene) else 0.0 * s)


def initial_positions(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Centreline (n, 3) at the material points ``s``."""
    tangent, _ = initial_frame(scene)
    if not is_natural(scene):
        return np.outer(s, tangent)
    s = np.asarray(s, dtype=float)
    axis, rate = _axis_and_rate(scene)
    e1 = np.array([1.0, 0.0, 0.0])
    along = axis * axis[0]                       # part of τ_tail along the axis (local)
    across = e1 - along
    # ∫0^s exp(σ[Ω0]×) e1 dσ: the axial part grows linearly, the rest turns about the axis.
    if rate > 0:
        sine, versine = np.sin(rate * s) / rate, (1.0 - np.cos(rate * s)) / rate
    else:
        sine, versine = s, 0.0 * s
    local = np.outer(s, along) + np.outer(sine, across) + np.outer(versine, np.cross(axis, e1))
    return local @ _tail_rotation(scene).T


def initial_tangents(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Unit tangents (n, 3) of the initial shape."""
    tangent, _ = initial_frame(scene)
    if not is_natural(scene):
        return np.tile(tangent, (np.size(s), 1))
    axis, rate = _axis_and_rate(scene)
    s = np.asarray(s, dtype=float)
    e1 = np.array([1.0, 0.0, 0.0])
    along = axis * axis[0]
    local = along + np.outer(np.cos(rate * s), e1 - along) + np.outer(np.sin(rate * s), np.cross(axis, e1))
    return local @ _tail_rotation(scene).T


def end_positions(scene: Scene) -> dict[str, np.ndarray]:
    """Initial tail and head positions (3 components each)."""
    r = initial_positions(scene, np.array([0.0, 1.0]))
    return {"tail": r[0], "head": r[1]}


def initial_spin(scene: Scene) -> np.ndarray:
    """Global angular velocity vector of the rigid spin (3 components)."""
    init = scene.initial
    axis = np.array([0.0, 0.0, 1.0]) if init.spin_axis is None else np.asarray(init.spin_axis, dtype=float)
    return init.spin * axis / np.linalg.norm(axis)


def initial_mode_direction(scene: Scene) -> np.ndarray:
    """Unit direction of the modal velocity, perpendicular to the body axis."""
    tangent, normal = initial_frame(scene)
    if scene.initial.mode_direction is None:
        return normal
    direction = np.asarray(scene.initial.mode_direction, dtype=float)
    direction = direction - (direction @ tangent) * tangent
    return direction / np.linalg.norm(direction)


def initial_velocity(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Global velocity (N, 3) of the material points ``s``."""
    init = scene.initial
    tangent, _ = initial_frame(scene)
    velocity = np.zeros((np.size(s), 3))
    velocity[:, : len(init.velocity)] = init.velocity
    if is_natural(scene):
        # Spin about the centre of the natural shape (the mean of its centreline).
        fine = np.linspace(0.0, 1.0, 4001)
        centre = trapezoid(initial_positions(scene, fine), fine, axis=0)
        return velocity + np.cross(initial_spin(scene), initial_positions(scene, s) - centre)
    arm = (s - 0.5)[:, None] * tangent[None, :]
    velocity += np.cross(initial_spin(scene), arm)
    if init.mode > 0:
        velocity += init.mode_velocity * free_free_shape(init.mode, s)[:, None] * initial_mode_direction(scene)
    return velocity


def initial_angular_velocity(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Global angular velocity (N, 3) of the sections at ``s``, consistent with the initial velocity.

    The rigid spin, plus for a straight start the rotation of the tangent by a mode,
    ``τ × ∂V/∂s`` (``∂τ/∂t = ω × τ``), and the twist mode about ``τ``.
    """
    init = scene.initial
    omega = np.tile(initial_spin(scene), (np.size(s), 1))
    if is_natural(scene):
        return omega
    tangent, _ = initial_frame(scene)
    if init.mode > 0:
        slope = init.mode_velocity * free_free_slope(init.mode, s)[:, None] * initial_mode_direction(scene)
        omega += np.cross(tangent, slope)
    if init.twist_mode > 0:
        omega += (init.twist_velocity * np.cos(init.twist_mode * np.pi * np.asarray(s)))[:, None] * tangent
    return omega


def initial_twist_rate(scene: Scene, s: np.ndarray) -> np.ndarray:
    """Angular velocity about the body axis, ω·τ, at the material points ``s`` (3D)."""
    init = scene.initial
    if is_natural(scene):
        rate = initial_tangents(scene, s) @ initial_spin(scene)
    else:
        tangent, _ = initial_frame(scene)
        rate = np.full(np.shape(s), initial_spin(scene) @ tangent)
    if init.twist_mode > 0:
        rate = rate + init.twist_velocity * np.cos(init.twist_mode * np.pi * np.asarray(s))
    return rate
