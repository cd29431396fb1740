"""The body wave and its cost (docs/actuation.md §8): frequency, wavelength, wave speed, slip, cost of transport.

From the curvature kymograph Ω_b(s, t) over the measured window (uniformly resampled in t):

* ``frequency`` f: the peak of the Hann-windowed temporal power spectrum of Ω_b (mean removed per
  s, summed over s): the strongest FFT bin, refined by maximising the windowed discrete-time
  Fourier transform's power within a bin of it;
* first temporal harmonic ``Ω̂(s) = Σ w(t) Ω_b(s, t) e^{+2πi f t} / Σ w`` (Hann weights ``w``); for a
  wave ``cos(k s - ω t)`` its phase is ``k s``;
* ``wavelength`` ``λ_b = 2π / |k|`` in body lengths, ``k`` the slope of ``unwrap(arg Ω̂)`` fitted by
  least squares over the inner body, weighted by ``|Ω̂|``;
* ``wave_speed_body = ± f λ_b`` (body lengths per time unit, in the material frame): positive when
  the curvature wave travels the way the actuation wave does (``wave_direction``);
* ``slip = |v̄| / (f λ_b)``: the body's speed over the wave's speed (1 for a body that slides
  along its own path, 0 for one that does not move);
* ``cost_of_transport = mean(P_muscle) / (W |v̄|)``: muscle work per weight and distance, ``W = m g L``
  the weight of the body, ``g~ = g L / c²`` in the scene's units (``Scales``), ``P_muscle = ∫ H⁺(p) ds``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

INNER = (0.1, 0.9)


@dataclass(frozen=True)
class BodyWave:
    frequency: Optional[float]
    wavelength: Optional[float]
    wave_speed_body: Optional[float]
    slip: Optional[float]
    cost_of_transport: Optional[float]


def _uniform(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples on a uniform grid of the same count (adaptive runs record unevenly)."""
    steps = np.diff(t)
    if steps.size and np.ptp(steps) <= 1e-9 * np.mean(steps):
        return t, values
    grid = np.linspace(t[0], t[-1], t.size)
    return grid, np.stack([np.interp(grid, t, values[:, j]) for j in range(values.shape[1])], axis=1)


def _detrended(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values less their mean in t at each s (a straight-line detrend would bias short windows)."""
    return values - values.mean(axis=0)


def dominant_frequency(t: np.ndarray, curvature: np.ndarray) -> Optional[float]:
    """f of the strongest temporal oscillation of ``curvature`` (n_t, n_s); None if it does not oscillate."""
    if t.size < 8:
        return None
    t, curvature = _uniform(t, curvature)
    dt = t[1] - t[0]
    weights = np.hanning(t.size)[:, None]
    centred = _detrended(t, curvature) * weights
    spectrum = np.abs(np.fft.rfft(centred, axis=0)) ** 2
    power = spectrum.sum(axis=1)
    power[0] = 0.0
    peak = int(np.argmax(power))
    if power[peak] <= 1e-30 * max(1.0, float(np.sum(curvature ** 2))):
        return None
    from scipy.optimize import minimize_scalar

    bin_width = 1.0 / (t.size * dt)

    def minus_power(frequency: float) -> float:   # the windowed DTFT's power between the bins
        return -float(np.sum(np.abs(np.exp(-2j * np.pi * frequency * (t - t[0])) @ centred) ** 2))

    best = minimize_scalar(minus_power, bounds=(max(peak - 1, 0.5) * bin_width, (peak + 1) * bin_width),
                           method="bounded", options={"xatol": 1e-10 * bin_width * max(peak, 1)})
    return float(best.x)


def first_harmonic(t: np.ndarray, curvature: np.ndarray, frequency: float) -> np.ndarray:
    """Ω̂(s): the complex amplitude of the temporal harmonic of frequency f at each s."""
    t, curvature = _uniform(t, curvature)
    weights = np.hanning(t.size + 2)[1:-1]
    phase = np.exp(2j * np.pi * frequency * t)
    return 2.0 * np.einsum("t,ts->s", weights * phase, _detrended(t, curvature)) / weights.sum()


def body_wavenumber(s: np.ndarray, harmonic: np.ndarray) -> Optional[float]:
    """k = d arg Ω̂ / ds over the inner body (weighted least squares); None without a clear wave."""
    inner = (s >= INNER[0]) & (s <= INNER[1])
    weight = np.abs(harmonic[inner])
    if inner.sum() < 3 or weight.max() <= 0.0:
        return None
    phase = np.unwrap(np.angle(harmonic[inner]))
    k, _ = np.polyfit(s[inner], phase, 1, w=np.sqrt(weight / weight.max()))
    return float(k)


def body_wave(s: np.ndarray, t: np.ndarray, curvature: np.ndarray, speed: float, muscle_power: float,
              gravity: Optional[float], wave_direction: int = 1) -> BodyWave:
    """The five observables of the module docstring from the window's kymograph ``curvature`` (n_t, n_s)."""
    frequency = dominant_frequency(t, curvature)
    if frequency is None:
        return BodyWave(None, None, None, None, _cost(muscle_power, speed, gravity))
    k = body_wavenumber(s, first_harmonic(t, curvature, frequency))
    if k is None or abs(k) < 1e-9:
        return BodyWave(frequency, None, None, None, _cost(muscle_power, speed, gravity))
    wavelength = 2.0 * np.pi / abs(k)
    wave_speed = frequency * wavelength
    return BodyWave(frequency, wavelength, float(np.sign(k)) * wave_direction * wave_speed, speed / wave_speed,
                    _cost(muscle_power, speed, gravity))


def _cost(muscle_power: float, speed: float, gravity: Optional[float]) -> Optional[float]:
    if gravity is None or gravity <= 0.0 or speed <= 1e-12 or not np.isfinite(muscle_power):
        return None
    return float(muscle_power / (gravity * speed))


def scene_gravity(scene) -> float:
    """g~ = g L / c² of a scene's scales (1 for a dimensionless scene, whose scales are all 1)."""
    scales = scene.scales
    return scales.gravity * scales.length / scales.speed ** 2
