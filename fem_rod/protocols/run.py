"""One run of a scene under its measurement protocol (docs/theory/steady_states.md#theory-steady-states), measured and summarised.

* ``finite``: from rest for ``run.periods`` periods, observables over the last
  ``run.measure_periods`` (a transient may still be under way: ``steady`` says);
* ``steady``: the limit cycle itself (:mod:`fem_rod.protocols.steady`), started
  from ``run.periods`` of transient, measured over ``run.measure_periods`` on
  the cycle, with the period-map residual.

Both ``fem-rod run`` and sweep points go through :func:`measure_run`.
"""
from __future__ import annotations

import math

from dataclasses import dataclass
from typing import Optional

import numpy as np

from fem_rod.observables.gait import GaitMetrics, measure_gait
from fem_rod.observables.waves import scene_gravity
from fem_rod.physics.actuation import travel_sign
from fem_rod.report import summary
from fem_rod.scene.model import Scene
from fem_rod.simulation import Result, simulate


@dataclass
class Measurement:
    result: Result
    gait: Optional[GaitMetrics]
    data: dict                                # the summary: `fem-rod run --json`
    cycle: Optional[np.ndarray] = None        # steady protocol: the converged cycle's state
    steady: Optional[object] = None           # steady protocol: the SteadyState (for its sensitivities)


def measure_run(scene: Scene, solver: str, progress: bool = False, log_steps: bool = False,
                start: Optional[np.ndarray] = None, checkpoint=None,
                checkpoint_interval_s: float = 30.0) -> Measurement:
    """``scene`` under ``scene.run.protocol``; ``start``: a nearby scene's cycle (steady protocol);
    ``checkpoint``: a file that a finite run saves to and resumes from."""
    if scene.run.protocol == "steady":
        from fem_rod.protocols.steady import periodic_steady_state

        steady = periodic_steady_state(scene, solver, progress=progress, start=start)
        if not math.isfinite(steady.residual) and steady.result.completed:
            # the period map itself failed (a solve that did not converge): no cycle, and no residual to judge
            # it by; a shooting that stalled above its tolerance keeps its cycle, with steady = false
            steady.result.status = "failed"
            steady.result.message = f"the limit cycle could not be computed: {steady.message}"
        data = summary(steady.result, steady.gait)
        data.update(steady=steady.converged, periodicity_residual=steady.residual,
                    transient_residual=steady.transient_residual, map_evaluations=steady.map_evaluations,
                    transient_periods=scene.run.periods)
        if steady.message and steady.result.completed:
            data["message"] = steady.message
        return Measurement(steady.result, steady.gait, data, steady.state if steady.converged else None, steady)
    result = simulate(scene, solver, progress=progress, log_steps=log_steps, checkpoint=checkpoint,
                      checkpoint_interval_s=checkpoint_interval_s)
    gait = None
    # The gait needs a dynamic run of at least one whole period.
    if (scene.run.mode == "dynamic" and result.completed and len(result.trajectory.t) > 1
            and result.trajectory.t[-1] >= scene.period):
        gait = measure_gait(result.trajectory, scene.period, scene.run.measure_periods, scene.run.steady_tol,
                            wave_direction=travel_sign(scene.actuation), gravity=scene_gravity(scene))
    return Measurement(result, gait, summary(result, gait))
