"""FEniCSx mixed finite-element solver of planar scenes (MODEL.md §8).

The residual is :func:`forms.planar_rod.planar_rod_residual` on an interval mesh
of the material line (``N - 1`` cells, so the vertices are the box method's
nodes). Element pairs (``numerics.fem_elements``): ``P1-DG0`` (r, θ, M in P1,
force and strain in DG0) or ``P2-DG1``. Position of degree k with the force in
DG(k-1) puts ``r'`` and the multiplier in the same space, so the constraint
``r' = (1+ε)τ`` holds cell-wise and no bubble of ``r`` is left free; a P2/DG0
pair leaves the P2 bubble unconstrained and slips under friction (MODEL.md §8,
``docs/fem_solver.md``).

Time: the BDF rule of :mod:`fem_rod.time_schemes`; the velocity is the BDF rate
of the position and the acceleration the BDF rate of the velocity, with the
history parts as coefficients. A static solve (``run.mode = "static"``) takes the
step's "time" as the load factor λ and sets ``a0 = 0`` with no history (no
inertia, no damping).

Ends (MODEL.md §6, :mod:`fem_rod.physics.ends`): a held end's position dofs (and
its angle dof when clamped) are Dirichlet conditions, imposed by replacing their
residual rows with ``u - u_held`` and their Jacobian rows with identity rows; end
forces and moments are point terms of the residual on the end vertices (``ds``).

Newton: :mod:`fem_rod.solvers.fem.snes` (PETSc SNES ``newtonls`` with the ``bt``
line search and an LU solve, MUMPS or PETSc's LU), Jacobian from
``ufl.derivative``. Forms, matrix, vectors and SNES are built once; a step only
updates constants and history arrays.
"""
from __future__ import annotations


import numpy as np
import ufl

from forms.planar_rod import PlanarRodTerms, planar_rod_residual
from fem_rod.initial import (end_positions, initial_angles, initial_angular_velocity, initial_positions,
                             initial_velocity, natural_curvature)
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.friction import friction_local
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import Sample, StepReport, require_features
from fem_rod.solvers.fem import compat, snes as newton
from fem_rod.solvers.fem.stepping import FemStepping
from fem_rod.solvers.state import predictor_change

PETSc = compat.PETSc
# Element layout: (degree of r, θ, M; degree of the discontinuous force and strain).
LAYOUTS = {"P1-DG0": (1, 0), "P2-DG1": (2, 1)}
# Quantities sampled at the vertices, in this order (see _sample_expression).
SAMPLED = ("rx", "ry", "theta", "M", "Nx", "Ny", "curvature", "vx", "vy", "theta_rate", "curvature_rate",
           "eps", "wave")


class FemPlanarSolver(FemStepping):
    name = "fem"

    def __init__(self, scene: Scene):
        if scene.dim != 2:
            raise ValueError("FemPlanarSolver needs a planar scene (dim = 2)")
        require_features(scene, "fem", ends=True, loads=True, static=True, natural_curvature=True,
                         bending_inertia=True)
        self.degree, self.force_degree = LAYOUTS[scene.numerics.fem_elements]
        self._set_up(scene)

    # -- setup ---------------------------------------------------------
    @staticmethod
    def _terms(scene: Scene) -> PlanarRodTerms:
        ground, act = scene.ground, scene.actuation
        return PlanarRodTerms(
            extensible=not scene.body.inextensible,
            axial_damping=scene.body.alpha_axial > 0 and not scene.body.inextensible,
            bending_damping=scene.body.alpha > 0,
            ground=ground is not None,
            directional_friction=ground is not None and ground.forward_ratio != ground.backward_ratio,
            actuation=None if act is None else act.mode,
            moment_powers=scene.body.moment_powers,
            natural_curvature=scene.body.natural_curvature is not None,
            gravity=scene.loads.gravity is not None,
            end_loads=tuple(None if end_conditions.holds_orientation(end) or (end.force is None and end.moment is None)
                            else end.load for _, end in end_conditions.ends_of(scene)),
            bending_inertia=not end_conditions.is_static(scene) and scene.body.bending_inertia > 0)

    def _build_spaces(self) -> None:
        k, kf, mesh = self.degree, self.force_degree, self.mesh
        elements = [compat.element(mesh, "Lagrange", k, (2,)), compat.element(mesh, "Lagrange", k),
                    compat.element(mesh, "DG", kf, (2,)), compat.element(mesh, "Lagrange", k)]
        if self.terms.extensible:
            elements.append(compat.element(mesh, "DG", kf))
        self.W = compat.function_space(mesh, compat.mixed_element(elements))
        self.position_space, self.position_dofs = compat.collapse(self.W.sub(0))
        self.angle_space, self.angle_dofs = compat.collapse(self.W.sub(1))
        # dofs (into W) of every field: r, θ, N, M[, ε]
        self.field_dofs = [np.asarray(compat.collapse(self.W.sub(i))[1]) for i in range(len(elements))]
        # position and angle: the fields whose change from the predictor measures a step's error
        self._kinematic_dofs = np.concatenate([self.position_dofs, self.angle_dofs])
        make = lambda: compat.dolfinx.fem.Function(self.W)  # noqa: E731
        self.u, self.u_now, self.u_old = make(), make(), make()
        self.rate_now, self.rate_old = make(), make()
        self.history, self.rate_history = make(), make()
        self.wave = compat.dolfinx.fem.Function(self.angle_space)
        self._wave_points = self.angle_space.tabulate_dof_coordinates()[:, 0].copy()

    def _build_forms(self) -> None:
        scene, mesh = self.scene, self.mesh
        ground = scene.ground
        constant = lambda v: compat.dolfinx.fem.Constant(mesh, compat.ScalarType(v))  # noqa: E731
        self.c = {
            "a0": constant(1.0), "m": constant(1.0), "EI": constant(scene.body.EI),
            "alpha": constant(scene.body.alpha), "compliance": constant(scene.body.compliance),
            "alpha_axial": constant(scene.body.alpha_axial),
            "kappa2": constant(ground.kappa2 if ground else 0.0),
            "kappa1_forward": constant(ground.forward_ratio if ground else 0.0),
            "kappa1_backward": constant(ground.backward_ratio if ground else 0.0),
            "eps_v": constant(ground.eps_v if ground else 1.0),
        }
        vector = lambda: compat.dolfinx.fem.Constant(mesh, np.zeros(2, dtype=compat.ScalarType))  # noqa: E731
        if self.terms.natural_curvature:
            self.c["kappa0"] = constant(natural_curvature(scene)[2])
        if self.terms.gravity:
            self.c["gravity"] = vector()
        ds = None
        if any(kind is not None for kind in self.terms.end_loads):
            ds = compat.end_measure(mesh)
            for name in ("tail", "head"):
                self.c[f"force_{name}"], self.c[f"moment_{name}"] = vector(), constant(0.0)
        dx = ufl.dx(metadata={"quadrature_degree": 2 * self.degree + 1})
        dv = compat.vertex_measure() if self.degree == 1 else dx   # lumped at the nodes for P1, as in 3D
        if self.terms.bending_inertia:
            self.c["I"] = constant(scene.body.bending_inertia)
        residual = planar_rod_residual(ufl.split(self.u), ufl.split(ufl.TestFunction(self.W)),
                                       ufl.split(self.history), ufl.split(self.rate_history), self.wave,
                                       self.c, self.terms, dx, ds, dv)
        jacobian = ufl.derivative(residual, self.u, ufl.TrialFunction(self.W))
        self._residual_form = compat.compile_form(residual)
        self._jacobian_form = compat.compile_form(jacobian)
        self._build_sampler()

    def _set_initial_state(self) -> None:
        scene = self.scene
        coords = self.position_space.tabulate_dof_coordinates()[:, 0]
        angle_coords = self.angle_space.tabulate_dof_coordinates()[:, 0]
        positions = initial_positions(scene, coords)[:, :2]
        velocity = initial_velocity(scene, coords)[:, :2]
        angles = initial_angles(scene, angle_coords)
        if scene.initial.shape == "straight":
            angles = np.deg2rad(scene.initial.heading)
        for target in (self.u_now, self.u):
            target.x.array[self.position_dofs] = positions.ravel()
            target.x.array[self.angle_dofs] = angles
        if not self.static:
            self.rate_now.x.array[self.position_dofs] = velocity.ravel()
            if self.terms.bending_inertia:   # θ̇ has inertia: start consistent with V
                self.rate_now.x.array[self.angle_dofs] = initial_angular_velocity(scene, angle_coords)[:, 2]

    def _find_held_dofs(self) -> None:
        """Dofs of W fixed by held ends: (name, end, position dofs (2), angle dof or None, held angle)."""
        coords = self.position_space.tabulate_dof_coordinates()[:, 0]
        angle_coords = self.angle_space.tabulate_dof_coordinates()[:, 0]
        self._held = []
        for name, end in end_conditions.ends_of(self.scene):
            if not end_conditions.holds_position(end):
                continue
            where = 0.0 if name == "tail" else 1.0
            node = int(np.argmin(np.abs(coords - where)))
            position = self.position_dofs[2 * node:2 * node + 2]
            angle = None
            if end_conditions.holds_orientation(end):
                angle = int(self.angle_dofs[int(np.argmin(np.abs(angle_coords - where)))])
            self._held.append((name, end, position, angle, self.u_now.x.array[angle] if angle is not None else 0.0))
        self._held_rows = np.array([dof for _, _, position, angle, _ in self._held
                                    for dof in (*position, *([] if angle is None else [angle]))], dtype=np.int32)
        self._held_values = np.zeros(self._held_rows.size)
        self._end_starts = end_positions(self.scene)

    def _update_ends_and_loads(self, t: float) -> None:
        """Held-dof values, end loads and gravity at time (or load factor) ``t``."""
        factor = end_conditions.load_factor(self.scene, t)
        values = []
        for name, end, _, angle, held_angle in self._held:
            values.extend(end_conditions.end_position(end, self._end_starts[name], t, self.static)[:2])
            if angle is not None:
                values.append(held_angle)
        self._held_values = np.array(values)
        if self.terms.gravity:
            self.c["gravity"].value[:] = factor * np.asarray(self.scene.loads.gravity[:2])
        for (name, end), kind in zip(end_conditions.ends_of(self.scene), self.terms.end_loads):
            if kind is None:
                continue
            force, moment = end_conditions.end_loads(end, factor)
            self.c[f"force_{name}"].value[:] = force[:2]
            self.c[f"moment_{name}"].value = moment[2]

    def _switch_to_mumps(self) -> None:
        """PETSc's LU can still meet a zero pivot; MUMPS pivots properly."""
        self.linear_solver = "mumps"
        pc = self.snes.getKSP().getPC()
        pc.reset()                      # the factor package cannot change on a set-up PC
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        newton.relax_mumps_workspace(self.snes.getKSP(), self._A)

    def _step(self, t_new: float) -> StepReport:
        dt = t_new - self.time
        a0, a1, a2 = self._coefficients(dt)
        self._set_histories(a1, a2, dt)
        self._update_wave(t_new)
        self._update_ends_and_loads(t_new)
        predicted = self._predict(dt)[self._kinematic_dofs]
        reason, iterations, residual = self._solve(self.snes)
        if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE and self.linear_solver != "mumps":
            self._switch_to_mumps()
            return StepReport(False, iterations, "PETSc LU failed; switched to MUMPS", residual)
        if reason <= 0:
            return StepReport(False, iterations, f"SNES diverged ({newton.reason_name(reason)})", residual)
        failed = self._take_solution(iterations, residual)
        if failed:
            return failed
        self._shift_levels(t_new, dt, a0)
        error = predictor_change(self.u.x.array[self._kinematic_dofs], predicted)
        return StepReport(True, iterations, f"SNES converged ({newton.reason_name(reason)})", residual, error)

    # -- state ---------------------------------------------------------
    def get_state(self) -> dict:
        return {**super().get_state(), "mumps": np.array(self.linear_solver == "mumps")}

    def set_state(self, state: dict) -> None:
        super().set_state(state)
        if bool(state["mumps"]) and self.linear_solver != "mumps":
            self._switch_to_mumps()

    # -- output --------------------------------------------------------
    def _build_sampler(self) -> None:
        """One vector expression of every sampled quantity, interpolated into DG1 and averaged at vertices."""
        fields = ufl.split(self.u_now)
        rates = ufl.split(self.rate_now)
        r, theta, force, moment = fields[:4]
        eps = fields[4] if self.terms.extensible else ufl.as_ufl(0.0)
        quantities = ufl.as_vector([r[0], r[1], theta, moment, force[0], force[1], theta.dx(0),
                                    rates[0][0], rates[0][1], rates[1], rates[1].dx(0), eps, self.wave])
        space = compat.function_space(self.mesh, compat.element(self.mesh, "DG", 1, (len(SAMPLED),)))
        self._sample_function = compat.dolfinx.fem.Function(space)
        self._sample_expression = compat.expression(quantities, space)
        coords = space.tabulate_dof_coordinates()[:, 0]
        node = np.rint(coords * (self.s.size - 1)).astype(int)
        self._sample_node = node
        self._sample_count = np.bincount(node, minlength=self.s.size).astype(float)

    def _sample(self) -> Sample:
        self._sample_function.interpolate(self._sample_expression)
        values = self._sample_function.x.array.reshape(-1, len(SAMPLED))
        nodal = np.zeros((self.s.size, len(SAMPLED)))
        np.add.at(nodal, self._sample_node, values)
        nodal /= self._sample_count[:, None]
        q = dict(zip(SAMPLED, nodal.T))
        n = self.s.size
        zeros = np.zeros(n)
        theta = q["theta"]
        tangent = np.column_stack([np.cos(theta), np.sin(theta), zeros])
        normal = np.column_stack([-np.sin(theta), np.cos(theta), zeros])
        velocity = np.column_stack([q["vx"], q["vy"], zeros])
        stretch = 1.0 + q["eps"]
        if self.scene.ground is not None:
            g = self.scene.ground
            f_t, f_n = friction_local(np.einsum("ij,ij->i", velocity, tangent),
                                      np.einsum("ij,ij->i", velocity, normal),
                                      g.kappa2, g.forward_ratio, g.backward_ratio, g.eps_v)
        else:
            f_t = f_n = zeros
        mode = self.terms.actuation
        p_torque = self.terms.moment_powers[1]
        torque = stretch ** p_torque * q["wave"] if mode == "torque" else zeros
        if mode == "active_moment":
            power = q["wave"] * q["curvature_rate"]
        elif mode == "curvature":
            power = self.scene.body.EI * q["wave"] * q["curvature_rate"]
        else:
            power = q["theta_rate"] * torque
        z = lambda values: np.column_stack([zeros, zeros, values])  # noqa: E731
        fields = {
            "r": np.column_stack([q["rx"], q["ry"], zeros]),
            "tangent": tangent,
            "normal": normal,
            "V": velocity,
            "T": np.column_stack([q["Nx"], q["Ny"], zeros]),
            "M": z(q["M"]),
            "Omega": z(q["curvature"]),
            "Omega_dot": z(q["curvature_rate"]),
            "omega": z(q["theta_rate"]),
            "Q": z(torque),
            "F": (stretch * f_t)[:, None] * tangent + (stretch * f_n)[:, None] * normal,
            "eps": q["eps"].copy(),
            "muscle_power": power,
        }
        return Sample(self.time, fields)
