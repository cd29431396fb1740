"""What both box solvers do with their time levels (docs/theory/rod.md#theory-balance-laws, docs/theory/box_method.md#theory-box-time).

A box solver keeps its two newest accepted time levels (``self._levels``, newest
first; dataclasses of type ``self.level_type``). This mixin saves and restores
them (checkpoints), recovers positions from ``∂r/∂s = (1+ε) τ`` (``_chain``, or the
static solve's position slots), advances the tail with ``∂r/∂t = R V`` by the
scheme's BDF rule — or takes it from a held end — and forms the Newton predictor.
The solver supplies ``_chain``, ``_static_positions`` and ``_tail_velocity``.
"""
from __future__ import annotations

import numpy as np

from fem_rod.physics.initial import end_positions
from fem_rod.physics import ends as end_conditions
from fem_rod.physics.environment import EP_OBSTACLE_SLOTS
from fem_rod.solvers.base import require_features
from fem_rod.solvers.box.environment import BoxEnvironment
from fem_rod.solvers.box.obstacles import BoxObstacles
from fem_rod.solvers.sampling import surroundings_of
from fem_rod.solvers.state import pack_levels, unpack_levels
from fem_rod.time_schemes import get_scheme


class BoxLevels:
    level_type: type
    dim: int
    equations: object   # the module of the model's box rows (planar_equations or spatial_equations)

    def _set_up_grid(self, scene) -> None:
        """Checks common to both box solvers, the scheme, the uniform node grid ``s``, the
        end bookkeeping, the parameter vector (:meth:`_parameters`) and the counters."""
        if scene.dim != self.dim:
            raise ValueError(f"{type(self).__name__} needs a scene with dim = {self.dim}")
        require_features(scene, "box", ends=True, loads=True, static=True, natural_curvature=True)
        self.scene = scene
        self._surroundings = surroundings_of(scene)
        self.static = end_conditions.is_static(scene)
        self.scheme = get_scheme(scene.numerics.scheme)
        n = scene.numerics.N
        self.s = np.linspace(0.0, 1.0, n)
        self.s_mid = 0.5 * (self.s[1:] + self.s[:-1])
        self.ds = 1.0 / (n - 1)
        self._end_starts = end_positions(scene)
        # Free, unloaded ends and no gravity: the end parameters stay zero (the crawler's fast path).
        self._ends_or_loads = not scene.ends.free or scene.loads.gravity is not None
        self._anchored = self.static or any(end_conditions.holds_position(end) for _, end in
                                            end_conditions.ends_of(scene))
        self._par = self._parameters(scene)
        self._environment = BoxEnvironment(scene, n - 1)
        self._obstacles = BoxObstacles(scene)
        self._dt_previous: float | None = None
        self.time = 0.0
        self.newton_iterations = 0
        from fem_rod.solvers.hooks import make_driver

        self.hooks = make_driver(scene, None, self.s)   # the scene's controller; make_solver adds Python hooks
        self.laws: tuple = ()          # user force laws (fem_rod.physics.user_laws); make_solver adds them
        self._law_callback = None

    def use_laws(self, laws: tuple) -> None:
        """Apply the user force laws ``laws`` (checked :class:`fem_rod.physics.user_laws.ForceLaw`) implicitly
        in every step: compiled once into the rows' callback (:mod:`fem_rod.solvers.box.user_laws`)."""
        from fem_rod.solvers.base import UnsupportedScene
        from fem_rod.solvers.box.user_laws import N_USER_CELL, compile_laws

        if not laws:
            return
        if self.static:
            raise UnsupportedScene(["laws: user force laws need a dynamic run (run.mode = 'static' has no "
                                    "velocity and no BDF position)"], "solver options")
        self._law_callback = compile_laws(laws)
        self._law_cells = np.zeros((self.s.size - 1, N_USER_CELL))
        self.laws = tuple(laws)

    def _parameters(self, scene) -> np.ndarray:
        """The parameter vector of the box rows (``self.equations.P_*``) shared by both models;
        a solver adds its own in :meth:`_model_parameters`."""
        eq = self.equations
        par = np.zeros(eq.N_PARAMS)
        body = scene.body
        par[eq.P_DS] = self.ds
        par[eq.P_MASS] = 1.0
        par[eq.P_COMPLIANCE] = body.compliance
        par[eq.P_ALPHA_AXIAL] = body.alpha_axial
        par[eq.P_EI] = body.EI
        par[eq.P_ALPHA] = body.alpha
        par[eq.P_PT], par[eq.P_PQ] = body.moment_powers
        par[eq.P_STATIC] = 1.0 if self.static else 0.0
        par[eq.P_GRAVITY] = 1.0 if scene.loads.gravity is not None else 0.0
        self._model_parameters(scene, par)
        return par

    def _environment_arguments(self, coefficients: tuple[float, float], dt: float, current, previous) -> tuple:
        """The rows' environment arguments of a step, ``(par, fields, cell data)``, or Nones without
        surroundings: the cells' position history from the chains of the past levels, where the law reads
        positions (docs/environment.md §5)."""
        environment = self._environment
        if not environment.on:
            return None, None, None
        if not environment.reads_positions:
            return environment.par, environment.fields, environment.cells
        chains = [self._kept_chain(current)] + ([self._kept_chain(previous)] if previous is not None else [])
        cells = environment.cell_data(chains, coefficients, dt)
        if not self._obstacles.on:
            return environment.par, environment.fields, cells
        # candidate obstacles of each cell (docs/obstacles.md §5): twice what a node moved in the last step
        margin = 2.0 * np.max(np.linalg.norm(chains[0] - chains[1], axis=1)) * dt / (current.t - previous.t) \
            if previous is not None else None
        columns = self._obstacles.columns(chains[0], margin)
        par = environment.par.copy()
        par[EP_OBSTACLE_SLOTS] = columns.shape[1]
        return par, environment.fields, np.hstack([cells, columns])

    def _obstacles_missed(self, level) -> str:
        """After a converged step: why it must be refused (a cell reached an obstacle it did not list), or ""."""
        if not self._obstacles.on:
            return ""
        return self._obstacles.missed(self._kept_chain(level)) or ""

    def _sampled_obstacle_force(self, level, velocity: np.ndarray):
        """The obstacles' part of the sampled force at the nodes from this step's candidate lists, or None (no
        obstacles, or lists that may not cover the level: the sampling then asks the tree)."""
        if not self._obstacles.on or self.static:
            return None
        return self._obstacles.sampled_force(self._kept_chain(level), velocity, 1.0 + level.eps)

    def _kept_chain(self, level) -> np.ndarray:
        """``self._chain(level)`` (read-only), kept for the newest levels: a step asks for it several times."""
        kept = self.__dict__.setdefault("_chains", {})
        entry = kept.get(id(level))
        if entry is not None and entry[0] is level and entry[1] is level.y and entry[2] is level.eps \
                and np.array_equal(entry[3], level.r_tail):
            return entry[4]
        chain = self._chain(level)
        if len(kept) >= 4:
            kept.clear()
        kept[id(level)] = (level, level.y, level.eps, np.array(level.r_tail, copy=True), chain)
        return chain

    def _model_parameters(self, scene, par: np.ndarray) -> None:
        """Parameters only one model has (none by default)."""

    def get_state(self) -> dict:
        state = pack_levels(self._levels, {"time": self.time, "newton_iterations": self.newton_iterations,
                                           "dt_previous": np.nan if self._dt_previous is None else self._dt_previous})
        if self.hooks is not None:
            state.update(self.hooks.state())
        return state

    def set_state(self, state: dict) -> None:
        if self.hooks is not None:
            self.hooks.set_state(state)
        self._levels = unpack_levels(state, self.level_type)
        self.time = float(state["time"])
        self.newton_iterations = int(state["newton_iterations"])
        dt_previous = float(state["dt_previous"])
        self._dt_previous = None if np.isnan(dt_previous) else dt_previous

    def positions(self, level=None) -> np.ndarray:
        level = level or self._levels[0]
        if self.static:
            return self._static_positions(level)
        return self._kept_chain(level).copy()

    def _predictor(self, dt: float) -> np.ndarray:
        """Linear extrapolation of the last two levels to the new time (the newest level alone at first)."""
        current = self._levels[0]
        if len(self._levels) < 2:
            return current.y
        previous = self._levels[1]
        return current.y + (dt / (current.t - previous.t)) * (current.y - previous.y)

    def _tail_position(self, level, dt: float, a0: float, r_history: np.ndarray) -> np.ndarray:
        """The tail: advanced by ∂r/∂t = R V, or held where its condition says (or found from a held head)."""
        if not self._anchored:
            return (dt * self._tail_velocity(level) - r_history) / a0
        tail, head = self.scene.ends.tail, self.scene.ends.head
        if self.static:
            return self._static_positions(level)[0]
        if end_conditions.holds_position(tail):
            return end_conditions.end_position(tail, self._end_starts["tail"], level.t, False)
        chain = self._chain(level)
        head_at = end_conditions.end_position(head, self._end_starts["head"], level.t, False)
        return head_at - (chain[-1] - chain[0])

    # -- Python hooks and controllers (fem_rod.solvers.hooks) ------------
    def _hook_muscles(self, t: float, prepare: bool) -> tuple[np.ndarray, np.ndarray]:
        """(M_act at the nodes, Q at the midpoints), local (n, 3), of the hooks at ``t``; ``prepare``:
        first let them see the last accepted level (at the start of a step)."""
        if prepare:
            self.hooks.prepare(self)
        return self.hooks.muscles(self.s, self.s_mid, t)

    def _hook_cell_loads(self, t: float) -> np.ndarray | None:
        """The explicit loads at the cell midpoints, global: (N-1, 3) [f_x, f_y, q_z] in the plane,
        (N-1, 6) [f, q] in 3D; None without them."""
        if self.hooks is None or self.hooks.hooks.loads is None:
            return None
        force, couple = self.hooks.loads(self.s_mid, t)
        zeros = np.zeros((self.s_mid.size, 3))
        force = zeros if force is None else force
        couple = zeros if couple is None else couple
        if self.dim == 2:
            return np.column_stack([force[:, 0], force[:, 1], couple[:, 2]])
        return np.concatenate([force, couple], axis=1)

    def _sampled_muscles(self, muscles: tuple[np.ndarray, np.ndarray], t: float) -> tuple[np.ndarray, np.ndarray]:
        """The scene's (M_act, Q) at the nodes plus the hooks' (as the step to ``t`` applied them)."""
        hook_active, hook_torque = self.hooks.muscles(self.s, self.s, t)
        return muscles[0] + hook_active, muscles[1] + hook_torque

    def _row_extras(self, environment: tuple, t: float, coefficients: tuple, dt: float, current, previous) -> tuple:
        """The trailing inputs of the rows: the environment's (or Nones), the hooks' explicit cell loads
        (or None), then the user laws' callback and cell data (or None)."""
        return (*environment, self._hook_cell_loads(t), self._user_law_arguments(t, coefficients, dt, current,
                                                                                   previous))

    def _user_law_arguments(self, t: float, coefficients: tuple, dt: float, current, previous):
        """``(callback, cell data)`` of the user laws for the step to ``t`` (:func:`fem_rod.solvers.box.user_laws.cell_data`:
        the cells' BDF position history from the chains of the past levels), or None without laws."""
        if self._law_callback is None:
            return None
        from fem_rod.solvers.box.user_laws import cell_data

        chains = [self._kept_chain(current)] + ([self._kept_chain(previous)] if previous is not None else [])
        return self._law_callback, cell_data(self._law_cells, chains, coefficients, dt, self.s_mid, t)

    def _sampled_law_force(self, level, r: np.ndarray, velocity: np.ndarray, tangent: np.ndarray):
        """The user laws' force (N, 3) at the nodes of ``level`` (numpy), or None without laws."""
        if not self.laws:
            return None
        from fem_rod.physics.user_laws import nodal_force

        return nodal_force(self.laws, r, velocity, self.s, level.t, tangent)
