"""Every DOLFINx-version-dependent call, in one place (DOLFINx 0.5.2 and 0.11).

0.5.2 is Debian 12's ``python3-dolfinx-real`` (UFL 2022.2, PETSc 3.18); 0.11 is
the PyPI wheel ``dolfinx-solver-real`` (Python ≥ 3.12), which must be imported
before ``dolfinx``. The differences used here (verified on both):

* elements: ``ufl.FiniteElement``/``VectorElement``/``MixedElement`` (0.5) vs
  ``basix.ufl.element(..., shape=)``/``mixed_element`` (0.11);
* spaces: ``fem.FunctionSpace`` vs ``fem.functionspace``;
* ``W.sub(i).collapse()`` returns the dof map as a list (0.5) or a one-item list of arrays (0.11);
* a Function's PETSc vector: ``u.vector`` vs ``u.x.petsc_vec``;
* ``fem.petsc.create_vector`` takes the form (0.5) or the space (0.11);
* ``element.interpolation_points`` is a method (0.5) or a property (0.11);
* the 0.5 JIT logs INFO lines on the root logger;
* UFL 2022.2's structural equality of expressions (``Expr.__eq__``) walks a shared DAG as a
  tree, and FFCx 0.5 calls it for every hash match while it builds a form's scalar graph: 82 %
  of the compile of a 3D form (py-spy). :func:`_memoized_expr_equals` gives the same answers
  without walking a pair of subtrees twice; FFCx's generated C is byte-identical (the 3D nominal
  form, checked with an empty cache) and that form compiles in 10 s instead of 33 s. Installed
  only where ``Expr.__eq__`` is that UFL's ``nonrecursive_expr_equals`` (not on 0.11's UFL).

The end-vertex measure (:func:`end_measure`) and the row replacement of held
dofs (:func:`replace_rows`, :func:`identity_rows`) use calls that are the same on
both versions; they sit here so that the solvers need no DOLFINx or PETSc detail.
"""
from __future__ import annotations

import os
import sys
import tempfile

try:  # the 0.11 wheel sets up its shared libraries when imported first
    import dolfinx_solver  # noqa: F401
except ImportError:
    pass

import dolfinx  # noqa: E402
import dolfinx.fem  # noqa: E402
import dolfinx.fem.petsc  # noqa: E402
import dolfinx.mesh  # noqa: E402
import numpy as np  # noqa: E402
import ufl  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

VERSION = tuple(int(x) for x in dolfinx.__version__.split(".")[:2])


def _memoized_expr_equals(self, other) -> bool:
    """UFL 2022.2's ``nonrecursive_expr_equals`` (exact structural equality), visiting each pair of
    subtrees once and stopping at the first pair whose hashes differ (equal expressions have equal
    hashes); like it, a match makes ``self`` share ``other``'s operands."""
    if type(self) != type(other) or hash(self) != hash(other):
        return False
    if self is other:
        return True
    visited = set()
    pending = [(self, other)]
    while pending:
        a, b = pending.pop()
        if a._ufl_is_terminal_:
            if not a == b:
                return False
            continue
        a_operands, b_operands = a.ufl_operands, b.ufl_operands
        if len(a_operands) != len(b_operands):
            return False
        for x, y in zip(a_operands, b_operands):
            if x is y:
                continue
            if x._ufl_typecode_ != y._ufl_typecode_ or hash(x) != hash(y):
                return False
            if (id(x), id(y)) not in visited:
                visited.add((id(x), id(y)))
                pending.append((x, y))
    self.ufl_operands = other.ufl_operands
    return True


def _use_memoized_expr_equals() -> bool:
    """Install :func:`_memoized_expr_equals` as ``Expr.__eq__`` where UFL has the tree walk (module docstring)."""
    from ufl.core.expr import Expr
    try:
        from ufl.exprequals import nonrecursive_expr_equals
    except ImportError:
        return False
    if Expr.__eq__ is nonrecursive_expr_equals:
        Expr.__eq__ = _memoized_expr_equals
    return Expr.__eq__ is _memoized_expr_equals


MEMOIZED_EXPR_EQUALS = _use_memoized_expr_equals()
MODERN = VERSION >= (0, 8)
if MODERN:
    import basix.ufl  # noqa: E402

COMM = MPI.COMM_SELF
ScalarType = PETSc.ScalarType


def vertex_measure():
    """``dx`` with the trapezoidal (vertex) rule: a ``custom`` quadrature, because FFCx 0.5's
    ``vertex`` scheme is broken on intervals."""
    return ufl.dx(metadata={"quadrature_rule": "custom", "quadrature_points": ((0.0,), (1.0,)),
                            "quadrature_weights": (0.5, 0.5), "quadrature_degree": 1})


def create_interval(n_cells: int, length: float = 1.0):
    return dolfinx.mesh.create_interval(COMM, n_cells, [0.0, length])


def element(mesh, family: str, degree: int, shape: tuple[int, ...] = ()):
    """``family``: "Lagrange" or "DG"; ``shape`` () for a scalar, (k,) for a k-vector."""
    if MODERN:
        return basix.ufl.element(family, mesh.basix_cell(), degree, shape=tuple(shape))
    if shape:
        return ufl.VectorElement(family, mesh.ufl_cell(), degree, dim=shape[0])
    return ufl.FiniteElement(family, mesh.ufl_cell(), degree)


def mixed_element(elements):
    return basix.ufl.mixed_element(list(elements)) if MODERN else ufl.MixedElement(list(elements))


def function_space(mesh, elem):
    """The space of ``elem`` on ``mesh`` (0.5 compiles the element on the way: its build lines are dropped)."""
    if MODERN:
        return dolfinx.fem.functionspace(mesh, elem)
    with _QuietJit():
        return dolfinx.fem.FunctionSpace(mesh, elem)


def function(space):
    return dolfinx.fem.Function(space)


def collapse(subspace):
    """(collapsed space, indices into the parent's dof array)."""
    space, dofs = subspace.collapse()
    if MODERN:
        dofs = dofs[0] if isinstance(dofs, (list, tuple)) and len(dofs) == 1 and np.ndim(dofs[0]) else dofs
    return space, np.asarray(dofs, dtype=np.int32)


def petsc_vector(function):
    return function.x.petsc_vec if MODERN else function.vector


class _QuietJit:
    """0.5's JIT (cffi/setuptools) prints ``INFO:root:`` build lines on stderr; drop them.

    They come from the compiler driver, not through this process's loggers, so the
    file descriptor 2 is captured while compiling and everything but those lines is
    written back to stderr.
    """

    def __enter__(self):
        sys.stderr.flush()
        self._saved = os.dup(2)
        self._capture = tempfile.TemporaryFile(mode="w+b")
        os.dup2(self._capture.fileno(), 2)

    def __exit__(self, *exc):
        sys.stderr.flush()
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._capture.seek(0)
        kept = [line for line in self._capture.read().decode(errors="replace").splitlines(keepends=True)
                if not line.startswith("INFO:")]
        self._capture.close()
        if kept:
            sys.stderr.write("".join(kept))


# Seconds to wait for another process compiling the same form (a pytest-xdist worker: DOLFINx's
# default, 10 s, is shorter than one 3D form's FFCx compile on a loaded 2-core machine, 20-90 s,
# and the waiting worker then fails with "JIT compilation timed out"). Not part of the cache key.
JIT_TIMEOUT = 900


def compile_form(form):
    with _QuietJit():
        return dolfinx.fem.form(form, **{"jit_options" if MODERN else "jit_params": {"timeout": JIT_TIMEOUT}})


def create_vector(compiled_form, space):
    return dolfinx.fem.petsc.create_vector(space if MODERN else compiled_form)


def create_matrix(compiled_form):
    return dolfinx.fem.petsc.create_matrix(compiled_form)


def assemble_vector_into(vector, compiled_form) -> None:
    with vector.localForm() as local:
        local.set(0.0)
    dolfinx.fem.petsc.assemble_vector(vector, compiled_form)
    vector.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)


def assemble_matrix_into(matrix, compiled_form) -> None:
    matrix.zeroEntries()
    dolfinx.fem.petsc.assemble_matrix(matrix, compiled_form, bcs=[])
    matrix.assemble()


def interpolation_points(space):
    points = space.element.interpolation_points
    return points() if callable(points) else points


def expression(ufl_expression, space):
    """A compiled expression to interpolate into ``space``."""
    with _QuietJit():
        return dolfinx.fem.Expression(ufl_expression, interpolation_points(space))


def end_measure(mesh, tags: tuple[int, int] = (1, 2)):
    """``ds`` over the two end vertices of an interval mesh, ids ``tags`` = (tail at x = 0, head at x = L)."""
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)   # exterior facet integrals need facet → cell
    x_min, x_max = mesh.geometry.x[:, 0].min(), mesh.geometry.x[:, 0].max()
    facets, values = [], []
    for tag, x_end in zip(tags, (x_min, x_max)):
        found = dolfinx.mesh.locate_entities_boundary(mesh, tdim - 1, lambda x, x_end=x_end: np.isclose(x[0], x_end))
        facets.append(found)
        values.append(np.full(found.size, tag, dtype=np.int32))
    facets, values = np.concatenate(facets), np.concatenate(values)
    order = np.argsort(facets)
    marked = dolfinx.mesh.meshtags(mesh, tdim - 1, facets[order].astype(np.int32), values[order])
    return ufl.Measure("ds", domain=mesh, subdomain_data=marked)


def allow_identity_rows(matrix) -> None:
    """Prepare a matrix for :func:`identity_rows`: zeroed rows keep their sparsity pattern (so the
    next assembly fits), and no inode LU (PETSc 3.18's inode factorisation fails on such rows)."""
    matrix.setOption(PETSc.Mat.Option.KEEP_NONZERO_PATTERN, True)
    matrix.setOption(PETSc.Mat.Option.USE_INODES, False)


def replace_rows(vector, rows: np.ndarray, values: np.ndarray) -> None:
    """Overwrite entries ``rows`` of an assembled (serial) residual vector."""
    if rows.size:
        vector.setValues(rows, values, addv=PETSc.InsertMode.INSERT_VALUES)
        vector.assemble()


def identity_rows(matrix, rows: np.ndarray) -> None:
    """Rows ``rows`` of an assembled matrix become rows of the identity (Dirichlet rows)."""
    if rows.size:
        matrix.zeroRows(rows, diag=1.0)
