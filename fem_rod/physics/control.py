"""Feedback controllers of the actuation (issue 13 §3, docs/actuation.md §6).

A controller is evaluated once per step from the last accepted state (the solver's
:class:`fem_rod.solvers.hooks.HookDriver` calls :meth:`Controller.observe` with the sample
of each newly accepted level, then :meth:`Controller.values` at the step's time), so every
Newton solve stays as it is. Its internal state (:meth:`get_state`/:meth:`set_state`) is
kept in checkpoints.

:class:`ProprioceptiveController`: Wen et al. (2012, PNAS 109:10823) found that the bending
of a C. elegans body region is driven by the curvature of the region ahead of it
(proprioceptive coupling); Boyle, Berri & Cohen (2012, Front. Comput. Neurosci. 6:10) model
each body unit as a bistable (hysteretic) neuron switched by the stretch it senses, and the
head unit as a self-oscillator. Here, with segments ``i`` of centres ``s_i``:

* sensed curvature ``K_i = (1/ℓ) ∫_{s_i+δ}^{s_i+δ+ℓ} Ω_b ds`` (clipped to the body; δ > 0 ahead,
  towards the head at s = 1; δ < 0 behind);
* switch ``σ_i``: with ``switch = "hysteresis"``, ``σ_i = +1`` if ``K_i > θ``, ``-1`` if
  ``K_i < -θ``, else unchanged; with ``"sigmoid"``, ``σ_i = tanh(K_i/θ)``;
* head (segments with ``s_i ≥ 1 - head_fraction``): ``head = "pacemaker"``: ``σ = sign(cos 2π f t)``;
  ``head = "self"`` (Boyle–Berri–Cohen's oscillator): its own mean curvature ``K_h`` over the head
  region flips it, ``σ → -σ`` when ``σ K_h > θ_h`` (it has bent far enough the way it drives);
* muscle activation ``A_i`` relaxes to ``A σ_i`` with the time constant τ_m:
  ``A_i(t) = A σ_i + (A_i(t_n) - A σ_i) e^{-(t - t_n)/τ_m}`` (exact between observations);
* output ``a(s, t)``: the ``A_i`` joined linearly between segment centres (held beyond the ends),
  in the controller's ``mode`` about its ``axis``.
"""
from __future__ import annotations

from typing import Callable

import numpy as np


class Controller:
    """Base of a controller: a mode, an axis, a name; observe / values / state."""

    name = "controller"
    mode = "curvature"
    axis = "b"

    def observe(self, sample) -> None:   # pragma: no cover - interface
        raise NotImplementedError

    def values(self, s: np.ndarray, t: float) -> np.ndarray:   # pragma: no cover - interface
        raise NotImplementedError

    def get_state(self) -> dict[str, np.ndarray]:
        return {}

    def set_state(self, state: dict) -> None:
        pass


class OpenLoopController(Controller):
    """A controller that ignores the state and returns ``law(s, t)``: the open-loop wave as a controller."""

    def __init__(self, law: Callable[[np.ndarray, float], np.ndarray], mode: str = "torque", axis: str = "b",
                 name: str = "open loop"):
        self.law, self.mode, self.axis, self.name = law, mode, axis, name
        self.observed = 0

    def observe(self, sample) -> None:
        self.observed += 1

    def values(self, s: np.ndarray, t: float) -> np.ndarray:
        return self.law(s, t)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"observed": np.array(self.observed)}

    def set_state(self, state: dict) -> None:
        self.observed = int(state["observed"])


def bending_of(sample) -> np.ndarray:
    """Signed Ω_b = Ω·b at the sample's nodes (b = τ × n, written out: np.cross is slow on small arrays)."""
    t, n, omega = sample["tangent"], sample["normal"], sample["Omega"]
    return (omega[:, 0] * (t[:, 1] * n[:, 2] - t[:, 2] * n[:, 1])
            + omega[:, 1] * (t[:, 2] * n[:, 0] - t[:, 0] * n[:, 2])
            + omega[:, 2] * (t[:, 0] * n[:, 1] - t[:, 1] * n[:, 0]))


class ProprioceptiveController(Controller):
    """The proprioceptive controller of the module docstring; ``settings`` is a
    :class:`fem_rod.scene.model.ProprioceptiveControl` (or anything with its fields)."""

    name = "proprioceptive"

    def __init__(self, settings, s_nodes: np.ndarray):
        self.settings = settings
        self.mode, self.axis = settings.mode, settings.axis
        n = settings.segments
        self.centres = (np.arange(n) + 0.5) / n
        self.head = self.centres >= 1.0 - settings.head_fraction
        self.s_nodes = np.asarray(s_nodes, dtype=float)
        self.switch = np.ones(n)   # every unit starts switched to +1
        self.activation = np.zeros(n)
        self.t_observed = 0.0

    # -- the sensed curvature of each receptive field --------------------
    def _field_means(self, s: np.ndarray, curvature: np.ndarray) -> np.ndarray:
        settings = self.settings
        integral = np.concatenate([[0.0], np.cumsum(0.5 * (curvature[1:] + curvature[:-1]) * np.diff(s))])
        lower = np.clip(self.centres + settings.field_offset, s[0], s[-1])
        upper = np.clip(self.centres + settings.field_offset + settings.field_length, s[0], s[-1])
        width = np.maximum(upper - lower, 1e-12)
        means = (np.interp(upper, s, integral) - np.interp(lower, s, integral)) / width
        # a field that leaves the body: the curvature at its nearest end
        outside = upper - lower <= 1e-12
        means[outside] = np.interp(lower[outside], s, curvature)
        return means

    def _activation_at(self, t: float) -> np.ndarray:
        target = self.settings.amplitude * self.switch
        tau = self.settings.muscle_time
        if tau <= 0.0:
            return target
        return target + (self.activation - target) * np.exp(-(t - self.t_observed) / tau)

    def observe(self, sample) -> None:
        settings = self.settings
        self.activation = self._activation_at(sample.t)
        self.t_observed = sample.t
        curvature = bending_of(sample)
        s = self.s_nodes
        sensed = self._field_means(s, curvature)
        body = ~self.head
        if settings.switch == "sigmoid":
            self.switch[body] = np.tanh(sensed[body] / settings.threshold)
        else:
            self.switch[body] = np.where(sensed[body] > settings.threshold, 1.0,
                                         np.where(sensed[body] < -settings.threshold, -1.0, self.switch[body]))
        if settings.head == "pacemaker":
            self.switch[self.head] = 1.0 if np.cos(2 * np.pi * settings.head_frequency * sample.t) >= 0 else -1.0
        else:
            head_region = s >= 1.0 - settings.head_fraction
            head_curvature = float(np.mean(curvature[head_region])) if head_region.any() else curvature[-1]
            sigma = self.switch[self.head][0] if self.head.any() else 1.0
            if sigma * head_curvature > settings.head_threshold:
                self.switch[self.head] = -sigma

    def values(self, s: np.ndarray, t: float) -> np.ndarray:
        return np.interp(s, self.centres, self._activation_at(t))

    def get_state(self) -> dict[str, np.ndarray]:
        return {"switch": self.switch.copy(), "activation": self.activation.copy(),
                "t_observed": np.array(self.t_observed)}

    def set_state(self, state: dict) -> None:
        self.switch = np.array(state["switch"], dtype=float)
        self.activation = np.array(state["activation"], dtype=float)
        self.t_observed = float(state["t_observed"])
