"""The front door, ``make demo`` (``fem-rod demo``): one crawler, both solvers, numbers and pictures.

What it does, for the paper's nominal crawler (``demos/scenes/nominal.toml``,
docs/theory/steady_states.md#theory-paper-studies) or any dynamic scene given:

1. runs the scene with the **FEniCSx** mixed finite-element solver (docs/theory/fem.md#theory-fem:
   the UFL weak form of ``forms/planar_rod.py``, PETSc SNES Newton) and with the
   paper's **box method** (docs/theory/box_method.md#theory-box), on the same nodes and time steps;
2. prints the paper's observables (docs/theory/rod.md#theory-observables) of both runs, side by side, and their
   relative gap ``|fem - box| / |box|``: the cross-check of the two solvers;
3. writes into ``OUT`` the FEM run's ParaView series (``vtk/body.pvd``), an
   animation (``body.gif``), the gait figure (``gait.png``), both runs' result
   archives and a ``README.txt`` saying what each file is, and names them.

:func:`run` is all of it; ``fem-rod demo`` (:mod:`fem_rod.cli.demo`) calls it, and a test on a 2-period scene.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING


if TYPE_CHECKING:                # the solvers load when the demo runs, not when the CLI starts
    from fem_rod.protocols import Measurement
    from fem_rod.scene.model import Scene

NOMINAL = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "nominal.toml"
SOLVERS = {"fem": "FEniCSx mixed FEM, SNES", "box": "the paper's box method"}
FIRST_RUN = {"fem": "FFCx compiles the weak form on a machine's first run, a few seconds",
             "box": "numba compiles the kernels on a machine's first run, 15-20 s"}
OBSERVABLES = {"stride": "stride (L/T)", "efficiency": "efficiency", "shape_ratio": "shape ratio"}
FRAMES_PER_PERIOD = 10            # enough to follow the wave; the GIF plays a period in half a second
VTK_SAMPLES_PER_PERIOD = 25
EXIT_SOLVER_FAILED = 3


def run(scene_file: Path | str = NOMINAL, out: Path | None = None, periods: float | None = None,
        overrides: list[str] = (), frames: int | None = None, camera: str = "follow") -> int:
    """The demo of ``scene_file`` into ``out`` (default ``out/<scene name>``); 0 when both runs completed,
    :data:`EXIT_SOLVER_FAILED` when one did not (what it computed is kept)."""
    from fem_rod.io.output import check_output_dir
    from fem_rod.io.results import write_result
    from fem_rod.io.vtk import write_pvd
    from fem_rod.protocols import measure_run
    from fem_rod.scene import SceneError
    from fem_rod.io.scenes import load_scene
    from fem_rod.viz.animate import start_animation
    from fem_rod.viz.figures import gait_figure

    started = time.perf_counter()
    overrides = list(overrides) + ([] if periods is None else [f"periods={periods}"])
    scene = load_scene(scene_file, overrides)
    if scene.run.mode != "dynamic" or scene.run.periods < 1:
        raise SceneError([f"run.mode = {scene.run.mode!r}, run.periods = {scene.run.periods:g}: the demo measures "
                          f"a gait, so it needs a dynamic run of at least one period (allowed: periods >= 1)"],
                         str(scene_file))
    out = check_output_dir(out or Path("out") / scene.name)   # before any solve (fem_rod.io.output)
    out.mkdir(parents=True, exist_ok=True)
    n = scene.numerics
    print(f"fem_rod demo: scene {scene.name!r} ({scene.description or scene_file})")
    print(f"  {scene.run.periods:g} periods from rest, N = {n.N} nodes, dt = {n.dt:g} = T/{scene.period / n.dt:.4g}, "
          f"{n.scheme}; observables over the last {scene.run.measure_periods} periods (docs/theory/rod.md#theory-observables)")

    # 1. Both solvers on the same scene. The animation of the FEM run renders in
    #    another process (and core) while the box method runs.
    runs: dict[str, Measurement] = {}
    rendering = None
    frames = frames or max(2, round(FRAMES_PER_PERIOD * scene.run.periods))
    for step, solver in enumerate(SOLVERS, start=1):
        print(f"[{step}/4] {solver}: {SOLVERS[solver]} ({FIRST_RUN[solver]}) ...", flush=True)
        measured = measure_run(scene, solver, progress=sys.stderr.isatty())
        result = measured.result
        if not result.completed or measured.gait is None:
            write_result(out / f"result_{solver}.npz", scene, result.trajectory, solver=solver,
                         status=result.status, message=result.message, stats=result.stats.as_dict(), metrics=measured.data)
            reason = result.message or "the gait needs a dynamic run of at least one period"
            print(f"fem-rod demo: the {solver} run gave no gait: {reason}; what it computed is in "
                  f"{out / f'result_{solver}.npz'}", file=sys.stderr)
            if rendering is not None:
                rendering.wait()
            return EXIT_SOLVER_FAILED
        stats = measured.result.stats
        print(f"      {stats.n_steps} steps, {stats.newton_iterations} Newton iterations, "
              f"{stats.wall_time_s:.1f} s (set-up {stats.setup_time_s:.1f} s)")
        runs[solver] = measured
        if solver == "fem":
            rendering = start_animation(measured.result.trajectory, scene, out / "body.gif", frames=frames,
                                        camera=camera, title=f"{scene.name} · FEM")

    # 2. The cross-check.
    print()
    print(format_table(runs))
    print()

    # 3. Files: the FEM run's ParaView series, both runs' archives and observables.
    print("[3/4] ParaView series and result files ...", flush=True)
    tick = time.perf_counter()
    fem = runs["fem"].result
    samples_per_period = max(1, round(scene.period / (n.dt * n.output_every)))
    for stale in (out / "vtk").glob("body_*.vtp"):       # an earlier, longer demo's
        stale.unlink()
    every = max(1, round(samples_per_period / VTK_SAMPLES_PER_PERIOD))
    pvd = write_pvd(out / "vtk", fem.trajectory, scene, every=every)
    for solver, measured in runs.items():
        result = measured.result
        write_result(out / f"result_{solver}.npz", scene, result.trajectory, solver=solver, status=result.status,
                     message=result.message, stats=result.stats.as_dict(), metrics=measured.data)
    (out / "summary.json").write_text(json.dumps({"runs": {k: m.data for k, m in runs.items()},
                                                  "relative_gap": relative_gaps(runs)}, indent=1))
    print(f"      {time.perf_counter() - tick:.1f} s")

    # 4. Pictures of the FEM run.
    print("[4/4] gait figure and animation of the FEM run ...", flush=True)
    tick = time.perf_counter()
    data = runs["fem"].data
    gait_figure(fem.trajectory, scene, out / "gait.png", runs["fem"].gait,
                title=f"{scene.name}, FEM: stride {data['stride']:+.4f} L/T, efficiency {_number(data['efficiency'])}"
                      f", shape ratio {_number(data['shape_ratio'])}")
    rendering.wait()
    (out / "README.txt").write_text(readme_text(scene, runs, out, pvd, frames, camera))
    print(f"      {frames} frames, {time.perf_counter() - tick:.1f} s more")

    print(f"done in {time.perf_counter() - started:.0f} s. Files in {out}/:")
    for name, what in files(out, pvd).items():
        print(f"  {name:14s} {what}")
    return 0


def relative_gaps(runs: dict[str, Measurement]) -> dict[str, float | None]:
    """``|fem - box| / |box|`` of each observable (None where one is undefined)."""
    gaps = {}
    for key in OBSERVABLES:
        fem, box = runs["fem"].data[key], runs["box"].data[key]
        gaps[key] = None if fem is None or box is None or box == 0 else abs(fem - box) / abs(box)
    return gaps


def _number(value, spec: str = ".3g") -> str:
    return "n/a" if value is None else format(value, spec)


def format_table(runs: dict[str, Measurement]) -> str:
    head = f"{'solver':34s}" + "".join(f"{label:>14s}" for label in OBSERVABLES.values()) + f"{'wall time (s)':>15s}"
    lines = [head]
    for solver, measured in runs.items():
        data = measured.data
        lines.append(f"{solver + '  ' + SOLVERS[solver]:34s}{_number(data['stride'], '+.5f'):>14s}"
                     f"{_number(data['efficiency'], '.4g'):>14s}{_number(data['shape_ratio'], '.4g'):>14s}"
                     f"{data['wall_time_s']:>15.1f}")
    gaps = relative_gaps(runs)
    lines.append(f"{'relative gap |fem - box| / |box|':34s}"
                 + "".join(f"{_number(None if g is None else 100 * g, '.2g') + ' %':>14s}" for g in gaps.values()))
    lines.append("(wall times include FFCx's and numba's compilation on a machine's first run)")
    return "\n".join(lines)


def files(out: Path, pvd: Path) -> dict[str, str]:
    return {
        str(pvd.relative_to(out)): f"ParaView time series of the FEM run: paraview {pvd}",
        "body.gif": "animation of the FEM run (any browser or image viewer)",
        "gait.png": "gait figure: trajectory, body shapes, kymographs",
        "README.txt": "what each file is, and how to open the .pvd in ParaView",
    }


def readme_text(scene: Scene, runs: dict[str, Measurement], out: Path, pvd: Path, frames: int,
                camera: str) -> str:
    n = scene.numerics
    return f"""fem_rod demo: scene {scene.name!r}, written by `fem-rod demo` ({time.strftime('%Y-%m-%d %H:%M')})

{scene.run.periods:g} periods from rest with both solvers, N = {n.N} nodes, dt = {n.dt:g}, {n.scheme};
observables over the last {scene.run.measure_periods} periods (docs/theory/rod.md#theory-observables).
Time unit L/c; period T = {scene.period:g}.

{format_table(runs)}

A stride is positive when the body moves the way the torque wave travels (tail to head).

Files
  {str(pvd.relative_to(out)):17s} the FEM run's body over time for ParaView: one polyline (.vtp) per sample,
                    {VTK_SAMPLES_PER_PERIOD} a period, with point data curvature, Omega, moment, tension, velocity,
                    friction (ground force), torque, strain, radius and s (arc length from the tail).
  body.gif          animation of the FEM run, {frames} frames, camera '{camera}' (from above; obliquely in 3D): the body
                    coloured by its curvature, a dot on the head, the centre of mass's path (grey: the
                    whole run, black: so far), the ground with a grid (its spacing is written in the picture).
  gait.png          gait figure of the FEM run: trajectory (head, tail, centre of mass, a dot at the start
                    of each period), the body over the last period moving with the mean velocity, and
                    the kymographs of curvature and ground force over the last period.
  result_fem.npz    the recorded runs (fem_rod.io.results.read_result); `fem-rod animate FILE`
  result_box.npz    redraws the pictures of either (options: --frames, --camera)
  summary.json      both runs' observables, as `fem-rod run --json` prints them, and their gaps
  README.txt        this file

Open the .pvd in ParaView (5.9 or later)
  1. paraview {pvd.relative_to(out)}      (from this folder; or File > Open, choose body.pvd, then Apply)
  2. Filters > Alphabetical > Tube, Radius {scene.body.radius:g} (the body's radius), Apply: a tube
     instead of a line.
  3. In the toolbar, colour by "curvature" (or tension, friction, ...).
  4. Press Play (the green arrow): the time steps are the run's times in units of L/c.
"""
