"""Wall time of the FEniCSx solver on the nominal crawler (20 periods), and where it goes.

For each time scheme, runs the nominal scene at the (N, dt) that the
refinement study found to give the stride to better than 1 % (see
docs/fem_solver.md), a few times, and prints: median wall time, time per step
and per Newton iteration, and the split between residual assembly, Jacobian
assembly, the rest of SNES (LU factorisation and solve, line search), the
Python around it, and sampling. Run: ``python benchmarks/bench_fem.py [--repeats 3]``; ``--actuation``:
the cost of a kymograph and of controllers against the analytic wave (``benchmarks/actuation_cost.py``).
"""
from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver

NOMINAL = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "nominal.toml"
# (scheme, N, steps per period): stride within 1 % of the refined limit (docs/fem_solver.md)
CASES = [("bdf2", 13, 25), ("backward_euler", 25, 50), ("bdf2", 50, 50)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--actuation", action="store_true",
                        help="instead: the cost of a kymograph and of controllers against the analytic wave "
                             "(benchmarks/actuation_cost.py)")
    args = parser.parse_args()
    if args.actuation:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from actuation_cost import report

        report("fem", ["periods=4", *args.set], args.repeats)
        return
    header = (f"{'scheme':15s} {'N':>4s} {'dt':>7s} {'wall [s]':>9s} {'min-max':>13s} {'step [ms]':>10s} "
              f"{'iter [ms]':>10s} {'residual':>9s} {'jacobian':>9s} {'snes rest':>10s} {'python':>7s} "
              f"{'sample':>7s} {'stride':>10s}")
    print("FEM solver, nominal crawler, 20 periods; shares of the wall time")
    print(header)
    for scheme, n_nodes, per_period in CASES:
        overrides = [f"scheme={scheme}", f"N={n_nodes}", f"dt={1.0 / per_period}", "periods=20", *args.set]
        scene = load_scene(NOMINAL, overrides)
        simulate(load_scene(NOMINAL, overrides + ["periods=1"]), "fem")   # JIT-compile the forms once
        walls, runs = [], []
        for _ in range(args.repeats):
            solver = make_solver("fem", scene)
            result = simulate(scene, solver)
            walls.append(result.stats.wall_time_s)
            runs.append((result, solver.timers))
        wall = statistics.median(walls)
        result, timers = runs[walls.index(wall)] if wall in walls else runs[0]
        total = result.stats.wall_time_s
        snes_rest = timers["snes"] - timers["residual"] - timers["jacobian"]
        python = total - timers["snes"] - timers["sample"]
        share = lambda seconds: f"{100 * seconds / total:8.0f}%"  # noqa: E731
        stride = measure_gait(result.trajectory, scene.period, scene.run.measure_periods).stride
        print(f"{scheme:15s} {n_nodes:4d} {scene.numerics.dt:7.4f} {wall:9.3f} "
              f"{min(walls):6.3f}-{max(walls):6.3f} {1e3 * total / result.stats.n_steps:10.3f} "
              f"{1e3 * total / result.stats.newton_iterations:10.3f} {share(timers['residual'])} "
              f"{share(timers['jacobian'])} {share(snes_rest):>10s} {share(python):>7s} {share(timers['sample']):>7s} "
              f"{stride:10.6f}")


if __name__ == "__main__":
    main()
