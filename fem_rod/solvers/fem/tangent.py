"""The tangent-linear model of the planar FEM steps (docs/sensitivities.md §2), for
:mod:`fem_rod.studies.sensitivity`.

A step solves ``F(u_n; h, h_r, c) = 0`` (the UFL residual of :mod:`fem_rod.forms.planar_rod`),
where the history parts ``h = (a1 u_{n-1} + a2 u_{n-2})/Δt`` and ``h_r`` (the same of the rates)
carry the previous levels and ``c`` the constants and the wave. Differentiating the converged step,

    J δu_n = -(K δh + K_r δh_r + F_c δc),    J = ∂F/∂u,  K = ∂F/∂h,  K_r = ∂F/∂h_r,

and the new rate level is ``(a0/Δt) u_n + h``, so its tangent is ``(a0/Δt) δu_n + δh``.

* ``J``: the solver's own compiled Jacobian form, assembled at the converged ``u_n`` (held
  rows identity), factorised once per step (scipy's sparse LU of the assembled matrix).
* ``K``, ``K_r``: UFL ``derivative`` of the residual with respect to the history coefficients
  (two more compiled forms; exact).
* ``F_c δc`` (any parameter): the shadow solvers of :mod:`fem_rod.studies.sensitivity` (the scene at
  ``p ± σ``), their residual form assembled at the base ``u_n``.

The cycle state (:meth:`FemPlanarSolver.cycle_state`) moves the levels rigidly into the newest
level's frame (centroid at the origin, mean angle 0): a rotation, so not linear; its derivative
is taken by central differences of that map along each column (``O(ε²)``, ``ε = 1e-7`` of the
state's size; the map is a rotation and a shift, cheap and smooth).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg
import ufl

from fem_rod.solvers.fem import compat
from fem_rod.solvers.fem.planar import FemPlanarSolver

NORMALISATION_STEP = 1e-7


def raw_state(rod: FemPlanarSolver) -> np.ndarray:
    return np.concatenate([getattr(rod, name).x.array.copy() for name in rod.CYCLE_LEVELS])


def _normalised(rod: FemPlanarSolver, z: np.ndarray) -> np.ndarray:
    """:meth:`cycle_state` of the raw levels ``z`` (the solver's levels are restored)."""
    saved = raw_state(rod)
    size = rod.u_now.x.array.size
    for index, name in enumerate(rod.CYCLE_LEVELS):
        getattr(rod, name).x.array[:] = z[index * size:(index + 1) * size]
    out = rod.cycle_state()
    for index, name in enumerate(rod.CYCLE_LEVELS):
        getattr(rod, name).x.array[:] = saved[index * size:(index + 1) * size]
    return out


def normalise_tangent(rod: FemPlanarSolver, d_state: np.ndarray) -> np.ndarray:
    """The derivative of the cycle-state map at the solver's levels, applied to the columns of ``d_state``."""
    z = raw_state(rod)
    columns = d_state.reshape(d_state.shape[0], -1)
    out = np.empty_like(columns)
    for k in range(columns.shape[1]):
        column = columns[:, k]
        size = np.max(np.abs(column))
        if size == 0.0:
            out[:, k] = 0.0
            continue
        eps = NORMALISATION_STEP * max(np.max(np.abs(z)), 1.0) / size
        out[:, k] = (_normalised(rod, z + eps * column) - _normalised(rod, z - eps * column)) / (2.0 * eps)
    return out.reshape(d_state.shape)


def _scipy_matrix(matrix) -> sparse.csr_matrix:
    indptr, indices, data = matrix.getValuesCSR()
    return sparse.csr_matrix((data, indices, indptr), shape=matrix.getSize())


class _HistoryForms:
    """``∂F/∂h`` and ``∂F/∂h_r`` of one solver, compiled once."""

    def __init__(self, rod: FemPlanarSolver):
        residual = rod._residual_ufl
        trial = ufl.TrialFunction(rod.W)
        self.forms = [compat.compile_form(ufl.derivative(residual, coefficient, trial))
                      for coefficient in (rod.history, rod.rate_history)]
        self.matrices = [compat.create_matrix(f) for f in self.forms]

    def assemble(self, held_rows: np.ndarray) -> list[sparse.csr_matrix]:
        out = []
        for compiled, matrix in zip(self.forms, self.matrices):
            compat.assemble_matrix_into(matrix, compiled)
            K = _scipy_matrix(matrix).tolil() if held_rows.size else _scipy_matrix(matrix)
            if held_rows.size:
                K[held_rows, :] = 0.0   # held rows read u only
                K = K.tocsr()
            out.append(K)
        return out


class FemStep:
    """One converged base step, linearised."""

    def __init__(self, rod: FemPlanarSolver, inputs: tuple):
        self.rod, self.inputs = rod, inputs
        self.y = rod.u.x.array.copy()
        compat.assemble_matrix_into(rod._A, rod._jacobian_form)
        compat.identity_rows(rod._A, rod._held_rows)
        self.lu = sparse_linalg.splu(_scipy_matrix(rod._A).tocsc())
        self._history = None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self.lu.solve(rhs)

    def propagate(self, d_state: np.ndarray, source: np.ndarray | None = None) -> np.ndarray:
        """The levels' tangent after the step from their tangent before it (columns of ``d_state``);
        ``source``: the parameter rows ``F_p`` of each column."""
        rod = self.rod
        _, dt, a0, a1, a2 = self.inputs
        if self._history is None:
            if not hasattr(rod, "_history_forms"):
                rod._history_forms = _HistoryForms(rod)
            self._history = rod._history_forms.assemble(rod._held_rows)
        K, K_rate = self._history
        n = self.y.size
        d_now, d_old, d_rate_now, d_rate_old = (d_state[i * n:(i + 1) * n] for i in range(4))
        d_history = (a1 * d_now + a2 * d_old) / dt
        d_rate_history = (a1 * d_rate_now + a2 * d_rate_old) / dt
        rhs = -(K @ d_history + K_rate @ d_rate_history)
        if source is not None:
            rhs = rhs - source
        d_u = self.solve(np.asarray(rhs))
        d_rate = (a0 / dt) * d_u + d_history
        return np.concatenate([d_u, d_now, d_rate, d_rate_now])


class FemPlanarLinearisation:
    """What :mod:`fem_rod.studies.sensitivity` asks of a solver family, for the planar FEM solver."""

    name = "fem"
    mirror_parameters = True   # the friction reads the history nonlinearly (fem_rod.studies.sensitivity)
    period_step = 1e-4         # σ of F_p (the rows are linear or mildly nonlinear in p)

    @staticmethod
    def make(scene) -> FemPlanarSolver:
        return FemPlanarSolver(scene)

    raw_state = staticmethod(raw_state)
    normalise_tangent = staticmethod(normalise_tangent)

    @staticmethod
    def set_levels(rod: FemPlanarSolver, state: np.ndarray, t: float, dt: float, reference) -> None:
        rod.set_cycle_state(state, t, dt)

    @staticmethod
    def step_inputs(rod: FemPlanarSolver, t_new: float) -> tuple:
        """Set the step's scheme, histories and coefficients; ``(t_new, dt, a0, a1, a2)``."""
        dt = t_new - rod.time
        a0, a1, a2 = rod._coefficients(dt)
        rod._set_histories(a1, a2, dt)
        rod._update_coefficients(t_new)
        return t_new, dt, a0, a1, a2

    @staticmethod
    def linearise(rod: FemPlanarSolver, inputs: tuple) -> FemStep:
        return FemStep(rod, inputs)

    @staticmethod
    def residual(step: FemStep, shadow: FemPlanarSolver, inputs: tuple) -> np.ndarray:
        """The shadow's residual (its histories, coefficients and held values) at the base ``u_n``."""
        shadow.u.x.array[:] = step.y
        shadow.u.x.scatter_forward()
        compat.assemble_vector_into(shadow._b, shadow._residual_form)
        out = shadow._b.array.copy()
        if shadow._held_rows.size:
            out[shadow._held_rows] = step.y[shadow._held_rows] - shadow._held_values
        return out

    @staticmethod
    def unknowns(step: FemStep) -> np.ndarray:
        return step.y

    @staticmethod
    def accept(shadow: FemPlanarSolver, unknowns: np.ndarray, inputs: tuple) -> None:
        t_new, dt, a0, _, _ = inputs
        shadow.u.x.array[:] = unknowns
        shadow.u.x.scatter_forward()
        shadow._shift_levels(t_new, dt, a0)


__all__ = ["FemPlanarLinearisation", "FemStep"]
