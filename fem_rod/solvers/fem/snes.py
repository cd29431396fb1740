"""The Newton solver of the FEM solvers: PETSc SNES ``newtonls`` with the ``bt`` line search, LU.

The settings are those of the planar solver (``docs/fem_solver.md``): ``rtol 1e-9``,
``atol 1e-10``, ``stol = min(numerics.newton_tol, 1e-8)``, ``max_it =
numerics.newton_max_iter``, and either PETSc's own LU (natural ordering, rows
swapped onto the diagonal) or MUMPS. Options live under a prefix of their own and
are removed from PETSc's global table once the SNES has read them.
"""
from __future__ import annotations

import itertools
import weakref

from fem_rod.scene.model import Numerics
from fem_rod.solvers.fem import compat

PETSc = compat.PETSc
LINEAR_SOLVERS = {
    "mumps": {"pc_factor_mat_solver_type": "mumps"},
    # PETSc's LU meets zero pivots on the saddle point unless rows are swapped onto
    # the diagonal; the natural (banded, 1D) ordering keeps the fill small.
    "petsc": {"pc_factor_mat_solver_type": "petsc", "pc_factor_mat_ordering_type": "natural",
              "pc_factor_nonzeros_along_diagonal": "1e-12"},
}
MUMPS_WORKSPACE_PERCENT = 200
_instances = itertools.count()


def newton_settings(numerics: Numerics, linear_solver: str) -> dict[str, object]:
    return {"snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_rtol": 1e-9, "snes_atol": 1e-10,
            "snes_stol": min(numerics.newton_tol, 1e-8), "snes_max_it": numerics.newton_max_iter,
            "ksp_type": "preonly", "pc_type": "lu", **LINEAR_SOLVERS[linear_solver]}


def build_snes(settings: dict[str, object], residual, jacobian, b, A, name: str = "fem_rod"):
    """A configured SNES calling ``residual(snes, x, b)`` and ``jacobian(snes, x, A, P)``.

    The callbacks (bound methods of a solver) are held weakly: petsc4py keeps them inside
    the PETSc object, out of sight of Python's garbage collector, so a strong reference
    would keep every solver (mesh, forms, matrices, communicators) alive; on DOLFINx 0.11
    a process then crashes after a few hundred solvers.
    """
    prefix = f"{name}_{next(_instances)}_"
    options = PETSc.Options()
    for key, value in settings.items():
        options[prefix + key] = value
    snes = PETSc.SNES().create(compat.COMM)
    snes.setOptionsPrefix(prefix)
    snes.setFunction(_weakly(residual), b)
    snes.setJacobian(_weakly(jacobian), A)
    snes.setFromOptions()
    snes.getKSP().setFromOptions()
    for key in settings:   # PETSc 3.18's options table is small and global
        options.delValue(prefix + key)
    if settings.get("pc_factor_mat_solver_type") == "mumps":
        relax_mumps_workspace(snes.getKSP(), A)
    return snes


def relax_mumps_workspace(ksp, A) -> None:
    """MUMPS ICNTL(14) = 200 (% extra workspace; default 20): the zero pivots of this saddle
    point are delayed, and above ~10k unknowns (N ≈ 800 in 3D) the default estimate runs
    out (INFOG(1) = -9). Set on the factor itself, because MUMPS reads its options at the
    first factorisation, after the SNES's options have been removed."""
    ksp.setOperators(A, A)
    pc = ksp.getPC()
    pc.setFactorSetUpSolverType()
    pc.getFactorMatrix().setMumpsIcntl(14, MUMPS_WORKSPACE_PERCENT)


def _weakly(method):
    """``method`` (bound) called through a weak reference to its object."""
    reference = weakref.WeakMethod(method)

    def call(*args):
        return reference()(*args)

    return call


def reason_name(reason: int) -> str:
    names = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}
    return names.get(reason, str(reason))
