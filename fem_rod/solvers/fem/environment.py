"""Where the surroundings enter the FEM solvers (docs/environment.md §5, "Weak forms").

:class:`FemEnvironment` holds the :class:`~fem_rod.forms.environment.EnvironmentCoefficients`
of a scene (constants from :func:`fem_rod.physics.environment.environment_parameters`, the
same numbers the box rows read): the flat default's friction constants, or an ``[environment]``
table's, whose fields' Taylor coefficients (P1 functions at the nodes) it refreshes from the
numpy fields at the current Newton iterate:
:meth:`FemEnvironment.update` is called before every residual and Jacobian assembly
(:class:`fem_rod.solvers.fem.stepping.FemStepping`).
"""
from __future__ import annotations

import numpy as np

from fem_rod.forms.environment import EnvironmentCoefficients, EnvironmentFields, EnvironmentTable
from fem_rod.physics import environment as law
from fem_rod.physics.fields import evaluate_field
from fem_rod.solvers.fem import compat
from fem_rod.solvers.fem.obstacles import FemObstacles

# (EP slot, Taylor value/gradient attributes; the height also has a Hessian)
FIELD_SLOTS = (
    (law.EP_FIELD_HEIGHT, "height", law.EP_ON),
    (law.EP_FIELD_KAPPA2, "kappa2", law.EP_KAPPA2),
    (law.EP_FIELD_KF, "kappa_forward", law.EP_KF),
    (law.EP_FIELD_KB, "kappa_backward", law.EP_KB),
)


class FemEnvironment:
    """The coefficients of the surroundings of one FEM solver and their per-iterate refresh: the flat
    default's friction constants, or an ``[environment]`` table's constants and fields."""

    def __init__(self, solver):
        scene = solver.scene
        self.par, self.program = law.environment_parameters(scene)
        par = self.par
        constant = solver._constant
        support = constant(par[law.EP_SUPPORT]) if solver.dim == 3 else None
        self._mapped = []
        self.obstacles = None
        if scene.environment is None:   # the flat default: its friction constants only
            self.coefficients = EnvironmentCoefficients(
                constant(par[law.EP_KAPPA2]), constant(par[law.EP_KF]), constant(par[law.EP_KB]),
                constant(par[law.EP_EPSV]), support)
            return
        mesh = solver.mesh
        uphill = compat.dolfinx.fem.Constant(mesh, np.array([par[law.EP_UP_X], par[law.EP_UP_Y], 0.0],
                                                            dtype=compat.ScalarType))
        scalar = compat.function_space(mesh, compat.element(mesh, "Lagrange", 1))
        plane = compat.function_space(mesh, compat.element(mesh, "Lagrange", 1, (2,)))
        triple = compat.function_space(mesh, compat.element(mesh, "Lagrange", 1, (3,)))
        fields = {"expansion_point": compat.function(plane)}
        for _, name, _ in FIELD_SLOTS:
            fields[name] = compat.function(scalar)
            fields[f"{name}_gradient"] = compat.function(plane)
        fields["height_hessian"] = compat.function(triple)
        self._functions = fields
        gravity = par[law.EP_GRAVITY]
        if scene.obstacles is not None:
            self.obstacles = FemObstacles(solver)
        table = EnvironmentTable(
            ground=constant(par[law.EP_GROUND]), contact=constant(par[law.EP_CONTACT]),
            inverse_gravity=constant(1.0 / gravity if gravity > 0 else 0.0), gravity=constant(gravity),
            slope_sin=constant(par[law.EP_SLOPE_SIN]), slope_cos=constant(par[law.EP_SLOPE_COS]), uphill=uphill,
            stiffness=constant(par[law.EP_STIFFNESS]), damping=constant(par[law.EP_DAMPING]),
            smoothing=constant(par[law.EP_SMOOTHING] if par[law.EP_SMOOTHING] > 0 else 1.0),
            roll_radius=constant(par[law.EP_ROLL_RADIUS]), static_ratio=constant(par[law.EP_STATIC_RATIO]),
            stribeck_speed=constant(par[law.EP_STRIBECK] if par[law.EP_STRIBECK] > 0 else 1.0),
            C_t=constant(par[law.EP_C_T]), C_n=constant(par[law.EP_C_N]), fields=EnvironmentFields(**fields),
            roll_arm=constant(par[law.EP_ROLL_ARM]) if solver.dim == 3 else None)
        self.coefficients = EnvironmentCoefficients(
            None, None, None, constant(par[law.EP_EPSV]), support if solver.dim == 3 else None, table,
            None if self.obstacles is None else self.obstacles.coefficients)
        # node of every dof of the field spaces and of the position dofs
        n_nodes = solver.s.size
        node = lambda space: np.rint(space.tabulate_dof_coordinates()[:, 0] * (n_nodes - 1)).astype(int)  # noqa: E731
        self._scalar_nodes, self._plane_nodes, self._triple_nodes = node(scalar), node(plane), node(triple)
        self._position_nodes = node(solver.position_space)
        self._position_dofs = np.asarray(solver.position_dofs)
        self._dim = solver.dim
        self._mapped = [(slot, name) for slot, name, _ in FIELD_SLOTS if par[slot] >= 0]
        for slot, name, fallback in FIELD_SLOTS:   # uniform values: constant, zero slopes
            if par[slot] < 0 and name != "height":
                fields[name].x.array[:] = par[fallback]
        self._last = None

    def nodal_positions(self, array: np.ndarray) -> np.ndarray:
        """(N, 2): the ground coordinates (x, y) of the nodes in the mixed array ``array``."""
        positions = array[self._position_dofs].reshape(-1, self._dim)
        xy = np.zeros((positions.shape[0], 2))
        xy[self._position_nodes] = positions[:, :2]
        return xy

    def update(self, array: np.ndarray) -> None:
        """Expand the fields about the positions of the iterate ``array`` (skipped if unchanged); refill
        the obstacle slots (docs/obstacles.md §6)."""
        if self.obstacles is not None:
            self.obstacles.update(array)
        if not self._mapped:
            return
        xy = self.nodal_positions(array)
        if self._last is not None and np.array_equal(xy, self._last):
            return
        self._last = xy.copy()
        functions = self._functions
        functions["expansion_point"].x.array[:] = _blocked(xy, self._plane_nodes)
        for slot, name in self._mapped:
            values, gradients, hessians = evaluate_field(self.program, int(self.par[slot]), xy)
            functions[name].x.array[:] = values[self._scalar_nodes]
            functions[f"{name}_gradient"].x.array[:] = _blocked(gradients, self._plane_nodes)
            if name == "height":
                functions["height_hessian"].x.array[:] = _blocked(hessians, self._triple_nodes)


def _blocked(nodal: np.ndarray, dof_nodes: np.ndarray) -> np.ndarray:
    """The array of a blocked (vector) P1 function from nodal vectors: dof_nodes holds one node per
    block (tabulate_dof_coordinates lists blocks)."""
    return nodal[dof_nodes].ravel()
