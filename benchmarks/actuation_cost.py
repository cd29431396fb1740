"""The cost of composed actuation against the analytic wave (issue 13 §6), for bench_box / bench_fem.

The nominal crawler driven four ways with the same wave: the analytic single wave (the
reference), the same wave as one component (fields in the FEM), a periodic kymograph of it
(41 × 41 NPZ table, cubic splines) and an open-loop controller returning it (evaluated once per
step from the last accepted state, which samples that state); plus the proprioceptive
controller scene at the nominal N and dt (another gait: its Newton iterations per step differ).
On a shared machine the medians move by ±30 % from run to run; the ratio of the fastest runs is
the steadier number. Prints the median wall time per period over repeats and its ratio to the
analytic wave (target ≤ 1.3).
"""
from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

import numpy as np

from fem_rod.physics.control import OpenLoopController
from fem_rod.physics.actuation import as_components, component_value
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.hooks import Hooks

SCENES = Path(__file__).resolve().parents[1] / "demos" / "scenes"


def wave(act, s, t):
    """a(s, t) of the scene's single wave (about b)."""
    return sum(component_value(c, s, t, act.period, False)[0] for c in as_components(act) if c.axis == "b")


def _kymograph(folder: Path, act) -> str:
    s, t = np.linspace(0.0, 1.0, 41), np.linspace(0.0, act.period, 41)
    path = folder / "kymograph.npz"
    np.savez(path, s=s, t=t, a=np.array([wave(act, s, ti) for ti in t]))
    return str(path)


def variants(overrides: list[str]):
    """(label, scene, hooks or None) of the compared runs."""
    nominal = load_scene(SCENES / "nominal.toml", overrides)
    act = nominal.actuation
    raw = nominal.model_dump(exclude_none=True)
    raw.pop("actuation")
    folder = Path(tempfile.mkdtemp(prefix="bench_actuation_"))
    component = {"mode": act.mode, "amplitude": act.amplitude, "n_w": act.n_w}
    table = {"file": _kymograph(folder, act), "periodic": True, "units": "scene", "time_units": "time"}
    bare = load_scene(raw)
    controller = OpenLoopController(lambda s, t: wave(act, s, t), mode=act.mode)
    return [
        ("analytic wave", nominal, None),
        ("one component", load_scene({**raw, "actuation": {"components": [component]}}), None),
        ("kymograph 41x41", load_scene({**raw, "actuation": {"n_w": act.n_w, "components": [
            {"shape": "table", "mode": act.mode, "table": table}]}}), None),
        ("open-loop controller", bare, Hooks(controller=controller)),
        ("proprioceptive (N, dt)", load_scene(SCENES / "proprioceptive_crawler.toml",
                                              [f"N={nominal.numerics.N}", f"dt={nominal.numerics.dt}", *overrides]),
         None),
    ]


def report(solver: str, overrides: list[str], repeats: int) -> None:
    cases = variants(overrides)
    for label, scene, hooks in cases:   # compile kernels / forms once
        short = scene.model_copy(update={"run": scene.run.model_copy(update={"periods": 1.0})})
        simulate(short, make_solver(solver, short, hooks=hooks))
    walls = {label: [] for label, _, _ in cases}
    steps, iterations = {}, {}
    for _ in range(repeats):   # interleaved, so that the machine's noise hits every variant alike
        for label, scene, hooks in cases:
            result = simulate(scene, make_solver(solver, scene, hooks=hooks))
            walls[label].append(result.stats.wall_time_s / scene.run.periods)
            steps[label] = result.stats.n_steps / scene.run.periods
            iterations[label] = result.stats.newton_iterations / result.stats.n_steps
    rows = [(label, statistics.median(walls[label]), min(walls[label]), steps[label], iterations[label])
            for label, _, _ in cases]
    reference, reference_min = rows[0][1], rows[0][2]
    print(f"{solver} solver: actuation variants of the nominal crawler ({', '.join(overrides) or 'defaults'}), "
          f"median of {repeats}")
    print(f"{'actuation':24s} {'per period [ms]':>16s} {'min [ms]':>9s} {'steps/period':>13s} {'Newton/step':>12s} "
          f"{'ratio':>7s} {'ratio of mins':>14s}")
    for label, wall, fastest, steps, newton in rows:
        print(f"{label:24s} {1e3 * wall:16.2f} {1e3 * fastest:9.2f} {steps:13.0f} {newton:12.2f} "
              f"{wall / reference:7.2f} {fastest / reference_min:14.2f}")
