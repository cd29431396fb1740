"""Extra loads, actuation and controllers a Python caller hands to a solver (scenes stay pure data).

:class:`DistributedLoads` adds a distributed force and couple per unstretched length,
global components, as functions of the material points ``s`` (shape (n,)) and the time
``t`` of the step being solved: ``force(s, t)`` and ``couple(s, t)`` return arrays of
shape (n, 3) (a planar solver uses the x, y components of the force and the z component
of the couple). The FEM solvers interpolate them into P2 fields at every step
(``forms`` term ``external_loads``); the manufactured-solution tests drive the weak
forms with them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

LoadLaw = Callable[[np.ndarray, float], np.ndarray]


@dataclass(frozen=True)
class DistributedLoads:
    force: LoadLaw
    couple: LoadLaw
    name: str = "distributed loads"


# -- Python hooks of issue 13 §3-§4 (docs/actuation.md §6-§7) ---------------------------------
SampleLaw = Callable[[np.ndarray, float, object], np.ndarray]


class HookError(ValueError):
    """A hook returned something the solver cannot use; the message names the hook."""


@dataclass(frozen=True)
class ActuationHook:
    """An actuation a(s, t) from Python: ``law(s, t)`` returns shape (n,) at material points ``s``.

    It drives ``mode`` about ``axis`` like a scene component (docs/actuation.md §1); for
    ``damped_curvature`` its rate is ``rate(s, t)`` if given, else a central difference in t."""

    law: Callable[[np.ndarray, float], np.ndarray]
    mode: str = "torque"
    axis: str = "b"
    name: str = "actuation hook"
    rate: Optional[Callable[[np.ndarray, float], np.ndarray]] = None


@dataclass(frozen=True)
class ExplicitLoads:
    """Extra distributed force and couple per unstretched length, global components, applied explicitly:
    ``force(s, t, sample)`` and ``couple(s, t, sample)`` return shape (n, 3) at material points ``s``,
    with ``sample`` the last accepted state (:class:`fem_rod.trajectory.Sample`, its nodes at
    ``sample.s``) and ``t`` the time of the step being solved. Either may be None."""

    force: Optional[SampleLaw] = None
    couple: Optional[SampleLaw] = None
    name: str = "explicit loads"


@dataclass(frozen=True)
class Hooks:
    """What a Python caller adds to a run: an actuation callable, explicit loads, a controller
    (:class:`fem_rod.physics.control.Controller`). Scenes stay pure data; a run records the names."""

    actuation: Optional[ActuationHook] = None
    loads: Optional[ExplicitLoads] = None
    controller: Optional[object] = None

    def names(self) -> dict[str, str]:
        return {kind: getattr(self, kind).name for kind in ("actuation", "loads", "controller")
                if getattr(self, kind) is not None}

    @property
    def drives_muscles(self) -> bool:
        return self.actuation is not None or self.controller is not None


def checked(values, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``values`` as a float array of ``shape``, finite; :class:`HookError` naming ``what`` otherwise."""
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise HookError(f"{what} returned something that is not an array of numbers ({exc})") from None
    if array.shape != shape:
        raise HookError(f"{what} returned shape {array.shape}; it must return shape {shape}")
    if not np.all(np.isfinite(array)):
        raise HookError(f"{what} returned NaN or infinite values")
    return array


class HookDriver:
    """Evaluates a run's hooks for a solver, once per step from the last accepted state.

    ``prepare(rod)`` at the start of a step: when the solver has accepted a new level since the
    last call, it samples it and lets the controller observe it (the controller's state moves
    once per accepted step, whatever the retries). ``muscles(s_moment, s_torque, t)`` and
    ``loads(s, t)`` then evaluate without changing anything. ``state()``/``set_state()``: what a
    checkpoint keeps (the controller's state and the time of the level it last observed).
    """

    def __init__(self, scene, hooks: Hooks):
        self.scene, self.hooks = scene, hooks
        self.sample = None
        self._observed_time: Optional[float] = None

    def offer(self, sample, time: float) -> None:
        """A sample of the solver's current level that the run has just taken (used by :meth:`prepare`
        instead of sampling the same level again)."""
        self._offered = (time, sample)

    def prepare(self, rod) -> None:
        if self._observed_time is not None and self._observed_time == rod.time:
            return
        if self.hooks.controller is not None or self.hooks.loads is not None:
            offered = getattr(self, "_offered", None)
            self.sample = offered[1] if offered is not None and offered[0] == rod.time else rod.sample()
            self._offered = None
            self.sample.s = rod.s   # the material points of the sample's nodes, for the hooks
        if self.hooks.controller is not None:
            self.hooks.controller.observe(self.sample)
        self._observed_time = rod.time

    def _component_values(self, s: np.ndarray, t: float, torque: bool):
        """[(mode, axis, a, ∂a/∂t or None)] at ``s`` of the actuation hook and the controller whose mode is
        (``torque``) or is not a torque density."""
        out = []
        hook = self.hooks.actuation
        if hook is not None and (hook.mode == "torque") == torque:
            what = f"the actuation hook {hook.name!r}"
            value = checked(hook.law(s, t), (s.size,), what)
            rate = None
            if hook.mode == "damped_curvature":
                if hook.rate is not None:
                    rate = checked(hook.rate(s, t), (s.size,), f"{what} (rate)")
                else:
                    h = 1e-6 * max(1.0, abs(t))
                    rate = (checked(hook.law(s, t + h), (s.size,), what)
                            - checked(hook.law(s, t - h), (s.size,), what)) / (2.0 * h)
            out.append((hook.mode, hook.axis, value, rate))
        controller = self.hooks.controller
        if controller is not None and (controller.mode == "torque") == torque:
            value = checked(controller.values(s, t), (s.size,), f"the controller {controller.name!r}")
            rate = np.zeros_like(value) if controller.mode == "damped_curvature" else None
            out.append((controller.mode, controller.axis, value, rate))
        return out

    def muscles(self, s_moment: np.ndarray, s_torque: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(M_act at ``s_moment``, Q at ``s_torque``), local components (n, 3), of the hooks."""
        from fem_rod.physics.actuation import add_mode_loads

        active, torque = np.zeros((s_moment.size, 3)), np.zeros((s_torque.size, 3))
        if not self.hooks.drives_muscles:
            return active, torque
        for points, torque_modes in ((s_moment, False), (s_torque, True)):
            for mode, axis, value, rate in self._component_values(points, t, torque_modes):
                add_mode_loads(active, torque, mode, axis, value, rate, self.scene.body)
        return active, torque

    def loads(self, s: np.ndarray, t: float) -> tuple[Optional[np.ndarray], Optional[np.ndarray]]:
        """(force, couple) (n, 3), global, of the explicit loads at ``s`` (None where there is none)."""
        loads = self.hooks.loads
        if loads is None:
            return None, None
        force = None if loads.force is None else checked(loads.force(s, t, self.sample), (s.size, 3),
                                                         f"the force of {loads.name!r}")
        couple = None if loads.couple is None else checked(loads.couple(s, t, self.sample), (s.size, 3),
                                                           f"the couple of {loads.name!r}")
        return force, couple

    def state(self) -> dict[str, np.ndarray]:
        out = {"hooks/observed_time": np.array(np.nan if self._observed_time is None else self._observed_time)}
        if self.hooks.controller is not None:
            out.update({f"hooks/controller/{k}": np.asarray(v) for k, v in self.hooks.controller.get_state().items()})
        return out

    def set_state(self, state: dict) -> None:
        observed = float(state.get("hooks/observed_time", np.nan))
        self._observed_time = None if np.isnan(observed) else observed
        if self.hooks.controller is not None:
            prefix = "hooks/controller/"
            self.hooks.controller.set_state({k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)})
        self.sample = None


def make_driver(scene, hooks: Optional[Hooks], s_nodes: np.ndarray) -> Optional[HookDriver]:
    """The driver of a run's hooks and of the scene's built-in controller; None when there is neither."""
    act = scene.actuation
    if act is not None and act.controller is not None:
        from fem_rod.physics.control import ProprioceptiveController

        if hooks is not None and hooks.controller is not None:
            raise HookError("the scene has an [actuation.controller] and the run was given a controller hook: "
                            "use one of them")
        hooks = Hooks(actuation=None if hooks is None else hooks.actuation,
                      loads=None if hooks is None else hooks.loads,
                      controller=ProprioceptiveController(act.controller, s_nodes))
    if hooks is None or (not hooks.drives_muscles and hooks.loads is None):
        return None
    for what, part in (("actuation", hooks.actuation), ("controller", hooks.controller)):
        if part is not None:
            if part.mode not in ("torque", "active_moment", "curvature", "damped_curvature"):
                raise HookError(f"the {what} {part.name!r}: unknown mode {part.mode!r}; allowed: torque, "
                                f"active_moment, curvature, damped_curvature")
            if part.axis not in ("b", "n") or (part.axis == "n" and scene.dim == 2):
                raise HookError(f"the {what} {part.name!r}: axis {part.axis!r}; allowed: b, or n in 3D")
    return HookDriver(scene, hooks)
