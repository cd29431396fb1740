"""FEniCSx mixed finite-element solver of 3D scenes (MODEL.md §2–§4, §6, §8).

The residual is :func:`forms.spatial_rod.spatial_rod_residual` on an interval mesh
of the material line (``N - 1`` cells, so the vertices are the box method's
nodes). Elements: position, quaternion, norm multiplier and local moment in P1,
force and strain in DG0 (``P1-DG0``, the planar default); the rotation between
two nodes is the geodesic of their quaternions, so the curvature is constant on
a cell and a planar state is exactly the planar solver's state
(``docs/fem_solver.md``, 3D section).

Time: the BDF rule of :mod:`fem_rod.time_schemes` for the position (velocity),
the velocity (acceleration), the strain, the local curvature (Kelvin–Voigt rate,
levels kept cell-wise in DG0) and the spin ``ω_τ`` about the tangent (the
polar rotary inertia that fixes the torsion gauge; levels kept at the nodes).
Newton: :mod:`fem_rod.solvers.fem.snes`. Forms, matrix, vectors and SNES are
built once; a step only updates constants and coefficient arrays.
"""
from __future__ import annotations


import numpy as np
import ufl

from forms import spatial_rod as form
from fem_rod.initial import (end_positions, initial_angular_velocity, initial_positions, initial_quaternions,
                             initial_twist_rate, initial_velocity, natural_curvature)
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.actuation import wave as actuation_wave
from fem_rod.physics.friction import friction_local, in_plane_normal
from fem_rod.physics.rotations import C_matrices
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import Sample, StepReport, UnsupportedScene, require_features
from fem_rod.solvers.fem import compat, snes as newton
from fem_rod.solvers.fem.stepping import FemStepping
from fem_rod.solvers.state import predictor_change

PETSc = compat.PETSc
# Quantities sampled at the vertices: name -> number of components, in this order.
SAMPLED = {"r": 3, "tangent": 3, "V": 3, "T": 3, "M": 3, "Omega": 3, "Omega_dot": 3, "omega": 3, "Q": 3,
           "actuation_rate": 1, "eps": 1, "wave": 1}
SUPPORTED_ELEMENTS = ("P1-DG0",)


class FemSpatialSolver(FemStepping):
    name = "fem"

    def __init__(self, scene: Scene):
        if scene.dim != 3:
            raise ValueError("FemSpatialSolver needs a 3D scene (dim = 3)")
        require_features(scene, "fem (3D)", ends=True, loads=True, static=True, natural_curvature=True,
                         bending_inertia=True)
        if scene.numerics.fem_elements not in SUPPORTED_ELEMENTS:
            raise UnsupportedScene([f"numerics.fem_elements = {scene.numerics.fem_elements!r}: the 3D FEM offers "
                                    f"{', '.join(SUPPORTED_ELEMENTS)} only (the geodesic rotation is two-node)"],
                                   "scene for the fem solver")
        self._set_up(scene)

    # -- setup ---------------------------------------------------------
    @staticmethod
    def _terms(scene: Scene) -> form.SpatialRodTerms:
        ground, act = scene.ground, scene.actuation
        return form.SpatialRodTerms(
            extensible=not scene.body.inextensible,
            axial_damping=scene.body.alpha_axial > 0 and not scene.body.inextensible,
            bending_damping=scene.body.alpha > 0,
            ground=ground is not None,
            directional_friction=ground is not None and ground.forward_ratio != ground.backward_ratio,
            ground_support=ground is not None and ground.support_damping > 0,
            actuation=None if act is None else act.mode,
            rotary_inertia=not end_conditions.is_static(scene),
            bending_inertia=not end_conditions.is_static(scene) and scene.body.bending_inertia > 0,
            moment_powers=scene.body.moment_powers,
            natural_curvature=scene.body.natural_curvature is not None,
            gravity=scene.loads.gravity is not None,
            end_loads=tuple(None if end_conditions.holds_orientation(end) or (end.force is None and end.moment is None)
                            else end.load for _, end in end_conditions.ends_of(scene)))

    def _build_spaces(self) -> None:
        mesh, element = self.mesh, compat.element
        elements = [element(mesh, "Lagrange", 1, (3,)), element(mesh, "Lagrange", 1, (4,)),
                    element(mesh, "Lagrange", 1), element(mesh, "DG", 0, (3,)), element(mesh, "Lagrange", 1, (3,))]
        if self.terms.extensible:
            elements.append(element(mesh, "DG", 0))
        self.W = compat.function_space(mesh, compat.mixed_element(elements))
        self.position_space, self.position_dofs = compat.collapse(self.W.sub(form.POSITION))
        self.quaternion_space, self.quaternion_dofs = compat.collapse(self.W.sub(form.QUATERNION))
        self.multiplier_space, self.multiplier_dofs = compat.collapse(self.W.sub(form.NORM_MULTIPLIER))
        # position and frames: the fields whose change from the predictor measures a step's error
        self._kinematic_dofs = np.concatenate([self.position_dofs, self.quaternion_dofs])
        function = compat.dolfinx.fem.Function
        self.u, self.u_now, self.u_old = function(self.W), function(self.W), function(self.W)
        self.rate_now, self.rate_old = function(self.W), function(self.W)
        self.history, self.rate_history = function(self.W), function(self.W)
        node_space = compat.function_space(mesh, element(mesh, "Lagrange", 1))
        self.wave = function(node_space)
        self._wave_points = node_space.tabulate_dof_coordinates()[:, 0].copy()
        # Local curvature of the accepted levels and its BDF history/rate, one value a cell.
        cell_space = compat.function_space(mesh, element(mesh, "DG", 0, (3,)))
        self.curvature_now, self.curvature_old = function(cell_space), function(cell_space)
        self.curvature_history, self.curvature_rate = function(cell_space), function(cell_space)
        self._cell_space = cell_space
        # Local angular velocity of the accepted levels at the nodes, and the history of ω_τ.
        self.spin_space = compat.function_space(mesh, element(mesh, "Lagrange", 1, (3,)))
        self.spin_now, self.spin_old = function(self.spin_space), function(self.spin_space)
        self.spin_history = function(self.spin_space)
        self.xi = self._reference_coordinate()

    def _reference_coordinate(self):
        """ξ ∈ DG1: 0 at the left vertex of each cell, 1 at the right one (the X of the geodesic)."""
        space = compat.function_space(self.mesh, compat.element(self.mesh, "DG", 1))
        xi = compat.dolfinx.fem.Function(space)
        coords = space.tabulate_dof_coordinates()[:, 0]
        for cell in range(self.mesh.topology.index_map(1).size_local):
            dofs = space.dofmap.cell_dofs(cell)
            xi.x.array[dofs] = (coords[dofs] > coords[dofs].min()).astype(float)
        return xi

    def _build_forms(self) -> None:
        scene, mesh = self.scene, self.mesh
        ground, act = scene.ground, scene.actuation
        constant = lambda v: compat.dolfinx.fem.Constant(mesh, compat.ScalarType(v))  # noqa: E731
        self.c = {
            "a0": constant(1.0), "omega_coefficients": (constant(0.0), constant(0.0)),
            "m": constant(1.0), "EI": constant(scene.body.EI), "GJ": constant(scene.body.torsion_stiffness),
            "alpha": constant(scene.body.alpha), "J": constant(scene.body.polar_inertia),
            "I": constant(scene.body.bending_inertia),
            "compliance": constant(scene.body.compliance), "alpha_axial": constant(scene.body.alpha_axial),
            "kappa2": constant(ground.kappa2 if ground else 0.0),
            "kappa1_forward": constant(ground.forward_ratio if ground else 0.0),
            "kappa1_backward": constant(ground.backward_ratio if ground else 0.0),
            "eps_v": constant(ground.eps_v if ground else 1.0),
            "support_damping": constant(ground.support_damping if ground else 0.0),
            "out_of_plane": constant(act.out_of_plane if act else 0.0),
        }
        vector = lambda: compat.dolfinx.fem.Constant(mesh, np.zeros(3, dtype=compat.ScalarType))  # noqa: E731
        if self.terms.natural_curvature:
            self.c["kappa0"] = compat.dolfinx.fem.Constant(mesh, natural_curvature(scene).astype(compat.ScalarType))
        if self.terms.gravity:
            self.c["gravity"] = vector()
        ds = None
        if any(kind is not None for kind in self.terms.end_loads):
            ds = compat.end_measure(mesh, (form.TAIL, form.HEAD))
            for name in ("tail", "head"):
                self.c[f"force_{name}"], self.c[f"moment_{name}"] = vector(), vector()
        self._geometry = (self.xi, 1.0 / self.xi.dx(0))
        self._past = {"history": self.history, "rate_history": self.rate_history,
                      "curvature_history": self.curvature_history, "spin_history": self.spin_history,
                      "quaternions": (ufl.split(self.u_now)[form.QUATERNION], ufl.split(self.u_old)[form.QUATERNION]),
                      "wave": self.wave}
        dx = ufl.dx(metadata={"quadrature_degree": 3})    # as the planar P1 form: two Gauss points
        dv = compat.vertex_measure()
        residual = form.spatial_rod_residual(self.u, ufl.TestFunction(self.W), self._past, self.c, self.terms, dx,
                                             dv, self._geometry, ds)
        jacobian = ufl.derivative(residual, self.u, ufl.TrialFunction(self.W))
        self._residual_form = compat.compile_form(residual)
        self._jacobian_form = compat.compile_form(jacobian)
        q = ufl.split(self.u)[form.QUATERNION]
        self._curvature_expression = compat.expression(form.darboux_vector(q, self._geometry), self._cell_space)
        self._spin_expression = compat.expression(
            form.nodal_angular_velocity(q, self._past["quaternions"], self.c["omega_coefficients"]), self.spin_space)
        self._build_sampler()

    def _build_snes(self) -> None:
        super()._build_snes()
        self._mumps_snes = self.snes if self.linear_solver == "mumps" else None
        self.mumps_fallbacks = 0

    def _set_initial_state(self) -> None:
        """Straight (or natural) start: positions, frames, velocity, the spin about τ and the curvature levels."""
        scene = self.scene
        coords = self.position_space.tabulate_dof_coordinates()[:, 0]
        quaternions = initial_quaternions(scene, self.quaternion_space.tabulate_dof_coordinates()[:, 0])
        for target in (self.u_now, self.u_old, self.u):   # every level holds valid rotations
            target.x.array[self.position_dofs] = initial_positions(scene, coords).ravel()
            target.x.array[self.quaternion_dofs] = quaternions.ravel()
        if not self.static:
            self.rate_now.x.array[self.position_dofs] = initial_velocity(scene, coords).ravel()
            spin_coords = self.spin_space.tabulate_dof_coordinates()[:, 0]
            if self.terms.bending_inertia:   # every component of ω has inertia: start consistent with V
                frames = C_matrices(initial_quaternions(scene, spin_coords))
                spin = np.einsum("nij,nj->ni", frames, initial_angular_velocity(scene, spin_coords))
            else:                            # only ω_τ has: keep the box method's start exactly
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

    def _update_ends_and_loads(self, t: float) -> None:
        """Held-dof values, end loads and gravity at time (or load factor) ``t``."""
        factor = end_conditions.load_factor(self.scene, t)
        values = [value for name, end, _, _, orientation in self._held for value in (
            *end_conditions.end_position(end, self._end_starts[name], t, self.static), *orientation)]
        self._held_values = np.array(values)
        if self.terms.gravity:
            self.c["gravity"].value[:] = factor * np.asarray(self.scene.loads.gravity)
        for (name, end), kind in zip(end_conditions.ends_of(self.scene), self.terms.end_loads):
            if kind is None:
                continue
            force, moment = end_conditions.end_loads(end, factor)
            self.c[f"force_{name}"].value[:] = force
            self.c[f"moment_{name}"].value[:] = moment

    def _set_scheme(self, dt: float) -> float:
        """BDF coefficients of this step into the constants and every history; returns a0."""
        a0, a1, a2 = self._coefficients(dt)
        self.c["omega_coefficients"][0].value = a1 / dt
        self.c["omega_coefficients"][1].value = a2 / dt
        self._set_histories(a1, a2, dt)
        self.curvature_history.x.array[:] = self._history(self.curvature_now, self.curvature_old, a1, a2, dt)
        self.spin_history.x.array[:] = self._history(self.spin_now, self.spin_old, a1, a2, dt)
        return a0

    def _step(self, t_new: float) -> StepReport:
        dt = t_new - self.time
        a0 = self._set_scheme(dt)
        self._update_wave(t_new)
        self._update_ends_and_loads(t_new)
        predictor = self._predict(dt)
        predicted = predictor[self._kinematic_dofs]
        reason, iterations, residual = self._solve(self.snes)
        how = ""
        if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE and self.snes is not self._mumps_snes:
            # PETSc's LU does not pivot: it meets zero pivots on this saddle point at the straight
            # start (the q block vanishes with N = m = 0) and at some later steps. MUMPS pivots: solve
            # this step with it and go back to the (faster) PETSc LU for the next one.
            self.mumps_fallbacks += 1
            if self._mumps_snes is None:
                self._mumps_snes = self._new_snes("mumps")
            self.u.x.array[:] = predictor
            reason, more, residual = self._solve(self._mumps_snes)
            iterations += more
            how = " with MUMPS (PETSc's LU met a zero pivot)"
        if reason <= 0:
            return StepReport(False, iterations, f"SNES diverged ({newton.reason_name(reason)}){how}", residual)
        failed = self._take_solution(iterations, residual)
        if failed:
            return failed
        error = predictor_change(self.u.x.array[self._kinematic_dofs], predicted)
        self._accept(t_new, dt, a0)
        return StepReport(True, iterations, f"SNES converged ({newton.reason_name(reason)}){how}", residual, error)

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
    def _build_sampler(self) -> None:
        """One vector expression of every sampled quantity, interpolated into DG1 and averaged at vertices."""
        # The curvature and spin levels are swapped between Functions, and the wave holds the time of
        # the last attempted step: sample them through Functions of their own.
        self._sampled_curvature = compat.dolfinx.fem.Function(self._cell_space)
        self._sampled_spin = compat.dolfinx.fem.Function(self.spin_space)
        self._sampled_wave = compat.dolfinx.fem.Function(self.wave.function_space)
        fields, rates = ufl.split(self.u_now), ufl.split(self.rate_now)
        r, q, _, force, moment = fields[:5]
        frame = form.rotation_matrix(q)
        eps = fields[form.STRAIN] if self.terms.extensible else ufl.as_ufl(0.0)
        direction = form.actuation_direction(self.c)
        torque = ufl.as_vector((0.0, 0.0, 0.0))
        if self.terms.actuation == "torque":
            torque = (1.0 + eps) ** self.terms.moment_powers[1] * self._sampled_wave * ufl.dot(frame, direction)
        curvature_rate = self.curvature_rate
        quantities = {
            "r": r, "tangent": frame[:, 0], "V": rates[form.POSITION], "T": force, "M": ufl.dot(frame, moment),
            "Omega": ufl.dot(frame, self._sampled_curvature), "Omega_dot": ufl.dot(frame, curvature_rate),
            "omega": ufl.dot(frame, self._sampled_spin), "Q": torque,
            "actuation_rate": ufl.dot(direction, curvature_rate), "eps": eps, "wave": self._sampled_wave}
        components = []
        for name, size in SAMPLED.items():
            value = quantities[name]
            components.extend([value] if size == 1 else [value[i] for i in range(size)])
        space = compat.function_space(self.mesh, compat.element(self.mesh, "DG", 1, (len(components),)))
        self._sample_function = compat.dolfinx.fem.Function(space)
        self._sample_expression = compat.expression(ufl.as_vector(components), space)
        coords = space.tabulate_dof_coordinates()[:, 0]
        self._sample_node = np.rint(coords * (self.s.size - 1)).astype(int)
        self._sample_count = np.bincount(self._sample_node, minlength=self.s.size).astype(float)
        self._sample_width = len(components)

    def _sample(self) -> Sample:
        self._sampled_curvature.x.array[:] = self.curvature_now.x.array
        self._sampled_spin.x.array[:] = self.spin_now.x.array
        if self.scene.actuation is not None:
            self._sampled_wave.x.array[:] = actuation_wave(self.scene.actuation, self._wave_points, self.time)
        self._sample_function.interpolate(self._sample_expression)
        values = self._sample_function.x.array.reshape(-1, self._sample_width)
        nodal = np.zeros((self.s.size, self._sample_width))
        np.add.at(nodal, self._sample_node, values)
        nodal /= self._sample_count[:, None]
        q, start = {}, 0
        for name, size in SAMPLED.items():
            q[name] = nodal[:, start] if size == 1 else nodal[:, start:start + size]
            start += size
        tangent, velocity = q["tangent"], q["V"]
        normal = in_plane_normal(tangent)
        stretch = 1.0 + q["eps"]
        zeros = np.zeros(self.s.size)
        if self.scene.ground is not None:
            g = self.scene.ground
            f_t, f_n = friction_local(np.einsum("ij,ij->i", velocity, tangent),
                                      np.einsum("ij,ij->i", velocity, normal),
                                      g.kappa2, g.forward_ratio, g.backward_ratio, g.eps_v)
        else:
            f_t = f_n = zeros
        mode = self.terms.actuation
        if mode == "active_moment":
            power = q["wave"] * q["actuation_rate"]
        elif mode == "curvature":
            power = self.scene.body.EI * q["wave"] * q["actuation_rate"]
        else:
            power = np.einsum("ij,ij->i", q["omega"], q["Q"])
        fields = {name: q[name].copy() for name in ("r", "tangent", "V", "T", "M", "Omega", "Omega_dot", "omega",
                                                     "Q")}
        ground_force = f_t[:, None] * tangent + f_n[:, None] * normal
        if self.terms.ground_support:
            ground_force[:, 2] -= self.scene.ground.support_damping * velocity[:, 2]
        fields.update({
            "normal": normal,
            "F": stretch[:, None] * ground_force,
            "eps": q["eps"].copy(),
            "muscle_power": power,
        })
        return Sample(self.time, fields)
