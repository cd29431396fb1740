"""The one protocol every solver implements, and what a step reports.

A solver owns the discrete state of one scene. The time loop
(:mod:`fem_rod.simulation`) calls :meth:`RodSolver.try_step`; a step that fails
leaves the state untouched, so the loop can retry with a smaller step.
:meth:`RodSolver.sample` returns nodal fields in global components (a
:class:`fem_rod.trajectory.Sample`), the common currency of observers, energy checks and VTK export.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from fem_rod.scene.errors import SceneError
from fem_rod.scene.model import Scene
from fem_rod.validation import scene_problems
from fem_rod.trajectory import Sample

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
    """What a solver offers the periodic steady state (:mod:`fem_rod.protocols.steady`): its time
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
# fem_rod.validation.resolution asks 3 cells per wave).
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
