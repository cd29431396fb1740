"""User force laws in the box rows (:mod:`fem_rod.physics.user_laws`, docs/theory/environment.md#theory-user-laws).

The laws of a run are compiled once with numba into one C callback of a fixed signature
(:data:`LAW_SIGNATURE`),

    law(x, s, t, f):   x = [r (3), V (3), τ (3)] complex, s and t real, f (3) complex: the summed force,

with the namespace ``m`` = :mod:`fem_rod.solvers.box.user_law_math`. The rows take the callback as a
first-class function argument (its numba type is the signature, not the law), so the rows are compiled
and cached once for every law; a run without laws passes None, and numba prunes the pass.

Like every other load of the surroundings (:mod:`fem_rod.solvers.box.environment`), a law is evaluated
at the cell means, its position from the BDF rule of the step, ``r_c = (R(ū) V̄ - h̄_r)/c0``, ``h̄_r`` the
history part of the cell midpoints of the past levels (column ``U_R_HISTORY`` of the cells' data,
:func:`cell_data`), ``s`` the cell's midpoint and ``t`` the new level's time. Its force joins the momentum
rows in the cell's frame; its derivatives by the cell means it reads (planar ``V_τ, V_n, θ``; 3D ``V, β``)
are complex steps through the law (exact to round-off).
"""
from __future__ import annotations

import warnings

import numba
import numpy as np
from numba import types
from numba.core.errors import NumbaExperimentalFeatureWarning

from fem_rod.physics.rotations import C_matrix_into
from fem_rod.physics.user_laws import ForceLawError, ForceLaw

# The rows take the callback as a first-class function (numba calls the feature experimental; it is what lets
# one compiled and cached kernel serve every law).
warnings.filterwarnings("ignore", message="First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)

# The callback's signature: (x = [r, V, τ] (9), s, t, force (3)).
LAW_SIGNATURE = types.void(types.complex128[::1], types.float64, types.float64, types.complex128[::1])
# The cells' data of a step: h̄_r (3), the midpoint s, the time t.
U_R_HISTORY, U_S, U_T = 0, 3, 4
N_USER_CELL = 5
PLANAR_LAW_INPUTS = (2, 3, 4)     # V_τ, V_n, θ
SPATIAL_LAW_INPUTS = (3, 4, 5, 6, 7, 8, 9)   # V (3), β (4)


def _adder(law: ForceLaw):
    """A jitted ``add(x, s, t, f)`` that adds ``law``'s force at ``x = [r, V, τ]`` to ``f``."""
    from fem_rod.solvers.box import user_law_math as m

    user = numba.njit(law.force)
    if law.takes_tangent:
        @numba.njit
        def add(x, s, t, f):
            value = user(x[0:3], x[3:6], s, t, m, x[6:9])
            f[0] += value[0]
            f[1] += value[1]
            f[2] += value[2]
    else:
        @numba.njit
        def add(x, s, t, f):
            value = user(x[0:3], x[3:6], s, t, m)
            f[0] += value[0]
            f[1] += value[1]
            f[2] += value[2]
    return add


def _both(first, second):
    @numba.njit
    def add(x, s, t, f):
        first(x, s, t, f)
        second(x, s, t, f)
    return add


def compile_laws(laws: tuple[ForceLaw, ...]):
    """The C callback (:data:`LAW_SIGNATURE`) of the laws' summed force, compiled and checked once at the
    test point of :func:`fem_rod.physics.user_laws.check_law`; :class:`ForceLawError` naming the law that numba
    cannot compile or that disagrees with its numpy evaluation."""
    from fem_rod.physics.user_laws import NUMPY, _TEST_POINT

    p = _TEST_POINT
    x = np.concatenate([p["r"], p["v"], p["tau"]]).astype(np.complex128)
    combined = None
    for law in laws:
        add = _adder(law)
        f = np.zeros(3, np.complex128)
        try:
            add(x, p["s"], p["t"], f)
        except Exception as exc:   # numba's typing errors are long: their first lines say what
            lines = [line for line in str(exc).splitlines() if line.strip()][:4]
            raise ForceLawError(f"the force law {law.name!r} cannot be compiled by numba for the box solver "
                                f"({type(exc).__name__}: {' '.join(lines)}); write it with the namespace m "
                                "alone (m.exp, m.dot, m.vector, ...; no Python objects)") from None
        expected = np.asarray(law(p["r"], p["v"], p["s"], p["t"], NUMPY, p["tau"]), dtype=float)
        if not np.allclose(f.real, expected, rtol=1e-12, atol=1e-14 * (1.0 + np.max(np.abs(expected)))):
            raise ForceLawError(f"the force law {law.name!r} gives {f.real.tolist()} compiled by numba and "
                                f"{expected.tolist()} with numpy at the same point: use the namespace m alone")
        combined = add if combined is None else _both(combined, add)

    @numba.njit
    def law_sum(x, s, t, f):
        f[0] = f[1] = f[2] = 0.0
        combined(x, s, t, f)

    return numba.cfunc(LAW_SIGNATURE)(law_sum)


def cell_data(cells: np.ndarray, chains: list, coefficients: tuple, dt: float, s_mid: np.ndarray,
              t: float) -> np.ndarray:
    """Fill the cells' data (n_cells, :data:`N_USER_CELL`) of a step: ``h̄_r = Σ_j a_j r̄_{n-j}/Δt`` from the chain
    positions (N, 3) of the past levels (newest first) and the BDF coefficients ``(a1, a2)``, the midpoints
    and the time."""
    cells[:, U_R_HISTORY:U_R_HISTORY + 3] = 0.0
    for chain, a in zip(chains, coefficients):
        if a != 0.0:
            cells[:, U_R_HISTORY:U_R_HISTORY + 3] += a * 0.5 * (chain[1:] + chain[:-1])
    cells[:, U_R_HISTORY:U_R_HISTORY + 3] /= dt
    cells[:, U_S] = s_mid
    cells[:, U_T] = t
    return cells


@numba.njit(cache=True)
def planar_law_terms(law, u, cell, c0, x, f, out):
    """The laws' (f·τ, f·n) at the cell means ``u = [T_τ, T_n, V_τ, V_n, θ, Ω_b]`` (complex) into ``out`` (2):
    ``x`` (9), ``f`` (3) complex scratch."""
    cos_t, sin_t = np.cos(u[4]), np.sin(u[4])
    vx = u[2] * cos_t - u[3] * sin_t
    vy = u[2] * sin_t + u[3] * cos_t
    x[0] = (vx - cell[U_R_HISTORY]) / c0
    x[1] = (vy - cell[U_R_HISTORY + 1]) / c0
    x[2] = -cell[U_R_HISTORY + 2] / c0
    x[3], x[4], x[5] = vx, vy, 0.0
    x[6], x[7], x[8] = cos_t, sin_t, 0.0
    law(x, cell[U_S], cell[U_T], f)
    out[0] = f[0] * cos_t + f[1] * sin_t
    out[1] = -f[0] * sin_t + f[1] * cos_t


@numba.njit(cache=True)
def spatial_law_terms(law, z, cell, c0, C, x, f, out):
    """The laws' force in the cell's frame, ``C(β̄) f / |β̄|²``, at the cell means ``z`` (≥ 10: ``V`` at 3–5, ``β``
    at 6–9, complex) into ``out`` (3): ``C`` (3, 3), ``x`` (9), ``f`` (3) complex scratch."""
    norm2 = z[6] * z[6] + z[7] * z[7] + z[8] * z[8] + z[9] * z[9]
    C_matrix_into(z[6:10], C)
    for i in range(3):
        for j in range(3):
            C[i, j] = C[i, j] / norm2
    for j in range(3):   # global components: R x = Cᵀ x
        v = C[0, j] * z[3] + C[1, j] * z[4] + C[2, j] * z[5]
        x[3 + j] = v
        x[j] = (v - cell[U_R_HISTORY + j]) / c0
        x[6 + j] = C[0, j]
    law(x, cell[U_S], cell[U_T], f)
    for i in range(3):
        out[i] = C[i, 0] * f[0] + C[i, 1] * f[1] + C[i, 2] * f[2]
