"""The paper's locomotion observables (docs/theory/rod.md#theory-observables), from a recorded trajectory.

Definitions (``T`` the forcing period, the window the last ``K`` whole periods):

* centre of mass ``r_c(t) = ∫ r ds`` (uniform mass per unstretched length);
* per period (every whole period of the run, transient included), displacement
  ``Δr_c`` and the body axis ``ê`` (mean of ``r_head - r_tail``); **signed stride**
  ``λ = w sign(Δr_c·ê) |Δr_c|``: positive when the body moves the way the torque
  wave travels (docs/theory/rod.md#theory-sign-convention), with ``w = +1`` for a wave from tail to head and
  ``w = -1`` for one from head to tail (``wave_direction``, the scene's
  :func:`fem_rod.physics.actuation.travel_sign`);
* ``v̄ = (r_c(t_end) - r_c(t_end - K T)) / (K T)``, ``t_v̄ = v̄/|v̄|``;
* ``F_thrust = ∫ H⁺(F_e·t_v̄) ds``, ``F_drag = ∫ H⁻(F_e·t_v̄) ds``,
  ``P_muscle = ∫ H⁺(p) ds`` (``p`` the actuation's power density), and
  ``η = mean(F_thrust)|v̄| / mean(P_muscle)``;
* shape ratio ``d_tail/d_head``: peak-to-peak lateral excursion (across ``t_v̄``,
  mean drift ``v̄ t`` removed) of the tail over that of the head, per period;
* curvature: the maximum of ``|Ω_b|`` and the mean over ``s`` of its half range;
* amplitude-to-wavelength ratio: from the first temporal harmonic ``Y(s)`` of the
  lateral excursion in the frame moving with ``v̄``, amplitude ``mean |Y|`` over wavelength ``2π / |dφ/dx'|``
  (``φ = arg Y`` against the mean co-moving position ``x'``); the curvature wave's
  direction is +1 when ``Ω_b`` travels the way the torque wave does, -1 against it;
* periodicity: ``ρ_k = max |X(t) - X(t - kT)| / max |X|`` over the last period for
  the frame-invariant fields ``X = (Ω_b, V_τ, V_n)``; periodic with period ``kT``
  for the smallest ``k`` with ``ρ_k <= tol``;
* drift estimate: the change of the stride still to come, from the last three
  periods' strides as a geometric tail ``d₂ μ/(1 - μ)``, ``μ = d₂/d₁`` (``μ`` capped
  at 0.9999; ``|d₂|`` when the differences do not shrink) — a slowly relaxing
  drift along the body passes the periodicity test period by period;
* steady means ``ρ_1 <= tol`` and a drift estimate below ``tol`` of the stride.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Optional

import numpy as np
from scipy.integrate import trapezoid

from fem_rod.trajectory import Trajectory

Z_AXIS = np.array([0.0, 0.0, 1.0])


@dataclass
class PeriodMetrics:
    index: int
    t_start: float
    t_end: float
    displacement: list[float]
    stride: float
    d_tail: float
    d_head: float
    shape_ratio: Optional[float]


@dataclass
class GaitMetrics:
    period: float
    window: tuple[float, float]
    periods_measured: int
    stride: float
    stride_per_period: list[float]      # the measured window's periods
    mean_velocity: list[float]
    speed: float
    travel_direction: Optional[list[float]]
    thrust: float
    drag: float
    muscle_power: float
    efficiency: Optional[float]
    shape_ratio: Optional[float]
    max_curvature: float
    curvature_amplitude: float
    amplitude_to_wavelength: Optional[float]
    curvature_wave_direction: Optional[int]
    periodic: Optional[int]
    periodicity_residuals: dict[int, float]
    steady: bool
    periodicity_residual: Optional[float]
    drift_estimate: Optional[float]
    per_period: list[PeriodMetrics] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    # The body wave and its cost (fem_rod.observables.waves, docs/actuation.md §8).
    frequency: Optional[float] = None
    wavelength: Optional[float] = None
    wave_speed_body: Optional[float] = None
    slip: Optional[float] = None
    cost_of_transport: Optional[float] = None

    def to_dict(self) -> dict:
        out = asdict(self)
        out["per_period"] = [asdict(p) for p in self.per_period]
        out["periodicity_residuals"] = {str(k): v for k, v in self.periodicity_residuals.items()}
        return out


@dataclass
class Kymographs:
    s: np.ndarray
    t: np.ndarray
    curvature: np.ndarray      # Ω_b(s, t), shape (n_t, N)
    ground_force: np.ndarray   # F_e·t_v̄ (s, t)


def centre_of_mass(traj: Trajectory) -> np.ndarray:
    """r_c(t), shape (n, 3)."""
    return trapezoid(traj["r"], traj.s, axis=1) / (traj.s[-1] - traj.s[0])


def bending_curvature(traj: Trajectory) -> np.ndarray:
    """Signed Ω_b = Ω·b for planar motion (b = τ × n), shape (n, N)."""
    binormal = np.cross(traj["tangent"], traj["normal"])
    return np.einsum("tij,tij->ti", traj["Omega"], binormal)


def measure_gait(traj: Trajectory, period: float, measure_periods: int, steady_tol: float = 1e-3,
                 max_multiple: int = 4, wave_direction: int = 1, gravity: Optional[float] = None) -> GaitMetrics:
    """All observables of docs/theory/rod.md#theory-observables over the last ``measure_periods`` periods.

    ``wave_direction``: +1 when the torque wave travels tail to head, -1 head to tail
    (``travel_sign(scene.actuation)``); strides and the curvature-wave direction are
    signed relative to it. ``gravity``: g~ = g L/c² (:func:`fem_rod.observables.waves.scene_gravity`)
    for the cost of transport (None: not reported).
    """
    if wave_direction not in (1, -1):
        raise ValueError(f"wave_direction = {wave_direction!r}: must be +1 (tail to head) or -1 (head to tail)")
    notes: list[str] = []
    t = traj.t
    n_periods = int(math.floor((t[-1] - t[0]) / period + 1e-9))
    if n_periods < 1:
        raise ValueError(f"the run covers {t[-1] - t[0]:.4g} time units, less than one period ({period:.4g})")
    measured = min(measure_periods, n_periods)
    if measured < measure_periods:
        notes.append(f"only {n_periods} whole periods recorded; measured over {measured}")
    t_end = t[0] + n_periods * period
    t_start = t_end - measured * period
    rc = centre_of_mass(traj)
    rc_at = lambda when: np.array([np.interp(when, t, rc[:, c]) for c in range(3)])  # noqa: E731
    mean_velocity = (rc_at(t_end) - rc_at(t_start)) / (t_end - t_start)
    speed = float(np.linalg.norm(mean_velocity))
    window = traj.window(t_start, t_end)
    body_axis = _unit(np.mean(window["r"][:, -1] - window["r"][:, 0], axis=0))
    if speed > 1e-12:
        direction = mean_velocity / speed
        travel_direction = direction.tolist()
    else:
        direction = body_axis
        travel_direction = None
        notes.append("no net motion: thrust and drag are projected on the body axis")
    lateral = np.cross(Z_AXIS, direction)

    per_period = [_period_metrics(traj.window(t[0] + k * period, t[0] + (k + 1) * period), k,
                                  t[0] + k * period, t[0] + (k + 1) * period, rc_at, wave_direction)
                   for k in range(n_periods)]
    strides = [p.stride for p in per_period[n_periods - measured:]]

    s = traj.s
    force_along = np.einsum("tij,j->ti", window["F"], direction)
    thrust_t = trapezoid(np.maximum(force_along, 0.0), s, axis=1)
    drag_t = trapezoid(np.minimum(force_along, 0.0), s, axis=1)
    power_t = trapezoid(np.maximum(window["muscle_power"], 0.0), s, axis=1)
    thrust, drag, power = (_time_mean(window.t, q) for q in (thrust_t, drag_t, power_t))
    efficiency = thrust * speed / power if power > 0 else None
    if efficiency is None:
        notes.append("no muscle power: efficiency undefined")

    excursions = [_lateral_excursions(traj.window(a, a + period), mean_velocity, lateral)
                  for a in t_start + period * np.arange(measured)]
    d_tail, d_head = np.mean(excursions, axis=0)
    shape_ratio = float(d_tail / d_head) if d_head > 1e-12 else None

    curvature = bending_curvature(window)
    half_range = 0.5 * (curvature.max(axis=0) - curvature.min(axis=0))
    amp_to_wave, wave_dir = _travelling_wave(traj, t_end - period, t_end, period, mean_velocity, direction,
                                             lateral, notes)
    if wave_dir is not None:
        wave_dir *= wave_direction

    residuals = periodicity_residuals(traj, period, max_multiple)
    periodic = next((k for k in sorted(residuals) if residuals[k] <= steady_tol), None)
    rho1 = residuals.get(1)
    drift = drift_estimate([p.stride for p in per_period])
    if rho1 is None:
        notes.append("fewer than two periods recorded: periodicity not checked")

    from fem_rod.observables.waves import body_wave

    wave = body_wave(s, window.t, curvature, speed, power, gravity, wave_direction)
    return GaitMetrics(
        frequency=wave.frequency, wavelength=wave.wavelength, wave_speed_body=wave.wave_speed_body,
        slip=wave.slip, cost_of_transport=wave.cost_of_transport,
        period=period, window=(t_start, t_end), periods_measured=measured,
        stride=float(np.mean(strides)), stride_per_period=strides,
        mean_velocity=mean_velocity.tolist(), speed=speed, travel_direction=travel_direction,
        thrust=thrust, drag=drag, muscle_power=power, efficiency=efficiency, shape_ratio=shape_ratio,
        max_curvature=float(np.max(np.abs(curvature))), curvature_amplitude=float(np.mean(half_range)),
        amplitude_to_wavelength=amp_to_wave, curvature_wave_direction=wave_dir,
        periodic=periodic, periodicity_residuals=residuals,
        steady=bool(rho1 is not None and rho1 <= steady_tol and drift is not None
                    and abs(drift) <= steady_tol * max(abs(strides[-1]), 1e-3)),
        periodicity_residual=rho1, drift_estimate=drift,
        per_period=per_period, notes=notes)


def drift_estimate(strides: list[float]) -> Optional[float]:
    """The stride change still to come, from the last three periods (None with fewer)."""
    if len(strides) < 3:
        return None
    d1, d2 = strides[-2] - strides[-3], strides[-1] - strides[-2]
    if d1 == 0.0 or d2 == 0.0:
        return float(d2)
    ratio = d2 / d1
    if not 0.0 < ratio < 1.0 + 1e-12:
        return float(d2)
    ratio = min(ratio, 0.9999)
    return float(d2 * ratio / (1.0 - ratio))


def kymographs(traj: Trajectory, period: float, direction: Optional[list[float]]) -> Kymographs:
    """Ω_b(s, t) and F_e·t_v̄(s, t) over the last whole period."""
    n_periods = int(math.floor((traj.t[-1] - traj.t[0]) / period + 1e-9))
    t_end = traj.t[0] + n_periods * period
    window = traj.window(t_end - period, t_end)
    if direction is None:
        direction = _unit(np.mean(window["r"][:, -1] - window["r"][:, 0], axis=0))
    force_along = np.einsum("tij,j->ti", window["F"], np.asarray(direction))
    return Kymographs(traj.s, window.t, bending_curvature(window), force_along)


def periodicity_residuals(traj: Trajectory, period: float, max_multiple: int = 4) -> dict[int, float]:
    """ρ_k for k = 1 … max_multiple (as many as the record allows)."""
    t = traj.t
    invariant = np.concatenate([
        bending_curvature(traj),
        np.einsum("tij,tij->ti", traj["V"], traj["tangent"]),
        np.einsum("tij,tij->ti", traj["V"], traj["normal"]),
    ], axis=1)
    n_periods = int(math.floor((t[-1] - t[0]) / period + 1e-9))
    t_end = t[0] + n_periods * period
    last = (t >= t_end - period - 1e-9) & (t <= t_end + 1e-9)
    scale = np.max(np.abs(invariant[last])) or 1.0
    residuals = {}
    for k in range(1, max_multiple + 1):
        if t_end - (k + 1) * period < t[0] - 1e-9:
            break
        shifted = np.stack([np.interp(t[last] - k * period, t, invariant[:, j])
                            for j in range(invariant.shape[1])], axis=1)
        residuals[k] = float(np.max(np.abs(invariant[last] - shifted)) / scale)
    return residuals


def _period_metrics(win: Trajectory, index: int, a: float, b: float, rc_at, wave_direction: int = 1) -> PeriodMetrics:
    """Metrics of one period, with that period's own drift and travel direction."""
    displacement = rc_at(b) - rc_at(a)
    axis = _unit(np.mean(win["r"][:, -1] - win["r"][:, 0], axis=0))
    distance = float(np.linalg.norm(displacement))
    stride = math.copysign(distance, wave_direction * float(displacement @ axis)) if distance > 0 else 0.0
    direction = displacement / distance if distance > 1e-12 else axis
    d_tail, d_head = _lateral_excursions(win, displacement / (b - a), np.cross(Z_AXIS, direction))
    ratio = d_tail / d_head if d_head > 1e-12 else None
    return PeriodMetrics(index, a, b, displacement.tolist(), stride, d_tail, d_head, ratio)


def _lateral_excursions(win: Trajectory, drift_velocity: np.ndarray, lateral: np.ndarray) -> tuple[float, float]:
    """Peak-to-peak lateral excursion (d_tail, d_head), the drift ``v t`` removed."""
    drift = np.outer(win.t, drift_velocity)
    tail = (win["r"][:, 0] - drift) @ lateral
    head = (win["r"][:, -1] - drift) @ lateral
    return float(np.ptp(tail)), float(np.ptp(head))


def _travelling_wave(traj, a, b, period, mean_velocity, direction, lateral, notes):
    """(amplitude/wavelength, curvature-wave direction) from the first temporal harmonic.

    Positions are taken in the frame moving with the mean velocity ``v̄`` (docs/theory/rod.md#theory-shape-ratio).
    """
    win = traj.window(a, b)
    if win.t.size < 8:
        notes.append("too few samples in the last period for the wave analysis")
        return None, None
    times = win.t[:-1]  # one period, endpoint excluded
    phase = np.exp(-2j * np.pi * (times - times[0]) / period)
    drift = np.outer(times - times[0], mean_velocity)
    rel = win["r"][:-1] - drift[:, None, :]
    x_body = np.mean(rel @ direction, axis=0)
    harmonic = (2.0 / times.size) * np.einsum("t,ts->s", phase, rel @ lateral)
    amplitude = float(np.mean(np.abs(harmonic)))
    slope = np.polyfit(x_body, np.unwrap(np.angle(harmonic)), 1)[0]
    ratio = None
    if abs(slope) > 1e-9:
        ratio = amplitude / (2.0 * np.pi / abs(slope))
    curvature = bending_curvature(win)[:-1]
    k_harmonic = np.einsum("t,ts->s", phase, curvature)
    k_slope = np.polyfit(traj.s, np.unwrap(np.angle(k_harmonic)), 1)[0]
    # A wave cos(k s - ω t) has harmonic phase -k s: it travels to +s (tail to head) when the slope is negative.
    wave_dir = None if abs(k_slope) < 1e-6 else (1 if k_slope < 0 else -1)
    return ratio, wave_dir


def _time_mean(t: np.ndarray, values: np.ndarray) -> float:
    return float(trapezoid(values, t) / (t[-1] - t[0]))


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v)
    return v / norm if norm > 0 else np.array([1.0, 0.0, 0.0])
