"""The tangent-linear model of the planar box steps (docs/sensitivities.md §3).

One step solves ``R(y_n; H, H_ε, p) = 0`` (:func:`planar_equations.assemble`), where the
history parts ``H = (a1 y_{n-1} + a2 y_{n-2})/Δt`` and ``H_ε`` (the same of the strain) carry
the previous levels. Differentiating the converged step,

    J δy_n = -(K δH + K_ε δH_ε + R_p δp),      J = ∂R/∂y_n,  K = ∂R/∂H,  K_ε = ∂R/∂H_ε,

and ``δε_n`` follows from the axial law (:func:`fem_rod.physics.material.strain_from_tension`).

* ``J``: the rows' analytic Jacobian, assembled again at the converged ``y_n`` (not Newton's
  last iterate) and factorised once per step with LAPACK's banded LU (``dgbtrf``); every
  right-hand side of the step reuses the factors (``dgbtrs``).
* ``K``, ``K_ε``: banded like ``J`` (node ``k``'s history enters only the boxes of cells
  ``k-1`` and ``k`` and its end's rows), so nodes two apart share no row and 12 + 2
  coloured directions give every column: central differences of the rows along each. The
  rows are affine in ``H`` and ``H_ε`` when ``α_a = 0`` (the rates enter linearly, the axial
  law then does not read ``H_ε``), so the difference is exact to round-off; with axial damping
  the ``(1+ε)^p`` factors make it cubic in ``H_ε`` and the error is ``O(δ²)``, ``δ = 1e-6`` of
  the history's size.
* ``R_p δp``: along a parameter direction the step is replayed by two *shadow* solvers, built
  from the scene at ``p ± σ`` and holding the levels ``y ± σ δy``: the residual of the base
  ``y_n`` with the shadows' inputs, differenced centrally, is ``K δH + K_ε δH_ε + R_p`` to
  ``O(σ²)`` (:mod:`fem_rod.studies.sensitivity`). The shadows then accept ``y_n ± σ δy_n``
  as their level (strain, rates and tail by their own rules), so whatever a parameter changes
  (the period and step through ``n_w``, the torque, any ``par`` entry) enters by the solver's
  own code.

The state of a cycle is :meth:`PlanarBoxSolver.cycle_state`'s vector ``z = (y_0, ε_0, y_1, ε_1)``
(newest level first); its normalisation (the mean angle of the newest level subtracted) is
linear, :func:`normalise_tangent`.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
from scipy.linalg.lapack import dgbtrf, dgbtrs

from fem_rod.solvers.box import planar_equations as eq
from fem_rod.solvers.box.planar import PlanarBoxSolver, StepInputs
from fem_rod.solvers.box.planar_equations import BANDS, N_FIELDS, T_TAN, THETA

HISTORY_STEP = 1e-6   # relative size of the coloured history directions


class StepFactorError(RuntimeError):
    """The Jacobian of a converged step could not be factorised (a zero pivot)."""


def raw_state(rod: PlanarBoxSolver) -> np.ndarray:
    """The two levels as one vector, in :meth:`cycle_state`'s layout, without the rigid rotation removed."""
    return np.concatenate([part for level in rod._levels for part in (level.y.ravel(), level.eps)])


def normalise_tangent(rod: PlanarBoxSolver, d_state: np.ndarray) -> np.ndarray:
    """The derivative of the cycle-state normalisation (θ minus the newest level's mean θ) applied to
    the columns of ``d_state``."""
    n = rod.s.size
    size = n * N_FIELDS + n
    out = d_state.copy()
    theta = np.concatenate([index * size + np.arange(n) * N_FIELDS + THETA for index in range(2)])
    out[theta] -= np.mean(d_state[theta[:n]], axis=0)
    return out


class BoxStep:
    """One converged base step, linearised: the factors of ``J`` and the history Jacobians."""

    def __init__(self, rod: PlanarBoxSolver, inputs: StepInputs):
        self.inputs = inputs
        self.y = rod._levels[0].y.copy()
        n = self.y.shape[0]
        self.nodes = n
        size = self.y.size
        ab = np.zeros((size, 2 * BANDS[0] + BANDS[1] + 1))
        rhs = np.empty(size)
        eq.assemble(self.y, inputs.rows, ab, rhs, True)
        self.lu, self.pivots, info = dgbtrf(np.asfortranarray(ab.T), BANDS[0], BANDS[1])
        if info != 0:
            raise StepFactorError(f"the Jacobian of the step to t = {inputs.t:.6g} is singular (dgbtrf info {info})")
        self._history = None
        par = inputs.par
        denominator = 1.0 + par[eq.P_ALPHA_AXIAL] * par[eq.P_C0]
        self.strain_by_tension = par[eq.P_COMPLIANCE] / denominator
        self.strain_by_history = -par[eq.P_ALPHA_AXIAL] / denominator

    # -- pieces ------------------------------------------------------------
    def residual(self, inputs: StepInputs) -> np.ndarray:
        """The rows at the base unknowns ``y_n`` with other inputs (a shadow's)."""
        ab = np.empty((1, 1))
        rhs = np.empty(self.y.size)
        eq.assemble(self.y, inputs.rows, ab, rhs, False)
        return rhs

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``J⁻¹ rhs`` for a vector or the columns of a matrix."""
        x, info = dgbtrs(self.lu, BANDS[0], BANDS[1], rhs, self.pivots)
        if info != 0:
            raise StepFactorError(f"dgbtrs failed (info {info})")
        return x

    def _history_jacobians(self) -> tuple[sparse.csr_matrix, sparse.csr_matrix]:
        """``K = ∂R/∂H`` (rows × nodal unknowns) and ``K_ε = ∂R/∂H_ε`` (rows × nodes), by coloured
        central differences (module docstring)."""
        inputs, n = self.inputs, self.nodes
        history, strain_history = inputs.history, inputs.strain_history
        node_rows = [np.arange(max(0, 6 * k - 3), min(N_FIELDS * n, 6 * k + 9)) for k in range(n)]
        rows, cols, values = [], [], []
        strain_rows, strain_cols, strain_values = [], [], []

        def differentiate(parity: int, field: int | None):
            if field is None:
                step = HISTORY_STEP * (np.max(np.abs(strain_history)) + 1e-3)
                bump = np.zeros(n)
                bump[parity::2] = step
                plus = self._rows_with(history, strain_history + bump)
                minus = self._rows_with(history, strain_history - bump)
            else:
                step = HISTORY_STEP * (np.max(np.abs(history[:, field])) + 1.0)
                bump = np.zeros_like(history)
                bump[parity::2, field] = step
                plus = self._rows_with(history + bump, strain_history)
                minus = self._rows_with(history - bump, strain_history)
            return (plus - minus) / (2.0 * step)

        for parity in (0, 1):
            for field in range(N_FIELDS):
                column = differentiate(parity, field)
                for k in range(parity, n, 2):
                    r = node_rows[k]
                    rows.append(r)
                    cols.append(np.full(r.size, N_FIELDS * k + field))
                    values.append(column[r])
            column = differentiate(parity, None)
            for k in range(parity, n, 2):
                r = node_rows[k]
                strain_rows.append(r)
                strain_cols.append(np.full(r.size, k))
                strain_values.append(column[r])
        size = N_FIELDS * n
        K = sparse.csr_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))), shape=(size, size))
        K_strain = sparse.csr_matrix((np.concatenate(strain_values),
                                      (np.concatenate(strain_rows), np.concatenate(strain_cols))), shape=(size, n))
        return K, K_strain

    def _rows_with(self, history: np.ndarray, strain_history: np.ndarray) -> np.ndarray:
        inputs = self.inputs
        ab = np.empty((1, 1))
        rhs = np.empty(self.y.size)
        eq.assemble(self.y, (history, strain_history, inputs.active, inputs.torque, inputs.par, *inputs.environment),
                    ab, rhs, False)
        return rhs

    # -- the state's tangent -------------------------------------------------
    def propagate(self, d_state: np.ndarray) -> np.ndarray:
        """The tangent of the levels after the step from their tangent before it (columns of ``d_state``)."""
        n, inputs = self.nodes, self.inputs
        size = N_FIELDS * n
        level = size + n
        d_y0, d_e0 = d_state[:size], d_state[size:level]
        d_y1, d_e1 = d_state[level:level + size], d_state[level + size:]
        d_history = (inputs.a1 * d_y0 + inputs.a2 * d_y1) / inputs.dt
        d_strain_history = (inputs.a1 * d_e0 + inputs.a2 * d_e1) / inputs.dt
        if self._history is None:
            self._history = self._history_jacobians()
        K, K_strain = self._history
        d_y = self.solve(-(K @ d_history + K_strain @ d_strain_history))
        d_tension = d_y[T_TAN::N_FIELDS]
        d_strain = self.strain_by_tension * d_tension + self.strain_by_history * d_strain_history
        return np.concatenate([d_y, d_strain, d_y0, d_e0])


class PlanarBoxLinearisation:
    """What :mod:`fem_rod.studies.sensitivity` asks of a solver family, for the planar box solver."""

    name = "box"

    @staticmethod
    def make(scene) -> PlanarBoxSolver:
        return PlanarBoxSolver(scene)

    raw_state = staticmethod(raw_state)
    normalise_tangent = staticmethod(normalise_tangent)

    @staticmethod
    def set_levels(rod: PlanarBoxSolver, state: np.ndarray, t: float, dt: float, reference: PlanarBoxSolver) -> None:
        """Put ``rod`` at the levels ``state`` (raw layout) at ``t`` and ``t - dt``, its tail where
        ``reference``'s is (the observables do not see a translation)."""
        rod.set_cycle_state(state, t, dt)
        for level in rod._levels:
            level.r_tail = reference._levels[0].r_tail.copy()

    @staticmethod
    def step_inputs(rod: PlanarBoxSolver, t_new: float) -> StepInputs:
        return rod.step_inputs(t_new)

    @staticmethod
    def linearise(rod: PlanarBoxSolver, inputs: StepInputs) -> BoxStep:
        return BoxStep(rod, inputs)

    @staticmethod
    def residual(step: BoxStep, shadow: PlanarBoxSolver, inputs: StepInputs) -> np.ndarray:
        return step.residual(inputs)

    @staticmethod
    def unknowns(step: BoxStep) -> np.ndarray:
        return step.y.ravel()

    @staticmethod
    def accept(shadow: PlanarBoxSolver, unknowns: np.ndarray, inputs: StepInputs) -> None:
        shadow.accept_step(unknowns.reshape(-1, N_FIELDS), inputs)


__all__ = ["BoxStep", "PlanarBoxLinearisation", "raw_state", "normalise_tangent", "StepFactorError"]
