"""The one protocol every solver implements, and what a step reports.

A solver owns the discrete state of one scene. The time loop
(:mod:`fem_rod.simulation`) calls :meth:`RodSolver.try_step`; a step that fails
leaves the state untouched, so the loop can retry with a smaller step.
:meth:`RodSolver.sample` returns nodal fields in global components, the
common currency of observers, energy checks and VTK export.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from fem_rod.initial import end_positions
from fem_rod.scene.loader import SceneError
from fem_rod.scene.model import Scene

# Nodal fields of a sample: name -> components per node (1 = scalar).
SAMPLE_FIELDS: dict[str, int] = {
    "r": 3,           # position
    "tangent": 3,     # τ
    "normal": 3,      # n (in-plane normal of the centreline for ground contact)
    "V": 3,           # velocity ∂r/∂t
    "T": 3,           # internal force
    "M": 3,           # internal moment (elastic + viscous - active)
    "Omega": 3,       # Darboux vector (curvature, torsion)
    "Omega_dot": 3,   # its time rate
    "omega": 3,       # angular velocity
    "Q": 3,           # applied torque density per unstretched length
    "F": 3,           # ground force per unstretched length
    "eps": 1,         # axial strain
    "muscle_power": 1,  # power density of the actuation (ω·Q, or M_a ∂Ω_b/∂t)
}


@dataclass
class StepReport:
    """How one nonlinear solve ended: converged means the scaled residual and the scaled full
    Newton step are both below their tolerances (``numerics.residual_tol``, ``numerics.newton_tol``)."""

    converged: bool
    iterations: int
    reason: str = ""
    residual: float = float("nan")      # scaled residual at the last iterate
    newton_step: float = float("nan")   # scaled full (undamped) Newton step of the last iteration
    error: float = float("nan")   # scaled change from the predictor: the adaptive step's error proxy


@dataclass
class Sample:
    """Nodal fields at one time, global components, shape (N, 3) or (N,)."""

    t: float
    fields: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]


class RodSolver(Protocol):
    name: str
    time: float
    s: np.ndarray

    def try_step(self, t_new: float) -> StepReport:
        """Advance to ``t_new`` if the nonlinear solve converges; else leave the state as it was."""

    def sample(self) -> Sample:
        """Nodal fields at the current time."""

    def get_state(self) -> dict:
        """The discrete state (time levels and counters) as a flat dict of arrays."""

    def set_state(self, state: dict) -> None:
        """Continue from a state returned by :meth:`get_state` (same scene)."""


@runtime_checkable
class CycleState(Protocol):
    """What a solver offers the periodic steady state (:mod:`fem_rod.studies.steady`): its time
    levels as one frame-invariant vector (rigid translation and rotation removed), and back."""

    def cycle_state(self) -> np.ndarray:
        """The discrete state of the kept time levels as one vector."""

    def cycle_state_scales(self) -> np.ndarray:
        """Per-entry magnitudes of :meth:`cycle_state` (the shooting measures residuals in them)."""

    def set_cycle_state(self, x: np.ndarray, t: float, dt: float) -> None:
        """Continue from ``x``: the newest level at ``t``, the one before at ``t - dt``."""


class StepFailure(RuntimeError):
    """A step could not be completed even after the allowed step halvings."""

    def __init__(self, message: str, time: float, report: StepReport | None = None):
        super().__init__(message)
        self.time = time
        self.report = report


# Fewest nodes each solver works with, found by trying the nominal crawler and the clamped end-moment
# cantilever: at N = 2 (one cell) the box Jacobian of free ends is singular and the FEM returns a
# curvature of 1e-15 with 40 times the muscle power; from N = 3 both run (an actuated body needs more:
# fem_rod.scene.checks asks 3 cells per wave).
MIN_NODES = {"box": 3, "fem": 3}


def node_problems(scene: Scene, solver: str) -> list[str]:
    """``numerics.N`` below the solver's working minimum (:data:`MIN_NODES`), as one line, or none."""
    minimum = MIN_NODES.get(solver.split()[0], 3)
    if scene.numerics.N < minimum:
        return [f"numerics.N = {scene.numerics.N}: the {solver} solver needs at least {minimum} nodes "
                f"(allowed: {minimum} <= N)"]
    return []


class UnsupportedScene(SceneError):
    """The scene asks for something this solver does not implement (raised before any solve)."""


def require_features(scene: Scene, solver: str, *, ends: bool = False, loads: bool = False,
                     static: bool = False, natural_curvature: bool = False, bending_inertia: bool = False) -> None:
    """Refuse scene features a solver lacks (non-free ends, gravity, static solves, natural
    curvature, rotary inertia of bending), and combinations no solver can honour (:func:`scene_problems`)."""
    problems = node_problems(scene, solver)
    if not bending_inertia and scene.body.bending_inertia > 0:
        problems.append(f"body.bending_inertia = {scene.body.bending_inertia}: the {solver} solver has no rotary "
                        "inertia of bending (allowed: 0; the fem solver has it)")
    if not natural_curvature and scene.body.natural_curvature is not None:
        problems.append(f"body.natural_curvature: not supported by the {solver} solver yet")
    if not ends and not scene.ends.free:
        problems.append(f"ends: the {solver} solver supports free ends only "
                        f"(got tail {scene.ends.tail.kind!r}, head {scene.ends.head.kind!r} or end loads)")
    if not loads and scene.loads.gravity is not None:
        problems.append(f"loads.gravity: not supported by the {solver} solver yet")
    if not static and scene.run.mode == "static":
        problems.append(f"run.mode = 'static': not supported by the {solver} solver yet")
    problems += scene_problems(scene)
    if problems:
        raise UnsupportedScene(problems, f"scene for the {solver} solver")


def scene_problems(scene: Scene) -> list[str]:
    """What no solver can do with this scene (MODEL.md §6): one line per problem, naming the field."""
    problems = []
    static = scene.run.mode == "static"
    init = scene.initial
    if init.shape == "natural" and init.mode > 0:
        problems.append("initial.mode: a free–free mode profile needs initial.shape = 'straight'")
    contact = scene.environment is not None and scene.environment.contact is not None   # N from contact
    if scene.loads.gravity is not None and scene.ground is not None and not contact:
        problems.append("loads.gravity: the ground already carries the weight (κ2 holds g); "
                        "gravity needs a scene without [ground]")
    if static:
        if scene.ground is not None:
            problems.append("ground: friction is not allowed in a static solve (run.mode = 'static')")
        if scene.actuation is not None:
            problems.append("actuation: muscles are not allowed in a static solve (run.mode = 'static')")
        moving = any(init.velocity) or init.spin != 0.0 or init.mode != 0 or init.twist_mode != 0
        if moving:
            problems.append("initial: a static solve starts at rest (velocity, spin and modes must be zero)")
    starts = end_positions(scene)
    for name, end in (("tail", scene.ends.tail), ("head", scene.ends.head)):
        field_name = f"ends.{name}"
        if static and end.amplitude is not None:
            problems.append(f"{field_name}.amplitude: an oscillating end has no static meaning")
        if not static and end.kind != "free" and end.position is not None and not np.allclose(
                end.position, starts[name], rtol=0.0, atol=1e-12):
            problems.append(f"{field_name}.position: a dynamic run holds an end where it starts "
                            f"({_xyz(starts[name])}); move it with kind = 'prescribed' and a velocity, "
                            "or use run.mode = 'static'")
        if scene.dim == 2:
            problems += _planar_end_problems(field_name, end)
    if scene.dim == 2 and scene.loads.gravity is not None and scene.loads.gravity[2] != 0.0:
        problems.append("loads.gravity: a planar scene (dim = 2) moves in the x–y plane; gz must be 0")
    from fem_rod.scene.environment import environment_problems

    return problems + environment_problems(scene)


def _planar_end_problems(field_name: str, end) -> list[str]:
    """In a planar scene forces lie in the x–y plane and moments are about z (b in the local frame)."""
    problems = []
    for name in ("position", "velocity", "amplitude", "force"):
        value = getattr(end, name)
        if value is not None and value[2] != 0.0:
            frame = "b" if (name == "force" and end.load == "follower") else "z"
            problems.append(f"{field_name}.{name}: a planar scene (dim = 2) needs the {frame} component 0")
    if end.moment is not None and (end.moment[0] != 0.0 or end.moment[1] != 0.0):
        axes = "τ and n" if end.load == "follower" else "x and y"
        problems.append(f"{field_name}.moment: a planar scene (dim = 2) has moments about z only "
                        f"(the {axes} components must be 0)")
    return problems


def _xyz(vector) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in vector) + "]"
