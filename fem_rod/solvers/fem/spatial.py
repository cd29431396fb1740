"""FEniCSx mixed finite-element solver of 3D scenes (docs/theory/rod.md, docs/theory/environment.md, docs/theory/fem.md#theory-fem-3d).

The residual is :func:`fem_rod.forms.spatial_rod.spatial_rod_residual` on an interval mesh
of the material line (``N - 1`` cells, so the vertices are the box method's nodes).
Elements: position, quaternion, norm multiplier and local moment in P1, force and
strain in DG0 (``P1-DG0``, the planar default); the rotation between two nodes is the
geodesic of their quaternions, so the curvature is constant on a cell and a planar
state is exactly the planar solver's state (``docs/fem_solver.md``, 3D section).

Time: the BDF rule of :mod:`fem_rod.time_schemes` for the position (velocity), the
velocity (acceleration), the strain, the local curvature (Kelvin–Voigt rate, levels
kept cell-wise in DG0) and the spin ``ω`` (the rotary inertia; levels kept at the
nodes). Newton, ends and the shared machinery: :mod:`fem_rod.solvers.fem.stepping`.
Forms, matrix, vectors and SNES are built once; a step only updates constants and
coefficient arrays.
"""
from __future__ import annotations

import numpy as np
import ufl

from fem_rod.forms import quaternion as quat, spatial_rod as form
from fem_rod.forms.coefficients import Scheme
from fem_rod.physics.initial import (end_positions, initial_angular_velocity, initial_positions, initial_quaternions,
                             initial_twist_rate, initial_velocity, natural_curvature)
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.rotations import C_matrices
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import UnsupportedScene, require_features
from fem_rod.solvers.fem import compat
from fem_rod.solvers.fem.stepping import FemStepping
from fem_rod.solvers.sampling import PrimalFields

SUPPORTED_ELEMENTS = ("P1-DG0",)


class FemSpatialSolver(FemStepping):
    name = "fem"
    dim = 3

    def __init__(self, scene: Scene, external_loads=None, hooks=None, laws=()):
        if scene.dim != 3:
            raise ValueError("FemSpatialSolver needs a 3D scene (dim = 3)")
        require_features(scene, "fem (3D)", ends=True, loads=True, static=True, natural_curvature=True,
                         bending_inertia=True)
        if scene.numerics.fem_elements not in SUPPORTED_ELEMENTS:
            raise UnsupportedScene([f"numerics.fem_elements = {scene.numerics.fem_elements!r}: the 3D FEM offers "
                                    f"{', '.join(SUPPORTED_ELEMENTS)} only (the geodesic rotation is two-node)"],
                                   "scene for the fem solver")
        self._set_up(scene, external_loads, hooks, laws)

    # -- setup ---------------------------------------------------------
    @staticmethod
    def _model(scene: Scene) -> form.SpatialRodModel:
        return form.SpatialRodModel(extensible=not scene.body.inextensible,
                                    rotary_inertia=not end_conditions.is_static(scene))

    def _build_spaces(self) -> None:
        mesh, element = self.mesh, compat.element
        elements = [element(mesh, "Lagrange", 1, (3,)), element(mesh, "Lagrange", 1, (4,)),
                    element(mesh, "Lagrange", 1), element(mesh, "DG", 0, (3,)), element(mesh, "Lagrange", 1, (3,))]
        if self.model.extensible:
            elements.append(element(mesh, "DG", 0))
        self.W = compat.function_space(mesh, compat.mixed_element(elements))
        self.position_space, self.position_dofs = compat.collapse(self.W.sub(form.POSITION))
        self.quaternion_space, self.quaternion_dofs = compat.collapse(self.W.sub(form.QUATERNION))
        self.multiplier_space, self.multiplier_dofs = compat.collapse(self.W.sub(form.NORM_MULTIPLIER))
        self.field_dofs = [np.asarray(compat.collapse(self.W.sub(i))[1]) for i in range(len(elements))]
        # position and frames: the state (Newton's step test; a step's change from the predictor)
        self._state_fields = [self.field_dofs[form.POSITION], self.field_dofs[form.QUATERNION]]
        self._kinematic_dofs = np.concatenate([self.position_dofs, self.quaternion_dofs])
        function = compat.function
        self.u, self.u_now, self.u_old = function(self.W), function(self.W), function(self.W)
        self.rate_now, self.rate_old = function(self.W), function(self.W)
        self.history, self.rate_history = function(self.W), function(self.W)
        self._load_space = compat.function_space(mesh, element(mesh, "Lagrange", 1, (3,)))
        # Local curvature of the accepted levels and its BDF history/rate, one value a cell.
        cell_space = compat.function_space(mesh, element(mesh, "DG", 0, (3,)))
        self.curvature_now, self.curvature_old = function(cell_space), function(cell_space)
        self.curvature_history, self.curvature_rate = function(cell_space), function(cell_space)
        self._cell_space = cell_space
        # Local angular velocity of the accepted levels at the nodes, and its history.
        self.spin_space = compat.function_space(mesh, element(mesh, "Lagrange", 1, (3,)))
        self.spin_now, self.spin_old = function(self.spin_space), function(self.spin_space)
        self.spin_history = function(self.spin_space)
        self.xi = self._reference_coordinate()

    def _reference_coordinate(self):
        """ξ ∈ DG1: 0 at the left vertex of each cell, 1 at the right one (the X of the geodesic)."""
        space = compat.function_space(self.mesh, compat.element(self.mesh, "DG", 1))
        xi = compat.function(space)
        coords = space.tabulate_dof_coordinates()[:, 0]
        for cell in range(self.mesh.topology.index_map(1).size_local):
            dofs = space.dofmap.cell_dofs(cell)
            xi.x.array[dofs] = (coords[dofs] > coords[dofs].min()).astype(float)
        return xi

    def _build_forms(self) -> None:
        scene = self.scene
        scheme = Scheme(self._constant(1.0), (self._constant(0.0), self._constant(0.0)))
        kappa0 = compat.dolfinx.fem.Constant(self.mesh, natural_curvature(scene).astype(compat.ScalarType))
        self.c = self._coefficients_of(scheme, kappa0, GJ=self._constant(scene.body.torsion_stiffness))
        geometry = (self.xi, 1.0 / self.xi.dx(0))
        past_quaternions = (ufl.split(self.u_now)[form.QUATERNION], ufl.split(self.u_old)[form.QUATERNION])
        self._past = form.History(self.history, self.rate_history, self.curvature_history, self.spin_history,
                                  past_quaternions)
        measures = self._measures(3, geometry)    # as the planar P1 form: two Gauss points
        residual = form.spatial_rod_residual(self.u, ufl.TestFunction(self.W), self._past, self.c, self.model,
                                             measures)
        self._compile(residual)
        q = ufl.split(self.u)[form.QUATERNION]
        self._curvature_expression = compat.expression(quat.cell_rotation(q, geometry).darboux, self._cell_space)
        self._spin_expression = compat.expression(
            quat.nodal_angular_velocity(q, past_quaternions, scheme.omega_coefficients), self.spin_space)
        # The curvature and spin levels are swapped between Functions: sample them through Functions of their own.
        self._sampled_curvature = compat.function(self._cell_space)
        self._sampled_spin = compat.function(self.spin_space)
        fields, rates = ufl.split(self.u_now), ufl.split(self.rate_now)
        r, q_now, _, force, moment = fields[:5]
        frame = quat.rotation_matrix(q_now)
        self._build_sampler({
            "r": r, "frame": frame, "V": rates[form.POSITION], "T": force, "M": ufl.dot(frame, moment),
            "Omega": ufl.dot(frame, self._sampled_curvature), "Omega_dot": ufl.dot(frame, self.curvature_rate),
            "omega": ufl.dot(frame, self._sampled_spin),
            "eps": fields[form.STRAIN] if self.model.extensible else ufl.as_ufl(0.0)})

    def _set_initial_state(self) -> None:
        """Straight (or natural) start: positions, frames, velocity, the spin and the curvature levels."""
        scene = self.scene
        coords = self.position_space.tabulate_dof_coordinates()[:, 0]
        quaternions = initial_quaternions(scene, self.quaternion_space.tabulate_dof_coordinates()[:, 0])
        for target in (self.u_now, self.u_old, self.u):   # every level holds valid rotations
            target.x.array[self.position_dofs] = initial_positions(scene, coords).ravel()
            target.x.array[self.quaternion_dofs] = quaternions.ravel()
        if not self.static:
            self.rate_now.x.array[self.position_dofs] = initial_velocity(scene, coords).ravel()
            spin_coords = self.spin_space.tabulate_dof_coordinates()[:, 0]
            if scene.body.bending_inertia > 0:   # every component of ω has inertia: start consistent with V
                frames = C_matrices(initial_quaternions(scene, spin_coords))
                spin = np.einsum("nij,nj->ni", frames, initial_angular_velocity(scene, spin_coords))
            else:                                # only ω_τ has: keep the box method's start exactly
                spin = np.zeros((spin_coords.size, 3))
                spin[:, 0] = initial_twist_rate(scene, spin_coords)
            self.spin_now.x.array[:] = spin.ravel()
        self.curvature_now.interpolate(self._curvature_expression)     # of u: the initial shape
        self.curvature_old.x.array[:] = self.curvature_now.x.array

    def _find_held_dofs(self) -> None:
        """Dofs of W fixed by held ends: the position (3) and, for a held orientation, q (4) and λ.

        ``self._held``: (name, end, position dofs, orientation dofs, their held values) per held end.
        The multiplier of a held quaternion has no equation left, so it is held at 0 with it.
        """
        self._held = []
        for name, end in end_conditions.ends_of(self.scene):
            if not end_conditions.holds_position(end):
                continue
            where = 0.0 if name == "tail" else 1.0
            position = self._node_dofs(self.position_space, self.position_dofs, 3, where)
            orientation = np.zeros(0, dtype=np.int32)
            if end_conditions.holds_orientation(end):
                orientation = np.concatenate([self._node_dofs(self.quaternion_space, self.quaternion_dofs, 4, where),
                                              self._node_dofs(self.multiplier_space, self.multiplier_dofs, 1, where)])
            self._held.append((name, end, position, orientation, self.u_now.x.array[orientation].copy()))
        self._held_rows = np.array([dof for _, _, position, orientation, _ in self._held
                                    for dof in (*position, *orientation)], dtype=np.int32)
        self._held_values = self.u_now.x.array[self._held_rows].copy()
        self._end_starts = end_positions(self.scene)

    @staticmethod
    def _node_dofs(space, dofs, block: int, where: float) -> np.ndarray:
        """The ``block`` dofs (into W) of the node of ``space`` at s = ``where``."""
        node = int(np.argmin(np.abs(space.tabulate_dof_coordinates()[:, 0] - where)))
        return np.asarray(dofs[block * node:block * node + block], dtype=np.int32)

    def _update_ends(self, t: float) -> None:
        """Held-dof values at time (or load factor) ``t``."""
        values = [value for name, end, _, _, orientation in self._held for value in (
            *end_conditions.end_position(end, self._end_starts[name], t, self.static), *orientation)]
        self._held_values = np.array(values)

    def _set_scheme(self, dt: float) -> float:
        """BDF coefficients of this step into the constants and every history; returns a0."""
        a0, a1, a2 = self._coefficients(dt)
        omega = self.c.scheme.omega_coefficients
        omega[0].value = a1 / dt
        omega[1].value = a2 / dt
        self._set_histories(a1, a2, dt)
        self.curvature_history.x.array[:] = self._history(self.curvature_now, self.curvature_old, a1, a2, dt)
        self.spin_history.x.array[:] = self._history(self.spin_now, self.spin_old, a1, a2, dt)
        return a0

    def _accept(self, t_new: float, dt: float, a0: float) -> None:
        """Shift the levels: the new curvature and spin are evaluated before the old quaternions go."""
        curvature, spin = self.curvature_old, self.spin_old          # reuse the oldest levels' storage
        curvature.interpolate(self._curvature_expression)
        spin.interpolate(self._spin_expression)
        self.curvature_rate.x.array[:] = (a0 / dt) * curvature.x.array + self.curvature_history.x.array
        self.curvature_old, self.curvature_now = self.curvature_now, curvature
        self.spin_old, self.spin_now = self.spin_now, spin
        self._shift_levels(t_new, dt, a0)

    # -- state ---------------------------------------------------------
    LEVELS = FemStepping.LEVELS + ("curvature_now", "curvature_old", "curvature_rate", "spin_now", "spin_old")

    # -- output --------------------------------------------------------
    def _primal(self) -> PrimalFields:
        self._sampled_curvature.x.array[:] = self.curvature_now.x.array
        self._sampled_spin.x.array[:] = self.spin_now.x.array
        q = self._nodal_values()
        return PrimalFields(t=self.time, s=self.s, r=q["r"], frames=np.transpose(q["frame"], (0, 2, 1)), V=q["V"],
                            T=q["T"], M=q["M"], Omega=q["Omega"], Omega_dot=q["Omega_dot"], omega=q["omega"],
                            eps=q["eps"])
