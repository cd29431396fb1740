"""FEniCSx mixed finite-element solver of planar scenes (docs/theory/fem.md#theory-fem).

The residual is :func:`fem_rod.forms.planar_rod.planar_rod_residual` on an interval mesh
of the material line (``N - 1`` cells, so the vertices are the box method's nodes).
Element pairs (``numerics.fem_elements``): ``P1-DG0`` (r, θ, M in P1, force and strain
in DG0) or ``P2-DG1``. Position of degree k with the force in DG(k-1) puts ``r'`` and
the multiplier in the same space, so the constraint ``r' = (1+ε)τ`` holds cell-wise and
no bubble of ``r`` is left free; a P2/DG0 pair leaves the P2 bubble unconstrained and
slips under friction (docs/theory/fem.md#theory-fem-elements, ``docs/fem_solver.md``).

Time, Newton, ends and the shared machinery: :mod:`fem_rod.solvers.fem.stepping`. Held
ends fix the position dofs (and the angle dof when clamped); end forces and moments are
point terms of the residual on the end vertices. Forms, matrix, vectors and SNES are
built once; a step only updates constants and history arrays. The periodic steady state
(:mod:`fem_rod.protocols.steady`) reads and writes the time levels through
:meth:`FemPlanarSolver.cycle_state`.
"""
from __future__ import annotations

import numpy as np
import ufl

from fem_rod.forms import planar_rod as form
from fem_rod.forms.coefficients import Scheme
from fem_rod.physics.initial import (end_positions, initial_angles, initial_angular_velocity, initial_positions,
                             initial_velocity, natural_curvature)
from fem_rod.physics import ends as end_conditions
from fem_rod.scene.model import Scene
from fem_rod.solvers.base import require_features
from fem_rod.solvers.fem import compat
from fem_rod.solvers.fem.stepping import FemStepping
from fem_rod.solvers.sampling import PrimalFields, planar_frames

# Element layout: (degree of r, θ, M; degree of the discontinuous force and strain).
LAYOUTS = {"P1-DG0": (1, 0), "P2-DG1": (2, 1)}


class FemPlanarSolver(FemStepping):
    name = "fem"
    dim = 2

    def __init__(self, scene: Scene, external_loads=None, hooks=None, laws=()):
        if scene.dim != 2:
            raise ValueError("FemPlanarSolver needs a planar scene (dim = 2)")
        require_features(scene, "fem", ends=True, loads=True, static=True, natural_curvature=True,
                         bending_inertia=True)
        self.degree, self.force_degree = LAYOUTS[scene.numerics.fem_elements]
        self._set_up(scene, external_loads, hooks, laws)

    # -- setup ---------------------------------------------------------
    @staticmethod
    def _model(scene: Scene) -> form.PlanarRodModel:
        return form.PlanarRodModel(extensible=not scene.body.inextensible)

    def _build_spaces(self) -> None:
        k, kf, mesh = self.degree, self.force_degree, self.mesh
        elements = [compat.element(mesh, "Lagrange", k, (2,)), compat.element(mesh, "Lagrange", k),
                    compat.element(mesh, "DG", kf, (2,)), compat.element(mesh, "Lagrange", k)]
        if self.model.extensible:
            elements.append(compat.element(mesh, "DG", kf))
        self.W = compat.function_space(mesh, compat.mixed_element(elements))
        self.position_space, self.position_dofs = compat.collapse(self.W.sub(form.POSITION))
        self.angle_space, self.angle_dofs = compat.collapse(self.W.sub(form.ANGLE))
        # dofs (into W) of every field: r, θ, N, M[, ε]
        self.field_dofs = [np.asarray(compat.collapse(self.W.sub(i))[1]) for i in range(len(elements))]
        # position and angle: the state (Newton's step test; a step's change from the predictor)
        self._state_fields = [self.field_dofs[form.POSITION], self.field_dofs[form.ANGLE]]
        self._kinematic_dofs = np.concatenate([self.position_dofs, self.angle_dofs])
        self.u, self.u_now, self.u_old = (compat.function(self.W) for _ in range(3))
        self.rate_now, self.rate_old = compat.function(self.W), compat.function(self.W)
        self.history, self.rate_history = compat.function(self.W), compat.function(self.W)
        self._load_space = self.angle_space

    def _build_forms(self) -> None:
        scheme = Scheme(self._constant(1.0))
        self.c = self._coefficients_of(scheme, self._constant(natural_curvature(self.scene)[2]))
        # the rotary inertia at the nodes for P1 (as the 3D form), Gauss for P2
        measures = self._measures(2 * self.degree + 1)
        if self.degree > 1:
            measures = type(measures)(measures.dx, measures.dx, measures.ds)
        residual = form.planar_rod_residual(self.u, ufl.TestFunction(self.W),
                                            form.History(self.history, self.rate_history), self.c, self.model,
                                            measures)
        self._compile(residual)
        fields, rates = ufl.split(self.u_now), ufl.split(self.rate_now)
        r, theta, force, moment = fields[:4]
        self._build_sampler({
            "r": r, "theta": theta, "M": moment, "N": force, "curvature": theta.dx(0), "V": rates[form.POSITION],
            "theta_rate": rates[form.ANGLE], "curvature_rate": rates[form.ANGLE].dx(0),
            "eps": fields[form.STRAIN] if self.model.extensible else ufl.as_ufl(0.0)})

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
            if scene.body.bending_inertia > 0:   # θ̇ has inertia: start consistent with V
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

    def _update_ends(self, t: float) -> None:
        """Held-dof values at time (or load factor) ``t``."""
        values = []
        for name, end, _, angle, held_angle in self._held:
            values.extend(end_conditions.end_position(end, self._end_starts[name], t, self.static)[:2])
            if angle is not None:
                values.append(held_angle)
        self._held_values = np.array(values)

    # -- the periodic steady state (fem_rod.protocols.steady) ------------
    # The levels u_now, u_old (r, θ, N, M[, ε]) and their BDF rates, moved rigidly into the frame
    # of the newest level: centroid of its nodes at the origin, mean angle zero.
    CYCLE_LEVELS = ("u_now", "u_old", "rate_now", "rate_old")

    def cycle_state(self) -> np.ndarray:
        now = self.u_now.x.array
        shift = np.mean(now[self.field_dofs[form.ANGLE]])
        centre = now[self.field_dofs[form.POSITION]].reshape(-1, 2).mean(axis=0)
        cos, sin = np.cos(shift), np.sin(shift)
        rotate_back = np.array([[cos, sin], [-sin, cos]])       # R(-shift)
        parts = []
        for name in self.CYCLE_LEVELS:
            array = getattr(self, name).x.array.copy()
            is_level = name.startswith("u_")
            for field in (form.POSITION, form.FORCE):
                dofs = self.field_dofs[field]
                vectors = array[dofs].reshape(-1, 2)
                if field == form.POSITION and is_level:
                    vectors = vectors - centre
                array[dofs] = (vectors @ rotate_back.T).ravel()
            if is_level:
                array[self.field_dofs[form.ANGLE]] -= shift
            parts.append(array)
        return np.concatenate(parts)

    def cycle_state_scales(self) -> np.ndarray:
        parts = []
        for name in self.CYCLE_LEVELS:
            array = getattr(self, name).x.array
            scale = np.empty(array.size)
            for dofs in self.field_dofs:
                scale[dofs] = np.max(np.abs(array[dofs])) + 1e-6
            parts.append(scale)
        return np.concatenate(parts)

    def set_cycle_state(self, x: np.ndarray, t: float, dt: float) -> None:
        size = self.u_now.x.array.size
        for index, name in enumerate(self.CYCLE_LEVELS):
            getattr(self, name).x.array[:] = x[index * size:(index + 1) * size]
        self.u.x.array[:] = self.u_now.x.array
        self._dt_previous = dt
        self._have_previous = True
        self.time = t

    # -- output --------------------------------------------------------
    def _primal(self) -> PrimalFields:
        q = self._nodal_values()
        zeros = np.zeros(self.s.size)
        frames = planar_frames(q["theta"])
        binormal = lambda values: np.column_stack([zeros, zeros, values])  # noqa: E731
        in_plane = lambda vectors: np.column_stack([vectors, zeros])  # noqa: E731
        return PrimalFields(
            t=self.time, s=self.s, r=in_plane(q["r"]), frames=frames, V=in_plane(q["V"]), T=in_plane(q["N"]),
            M=binormal(q["M"]), Omega=binormal(q["curvature"]), Omega_dot=binormal(q["curvature_rate"]),
            omega=binormal(q["theta_rate"]), eps=q["eps"])
