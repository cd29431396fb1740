"""The Newton loop of one box step, for both models (docs/box_method.md, "Newton").

Damped Newton with backtracking on the banded box rows, the pieces and the convergence test
of :mod:`fem_rod.solvers.newton`. The rows are the planar model's
(:func:`fem_rod.solvers.box.planar_equations.assemble`) or the 3D one's
(:func:`fem_rod.solvers.box.spatial_equations.assemble`): the step passes the arguments of the
one it solves and None for the other, and numba compiles only the branch whose argument is not
None (a function passed as an argument would not be cached).
"""
from __future__ import annotations

import numba
import numpy as np

from fem_rod.solvers import newton
from fem_rod.solvers.box import planar_equations, spatial_equations


@numba.njit(cache=True)
def assemble(y, planar, spatial, ab, rhs, with_jacobian):
    """The residual ``rhs`` and, ``with_jacobian``, the band matrix ``ab`` of the model whose rows' inputs
    are given (``planar`` or ``spatial``; the other is None)."""
    if planar is not None:
        planar_equations.assemble(y, planar, ab, rhs, with_jacobian)
    if spatial is not None:
        spatial_equations.assemble(y, spatial, ab, rhs, with_jacobian)


@numba.njit(cache=True)
def solve_step(y0, planar, spatial, lower, upper, tol, residual_tol, max_iter, min_step):
    """Newton solve of one time step from the predictor ``y0`` (N, fields).

    Returns (y, status, iterations, scaled residual, scaled full Newton step)."""
    ab, rhs, delta, ipiv, ints, weights = newton.workspace(y0.size, lower, upper)
    y = y0.copy()
    trial = np.empty_like(y)
    assemble(y, planar, spatial, ab, rhs, True)
    norm = newton.norm(rhs)
    residual, newton_step = np.inf, np.inf
    for iteration in range(1, max_iter + 1):
        newton.row_weights(ab, y, lower, upper, weights)
        status = newton.newton_direction(ab, rhs, delta, ipiv, ints)
        if status != newton.CONVERGED:
            return y, status, iteration, residual, newton_step
        step = 1.0
        while True:
            newton.trial_point(y, delta, step, trial)
            assemble(trial, planar, spatial, ab, rhs, False)
            if newton.line_search_done(newton.norm(rhs), norm, step, min_step):
                break
            step *= 0.5
        status, residual, newton_step = newton.accept_update(y, trial, delta, rhs, weights, 0, tol, residual_tol)
        if status >= 0:
            return y, status, iteration, residual, newton_step
        assemble(y, planar, spatial, ab, rhs, True)
        norm = newton.norm(rhs)
    return y, newton.MAX_ITER, max_iter, residual, newton_step
