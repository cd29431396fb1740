"""Scalar fields of the ground position ``(x, y)``: heights and friction maps (docs/environment.md §3.2, §2).

A field is encoded once, from the scene, into a flat float array (a "program", so the
numba kernels take every kind through one signature), and evaluated by one jitted
scalar function, :func:`field_value`, which returns the value and its gradient
``(v, ∂v/∂x, ∂v/∂y)``. It is complex-step safe (branches test real parts), so the box
rows differentiate through it exactly; :func:`evaluate_field` runs it over arrays and adds
the Hessian by a complex step of the gradient (the FEM's Taylor coefficients).

Kinds (the first entry of a program):

* ``CONSTANT``: ``[0, v]``;
* ``PATCHES``: ``[1, background, n, (shape, p1, p2, p3, p4, edge, value) × n]``, laid over
  the background in order, ``v ← v + (v_i - v) I_i``: shape ``RECTANGLE`` (x0, x1, y0, y1),
  ``DISC`` (cx, cy, R, -), ``STRIPES`` (ex, ey, period P, fraction f) with the smooth
  indicators of docs/environment.md §3.2, ``S(u) = (1 + tanh u)/2`` over the edge width;
* ``SUM``: ``[2, base, n, (kind, p1 … p5) × n]``: ``base + Σ`` components ``SINE``
  (amplitude A, kx, ky, phase: ``A sin(k·x + phase)``), ``BUMP`` (A, cx, cy, width σ:
  ``A exp(-|x - c|²/(2σ²))``), ``PLANE`` (sx, sy: ``sx x + sy y``);
* ``SPLINE``: ``[3, n_tx, n_ty, x_lo, x_hi, y_lo, y_hi, tx…, ty…, c…]``: a tensor-product
  cubic B-spline (knots and coefficients), evaluated by de Boor's recursion; outside
  ``[x_lo, x_hi] × [y_lo, y_hi]`` the edge values hold. Two tables make one:
  :func:`spline_program` the bicubic interpolating spline (scipy's ``RectBivariateSpline``,
  C², which overshoots at a step of the data), :func:`monotone_spline_program` the
  tensor-product monotone cubic (C¹, never outside the data's bounds; friction tables).
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.constants import COMPLEX_STEP as HESSIAN_STEP
from fem_rod.physics.smooth import tanh_step

CONSTANT, PATCHES, SUM, SPLINE = 0, 1, 2, 3
RECTANGLE, DISC, STRIPES = 0, 1, 2
SINE, BUMP, PLANE = 0, 1, 2
PATCH_WIDTH = 7        # shape, 4 parameters, edge, value
COMPONENT_WIDTH = 6    # kind, 5 parameters


@numba.njit(cache=True)
def _indicator(program, at, x, y):
    """(I, ∂I/∂x, ∂I/∂y) of the patch whose entry starts at ``program[at]``."""
    shape = int(program[at])
    p1, p2, p3, p4, edge = program[at + 1], program[at + 2], program[at + 3], program[at + 4], program[at + 5]
    if shape == RECTANGLE:
        a, da = tanh_step((x - p1) / edge)
        b, db = tanh_step((p2 - x) / edge)
        c, dc = tanh_step((y - p3) / edge)
        d, dd = tanh_step((p4 - y) / edge)
        value = a * b * c * d
        return value, (da * b - a * db) * c * d / edge, a * b * (dc * d - c * dd) / edge
    if shape == DISC:
        dx, dy = x - p1, y - p2
        rho = np.sqrt(dx * dx + dy * dy + 1e-300)
        s, ds = tanh_step((p3 - rho) / edge)
        return s, -ds * dx / (rho * edge), -ds * dy / (rho * edge)
    # STRIPES: S((cos(2π x·e/P) - cos(π f)) / (2π w sin(π f)/P))
    wave = 2.0 * np.pi / p3
    phase = wave * (p1 * x + p2 * y)
    scale = wave * edge * np.sin(np.pi * p4)
    s, ds = tanh_step((np.cos(phase) - np.cos(np.pi * p4)) / scale)
    slope = -ds * np.sin(phase) * wave / scale
    return s, slope * p1, slope * p2


@numba.njit(cache=True)
def _component(program, at, x, y):
    """(h, ∂h/∂x, ∂h/∂y) of the analytic component whose entry starts at ``program[at]``."""
    kind = int(program[at])
    p1, p2, p3, p4 = program[at + 1], program[at + 2], program[at + 3], program[at + 4]
    if kind == SINE:
        arg = p2 * x + p3 * y + p4
        c = p1 * np.cos(arg)
        return p1 * np.sin(arg), c * p2, c * p3
    if kind == BUMP:
        dx, dy = x - p2, y - p3
        value = p1 * np.exp(-(dx * dx + dy * dy) / (2.0 * p4 * p4))
        return value, -value * dx / (p4 * p4), -value * dy / (p4 * p4)
    return p1 * x + p2 * y, p1 + 0.0 * x, p2 + 0.0 * y


@numba.njit(cache=True)
def _span(knots, n_knots, x):
    """Index i of the cubic knot span [t_i, t_{i+1}) holding x (3 <= i <= n_knots - 5)."""
    i = 3
    last = n_knots - 5
    while i < last and x.real >= knots[i + 1]:
        i += 1
    return i


@numba.njit(cache=True)
def _cubic_basis(knots, i, x, basis, slopes):
    """The four nonzero cubic B-splines N_{i-3..i} at x and their derivatives (de Boor–Cox)."""
    left = np.empty(4, basis.dtype)
    right = np.empty(4, basis.dtype)
    quad = np.empty(3, basis.dtype)
    basis[0] = 1.0 + 0.0 * x
    for j in range(1, 4):
        left[j] = x - knots[i + 1 - j]
        right[j] = knots[i + j] - x
        saved = 0.0 * x
        for r in range(j):
            temp = basis[r] / (right[r + 1] + left[j - r])
            basis[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        basis[j] = saved
        if j == 2:
            for r in range(3):
                quad[r] = basis[r]
    # N'_{k,3} = 3 N_{k,2}/(t_{k+3} - t_k) - 3 N_{k+1,2}/(t_{k+4} - t_{k+1}), k = i-3 … i
    for r in range(4):
        k = i - 3 + r
        slope = 0.0 * x
        if r >= 1:
            slope += 3.0 * quad[r - 1] / (knots[k + 3] - knots[k])
        if r <= 2:
            slope -= 3.0 * quad[r] / (knots[k + 4] - knots[k + 1])
        slopes[r] = slope


@numba.njit(cache=True)
def _spline(program, at, x, y):
    n_tx, n_ty = int(program[at]), int(program[at + 1])
    x_lo, x_hi, y_lo, y_hi = program[at + 2], program[at + 3], program[at + 4], program[at + 5]
    tx = program[at + 6:at + 6 + n_tx]
    ty = program[at + 6 + n_tx:at + 6 + n_tx + n_ty]
    coef = program[at + 6 + n_tx + n_ty:]
    n_cy = n_ty - 4
    # hold the edge values outside the grid (the derivative across the edge is then 0)
    if x.real < x_lo:
        x = x_lo + 0.0 * x
    elif x.real > x_hi:
        x = x_hi + 0.0 * x
    if y.real < y_lo:
        y = y_lo + 0.0 * y
    elif y.real > y_hi:
        y = y_hi + 0.0 * y
    bx = np.zeros(4) + 0.0 * x
    dbx = bx.copy()
    by = bx.copy()
    dby = bx.copy()
    ix = _span(tx, n_tx, x)
    iy = _span(ty, n_ty, y)
    _cubic_basis(tx, ix, x + 0.0 * y, bx, dbx)
    _cubic_basis(ty, iy, y + 0.0 * x, by, dby)
    value = 0.0 * bx[0]
    gx = 0.0 * bx[0]
    gy = 0.0 * bx[0]
    for a in range(4):
        for b in range(4):
            c = coef[(ix - 3 + a) * n_cy + (iy - 3 + b)]
            value += c * bx[a] * by[b]
            gx += c * dbx[a] * by[b]
            gy += c * bx[a] * dby[b]
    return value, gx, gy


@numba.njit(cache=True)
def field_value(program, offset, x, y):
    """(v, ∂v/∂x, ∂v/∂y) of the field whose program starts at ``program[offset]`` (module docstring)."""
    kind = int(program[offset])
    zero = 0.0 * x + 0.0 * y
    if kind == CONSTANT:
        return program[offset + 1] + zero, zero, zero
    if kind == PATCHES:
        value = program[offset + 1] + zero
        gx, gy = zero, zero
        at = offset + 3
        for _ in range(int(program[offset + 2])):
            weight, wx, wy = _indicator(program, at, x, y)
            target = program[at + 6]
            gx = gx + (target - value) * wx - weight * gx
            gy = gy + (target - value) * wy - weight * gy
            value = value + (target - value) * weight
            at += PATCH_WIDTH
        return value, gx, gy
    if kind == SUM:
        value = program[offset + 1] + zero
        gx, gy = zero, zero
        at = offset + 3
        for _ in range(int(program[offset + 2])):
            h, hx, hy = _component(program, at, x, y)
            value, gx, gy = value + h, gx + hx, gy + hy
            at += COMPONENT_WIDTH
        return value, gx, gy
    return _spline(program, offset + 1, x + zero, y + zero)


@numba.njit(cache=True)
def evaluate_field_into(program, offset, xy, values, gradients, hessians):
    """Value, gradient and Hessian (xx, xy, yy; by a complex step of the gradient) at points ``xy`` (n, 2)."""
    for k in range(xy.shape[0]):
        x, y = xy[k, 0], xy[k, 1]
        values[k], gradients[k, 0], gradients[k, 1] = field_value(program, offset, x, y)
        _, gxx, gxy = field_value(program, offset, x + 1j * HESSIAN_STEP, y + 0j)
        _, gyx, gyy = field_value(program, offset, x + 0j, y + 1j * HESSIAN_STEP)
        hessians[k, 0] = gxx.imag / HESSIAN_STEP
        hessians[k, 1] = 0.5 * (gxy.imag + gyx.imag) / HESSIAN_STEP
        hessians[k, 2] = gyy.imag / HESSIAN_STEP


def evaluate_field(program: np.ndarray, offset: int, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(values (n,), gradients (n, 2), Hessians (n, 3) as xx, xy, yy) of one field at points ``xy`` (n, 2)."""
    xy = np.ascontiguousarray(np.asarray(xy, dtype=float)[:, :2])
    n = xy.shape[0]
    values, gradients, hessians = np.empty(n), np.empty((n, 2)), np.empty((n, 3))
    evaluate_field_into(program, int(offset), xy, values, gradients, hessians)
    return values, gradients, hessians


# -- encoding (from the scene's numbers) ---------------------------------------------------

def patches_program(background: float, patches: list[tuple[int, float, float, float, float, float, float]]) -> list[float]:
    """``patches``: (shape, p1, p2, p3, p4, edge, value) each, laid over ``background`` in order."""
    program = [float(PATCHES), float(background), float(len(patches))]
    for patch in patches:
        assert len(patch) == PATCH_WIDTH
        program += [float(v) for v in patch]
    return program


def sum_program(base: float, components: list[tuple[int, float, float, float, float, float]]) -> list[float]:
    """``components``: (kind, p1 … p5) each (module docstring)."""
    program = [float(SUM), float(base), float(len(components))]
    for component in components:
        assert len(component) == COMPONENT_WIDTH
        program += [float(v) for v in component]
    return program


def spline_program(x: np.ndarray, y: np.ndarray, table: np.ndarray) -> list[float]:
    """The bicubic interpolating spline of ``table[j, i]`` at ``(x_i, y_j)`` (axes strictly increasing).

    Fewer than 4 points along an axis lower that axis's degree in scipy; this module's
    evaluator is cubic, so such an axis is refused by the scene (at least 4 points)."""
    from scipy.interpolate import RectBivariateSpline

    x, y, table = np.asarray(x, float), np.asarray(y, float), np.asarray(table, float)
    spline = RectBivariateSpline(x, y, table.T, kx=3, ky=3, s=0)
    tx, ty, coefficients = spline.tck
    return _spline_entries(x, y, tx, ty, coefficients)


def _spline_entries(x, y, tx, ty, coefficients) -> list[float]:
    return ([float(SPLINE), float(tx.size), float(ty.size), x[0], x[-1], y[0], y[-1]]
            + list(map(float, tx)) + list(map(float, ty)) + list(map(float, np.ravel(coefficients))))


def _monotone_control_points(x: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The B-spline coefficients (2n along axis 0) of the monotone cubic through ``values`` (n, ...) at
    ``x``: scipy's ``PchipInterpolator`` (Fritsch–Carlson slopes d_i, 0 at a local extremum, at most 3
    times the neighbouring secants), written on double interior knots. On [x_i, x_{i+1}] of width h
    the control points are y_i, y_i + h d_i/3, y_{i+1} - h d_{i+1}/3, y_{i+1}; with those slopes
    each lies between y_i and y_{i+1}, so the curve does too (the convex hull of its control points)."""
    from scipy.interpolate import PchipInterpolator

    slopes = PchipInterpolator(x, values, axis=0).derivative()(x)
    h = np.diff(x).reshape((-1,) + (1,) * (values.ndim - 1))
    points = np.empty((2 * x.size,) + values.shape[1:])
    points[0], points[-1] = values[0], values[-1]
    points[1:-1:2] = values[:-1] + h * slopes[:-1] / 3.0
    points[2:-1:2] = values[1:] - h * slopes[1:] / 3.0
    return points


def monotone_knots(x: np.ndarray) -> np.ndarray:
    """Cubic knots of a C¹ spline with breakpoints ``x``: the ends four times, the interior twice."""
    return np.concatenate([[x[0]] * 4, np.repeat(x[1:-1], 2), [x[-1]] * 4])


def monotone_spline_program(x: np.ndarray, y: np.ndarray, table: np.ndarray) -> list[float]:
    """The tensor-product monotone cubic through ``table[j, i]`` at ``(x_i, y_j)`` (axes strictly increasing).

    Monotone along each grid line where the data are, C¹, and its values never leave the data's
    range (nor, in each grid cell, the range of the control points next to it): friction that the
    data keep at or above 0 stays there (the bicubic spline dips to -10.8 next to a step 0 → 100).
    Built as the 1D monotone cubic along x of every row, then along y of every column of those
    coefficients (:func:`_monotone_control_points`), both passes convex combinations of the data."""
    x, y, table = np.asarray(x, float), np.asarray(y, float), np.asarray(table, float)
    along_x = _monotone_control_points(x, table.T)           # (2 nx, ny)
    coefficients = _monotone_control_points(y, along_x.T).T   # (2 nx, 2 ny)
    return _spline_entries(x, y, monotone_knots(x), monotone_knots(y), coefficients)
