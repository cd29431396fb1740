"""Wall time per period of the environment scenes against the flat ground (issue 12 §7), both solvers.

Rows: the nominal crawler on flat ground; among pegs (peg_array: hexagonal lattice, spacing 0.25 L)
with about 10, 100, 1000 and 10000 pegs (the lattice's region grows around the body's path, so
the pegs the body meets are the same few); on a slope; swimming (resistive-force medium).
Each run is ``--periods`` periods; the table gives the median over ``--repeats`` of the wall time
per period, its ratio to the flat run of the same solver, and the stride. Targets: box ≤ 2×,
FEM ≤ 3× flat, and flat in the peg count (the cKDTree index: only the pegs near the body are
evaluated). The first run of each scene (not timed) compiles the kernels and forms.

Run: ``python benchmarks/bench_environments.py [--solvers box fem] [--periods 4] [--repeats 3]``.
"""
from __future__ import annotations

import argparse
import copy
import math
import statistics
import tomllib
from pathlib import Path

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

SCENES = Path(__file__).resolve().parents[1] / "demos" / "scenes"
PEG_COUNTS = (10, 100, 1000, 10000)


def peg_scene(count: int) -> dict:
    """peg_array with its lattice's region widened (or narrowed) to hold about ``count`` pegs."""
    raw = tomllib.loads((SCENES / "peg_array.toml").read_text())
    raw = copy.deepcopy(raw)
    lattice = raw["environment"]["obstacles"]["lattices"][0]
    area = count * lattice["spacing"] ** 2 * math.sqrt(3) / 2     # a hex cell's area
    # a band along the path: 1.5 L tall at least, as long as it must be (the body starts at 0 … 1)
    height = max(0.6, min(math.sqrt(area), 40.0))
    width = area / height
    centre_x = 0.5
    lattice["region"] = [[centre_x - width / 2, -height / 2], [centre_x + width / 2, height / 2]]
    raw["name"] = f"peg_array_{count}"
    return raw


def cases() -> list[tuple[str, object]]:
    rows = [("flat (nominal)", SCENES / "nominal.toml")]
    rows += [(f"pegs ~{count}", peg_scene(count)) for count in PEG_COUNTS]
    rows += [("slope", SCENES / "slope.toml"), ("swimming (RFT)", SCENES / "swimming_rft.toml")]
    return rows


def time_per_period(source, solver: str, periods: float, repeats: int):
    scene = load_scene(source, [f"periods={periods}"])
    simulate(load_scene(source, ["periods=0.2"]), solver)          # compile / warm the caches
    times, result = [], None
    for _ in range(repeats):
        result = simulate(scene, solver)
        if not result.completed:
            return math.nan, math.nan, None, result.message
        times.append(result.stats.wall_time_s / scene.run.periods)
    measure = min(scene.run.measure_periods, max(1, int(periods) - 1))
    gait = measure_gait(result.trajectory, scene.period, measure)
    env = scene.environment
    pegs = None
    if env is not None and env.obstacles is not None:
        from fem_rod.physics.obstacles import obstacle_index

        pegs = obstacle_index(env.obstacles).n_pegs
    return statistics.median(times), gait.stride, pegs, ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--solvers", nargs="+", default=["box", "fem"], choices=["box", "fem"])
    parser.add_argument("--periods", type=float, default=4.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"wall time per period, median of {args.repeats} runs of {args.periods:g} periods each")
    print(f"{'scene':18s} {'pegs':>6s} " + " ".join(f"{s + ' [ms]':>10s} {'x flat':>7s} {'stride':>9s}"
                                                    for s in args.solvers))
    flat = {}
    for label, source in cases():
        cells, pegs = [], None
        for solver in args.solvers:
            per_period, stride, pegs, message = time_per_period(source, solver, args.periods, args.repeats)
            if label.startswith("flat"):
                flat[solver] = per_period
            ratio = per_period / flat[solver] if flat.get(solver) else math.nan
            cells.append(f"{1e3 * per_period:10.1f} {ratio:7.2f} {stride:+9.4f}" + (f" ({message})" if message else ""))
        print(f"{label:18s} {'' if pegs is None else pegs:>6} " + " ".join(cells))


if __name__ == "__main__":
    main()
