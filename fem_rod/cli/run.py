"""``fem-rod run``: one scene, one run.

``run`` checks everything before the solve: the scene, the options, the solver's
minimum N, and ``--out`` (a folder that can be written, holding no other run's
files: :mod:`fem_rod.io.output`). It never throws a finished result away: if
writing fails at the end, the summary is printed anyway, the message names the
path, and the results go to a fallback file (exit code 3). Ctrl-C stops after
the step under way, saves the checkpoint (with ``--out``) and says where it
stopped (exit code 130); the same command then resumes.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from fem_rod.cli.common import (EXIT_INTERRUPTED, EXIT_SOLVER_FAILED, add_set_option, flag_given, flags_needing,
                                load_from_args)
from fem_rod.cli.options import number
from fem_rod.cli.options import path as path_option
from fem_rod.scene.model import Run

CHECKPOINT = "checkpoint.npz"


def register(sub) -> None:
    run = sub.add_parser("run", help="simulate a scene and print its observables")
    run.add_argument("scene", help="scene TOML file")
    run.add_argument("--solver", default="box", choices=["box", "fem"])
    run.add_argument("--periods", type=number(float, field=Run.model_fields["periods"]),
                     help="run this many periods (overrides run.periods)")
    run.add_argument("--protocol", choices=["finite", "steady"],
                     help="finite run from rest, or the periodic steady state (limit cycle by shooting; "
                          "run.periods is then the transient that starts it)")
    add_set_option(run)
    run.add_argument("--sensitivities", metavar="NAMES",
                     help="with --protocol steady: comma-separated parameters (--set names, dotted keys of numeric "
                          "fields, envelope knots actuation.envelope[k]) whose exact derivatives and elasticities "
                          "at the limit cycle go into the output (docs/sensitivities.md)")
    run.add_argument("--out", type=path_option, help="folder for result.npz and periods.csv (one run per folder)")
    run.add_argument("--overwrite", action="store_true",
                     help="with --out: delete another run's files in the folder first (only fem-rod's own files)")
    run.add_argument("--vtk", action="store_true", help="also write a ParaView time series to OUT/vtk/body.pvd")
    run.add_argument("--vtk-every", type=number(int, ge=1, le=10 ** 7), metavar="K",
                     help="with --vtk: write every K-th recorded sample (K >= 1; default 1)")
    run.add_argument("--checkpoint-every", type=number(float, gt=0, le=1e7), metavar="SECONDS",
                     help="with --out: save OUT/checkpoint.npz this often (default 30); a rerun continues from it")
    run.add_argument("--restart", action="store_true", help="with --out: ignore an existing checkpoint")
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout (strict JSON: null, "
                                                         "never NaN)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--log-steps", action="store_true",
                     help="print every nonlinear solve (time, step, iterations, converged reason) to stderr")
    run.set_defaults(handler=_run)



def _run(args) -> int:
    from fem_rod.io.output import check_output_dir, claim_run_folder, folder_lock
    from fem_rod.scene.text import scene_to_toml
    from fem_rod.scene import SceneError
    from fem_rod.solvers.base import node_problems

    scene = load_from_args(args)
    problems = node_problems(scene, args.solver)
    if args.solver == "fem" and importlib.util.find_spec("dolfinx") is None:
        problems.append(f"--solver fem needs DOLFINx, which this Python ({sys.executable}) does not have; "
                        "use --solver box, or the environment scripts/bootstrap.sh makes")
    problems += flags_needing(args, "out", ("vtk", "overwrite", "restart", "checkpoint_every"),
                              "the files go to that folder")
    problems += flags_needing(args, "vtk", ("vtk_every",), "it thins the VTK series")
    if scene.run.protocol == "steady":   # the shooting keeps no checkpoint and logs no steps
        problems += [f"--{flag.replace('_', '-')} with the steady protocol: the limit cycle is searched without "
                     f"checkpoints or a step log (use --protocol finite)"
                     for flag in ("restart", "checkpoint_every", "log_steps") if flag_given(args, flag)]
    if args.vtk:
        from fem_rod.validation.resources import output_problems

        problems += output_problems(scene, args.vtk_every or 1)
    if args.sensitivities is not None:
        problems += _sensitivity_problems(args, scene)
    if problems:
        raise SceneError(problems, "command line")
    if args.out is None:
        return _run_into(args, scene, None)
    check_output_dir(args.out)
    with folder_lock(args.out):
        for line in claim_run_folder(args.out, scene_to_toml(scene), args.solver, overwrite=args.overwrite):
            print(f"fem-rod: {line}", file=sys.stderr)
        checkpoint = args.out / CHECKPOINT
        if args.restart and checkpoint.exists():
            checkpoint.unlink()
        return _run_into(args, scene, checkpoint)


def _run_into(args, scene, checkpoint) -> int:
    """The run itself, its outputs (``--out``: ``checkpoint`` is then the folder's) and its summary."""
    from fem_rod.io.results import json_text
    from fem_rod.protocols import measure_run
    from fem_rod.report import format_summary
    from fem_rod.simulation import RunInterrupted

    progress = not args.quiet and not args.json and not args.log_steps
    try:
        measured = measure_run(scene, args.solver, progress=progress, log_steps=args.log_steps,
                               checkpoint=checkpoint, checkpoint_interval_s=args.checkpoint_every or 30.0)
    except RunInterrupted as stop:
        where = (f"the run is saved in {stop.checkpoint}; run the same command again to resume" if stop.checkpoint
                 else "nothing was saved" + ("" if args.out else " (give --out DIR to make a run resumable)"))
        print(f"fem-rod: interrupted at t = {stop.time:.6g} (step {stop.done} of {stop.total}); {where}",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        saved = "nothing was saved" if checkpoint is None or not checkpoint.exists() else \
            f"the last checkpoint is {checkpoint}; run the same command again to resume from it"
        print(f"fem-rod: interrupted; {saved}", file=sys.stderr)
        return EXIT_INTERRUPTED
    result, data = measured.result, measured.data
    sensitivity_error = None
    if args.sensitivities is not None:
        sensitivity_error = _add_sensitivities(args, scene, measured)
    write_error = None
    if args.out is not None:
        write_error = _write_outputs(args, scene, measured)
    print(json_text(data) if args.json else format_summary(data))
    if write_error is not None:
        print(f"fem-rod: {write_error}", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    if not result.completed:
        print(f"fem-rod: run failed: {result.message}" + (f"; results so far are in {args.out}" if args.out else ""),
              file=sys.stderr)
        return EXIT_SOLVER_FAILED
    if sensitivity_error is not None:
        print(f"fem-rod: sensitivities failed: {sensitivity_error}", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    return 0


def _sensitivity_names(args) -> list[str]:
    return [name.strip() for name in args.sensitivities.split(",") if name.strip()]


def _sensitivity_problems(args, scene) -> list[str]:
    """What is wrong with ``--sensitivities`` (before any solve)."""
    from fem_rod.scene import SceneError
    from fem_rod.studies.parameters import resolve_parameters

    problems = []
    if scene.run.protocol != "steady":
        problems.append("--sensitivities needs the periodic steady state: add --protocol steady "
                        "(or run.protocol = \"steady\" in the scene)")
    if scene.dim != 2:
        problems.append(f"--sensitivities: implemented for planar scenes only (dim = {scene.dim})")
    if getattr(scene, "environment", None) is not None:
        problems.append("--sensitivities: not implemented for scenes with an [environment] table yet")
    try:
        resolve_parameters(_sensitivity_names(args), scene)
    except SceneError as exc:
        problems += [f"--sensitivities: {line}" for line in exc.problems]
    return problems


def _add_sensitivities(args, scene, measured) -> str | None:
    """Put the ``sensitivities`` object into the summary; the reason when they could not be computed."""
    from fem_rod.solvers.base import StepFailure
    from fem_rod.studies.sensitivity import SensitivityError, cycle_sensitivities

    data = measured.data
    data["sensitivities"] = None
    if measured.steady is None or not measured.steady.converged:
        return "the limit cycle did not converge"
    try:
        sensitivities = cycle_sensitivities(scene, _sensitivity_names(args), args.solver, steady=measured.steady)
    except (SensitivityError, StepFailure) as exc:   # a failed solve of the linearisation: exit 3, named
        return str(exc)
    data["sensitivities"] = sensitivities.to_dict()
    data["sensitivity_cycle_residual"] = sensitivities.cycle_residual
    data["sensitivity_wall_time_s"] = sensitivities.wall_time_s
    return None


def _write_outputs(args, scene, measured) -> str | None:
    """Write result.npz, periods.csv and the VTK series; on an OS error, the results go to a fallback file.

    Returns None when all went to ``--out``, else the message naming the failed path and the fallback.
    """
    from fem_rod.io.output import rescue_path
    from fem_rod.io.results import write_period_csv, write_result

    result, gait, data = measured.result, measured.gait, measured.data
    out = args.out

    def write_npz(path: Path) -> Path:
        return write_result(path, scene, result.trajectory, solver=result.solver, status=result.status,
                            message=result.message, stats=result.stats.as_dict(), metrics=data)

    target = out / "result.npz"
    try:
        write_npz(target)
        if gait is not None:
            target = out / "periods.csv"
            write_period_csv(target, gait.per_period, scene.scales)
        if args.vtk:
            from fem_rod.io.output import clear_run_files
            from fem_rod.io.vtk import write_pvd

            target = out / "vtk"
            clear_run_files([target] if target.is_dir() else [])   # no frames of an earlier series left over
            data["vtk"] = str(write_pvd(target, result.trajectory, scene, every=args.vtk_every or 1))
        data["out"] = str(out)
        return None
    except OSError as exc:
        failed = exc.filename or target
        reason = exc.strerror or str(exc)
    data["out"] = None
    data["write_error"] = f"{failed}: {reason}"
    rescue = rescue_path(scene.name, ".npz", avoid=out)
    if rescue is not None:
        try:
            write_npz(rescue)
        except OSError:
            rescue = None
    data["rescued_to"] = None if rescue is None else str(rescue)
    kept = (f"the results were saved to {rescue} instead (read it with fem-rod animate, or "
            f"fem_rod.io.results.read_result)" if rescue is not None
            else "no fallback location could be written either; the summary printed is all that is kept")
    return f"could not write the results to {failed}: {reason}; {kept}"
