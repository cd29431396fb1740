"""The math namespace ``m`` of a user force law in the box solver (:mod:`fem_rod.physics.user_laws`).

The box solver evaluates a law on complex numbers (the complex step of its derivatives,
:mod:`fem_rod.solvers.box.user_laws`), so every function here is analytic in its arguments or, where
the real function is not (``abs``, ``maximum``, the comparisons), decides on the real parts: the
imaginary part then carries the exact one-sided derivative. Vectors are complex arrays of shape (3,).
"""
from __future__ import annotations

import math

import numba
import numpy as np

pi = math.pi


@numba.njit(cache=True)
def exp(x):
    return np.exp(x)


@numba.njit(cache=True)
def log(x):
    return np.log(x)


@numba.njit(cache=True)
def sqrt(x):
    return np.sqrt(x)


@numba.njit(cache=True)
def sin(x):
    return np.sin(x)


@numba.njit(cache=True)
def cos(x):
    return np.cos(x)


@numba.njit(cache=True)
def tan(x):
    return np.tan(x)


@numba.njit(cache=True)
def sinh(x):
    return np.sinh(x)


@numba.njit(cache=True)
def cosh(x):
    return np.cosh(x)


@numba.njit(cache=True)
def tanh(x):
    return np.tanh(x)


@numba.njit(cache=True)
def atan(x):
    return np.arctan(x)


@numba.njit(cache=True)
def atan2(y, x):
    """atan2 of the real parts, and its derivative (x dy - y dx)/(x² + y²) on the imaginary parts."""
    yr, xr = np.real(y), np.real(x)
    return math.atan2(yr, xr) + 1j * (xr * np.imag(y) - yr * np.imag(x)) / (xr * xr + yr * yr)


@numba.njit(cache=True)
def abs(x):   # noqa: A001 (the namespace's name)
    return x if np.real(x) >= 0.0 else -x


@numba.njit(cache=True)
def maximum(a, b):
    return a if np.real(a) >= np.real(b) else b


@numba.njit(cache=True)
def minimum(a, b):
    return a if np.real(a) <= np.real(b) else b


@numba.njit(cache=True)
def gt(a, b):
    return np.real(a) > np.real(b)


@numba.njit(cache=True)
def lt(a, b):
    return np.real(a) < np.real(b)


@numba.njit(cache=True)
def where(condition, a, b):
    return a if condition else b


@numba.njit(cache=True)
def vector(x, y, z):
    out = np.empty(3, np.complex128)
    out[0], out[1], out[2] = x, y, z
    return out


@numba.njit(cache=True)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(cache=True)
def cross(a, b):
    return vector(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@numba.njit(cache=True)
def norm(a):
    return np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
