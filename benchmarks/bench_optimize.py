"""Cost of one exact gradient of the limit cycle against one steady solve and against finite differences.

Nominal crawler (box solver, steady protocol). Times, as medians over repeats in this process
(numba compiled first, not timed): one steady solve (shooting from rest, ``periodic_steady_state``);
one exact gradient of every observable with respect to α~, Q~, EI~, κ1, κ2, n_w given that cycle
(``cycle_sensitivities``: Newton polish, monodromy, parameter columns, tangent trajectories); and
central finite differences of the same six parameters (12 steady solves, each warm-started from the
base cycle: the cheapest honest FD). Prints the ratios.
Run: ``python benchmarks/bench_optimize.py [--N 50] [--repeats 3]``.
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from fem_rod.io.scenes import load_scene
from fem_rod.studies.parameters import resolve_parameter
from fem_rod.studies.sensitivity import cycle_sensitivities
from fem_rod.protocols.steady import periodic_steady_state

NOMINAL = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "nominal.toml"
PARAMETERS = ["alpha", "Q", "EI", "kappa1", "kappa2", "n_w"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--N", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scene = load_scene(NOMINAL, [f"N={args.N}"])
    steady = periodic_steady_state(scene)       # compiles the kernels
    cycle_sensitivities(scene, PARAMETERS, steady=steady)
    times = {"steady": [], "gradient": [], "finite differences": []}
    for _ in range(args.repeats):
        started = time.perf_counter()
        steady = periodic_steady_state(scene)
        times["steady"].append(time.perf_counter() - started)
        started = time.perf_counter()
        cycle_sensitivities(scene, PARAMETERS, steady=steady)
        times["gradient"].append(time.perf_counter() - started)
        started = time.perf_counter()
        for name in PARAMETERS:
            parameter = resolve_parameter(name, scene)
            value = parameter.value(scene)
            h = 1e-5 * max(abs(value), 1.0)
            for sign in (1, -1):
                periodic_steady_state(parameter.set(scene, value + sign * h), start=steady.state)
        times["finite differences"].append(time.perf_counter() - started)
    medians = {k: statistics.median(v) for k, v in times.items()}
    print(f"nominal crawler, N = {args.N}, {len(PARAMETERS)} parameters ({', '.join(PARAMETERS)}), "
          f"medians of {args.repeats}:")
    for name, value in medians.items():
        print(f"  {name:20s} {value:7.2f} s   ({value / medians['steady']:.2f} x one steady solve)")
    print(f"  gradient / finite differences: {medians['gradient'] / medians['finite differences']:.2f}")


if __name__ == "__main__":
    main()
