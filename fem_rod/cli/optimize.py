"""``fem-rod optimize SPEC``: the best gait under bounds and constraints (docs/optimisation.md).

Exit codes: 0 the optimiser stopped (its budget or its own test; failed evaluations are
recorded in the history, not fatal), 2 bad input (nothing was run: the spec, or a history file
of another optimisation), 130 interrupted (the history is saved; the same command resumes
without recomputing), 3 a worker process died or a file could not be written.
"""
from __future__ import annotations

import os
import sys
from concurrent.futures.process import BrokenProcessPool

from fem_rod.cli.common import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_SOLVER_FAILED, flags_excluding, refuse_flags
from fem_rod.cli.options import number, scheduler_address
from fem_rod.cli.options import path as path_option


def register(sub) -> None:
    parser = sub.add_parser("optimize", help="find the best gait of a scene (CMA-ES, Nelder-Mead, Powell, L-BFGS-B)",
                            description="Optimise an observable of a scene over bounded parameters (TOML spec, "
                                        "docs/optimisation.md). Every evaluation is saved in the history file; "
                                        "run the same command again to resume.")
    parser.add_argument("spec", type=path_option, help="optimisation spec TOML file")
    parser.add_argument("--out", type=path_option, help="history file (default: the spec's output)")
    parser.add_argument("--workers", type=number(int, ge=1, le=4096),
                        help="local worker processes for CMA-ES's generations (default: every core; 1 = serial)")
    parser.add_argument("--scheduler", metavar="ADDRESS", type=scheduler_address,
                        help="evaluate on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786")
    parser.add_argument("--overwrite", action="store_true", help="discard an existing history file and start again")
    parser.add_argument("--no-plots", action="store_true", help="write no convergence or landscape plot")
    parser.add_argument("--dry-run", action="store_true", help="validate the spec; run nothing")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(handler=_optimize)


def _optimize(args) -> int:
    from fem_rod.io.output import check_output_file
    from fem_rod.studies.executors import BackendError
    from fem_rod.studies.optimize import OptimizeReport, run_optimization
    from fem_rod.studies.optimize_spec import load_optimize_spec

    refuse_flags(flags_excluding(args, "dry_run", ("overwrite", "no_plots"), "a dry run computes and writes nothing")
                 + flags_excluding(args, "scheduler", ("workers",), "the Dask scheduler's workers evaluate the "
                                                                   "points, not local processes"))
    spec = load_optimize_spec(args.spec)
    output = args.out if args.out is not None else spec.output
    check_output_file(output, "the history file (--out or the spec's output)")
    workers = args.workers or os.cpu_count() or 1
    print(f"optimize {spec.name!r}: {spec.sense} {spec.objective} of scene {spec.base_scene.name!r} "
          f"({spec.solver}, {spec.protocol}) by {spec.method}, budget {spec.budget}", file=sys.stderr)
    for p in spec.parameters:
        print(f"  {p.name}: [{p.lower:g}, {p.upper:g}] {p.scale}, start {p.start:g}", file=sys.stderr)
    for c in spec.constraints:
        bounds = " and ".join(x for x in (f">= {c.min:g}" if c.min is not None else "",
                                          f"<= {c.max:g}" if c.max is not None else "") if x)
        print(f"  constraint: {c.observable} {bounds}", file=sys.stderr)
    if args.dry_run:
        print(f"  would write {output}", file=sys.stderr)
        return 0
    report = OptimizeReport()
    try:
        run_optimization(spec, output, workers=workers, scheduler=args.scheduler, overwrite=args.overwrite,
                         progress=not args.quiet, report=report, plots=not args.no_plots)
    except KeyboardInterrupt:
        print(f"fem-rod: interrupted after {report.computed} new evaluations; the history is saved in {output}; "
              f"run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BackendError as exc:
        print(f"fem-rod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenProcessPool as exc:
        print(f"fem-rod: a worker process died ({exc}); the history is saved in {output}; run the same command "
              f"again to resume", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    except OSError as exc:
        print(f"fem-rod: could not write {exc.filename or output}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    history = report.history
    best = history.best()
    failed = sum(e.status != "completed" for e in history.evaluations)
    print(f"{report.asked} evaluations asked: {report.computed} computed now, {report.reused} from the history; "
          f"{failed} failed; {report.stopped}; {report.wall_time_s:.1f} s")
    if best is None:
        print("no evaluation completed")
    else:
        shown = ", ".join(f"{k} = {v:.6g}" for k, v in best.parameters.items())
        constraints = "".join(f", {k} = {v:.6g}" for k, v in best.constraints.items() if v is not None)
        print(f"best: {spec.objective} = {best.objective:.6g} at {shown} (evaluation {best.index}{constraints})")
    for label, where in report.outputs.items():
        print(f"  {label}: {where}")
    return 0
