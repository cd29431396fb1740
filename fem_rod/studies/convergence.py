"""Mesh- and step-refinement studies: error against run time (docs/theory/steady_states.md#theory-convergence "convergence study").

For each solver and time scheme, three refinement sequences of one scene:

* ``space``: N over ``nodes`` at the smallest time step;
* ``time``: dt over ``steps`` at the largest N;
* ``joint``: N and dt refined together (the pairs ``nodes[i]``, ``steps[i]``).

Quantities: the stride, the efficiency and the head position at a fixed time.
Each sequence's error is measured against its Richardson extrapolation
``q* = q_f + (q_f - q_c)/(2^p - 1)`` from the two finest levels with the order
``p`` observed from the last three (``p = log2(|q_c - q_m|/|q_f - q_c|)``). When no
order can be observed (the differences vanish) or it falls outside [0.5, 6], the
declared order of the method is used instead, and the table says so in its
``extrapolation`` column (``declared p = 2`` against ``observed``). The
work-precision plot puts every joint sequence's stride error, measured against
one common reference, against its wall time.

Every run is stored as JSON under ``out/runs`` as soon as it finishes, so an
interrupted study resumes without recomputing.
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable, Optional

import numpy as np

from fem_rod.io.files import InputFileError, decode_file, read_text
from fem_rod.io.results import atomic_write
from fem_rod.observables.gait import measure_gait
from fem_rod.physics.actuation import travel_sign
from fem_rod.progress import Progress
from fem_rod.scene.model import Scene
from fem_rod.simulation import simulate

QUANTITIES = ("stride", "efficiency", "head_x", "head_y")
SCHEME_ORDER = {"backward_euler": 1, "bdf2": 2}
SPACE_ORDER = 2


@dataclass
class Level:
    """One run of a refinement study."""

    solver: str
    scheme: str
    N: int
    dt: float
    status: str
    stride: float
    efficiency: float
    head_x: float
    head_y: float
    wall_time_s: float
    newton_iterations: int

    @property
    def key(self) -> str:
        return level_key(self.solver, self.scheme, self.N, self.dt)


def level_key(solver: str, scheme: str, n_nodes: int, dt: float) -> str:
    return f"{solver}-{scheme}-N{n_nodes}-dt{dt:.6g}"


@dataclass
class Row:
    sequence: str
    solver: str
    scheme: str
    N: int
    dt: float
    quantity: str
    value: float
    error: float
    order: Optional[float]
    wall_time_s: float
    extrapolation: str = "observed"   # which order the Richardson reference used: "observed" or "declared p = …"


def run_level(scene: Scene, solver: str, scheme: str, n_nodes: int, dt: float, head_time: float) -> Level:
    numerics = scene.numerics.model_copy(update={"N": n_nodes, "dt": dt, "scheme": scheme})
    case = scene.model_copy(update={"numerics": numerics})
    result = simulate(case, solver)
    nan = float("nan")
    if not result.completed:
        return Level(solver, scheme, n_nodes, dt, "failed", nan, nan, nan, nan, result.stats.wall_time_s,
                     result.stats.newton_iterations)
    traj = result.trajectory
    gait = measure_gait(traj, case.period, case.run.measure_periods, wave_direction=travel_sign(case.actuation))
    head = [float(np.interp(head_time, traj.t, traj["r"][:, -1, c])) for c in range(2)]
    return Level(solver, scheme, n_nodes, dt, "completed", gait.stride,
                 nan if gait.efficiency is None else gait.efficiency, head[0], head[1],
                 result.stats.wall_time_s, result.stats.newton_iterations)


def plan(solvers: Iterable[str], schemes: Iterable[str], nodes: list[int], steps: list[float]):
    """(sequence, solver, scheme, [(N, dt), ...]) of the study; shared levels are run once."""
    sequences = []
    for solver in solvers:
        for scheme in schemes:
            sequences.append(("space", solver, scheme, [(n, min(steps)) for n in nodes]))
            sequences.append(("time", solver, scheme, [(max(nodes), dt) for dt in sorted(steps, reverse=True)]))
            sequences.append(("joint", solver, scheme, list(zip(nodes, sorted(steps, reverse=True)))))
    return sequences


def run_study(scene: Scene, solvers: list[str], schemes: list[str], nodes: list[int], steps: list[float],
              out: Optional[Path] = None, head_time: Optional[float] = None, progress: bool = True):
    """Run (or reload) every level; returns (sequences, {key: Level})."""
    head_time = scene.period if head_time is None else head_time
    sequences = plan(solvers, schemes, sorted(nodes), steps)
    needed = {(solver, scheme, n, dt) for _, solver, scheme, levels in sequences for n, dt in levels}
    cache = Path(out) / "runs" if out is not None else None
    levels: dict[str, Level] = {}
    warmed: set[str] = set()
    bar = Progress(len(needed), "convergence", enabled=progress, unit="run", interval_s=5.0)
    for solver, scheme, n, dt in sorted(needed, key=lambda item: (item[0], item[1], item[2], -item[3])):
        key = level_key(solver, scheme, n, dt)
        path = cache / f"{key}.json" if cache is not None else None
        cached = _cached_level(path) if path is not None and path.exists() else None
        if cached is not None:
            levels[key] = cached
        else:
            if solver not in warmed:   # compile numba kernels / FEM forms outside the timings
                short = scene.model_copy(update={"run": scene.run.model_copy(update={"periods": 1.0})})
                run_level(short, solver, scheme, min(nodes), max(steps), head_time)
                warmed.add(solver)
            levels[key] = run_level(scene, solver, scheme, n, dt, head_time)
            if path is not None:
                atomic_write(path, lambda tmp: tmp.write_text(json.dumps(asdict(levels[key]))))
        bar.update(1)
    bar.close()
    return sequences, levels


def _cached_level(path: Path) -> Optional[Level]:
    """The level stored at ``path`` by an earlier call; a damaged or foreign file is reported and run again."""
    try:
        return decode_file(path, "convergence run file", lambda p: Level(**json.loads(read_text(p, "convergence run file"))))
    except InputFileError as exc:
        print(f"fem-rod convergence: {exc}; running this level again", file=sys.stderr)
        return None


def observed_order(values: list[float]) -> Optional[float]:
    """Order from the last three levels of a halving sequence (None when not measurable)."""
    if len(values) < 3:
        return None
    coarse, middle, fine = values[-3:]
    d1, d2 = abs(middle - coarse), abs(fine - middle)
    if not (math.isfinite(d1) and math.isfinite(d2)) or d2 == 0.0 or d1 == 0.0:
        return None
    return math.log2(d1 / d2)


ORDER_RANGE = (0.5, 6.0)   # observed orders outside this are not trusted for the extrapolation


def extrapolation_order(order: Optional[float], declared: float) -> tuple[float, str]:
    """The order the Richardson reference uses, and how it was chosen (reported in the table)."""
    if order is not None and ORDER_RANGE[0] <= order <= ORDER_RANGE[1]:
        return order, "observed"
    return declared, f"declared p = {declared:g}"


def richardson(values: list[float], order: Optional[float], declared: float) -> float:
    p, _ = extrapolation_order(order, declared)
    return values[-1] + (values[-1] - values[-2]) / (2.0 ** p - 1.0)


def table(sequences, levels: dict[str, Level]) -> list[Row]:
    rows = []
    for sequence, solver, scheme, pairs in sequences:
        runs = [levels[level_key(solver, scheme, n, dt)] for n, dt in pairs]
        declared = {"space": SPACE_ORDER, "time": SCHEME_ORDER[scheme],
                    "joint": min(SPACE_ORDER, SCHEME_ORDER[scheme])}[sequence]
        for quantity in QUANTITIES:
            values = [getattr(run, quantity) for run in runs]
            order = observed_order(values)
            reference = richardson(values, order, declared)
            how = extrapolation_order(order, declared)[1]
            for run, value in zip(runs, values):
                rows.append(Row(sequence, solver, scheme, run.N, run.dt, quantity, value, abs(value - reference),
                                order, run.wall_time_s, how))
    return rows


def format_table(rows: list[Row]) -> str:
    lines = [f"{'sequence':8s} {'solver':6s} {'scheme':14s} {'N':>5s} {'dt':>9s} {'quantity':10s} "
             f"{'value':>13s} {'error':>10s} {'order':>6s} {'wall [s]':>9s}  extrapolation"]
    for row in rows:
        order = "" if row.order is None else f"{row.order:6.2f}"
        lines.append(f"{row.sequence:8s} {row.solver:6s} {row.scheme:14s} {row.N:5d} {row.dt:9.5f} "
                     f"{row.quantity:10s} {row.value:13.7f} {row.error:10.2e} {order:>6s} {row.wall_time_s:9.2f}  "
                     f"{row.extrapolation}")
    declared = sum(row.extrapolation != "observed" for row in rows)
    if declared:
        lines.append(f"note: {declared} rows measure their error against a Richardson reference with the method's "
                     f"declared order, because the observed one was missing or outside "
                     f"[{ORDER_RANGE[0]:g}, {ORDER_RANGE[1]:g}]")
    return "\n".join(lines)


def work_precision(sequences, levels: dict[str, Level], path: Path, quantity: str = "stride") -> Path:
    """Error of every joint sequence against one common reference, versus wall time (log–log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    joint = [(solver, scheme, pairs) for sequence, solver, scheme, pairs in sequences if sequence == "joint"]
    best = max(joint, key=lambda item: (SCHEME_ORDER[item[1]], item[0] == "fem"))
    best_values = [getattr(levels[level_key(best[0], best[1], n, dt)], quantity)
                   for n, dt in best[2]]
    reference = richardson(best_values, observed_order(best_values), 2.0)
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    for solver, scheme, pairs in joint:
        runs = [levels[level_key(solver, scheme, n, dt)] for n, dt in pairs]
        errors = [abs(getattr(run, quantity) - reference) for run in runs]
        ax.loglog([run.wall_time_s for run in runs], errors, "o-" if solver == "fem" else "s--",
                  label=f"{solver}, {scheme}")
        for run, error in zip(runs, errors):
            ax.annotate(f"N={run.N}", (run.wall_time_s, error), fontsize=6, xytext=(3, 3),
                        textcoords="offset points")
    ax.axhline(1e-3 * abs(reference), color="0.6", lw=0.8, ls=":", label="0.1 % of the stride")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel(f"|{quantity} - reference|")
    ax.set_title(f"work–precision, joint refinement (reference {reference:.6f})")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
