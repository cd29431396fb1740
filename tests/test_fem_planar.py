"""The FEniCSx solver against the box method, and its element pairs (docs/theory/fem.md#theory-fem)."""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from tests.conftest import SCENES, make_scene, needs_dolfinx

# Every test here re-runs on current DOLFINx (compat), the stride comparison at one damping (its
# other cases add no call of fem/compat.py, only physics that 0.5.2 checks).
pytestmark = [pytest.mark.fem, needs_dolfinx]
compat = pytest.mark.compat


def stride(solver, overrides):
    scene = load_scene(SCENES / "nominal.toml", overrides)
    result = simulate(scene, solver)
    assert result.completed, result.message
    return measure_gait(result.trajectory, scene.period, 2).stride


@pytest.mark.parametrize("kappa1", [0.0, 0.5])
@pytest.mark.parametrize("alpha", [0.1, pytest.param(1.0, marks=compat), 10.0])
def test_fem_and_box_converge_to_the_same_stride(alpha, kappa1):
    """Finite run of 4 periods: the gap is within 0.5 % and shrinks at second order in N
    (unless it is already below 0.2 %, where the two solvers' time errors dominate)."""
    gaps, strides = [], []
    for n_nodes in (26, 51):
        common = [f"alpha={alpha}", f"kappa1={kappa1}", f"N={n_nodes}", "dt=0.01", "periods=4"]
        box, fem = stride("box", common), stride("fem", common)
        gaps.append(abs(fem - box))
        strides.append(box)
    scale = max(abs(strides[-1]), 0.02)
    assert gaps[1] < 0.005 * scale
    assert gaps[1] < max(0.4 * gaps[0], 0.002 * scale)   # ≈ 1/4 for second order


def null_space_dimension(layout, inextensible):
    """Zero singular values of the static Jacobian at the straight state (no ground, no inertia)."""
    from fem_rod.solvers.fem import compat
    from fem_rod.solvers.fem.planar import FemPlanarSolver

    scene = make_scene(body={"EI": 1.0, "inextensible": inextensible}, numerics={"N": 9})
    scene.numerics.__dict__["fem_elements"] = layout     # bypass validation for the negative control
    solver = FemPlanarSolver(scene)
    solver.c.scheme.a0.value = 0.0                       # v = a = 0: the static operator
    compat.assemble_matrix_into(solver._A, solver._jacobian_form)
    dense = solver._A.convert("dense").getDenseArray()
    singular = np.linalg.svd(dense, compute_uv=False)
    return int(np.sum(singular < 1e-9 * singular.max()))


@compat
@pytest.mark.parametrize("inextensible", [True, False])
@pytest.mark.parametrize("layout", ["P1-DG0", "P2-DG1"])
def test_offered_element_pairs_have_only_rigid_null_modes(layout, inextensible):
    # Two translations and one rotation of the free rod; nothing else.
    assert null_space_dimension(layout, inextensible) == 3


@compat
def test_null_mode_check_catches_the_p2_dg0_bubble(monkeypatch):
    """Negative control: P2 position with a DG0 force leaves one free bubble per cell (docs/theory/fem.md#theory-fem-elements)."""
    from fem_rod.solvers.fem import planar

    monkeypatch.setitem(planar.LAYOUTS, "P2-DG0", (2, 0))
    assert null_space_dimension("P2-DG0", True) > 3


@compat
def test_p2_dg1_matches_p1_dg0_and_box_on_the_crawler():
    common = ["N=26", "dt=0.01", "periods=4"]
    p2 = stride("fem", common + ['numerics.fem_elements="P2-DG1"'])
    p1_fine = stride("fem", ["N=101", "dt=0.01", "periods=4"])
    box_fine = stride("box", ["N=101", "dt=0.01", "periods=4"])
    assert abs(p2 - p1_fine) < 1e-3 * abs(p1_fine)
    assert abs(p2 - box_fine) < 2e-3 * abs(box_fine)


@compat
def test_mumps_and_petsc_lu_agree():
    a = stride("fem", ["periods=2", 'numerics.linear_solver="petsc"'])
    b = stride("fem", ["periods=2", 'numerics.linear_solver="mumps"'])
    assert a == pytest.approx(b, rel=1e-10)


@compat
@pytest.mark.parametrize("dim", [2, 3])
def test_a_zero_pivot_of_petsc_lu_is_solved_again_with_mumps_in_the_same_step(dim):
    """Both FEM solvers meet a failed PETSc LU the same way: the step is solved again with MUMPS
    (not halved), and the next step goes back to PETSc's LU. Without the diagonal shift PETSc's
    LU meets the zero pivots of the saddle point at the straight start."""
    from fem_rod.solvers.fem import snes

    scene = load_scene(SCENES / "nominal.toml", ["periods=1", f"dim={dim}"])
    settings = dict(snes.LINEAR_SOLVERS["petsc"])
    del settings["pc_factor_nonzeros_along_diagonal"]
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(snes.LINEAR_SOLVERS, "petsc", settings)
        solver = make_solver("fem", scene)
    report = solver.try_step(0.02)
    assert report.converged and "MUMPS" in report.reason and solver.mumps_fallbacks == 1
    assert solver.snes.getKSP().getPC().getFactorSolverType() == "petsc"
    assert solver.time == 0.02


def test_the_memoized_ufl_equality_gives_ufl_s_own_answers():
    """fem/compat.py replaces UFL 2022.2's Expr.__eq__ (a tree walk of a shared DAG: 82 % of a 3D form's
    FFCx time) by a walk that visits each pair of subtrees once; it must answer as UFL's own does."""
    import ufl
    from ufl.exprequals import nonrecursive_expr_equals

    from fem_rod.solvers.fem import compat

    assert compat.MEMOIZED_EXPR_EQUALS and ufl.core.expr.Expr.__eq__ is compat._memoized_expr_equals
    mesh = compat.create_interval(4)
    u = compat.function(compat.function_space(mesh, compat.element(mesh, "Lagrange", 1)))

    def shared(depth, leaf, outer=ufl.sin):
        x = leaf
        for level in range(depth):
            x = (outer if level == depth - 1 else ufl.sin)(x) * x + x   # each level uses x three times
        return x

    cases = [(lambda: shared(6, u), lambda: shared(6, u)),                       # equal, distinct objects
             (lambda: shared(6, u), lambda: shared(6, u + 1.0)),                 # differ at the leaf
             (lambda: shared(6, u), lambda: shared(6, u, outer=ufl.cos)),        # differ at the top
             (lambda: shared(6, u), lambda: shared(5, u)),                       # other depth
             (lambda: shared(3, u), lambda: ufl.as_ufl(2.0))]                    # other type
    answers = []
    for left, right in cases:
        expected = nonrecursive_expr_equals(left(), right())
        assert compat._memoized_expr_equals(left(), right()) == expected
        answers.append(expected)
    assert answers == [True, False, False, False, False]
    # 40 levels: 3^40 paths through the DAG, which the tree walk could not finish; the memoized one can
    assert shared(40, u) == shared(40, u) and not shared(40, u) == shared(40, u + 1.0)


@compat
def test_a_form_compiled_from_an_empty_cache_is_found_by_the_next_solver(tmp_path, monkeypatch):
    """The JIT cache's key of each form is its signature at compile time. A solver that compiles into an
    empty cache must file its residual and Jacobian under the keys the next solver (fresh UFL objects,
    both forms found cached) asks for; before the signatures were fixed ahead of the compiles, the
    residual's compile changed the Jacobian's key (each Jacobian compiled twice per machine)."""
    from fem_rod.solvers.fem import compat as fem_compat

    compiled = []

    def compile_into_tmp(form):
        compiled.append(form.signature())
        options = {"cache_dir": str(tmp_path), "timeout": fem_compat.JIT_TIMEOUT}
        return fem_compat.dolfinx.fem.form(form, **{"jit_options" if fem_compat.MODERN else "jit_params": options})

    monkeypatch.setattr(fem_compat, "compile_form", compile_into_tmp)
    scene = load_scene(SCENES / "nominal.toml", ["N=11"])
    make_solver("fem", scene)              # compiles both into the empty folder
    first = list(compiled)
    compiled.clear()
    make_solver("fem", scene)              # finds both there
    assert len(first) == 2 and compiled == first
