"""Newton's method with backtracking line search on a banded system, compiled.

Solves ``R(y) = 0`` for the block-banded box equations of docs/theory/box_method.md#theory-box. The
linear solves call LAPACK's banded LU ``dgbsv`` (through scipy's
``cython_lapack``, so numba can call it without the Python wrapper); no dense
matrix is ever formed. The whole iteration runs in numba because at these sizes
(a few hundred unknowns) Python overhead would cost more than the algebra.

Band storage is LAPACK's: ``ab[j, kl + ku + i - j] = A[i, j]`` in a C array of
shape ``(n, 2 kl + ku + 1)`` (the Fortran ``(ldab, n)`` array seen from C).

Convergence (:func:`accept_update`) needs both, at the new iterate ``y + λ δ`` (after the line
search):

* the scaled residual is small: ``max_i |R_i| / w_i <= residual_tol``, with the row weights
  ``w_i = Σ_j |J_ij| (|y_j| + 1)`` of the linearisation (the size of the terms that row
  balances), taken before the LU overwrites the matrix;
* the full, undamped Newton step ``δ = -J⁻¹ R`` of the iteration is small on every unknown
  class ``c`` (a column of the box unknowns): ``|δ|_c = max|δ[:, c]| / (max|y[:, c]| + 1) <=
  newton_tol``. (The FEM tests only its state fields, position and rotation, because its
  force multiplier is fixed only to the conditioning of its saddle point; the box rows are a
  first-order system that fixes the tensions as well as the rest.)

The size of the update alone is not enough: when the line search bottoms out (``λ = 1/64``)
a damped update can be tiny while the state is far from the solution. Testing the full step
of the last iteration, rather than the step still to come, leaves the state an order of
convergence below the tolerance (error ~ ``|δ|²``), which keeps solutions smooth in the data
(period maps, planar scenes run in 3D agree to round-off). Both numbers are returned, so
every step reports them (:class:`~fem_rod.solvers.base.StepReport`); the FEM solvers apply
the same test (:mod:`fem_rod.solvers.fem.snes`).

Each model writes its Newton loop as a jitted function that names its own
``assemble`` (numba cannot cache kernels that take functions as arguments) and
builds it from the pieces here::

    ab, rhs, delta, ipiv, ints, weights = workspace(y0.size, kl, ku)
    assemble(y, ..., ab, rhs, True)
    for iteration in range(1, max_iter + 1):
        row_weights(ab, y, kl, ku, weights)                         # before the LU
        status = newton_direction(ab, rhs, delta, ipiv, ints)       # solve J δ = -R
        step = 1.0
        while True:                                                 # backtracking
            trial_point(y, delta, step, trial)
            assemble(trial, ..., ab, rhs, False)
            if line_search_done(norm(rhs), norm, step, min_step): break
            step *= 0.5
        status, residual, newton_step = accept_update(y, trial, delta, rhs, weights, 0, tol, residual_tol)

The line search halves the step until ``|R|`` drops (Armijo, factor 1e-4) or the step
reaches ``min_step``.
"""
from __future__ import annotations

import llvmlite.binding as llvm
import numba
import numpy as np
from numba import types
from numba.extending import get_cython_function_address

from fem_rod.solvers.base import StepReport

# dgbsv is linked by symbol name, registered at import, so compiled kernels can be cached.
llvm.add_symbol("fem_rod_dgbsv", get_cython_function_address("scipy.linalg.cython_lapack", "dgbsv"))
_INT_P, _DOUBLE_P = types.CPointer(types.int32), types.CPointer(types.float64)
_DGBSV = types.ExternalFunction("fem_rod_dgbsv", types.void(_INT_P, _INT_P, _INT_P, _INT_P, _DOUBLE_P,
                                                            _INT_P, _INT_P, _DOUBLE_P, _INT_P, _INT_P))

CONVERGED, NOT_FINITE, SINGULAR, MAX_ITER = 0, 1, 2, 3
REASONS = {CONVERGED: "converged", NOT_FINITE: "residual or update is not finite",
           SINGULAR: "singular Jacobian (zero pivot in banded LU)", MAX_ITER: "no convergence"}


@numba.njit(cache=True)
def banded_solve(ab, rhs, ipiv, lapack_ints):
    """Solve in place with dgbsv; ``lapack_ints = [n, kl, ku, 1, ldab, n, info]``; returns info."""
    _DGBSV(lapack_ints[0:].ctypes, lapack_ints[1:].ctypes, lapack_ints[2:].ctypes, lapack_ints[3:].ctypes,
           ab.ctypes, lapack_ints[4:].ctypes, ipiv.ctypes, rhs.ctypes, lapack_ints[5:].ctypes,
           lapack_ints[6:].ctypes)
    return lapack_ints[6]


@numba.njit(cache=True)
def put_rows(ab, rhs, first_row, first_col, out, jac, offset, with_jacobian):
    """Residual rows ``first_row …`` from ``out`` and, if asked, the nonzeros of their Jacobian
    block ``jac`` at columns ``first_col …`` into the band storage ``ab`` (``offset = kl + ku``)."""
    for i in range(out.size):
        rhs[first_row + i] = out[i]
    if with_jacobian:
        for i in range(out.size):
            row = first_row + i
            for j in range(jac.shape[1]):
                if jac[i, j] != 0.0:
                    col = first_col + j
                    ab[col, offset + row - col] = jac[i, j]


@numba.njit(cache=True)
def norm(v):
    total = 0.0
    for x in v:
        total += x * x
    return np.sqrt(total)


@numba.njit(cache=True)
def workspace(size, kl, ku):
    """Arrays of one Newton solve: (band matrix, residual, update, pivots, LAPACK ints, row weights)."""
    ldab = 2 * kl + ku + 1
    return (np.zeros((size, ldab)), np.empty(size), np.empty(size), np.empty(size, dtype=np.int32),
            np.array([size, kl, ku, 1, ldab, size, 0], dtype=np.int32), np.empty(size))


@numba.njit(cache=True)
def row_weights(ab, y, kl, ku, weights):
    """``w_i = Σ_j |J_ij| (|y_j| + 1)`` from the band storage (call before the LU overwrites it)."""
    n = weights.size
    flat_y = y.reshape(y.size)
    offset = kl + ku
    for i in range(n):
        weights[i] = 0.0
    for j in range(n):
        size = abs(flat_y[j]) + 1.0
        for i in range(max(0, j - ku), min(n, j + kl + 1)):
            weights[i] += abs(ab[j, offset + i - j]) * size
    for i in range(n):
        if weights[i] == 0.0:
            weights[i] = 1.0


@numba.njit(cache=True)
def newton_direction(ab, rhs, delta, ipiv, lapack_ints):
    """``delta = -J⁻¹ R``; returns CONVERGED (meaning: go on), NOT_FINITE or SINGULAR."""
    if not np.isfinite(norm(rhs)):
        return NOT_FINITE
    for i in range(rhs.size):
        delta[i] = -rhs[i]
    if banded_solve(ab, delta, ipiv, lapack_ints) != 0:
        return SINGULAR
    return CONVERGED


@numba.njit(cache=True)
def trial_point(y, delta, step, trial):
    flat_trial = trial.reshape(trial.size)
    flat_y = y.reshape(y.size)
    for i in range(flat_y.size):
        flat_trial[i] = flat_y[i] + step * delta[i]


@numba.njit(cache=True)
def line_search_done(trial_norm, reference_norm, step, min_step):
    """Armijo test of the backtracking line search (or the smallest step reached)."""
    return trial_norm <= (1.0 - 1e-4 * step) * reference_norm or step <= min_step


@numba.njit(cache=True)
def accept_update(y, trial, delta, rhs, weights, first_state_field, tol, residual_tol):
    """Copy ``trial`` into ``y``; returns (status, scaled residual, scaled full Newton step).

    ``delta`` is the undamped Newton step of this iteration, ``rhs`` the residual at ``trial``,
    ``weights`` the row weights of the Jacobian; the step is measured on the unknown classes
    from ``first_state_field`` on. Status: CONVERGED, NOT_FINITE or -1 (keep iterating).
    """
    residual = 0.0
    for i in range(rhs.size):
        residual = max(residual, abs(rhs[i]) / weights[i])
    n_nodes, n_fields = trial.shape
    newton_step = 0.0
    for c in range(first_state_field, n_fields):
        scale = 1.0
        change = 0.0
        for k in range(n_nodes):
            scale = max(scale, abs(trial[k, c]) + 1.0)
            change = max(change, abs(delta[k * n_fields + c]))
        newton_step = max(newton_step, change / scale)
    y[:, :] = trial
    if not (np.isfinite(newton_step) and np.isfinite(residual)):
        return NOT_FINITE, residual, newton_step
    if newton_step <= tol and residual <= residual_tol:
        return CONVERGED, residual, newton_step
    return -1, residual, newton_step


def step_report(status: int, iterations: int, residual: float, newton_step: float, max_iter: int) -> StepReport:
    """Turn a kernel's return values into a :class:`StepReport`."""
    reason = REASONS[status] + (f" in {max_iter} iterations" if status == MAX_ITER else "")
    return StepReport(status == CONVERGED, int(iterations), reason, float(residual), newton_step=float(newton_step))
