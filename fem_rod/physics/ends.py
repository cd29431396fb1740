"""End conditions and load factors (docs/theory/rod.md#theory-boundary-conditions), in global components, for every solver.

An end is *held* (``pinned``, ``clamped``, ``prescribed``) or *loaded* (``free``, with an
optional force and moment; a pinned end may carry a moment). Conventions shared by
the solvers:

* the internal force and moment at an end equal ``sign`` times the applied load,
  ``sign = -1`` at the tail (``s = 0``) and ``+1`` at the head (``s = L``): ``T(L) = F_head``,
  ``T(0) = -F_tail`` (the segment ``[a, b]`` feels ``T(b) - T(a)``);
* ``dead`` loads are global components, ``follower`` loads components in the end's
  local frame ``(τ, n, b)``;
* a dynamic run holds an end where it starts, and a ``prescribed`` end moves as
  ``r0 + velocity t + amplitude sin(2π f t)``;
* a static solve (``run.mode = "static"``) treats the solver's "time" as the load factor
  ``λ ∈ [0, 1]``: loads and gravity are ``λ`` times their values, and a held end's
  displacement from its initial position is ``λ`` times ``(position - r0) + velocity``.
"""
from __future__ import annotations

import numpy as np

from fem_rod.scene.model import EndCondition, Scene

END_SIGN = {"tail": -1.0, "head": 1.0}
HELD = ("pinned", "clamped", "prescribed")


def is_static(scene: Scene) -> bool:
    return scene.run.mode == "static"


def load_factor(scene: Scene, t: float) -> float:
    """λ of a static solve (the solver's "time"); 1 in a dynamic run."""
    return float(t) if is_static(scene) else 1.0


def holds_position(end: EndCondition) -> bool:
    return end.kind in HELD


def holds_orientation(end: EndCondition) -> bool:
    return end.kind == "clamped" or (end.kind == "prescribed" and end.hold_orientation)


def _vector(value) -> np.ndarray:
    return np.zeros(3) if value is None else np.asarray(value, dtype=float)


def end_position(end: EndCondition, start: np.ndarray, t: float, static: bool) -> np.ndarray:
    """Where a held end is at time ``t`` (dynamic) or load factor ``t`` (static); ``start`` = r0."""
    start = np.asarray(start, dtype=float)
    target = start if end.position is None else np.asarray(end.position, dtype=float)
    if static:
        return start + t * (target - start + _vector(end.velocity))
    r = target + _vector(end.velocity) * t
    if end.amplitude is not None:
        r = r + _vector(end.amplitude) * np.sin(2.0 * np.pi * end.frequency * t)
    return r


def end_velocity(end: EndCondition, t: float, static: bool) -> np.ndarray:
    """Velocity of a held end (global; zero in a static solve)."""
    if static:
        return np.zeros(3)
    v = _vector(end.velocity)
    if end.amplitude is not None:
        omega = 2.0 * np.pi * end.frequency
        v = v + _vector(end.amplitude) * omega * np.cos(omega * t)
    return v


def end_loads(end: EndCondition, factor: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(force, moment) applied at the end, times ``factor``: dead = global, follower = local."""
    return factor * _vector(end.force), factor * _vector(end.moment)


def ends_of(scene: Scene):
    """((name, condition), ...) for the tail and the head."""
    return (("tail", scene.ends.tail), ("head", scene.ends.head))
