"""Wall time per period of the environment scenes against the flat ground (issue 12 §7), both solvers.

Rows: the nominal crawler on flat ground; among pegs (peg_array: hexagonal lattice, spacing 0.25 L)
with about 10, 100, 1000 and 10000 pegs (the lattice's region grows around the body's path, so
the pegs the body meets are the same few); on a slope; swimming (resistive-force medium).
Each run is ``--periods`` periods; the table gives the median over ``--repeats`` of the wall time
per period, its ratio to the flat run of the same solver, and the stride. Targets: box ≤ 2×,
FEM ≤ 3× flat, and flat in the peg count (the cKDTree index: only the pegs near the body are
evaluated). The first run of each scene (not timed) compiles the kernels and forms.

Run: ``python benchmarks/bench_environments.py [--solvers box fem] [--periods 4] [--repeats 3]``.

The peg-count table (issue 24: resources bounded in total), ``--peg-table``: the box solver on
peg_array with about 1e1 … 1e6 pegs (and flat ground), each one ``fem-rod run --json`` in its own
process, run once untimed (numba's cache) and then measured: the run's wall time per period (its
``wall_time_s``, set-up included), the process's peak resident memory (``ru_maxrss`` of the child)
and the resource estimate of :mod:`fem_rod.validation.resources` beside it. Measured (box, N = 50,
dt = T/50, 20 periods, one run each, 2026-12-25, on the shared 2-core machine while a test process
ran beside it: the times move by a factor of 2 between runs; an earlier run at a lower load gave
0.040–0.050 s a period for 90 to 99 544 pegs, 0.063 flat)::

    pegs        s/period  peak MB  estimate MB    stride  touched
    flat           0.060      212          335   -0.6931        -
    12             0.134      231          335   -0.6936        4
    90             0.132      215          335   -0.6948       10
    986            0.107      215          336   -0.7008       28
    10044          0.121      217          341   -0.7454       80
    99544          0.124      243          395   -0.7463       89
    946128         0.124      462          906   -0.7463       89

The time per period is flat in the peg count (the k-d tree: only the pegs near the body are
evaluated); the set-up (expanding the lattice, the index, the overlap and penetration checks)
is about 2 s at 10⁶ pegs. The peak stays under the estimate, and at 10⁶ pegs over 20 periods
under the 2 GB budget (0.46 GB; the run JSON's obstacle report holds only the 89 pegs touched).
``python benchmarks/bench_environments.py --peg-table [--peg-periods 20]``.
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
PEG_TABLE_COUNTS = (10, 100, 1000, 10_000, 100_000, 950_000)
CLI = "import sys; from fem_rod.cli import main; sys.exit(main())"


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


def peg_table(periods: float) -> None:
    """The peg-count table of the module docstring, each row in a fresh interpreter (its own peak)."""
    import subprocess
    import sys
    import tempfile

    import tomli_w

    from fem_rod.validation.resources import BASE_BYTES, memory_estimate

    print(f"box solver, {periods:g} periods a run, one process a row")
    print(f"{'pegs':10s} {'s/period':>9s} {'peak MB':>8s} {'estimate MB':>12s} {'stride':>9s} {'touched':>8s}")
    rows = [("flat", SCENES / "nominal.toml")] + [(count, peg_scene(count)) for count in PEG_TABLE_COUNTS]
    with tempfile.TemporaryDirectory() as folder:
        for label, source in rows:
            if isinstance(source, dict):
                path = Path(folder) / f"{source['name']}.toml"
                path.write_text(tomli_w.dumps(source))
            else:
                path = source
            # one untimed run first (numba's cache); then the measured one, in a process of its own
            subprocess.run([sys.executable, "-c", CLI, "run", str(path), "--set", "periods=0.2"],
                           capture_output=True, check=False)
            data, peak = _measured_row(path, periods)
            scene = load_scene(path, [f"periods={periods!r}"])
            estimate = (BASE_BYTES + sum(memory_estimate(scene).values())) / 1e6
            obstacles = data.get("obstacles") or {}
            pegs = obstacles.get("count", label)
            print(f"{pegs!s:10s} {data['wall_time_s'] / periods:9.3f} {peak:8.0f} {estimate:12.0f} "
                  f"{data['stride']:+9.4f} {obstacles.get('touched', '-')!s:>8s}")


def _measured_row(path: Path, periods: float) -> tuple[dict, float]:
    """One measured run in a fresh child (``fork`` of a small launcher, so ``ru_maxrss`` is that run's)."""
    import json
    import os
    import sys

    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:   # the child: becomes the run
        os.close(read)
        os.dup2(write, 1)
        os.execv(sys.executable, [sys.executable, "-c", CLI, "run", str(path), "--set", f"periods={periods!r}",
                                  "--json"])
    os.close(write)
    with os.fdopen(read) as stream:
        out = stream.read()
    _, status, usage = os.wait4(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{path}: exit {os.waitstatus_to_exitcode(status)}")
    return json.loads(out), usage.ru_maxrss / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--solvers", nargs="+", default=["box", "fem"], choices=["box", "fem"])
    parser.add_argument("--periods", type=float, default=4.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--peg-table", action="store_true", help="the peg-count table: time and peak memory, "
                                                                 "1e1 … 1e6 pegs (box)")
    parser.add_argument("--peg-periods", type=float, default=20.0, help="periods a run of the peg-count table")
    args = parser.parse_args()
    if args.peg_table:
        peg_table(args.peg_periods)
        return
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
