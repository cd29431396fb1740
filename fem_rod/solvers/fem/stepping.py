"""What both FEM solvers share: set-up, coefficients, BDF levels, the Newton solve, sampling.

The BDF rule of :mod:`fem_rod.time_schemes` (the time discretisation of docs/theory/box_method.md#theory-box-time, as in
the box method): ``ẏ_n = a0 y_n + h``, ``h = (a1 y_{n-1} + a2 y_{n-2})/Δt``, applied to the
mixed unknown ``u`` (so the velocity is the rate of the position) and to its rate ``v``
(so the acceleration is the rate of the velocity). A static solve (``run.mode =
"static"``) takes the step's "time" as the load factor λ: ``a0 = 0`` and no history.
Held ends are Dirichlet rows: residual ``u - u_held`` and identity Jacobian rows.

Newton: PETSc SNES (:mod:`fem_rod.solvers.fem.snes`) with the convergence test of the box
solver (:mod:`fem_rod.solvers.newton`): the scaled residual ``max_i |F_i| / w_i``,
``w_i = Σ_j |J_ij| (|x_j| + 1)``, and the full (undamped) Newton step, per field of the
mixed space, must both be below their tolerances. When PETSc's own LU meets a zero
pivot the same step is solved again with MUMPS (which pivots), and the next step goes
back to PETSc's LU; both solvers do this.

A solver using :class:`FemStepping` calls ``_set_up(scene)`` and provides ``_model``,
``_build_spaces`` (``W``, the Functions ``u, u_now, u_old, rate_now, rate_old, history,
rate_history``, ``_load_space``, ``field_dofs``, ``_state_fields`` (the dofs of position and rotation:
Newton's step test), ``_kinematic_dofs``),
``_build_forms`` (with :meth:`_coefficients_of` and :meth:`_compile`),
``_set_initial_state``, ``_find_held_dofs`` (``_held_rows``/``_held_values``),
``_update_ends`` and ``_primal``; the mixin does the rest.
"""
from __future__ import annotations

import time as wallclock
from collections import defaultdict

import numpy as np
import ufl

from fem_rod.forms.coefficients import EndLoad, ExternalLoads, Inertia, Material, Muscles, RodCoefficients, Scheme
from fem_rod.forms.user_laws import UserLawCoefficients
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.actuation import muscle_loads
from fem_rod.physics.environment import environment_of
from fem_rod.solvers.base import StepReport
from fem_rod.trajectory import Sample
from fem_rod.solvers.fem import compat, snes as newton
from fem_rod.solvers.fem.environment import FemEnvironment
from fem_rod.solvers.sampling import complete_sample, surroundings_of
from fem_rod.time_schemes import get_scheme

PETSc = compat.PETSc


class FemStepping:
    # Functions whose arrays are the solver's state (a checkpoint); solvers add theirs.
    LEVELS: tuple[str, ...] = ("u_now", "u_old", "rate_now", "rate_old")
    dim: int

    # -- set-up --------------------------------------------------------
    def _set_up(self, scene, external_loads=None, hooks=None, laws=()) -> None:
        """Mesh of the material line (``N - 1`` cells), the solver's spaces, forms and SNES, the start;
        ``laws``: user force laws (checked :class:`fem_rod.physics.user_laws.ForceLaw`), traced into the residual."""
        from fem_rod.solvers.hooks import make_driver

        if laws and end_conditions.is_static(scene):
            from fem_rod.solvers.base import UnsupportedScene

            raise UnsupportedScene(["laws: user force laws need a dynamic run (run.mode = 'static' has no "
                                    "velocity)"], "solver options")
        self.laws = tuple(laws)
        self.scene = scene
        self._surroundings = surroundings_of(scene)
        self.static = end_conditions.is_static(scene)
        self.scheme = get_scheme(scene.numerics.scheme)
        self.external_loads = external_loads
        n_nodes = scene.numerics.N
        self.s = np.linspace(0.0, 1.0, n_nodes)
        self.hooks = make_driver(scene, hooks, self.s)   # Python hooks and the scene's controller
        self.mesh = compat.create_interval(n_nodes - 1)
        self.model = self._model(scene)
        self._build_spaces()
        self._build_forms()
        self._build_snes()
        self._set_initial_state()
        self._find_held_dofs()
        if self._held_rows.size:
            compat.allow_identity_rows(self._A)
        self.time = 0.0
        self._dt_previous: float | None = None
        self._have_previous = False
        self.newton_iterations = 0
        self.mumps_fallbacks = 0
        self.timers: dict[str, float] = defaultdict(float)   # seconds: residual, jacobian, snes, step, sample

    def _constant(self, value):
        return compat.dolfinx.fem.Constant(self.mesh, compat.ScalarType(value))

    def _vector(self, size: int):
        return compat.dolfinx.fem.Constant(self.mesh, np.zeros(size, dtype=compat.ScalarType))

    def _coefficients_of(self, scheme: Scheme, natural_curvature, **material) -> RodCoefficients:
        """The coefficient families the scene names, as UFL constants (updated by :meth:`_update_coefficients`)."""
        scene, size = self.scene, self.dim
        body, act = scene.body, scene.actuation
        couple_size = 1 if self.dim == 2 else 3
        load = lambda: EndLoad(self._vector(size), self._vector(size),  # noqa: E731
                               self._constant(0.0) if couple_size == 1 else self._vector(3),
                               self._constant(0.0) if couple_size == 1 else self._vector(3))
        self.environment = FemEnvironment(self) if environment_of(scene) is not None else None
        # Muscles, end loads and extra loads are always built, zero where the scene has none: they
        # only scale, and one compiled form then serves scenes with and without them.
        # The muscles (docs/actuation.md): M_act and Q as P1 fields of local components, set each step.
        self._load_points = self._load_space.tabulate_dof_coordinates()[:, 0].copy()
        self._muscle_fields = (compat.function(self._load_space), compat.function(self._load_space))
        self._muscles_move = act is not None or (self.hooks is not None and self.hooks.hooks.drives_muscles)
        muscles = Muscles(*self._muscle_fields)
        ends = (load(), load())
        space = compat.function_space(self.mesh, compat.element(self.mesh, "Lagrange", 2, (self.dim,)))
        couple_space = compat.function_space(self.mesh, compat.element(self.mesh, "Lagrange", 2, (3,))
                                             if self.dim == 3 else compat.element(self.mesh, "Lagrange", 2))
        external = ExternalLoads(compat.function(space), compat.function(couple_space))
        # The plane's rotary term vanishes in a static solve (a0 = 0); the 3D one is not built there.
        bending = None if self.static and self.dim == 3 else self._constant(body.bending_inertia)
        inertia = Inertia(self._constant(1.0), bending, self._constant(body.polar_inertia) if self.dim == 3 else None)
        self._law_time = self._constant(0.0) if self.laws else None
        user_laws = (None if not self.laws else
                     UserLawCoefficients(self.laws, ufl.SpatialCoordinate(self.mesh)[0], self._law_time))
        return RodCoefficients(
            scheme=scheme,
            material=Material(self._constant(body.EI), self._constant(body.alpha), self._constant(body.compliance),
                              self._constant(body.alpha_axial), natural_curvature,
                              tuple(self._constant(float(p)) for p in body.moment_powers), **material),
            inertia=inertia, gravity=self._vector(size), muscles=muscles, ends=ends,
            external=external, environment=None if self.environment is None else self.environment.coefficients,
            user_laws=user_laws)

    def _end_load_kinds(self) -> tuple:
        """Per end: its load kind ("dead"/"follower") when it carries a force or moment, else None."""
        return tuple(None if end_conditions.holds_orientation(end) or (end.force is None and end.moment is None)
                     else end.load for _, end in end_conditions.ends_of(self.scene))

    def _measures(self, quadrature_degree: int, geometry=None):
        from fem_rod.forms.coefficients import HEAD, TAIL, Measures

        dx = ufl.dx(metadata={"quadrature_degree": quadrature_degree})
        ds = compat.end_measure(self.mesh, (TAIL, HEAD)) if self.c.ends is not None else None
        return Measures(dx, compat.vertex_measure(), ds, geometry)

    def _compile(self, residual) -> None:
        """The residual, its Jacobian ``ufl.derivative(F, u)``, both compiled."""
        jacobian = ufl.derivative(residual, self.u, ufl.TrialFunction(self.W))
        # Both signatures (the JIT cache's keys) before either compile: compiling the residual changes what a
        # signature computed later sees, so a Jacobian signed after it got another key in the process that
        # compiled the residual than in one that found it cached, and each Jacobian was compiled twice per
        # machine (the 3D ones 5-12 s each; `make warm` did not warm them). UFL keeps a form's signature.
        residual.signature()
        jacobian.signature()
        self._residual_ufl = residual   # its derivatives w.r.t. the histories: fem_rod.solvers.fem.tangent
        self._residual_form = compat.compile_form(residual)
        self._jacobian_form = compat.compile_form(jacobian)

    # -- coefficients of a step ----------------------------------------
    def _update_coefficients(self, t: float) -> None:
        """Wave, end loads, gravity and extra loads at time (or load factor) ``t``."""
        scene, c = self.scene, self.c
        factor = end_conditions.load_factor(scene, t)
        if self.hooks is not None:
            self.hooks.prepare(self)
        if self._law_time is not None:   # the user laws' t
            self._law_time.value = t
        if self._muscles_move:
            active, torque = muscle_loads(scene.actuation, scene.body, self._load_points, t)
            if self.hooks is not None:
                hook_active, hook_torque = self.hooks.muscles(self._load_points, self._load_points, t)
                active, torque = active + hook_active, torque + hook_torque
            for function, values in zip(self._muscle_fields, (active, torque)):
                function.x.array[:] = (values[:, 2] if self.dim == 2 else values).ravel()
        if scene.loads.gravity is not None:
            c.gravity.value[:] = factor * np.asarray(scene.loads.gravity[:self.dim])
        if c.ends is not None:
            for (name, end), kind, load in zip(end_conditions.ends_of(scene), self._end_load_kinds(), c.ends):
                if kind is None:
                    continue
                force, moment = end_conditions.end_loads(end, factor)
                target_force, target_moment = ((load.dead_force, load.dead_moment) if kind == "dead"
                                               else (load.follower_force, load.follower_moment))
                target_force.value[:] = force[:self.dim]
                if self.dim == 2:
                    target_moment.value = moment[2]
                else:
                    target_moment.value[:] = moment
        hook_loads = self.hooks is not None and self.hooks.hooks.loads is not None
        if self.external_loads is not None or hook_loads:
            for index, function in enumerate((c.external.force, c.external.couple)):
                points = function.function_space.tabulate_dof_coordinates()[:, 0]
                values = np.zeros((points.size, 3))
                if self.external_loads is not None:
                    law = (self.external_loads.force, self.external_loads.couple)[index]
                    values = values + np.asarray(law(points, t), dtype=float)
                if hook_loads:   # explicit, from the last accepted state (docs/actuation.md §7)
                    extra = self.hooks.loads(points, t)[index]
                    if extra is not None:
                        values = values + extra
                if self.dim == 2:   # the plane: (x, y) of the force, the z component of the couple
                    values = values[:, :2] if function is c.external.force else values[:, 2]
                function.x.array[:] = values.ravel()
        self._update_ends(t)

    # -- SNES ----------------------------------------------------------
    def _build_snes(self) -> None:
        self.linear_solver = self.scene.numerics.linear_solver
        self._x = compat.petsc_vector(self.u)
        self._iterate = self._x.duplicate()     # SNES must not iterate on u's own vector
        self._b = compat.create_vector(self._residual_form, self.W)
        self._A = compat.create_matrix(self._jacobian_form)
        self._test = newton.ConvergenceTest(self._state_fields, self.scene.numerics)
        self.snes = self._new_snes(self.linear_solver)
        self._mumps_snes = self.snes if self.linear_solver == "mumps" else None

    def _new_snes(self, linear_solver: str):
        return newton.build_snes(newton.newton_settings(self.scene.numerics, linear_solver),
                                 self._assemble_residual, self._assemble_jacobian, self._b, self._A, self._test)

    def _load(self, x) -> None:
        x.copy(self._x)
        self._x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _assemble_residual(self, snes, x, b) -> None:
        started = wallclock.perf_counter()
        self._load(x)
        if self.environment is not None:
            self.environment.update(self.u.x.array)
        compat.assemble_vector_into(b, self._residual_form)
        if self._held_rows.size:
            compat.replace_rows(b, self._held_rows, x.getValues(self._held_rows) - self._held_values)
        self.timers["residual"] += wallclock.perf_counter() - started

    def _assemble_jacobian(self, snes, x, A, _preconditioner) -> None:
        started = wallclock.perf_counter()
        self._load(x)
        if self.environment is not None:
            self.environment.update(self.u.x.array)
        compat.assemble_matrix_into(A, self._jacobian_form)
        compat.identity_rows(A, self._held_rows)
        self._test.linearised_at(snes, x, A)
        self.timers["jacobian"] += wallclock.perf_counter() - started

    def _solve(self, snes) -> tuple[int, int]:
        """Newton from the predictor in ``u``: (converged reason, iterations)."""
        self._x.copy(self._iterate)
        self._test.start()
        started = wallclock.perf_counter()
        snes.solve(None, self._iterate)
        self.timers["snes"] += wallclock.perf_counter() - started
        iterations = snes.getIterationNumber()
        self.newton_iterations += iterations
        return snes.getConvergedReason(), iterations

    def _solve_step(self, predictor: np.ndarray) -> tuple[int, int, str]:
        """SNES from ``predictor``; a zero pivot of PETSc's LU is met by solving the step again with
        MUMPS (the next step goes back to the faster PETSc LU). Returns (reason, iterations, note)."""
        reason, iterations = self._solve(self.snes)
        if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE and self.snes is not self._mumps_snes:
            self.mumps_fallbacks += 1
            if self._mumps_snes is None:
                self._mumps_snes = self._new_snes("mumps")
            self.u.x.array[:] = predictor
            self.u.x.scatter_forward()
            reason, more = self._solve(self._mumps_snes)
            return reason, iterations + more, " with MUMPS (PETSc's LU met a zero pivot)"
        return reason, iterations, ""

    def _take_solution(self) -> bool:
        """Copy SNES's iterate, with the last Newton step the convergence test computed, into ``u``;
        False if it is not finite."""
        if self._test.last_step is not None:
            self._iterate.axpy(-1.0, self._test.last_step)
        self._iterate.copy(self._x)
        self.u.x.scatter_forward()
        return bool(np.all(np.isfinite(self.u.x.array)))

    # -- stepping ------------------------------------------------------
    def try_step(self, t_new: float) -> StepReport:
        started = wallclock.perf_counter()
        try:
            return self._step(t_new)
        finally:
            self.timers["step"] += wallclock.perf_counter() - started

    def _step(self, t_new: float) -> StepReport:
        """One Newton solve to ``t_new``; the levels move only if it converges."""
        from fem_rod.solvers.state import predictor_change

        dt = t_new - self.time
        a0 = self._set_scheme(dt)
        self._update_coefficients(t_new)
        predictor = self._predict(dt)
        reason, iterations, note = self._solve_step(predictor)
        residual, step = self._test.residual, self._test.newton_step
        if reason <= 0:
            return StepReport(False, iterations, f"SNES diverged ({newton.reason_name(reason)}){note}", residual, step)
        if not self._take_solution():
            return StepReport(False, iterations, "SNES returned a non-finite state", residual, step)
        error = predictor_change(self.u.x.array[self._kinematic_dofs], predictor[self._kinematic_dofs])
        self._accept(t_new, dt, a0)
        return StepReport(True, iterations, f"converged{note}", residual, step, error)

    def _coefficients(self, dt: float) -> tuple[float, float, float]:
        """(a0, a1, a2) of this step (zero in a static solve); sets the scheme's ``a0 = a0/Δt``."""
        previous = self._dt_previous if self._have_previous else None
        if self.static:   # no inertia, no damping: a0 = 0 and no history
            a0, a1, a2 = 0.0, 0.0, 0.0
        else:
            a0, a1, a2 = self.scheme.coefficients(dt, previous)
        self.c.scheme.a0.value = a0 / dt
        return a0, a1, a2

    def _set_scheme(self, dt: float) -> float:
        """BDF coefficients of this step into the constants and the histories; returns a0."""
        a0, a1, a2 = self._coefficients(dt)
        self._set_histories(a1, a2, dt)
        return a0

    @staticmethod
    def _history(now, old, a1: float, a2: float, dt: float) -> np.ndarray:
        """The history part ``(a1 y_{n-1} + a2 y_{n-2})/Δt`` of two accepted levels."""
        return (a1 * now.x.array + (a2 * old.x.array if a2 else 0.0)) / dt

    def _set_histories(self, a1: float, a2: float, dt: float) -> None:
        self.history.x.array[:] = self._history(self.u_now, self.u_old, a1, a2, dt)
        self.rate_history.x.array[:] = self._history(self.rate_now, self.rate_old, a1, a2, dt)

    def _predict(self, dt: float) -> np.ndarray:
        """Put the predictor in ``u`` (linear in λ for static solves, else ``u + Δt v``); returns a copy."""
        if self.static and self._have_previous:
            self.u.x.array[:] = self.u_now.x.array + (dt / self._dt_previous) * (
                self.u_now.x.array - self.u_old.x.array)
        else:
            self.u.x.array[:] = self.u_now.x.array + dt * self.rate_now.x.array
        self.u.x.array[self._held_rows] = self._held_values
        return self.u.x.array.copy()

    def _accept(self, t_new: float, dt: float, a0: float) -> None:
        self._shift_levels(t_new, dt, a0)

    def _shift_levels(self, t_new: float, dt: float, a0: float) -> None:
        """Accept ``u``: its BDF rate becomes the new rate level; the previous levels move down."""
        rate = (a0 / dt) * self.u.x.array + self.history.x.array
        self.u_old.x.array[:] = self.u_now.x.array
        self.rate_old.x.array[:] = self.rate_now.x.array
        self.u_now.x.array[:] = self.u.x.array
        self.rate_now.x.array[:] = rate
        self._have_previous = True
        self._dt_previous = dt
        self.time = t_new

    # -- state ---------------------------------------------------------
    def get_state(self) -> dict:
        state = {name: getattr(self, name).x.array.copy() for name in self.LEVELS}
        state.update({"time": np.array(self.time), "newton_iterations": np.array(self.newton_iterations),
                      "dt_previous": np.array(np.nan if self._dt_previous is None else self._dt_previous),
                      "have_previous": np.array(self._have_previous)})
        if self.hooks is not None:
            state.update(self.hooks.state())
        return state

    def set_state(self, state: dict) -> None:
        if self.hooks is not None:
            self.hooks.set_state(state)
        for name in self.LEVELS:
            getattr(self, name).x.array[:] = state[name]
        self.u.x.array[:] = state["u_now"]
        self.time = float(state["time"])
        self.newton_iterations = int(state["newton_iterations"])
        dt_previous = float(state["dt_previous"])
        self._dt_previous = None if np.isnan(dt_previous) else dt_previous
        self._have_previous = bool(state["have_previous"])

    # -- output --------------------------------------------------------
    def _build_sampler(self, quantities: dict[str, object]) -> None:
        """One vector expression of every sampled quantity (``name -> UFL scalar or vector``),
        interpolated into DG1 and averaged at the vertices by :meth:`_nodal_values`."""
        components, self._sampled = [], {}
        for name, value in quantities.items():
            shape = ufl.shape(value)
            size = int(np.prod(shape)) if shape else 1
            self._sampled[name] = (len(components), shape)
            if not shape:
                components.append(value)
            elif len(shape) == 1:
                components.extend(value[i] for i in range(shape[0]))
            else:
                components.extend(value[i, j] for i in range(shape[0]) for j in range(shape[1]))
            assert size == len(components) - self._sampled[name][0]
        space = compat.function_space(self.mesh, compat.element(self.mesh, "DG", 1, (len(components),)))
        self._sample_function = compat.function(space)
        self._sample_expression = compat.expression(ufl.as_vector(components), space)
        coords = space.tabulate_dof_coordinates()[:, 0]
        self._sample_node = np.rint(coords * (self.s.size - 1)).astype(int)
        self._sample_count = np.bincount(self._sample_node, minlength=self.s.size).astype(float)
        self._sample_width = len(components)

    def _nodal_values(self) -> dict[str, np.ndarray]:
        """The sampled quantities at the nodes: each the mean of its DG1 values at the vertex."""
        self._sample_function.interpolate(self._sample_expression)
        values = self._sample_function.x.array.reshape(-1, self._sample_width)
        nodal = np.zeros((self.s.size, self._sample_width))
        np.add.at(nodal, self._sample_node, values)
        nodal /= self._sample_count[:, None]
        out = {}
        for name, (start, shape) in self._sampled.items():
            size = int(np.prod(shape)) if shape else 1
            block = nodal[:, start:start + size]
            out[name] = block[:, 0].copy() if not shape else block.reshape((self.s.size,) + tuple(shape)).copy()
        return out

    def sample(self) -> Sample:
        started = wallclock.perf_counter()
        try:
            primal = self._primal()
            muscles = None
            if self.hooks is not None:
                hook_active, hook_torque = self.hooks.muscles(primal.s, primal.s, primal.t)
                active, torque = muscle_loads(self.scene.actuation, self.scene.body, primal.s, primal.t)
                muscles = (active + hook_active, torque + hook_torque)
            if self.laws:   # the user laws at the nodes, as the vertex rule applies them
                from fem_rod.physics.user_laws import nodal_force

                primal.law_force = nodal_force(self.laws, primal.r, primal.V, primal.s, primal.t, primal.frames[:, 0])
            return complete_sample(primal, self.scene, self.static, muscles, self._surroundings)
        finally:
            self.timers["sample"] += wallclock.perf_counter() - started
