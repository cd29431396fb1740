"""Muscle action (docs/theory/actuation.md#theory-torque-wave, the paper's eq. 10; docs/actuation.md) and what it drives.

Every actuation is a list of components (:func:`as_components`: the single wave of an
``[actuation]`` table is one component, two with ``out_of_plane``), summed by
:func:`composed_loads` into ``(M_act, Q)``: the one numpy evaluation that the box rows and the
FEM's fields both take. A component is ``a(s, t) = A · e(s) · r(t) · g(s, t)``, its shape ``g`` a
travelling wave ``cos[2π n_w (s ∓ v t) + φ]`` (``s - t``: from the tail (s = 0) to the head
(s = 1), the paper's formula; ``s + t`` the other way), a constant bias or a table; ``e`` the
envelope of the scene's knots and ``r`` the start ``r = (1 - cos(π t/T_r))/2`` for ``t < T_r``
(``T_r`` = ramp periods × period) or a linear one.

What ``a`` drives is the component's ``mode``, about its local axis ``b`` (in the plane) or
``n`` (out of it, 3D):

* ``torque``: a torque density ``Q = a`` per unstretched length in the moment balance;
* ``active_moment``: a muscle moment ``M_act = a`` in the moment law (docs/theory/rod.md#theory-bending);
* ``curvature``: a preferred curvature, ``M_act = EI a``;
* ``damped_curvature``: ``M_act = EI (a + α ∂a/∂t)``.

:func:`muscle_loads` gives ``(M_act, Q)`` at any material points: the box rows (torque at the
cell midpoints, moment at the nodes), the FEM's fields (:func:`fem_rod.forms.laws.muscle_couple`)
and every solver's sampled fields. The actuation's power density is :func:`muscle_power`,
``ω·Q + M_act·∂Ω/∂t`` (docs/theory/rod.md#theory-efficiency).

:func:`travel_sign` is +1 for a wave towards the head, -1 towards the tail: the
observables multiply their tail-to-head sign by it, so that a stride is positive
when the body moves the way the wave travels (docs/theory/rod.md#theory-sign-convention).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from fem_rod.physics.actuation_table import interpolant
from fem_rod.scene.model import Actuation, ActuationComponent, Body

def travel_sign(actuation: Optional[Actuation]) -> int:
    """+1 when the wave travels tail to head (or there is no wave), -1 when it travels head to tail."""
    return -1 if actuation is not None and actuation.direction == "head_to_tail" else 1


def muscle_loads(actuation: Actuation | None, body: Body, s: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(M_act, Q), local components, shape (n, 3) each, at material points ``s`` and time ``t``."""
    s = np.asarray(s, dtype=float)
    if actuation is None:
        return np.zeros((s.size, 3)), np.zeros((s.size, 3))
    return composed_loads(actuation, body, s, t)


def muscle_power(omega: np.ndarray, torque: np.ndarray, active: np.ndarray, curvature_rate: np.ndarray) -> np.ndarray:
    """Power density of the actuation per node, ω·Q + M_act·∂Ω/∂t (all vectors in one frame, shape (n, 3))."""
    return np.einsum("ni,ni->n", active, curvature_rate) + np.einsum("ni,ni->n", omega, torque)


# -- composed actuation (docs/actuation.md §1-§4) ------------------------
AXIS_INDEX = {"n": 1, "b": 2}


def as_components(actuation: Actuation) -> list[ActuationComponent]:
    """The actuation as a list of components: its own, or the single wave as one (two with out_of_plane)."""
    if actuation.components is not None:
        return list(actuation.components)
    if actuation.controller is not None:   # the controller replaces the single wave
        return []
    common = dict(shape="wave", mode=actuation.mode, amplitude=actuation.amplitude, n_w=actuation.n_w,
                  phase=actuation.phase, direction=actuation.direction, envelope=actuation.envelope,
                  ramp_periods=actuation.ramp_periods)
    components = [ActuationComponent(axis="b", **common)]
    if actuation.out_of_plane != 0.0:
        out_of_plane = {**common, "amplitude": actuation.amplitude * actuation.out_of_plane}
        components.append(ActuationComponent(axis="n", **out_of_plane))
    return components


def component_envelope(component: ActuationComponent, s: np.ndarray) -> np.ndarray:
    """e(s): 1 without knots; the knots joined linearly, or by their natural cubic spline (held beyond the ends)."""
    if component.envelope is None:
        return np.ones_like(s)
    knots = np.asarray(component.envelope, dtype=float)
    if component.envelope_kind == "linear" or len(knots) == 2:
        return np.interp(s, knots[:, 0], knots[:, 1])
    from scipy.interpolate import CubicSpline

    inside = np.clip(s, knots[0, 0], knots[-1, 0])
    return CubicSpline(knots[:, 0], knots[:, 1], bc_type="natural")(inside)


def component_ramp(component: ActuationComponent, t: float, period: float) -> tuple[float, float]:
    """(r(t), r'(t)): smooth (1 - cos(π t/T_r))/2 or linear t/T_r over T_r = ramp_periods · period."""
    ramp_time = component.ramp_periods * period
    if ramp_time <= 0.0 or t >= ramp_time:
        return 1.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0
    if component.ramp == "linear":
        return t / ramp_time, 1.0 / ramp_time
    x = np.pi * t / ramp_time
    return 0.5 * (1.0 - np.cos(x)), 0.5 * np.pi / ramp_time * np.sin(x)


def component_shape(component: ActuationComponent, s: np.ndarray, t: float, period: float,
                    with_rate: bool = True) -> tuple[np.ndarray, Optional[np.ndarray]]:
    """(g, ∂g/∂t) of the component's shape without amplitude, envelope and ramp (the rate None
    unless ``with_rate``, for a table)."""
    if component.shape == "bias":
        return np.ones_like(s), np.zeros_like(s)
    if component.shape == "table":
        spline = interpolant(component.table, period)
        return spline.values(s, t), spline.rate(s, t) if with_rate else None
    sign = -1.0 if component.direction == "tail_to_head" else 1.0
    k = 2.0 * np.pi * component.n_w
    argument = k * (s + sign * component.speed * t) + component.phase
    return np.cos(argument), -np.sin(argument) * k * sign * component.speed


def component_value(component: ActuationComponent, s: np.ndarray, t: float, period: float,
                    with_rate: bool = True) -> tuple[np.ndarray, Optional[np.ndarray]]:
    """(a, ∂a/∂t) of one component, a = A e(s) r(t) g(s, t), at material points ``s`` (the rate
    None unless ``with_rate``)."""
    g, g_rate = component_shape(component, s, t, period, with_rate)
    r, r_rate = component_ramp(component, t, period)
    scale = component.amplitude * component_envelope(component, s)
    if not with_rate:
        return scale * r * g, None
    return scale * r * g, scale * (r_rate * g + r * g_rate)


def composed_loads(actuation: Actuation, body: Body, s: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(M_act, Q) of the summed components (docs/actuation.md §2): per mode

    torque: Q += a d; active_moment: M_act += a d; curvature: M_act += EI a d;
    damped_curvature: M_act += EI (a + α ∂a/∂t) d, so M = EI (Ω - κ0) + α EI (∂Ω/∂t - ∂κ0/∂t).
    """
    active = np.zeros((s.size, 3))
    torque = np.zeros((s.size, 3))
    period = actuation.period
    for component in as_components(actuation):
        value, rate = component_value(component, s, t, period, with_rate=component.mode == "damped_curvature")
        add_mode_loads(active, torque, component.mode, component.axis, value, rate, body)
    return active, torque


def add_mode_loads(active: np.ndarray, torque: np.ndarray, mode: str, axis: str, value: np.ndarray,
                   rate: Optional[np.ndarray], body: Body) -> None:
    """Add one scalar actuation field ``value`` (and its rate, for ``damped_curvature``) in ``mode``
    about ``axis`` to the local (M_act, Q) arrays (the table of docs/actuation.md §1)."""
    column = AXIS_INDEX[axis]
    if mode == "torque":
        torque[:, column] += value
    elif mode == "active_moment":
        active[:, column] += value
    elif mode == "curvature":
        active[:, column] += body.EI * value
    elif mode == "damped_curvature":
        active[:, column] += body.EI * (value + body.alpha * rate)
    else:
        raise ValueError(f"unknown actuation mode {mode!r}; allowed: torque, active_moment, curvature, "
                         f"damped_curvature")
