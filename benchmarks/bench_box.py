"""Wall time of the box solver on the nominal crawler (20 periods, the scene's default numerics).

Prints a table: median over repeats of the whole run, and per period, per step
and per Newton iteration; plus the stride, to show the accuracy it is bought at.
Run: ``python benchmarks/bench_box.py [--repeats 5] [--set NAME=VALUE ...]``; ``--actuation``: the
cost of a kymograph and of controllers against the analytic wave (``benchmarks/actuation_cost.py``).
"""
from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

NOMINAL = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "nominal.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--actuation", action="store_true",
                        help="instead: the cost of a kymograph and of controllers against the analytic wave "
                             "(benchmarks/actuation_cost.py)")
    args = parser.parse_args()
    if args.actuation:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from actuation_cost import report

        report("box", ["periods=10", *args.set], args.repeats)
        return
    scene = load_scene(NOMINAL, ["periods=20", *args.set])
    simulate(load_scene(NOMINAL, ["periods=1", *args.set]), "box")  # compile / load the numba cache
    times, result = [], None
    for _ in range(args.repeats):
        result = simulate(scene, "box")
        times.append(result.stats.wall_time_s)
    gait = measure_gait(result.trajectory, scene.period, scene.run.measure_periods)
    wall = statistics.median(times)
    stats = result.stats
    print(f"box solver, nominal crawler: N = {scene.numerics.N}, dt = {scene.numerics.dt:g}, "
          f"{scene.numerics.scheme}, {scene.run.periods:g} periods, {args.repeats} repeats")
    print(f"{'quantity':28s} {'value':>12s}")
    rows = [
        ("wall time, median [s]", wall),
        ("wall time, min / max [s]", f"{min(times):.3f} / {max(times):.3f}"),
        ("per period [ms]", 1e3 * wall / scene.run.periods),
        ("steps", stats.n_steps),
        ("per step [us]", 1e6 * wall / stats.n_steps),
        ("Newton iterations", stats.newton_iterations),
        ("per Newton iteration [us]", 1e6 * wall / stats.newton_iterations),
        ("stride [L/period]", gait.stride),
    ]
    for name, value in rows:
        text = value if isinstance(value, str) else (f"{value:12d}" if isinstance(value, int) else f"{value:12.4f}")
        print(f"{name:28s} {text:>12s}")


if __name__ == "__main__":
    main()
