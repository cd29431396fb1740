"""``fem-rod sweep SPEC``: a scene over a grid of parameters, resumable, in parallel (docs/sweeps.md).

Exit codes: 0 every point is recorded (failed points are results too: they are
listed, with their reasons, and kept in the file), 2 bad input (nothing was
run), 130 interrupted, 3 a worker process died or the file could not be written
(in these cases the finished points are saved, to the sweep file or to the
fallback file the message names; run the same command again to resume).
"""
from __future__ import annotations

import os
import sys
from concurrent.futures.process import BrokenProcessPool

from fem_rod.cli.common import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_SOLVER_FAILED, flags_excluding, refuse_flags
from fem_rod.cli.options import number, scheduler_address
from fem_rod.cli.options import path as path_option

EXIT_WORKER_DIED = EXIT_SOLVER_FAILED
SHOWN_PROBLEMS = 10


def register(sub) -> None:
    sweep = sub.add_parser("sweep", help="run a scene over a grid of parameters into a netCDF file",
                           description="Run a scene over the grid of a sweep spec (TOML). Finished points are "
                                       "saved as they come; run the same command again to resume.")
    sweep.add_argument("spec", type=path_option, help="sweep spec TOML file (see docs/sweeps.md)")
    sweep.add_argument("--out", type=path_option, help="sweep file (default: the spec's output)")
    sweep.add_argument("--workers", type=number(int, ge=1, le=4096),
                       help="local worker processes (default: every core; 1 = serial)")
    sweep.add_argument("--scheduler", metavar="ADDRESS", type=scheduler_address,
                       help="run on a Dask distributed scheduler, e.g. tcp://127.0.0.1:8786")
    sweep.add_argument("--retry-failed", action="store_true", help="compute failed and errored points again")
    sweep.add_argument("--overwrite", action="store_true", help="discard an existing sweep file and start again")
    sweep.add_argument("--save-interval", type=number(float, ge=0, le=1e7), metavar="SECONDS",
                       help="save the file at most this often while points finish (default 5; 0: after every point)")
    sweep.add_argument("--dry-run", action="store_true", help="validate the spec and show the grid; run nothing")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=_sweep)


def _sweep(args) -> int:
    from fem_rod.studies.executors import BackendError, describe_backend
    from fem_rod.studies.sweep import SweepReport, run_sweep
    from fem_rod.studies.sweep_spec import load_sweep_spec
    from fem_rod.studies.sweep_store import SweepFileError, SweepWriteError

    from fem_rod.io.output import check_output_file

    refuse_flags(flags_excluding(args, "dry_run", ("overwrite", "retry_failed", "save_interval"),
                                 "a dry run computes and writes nothing")
                 + flags_excluding(args, "overwrite", ("retry_failed",), "--overwrite discards every point, "
                                                                      "so none is left to retry")
                 + flags_excluding(args, "scheduler", ("workers",), "the Dask scheduler's workers compute the "
                                                                   "points, not local processes"))
    spec = load_sweep_spec(args.spec)
    output = args.out if args.out is not None else spec.output
    check_output_file(output, "the sweep file (--out or the spec's output)")
    if output.exists() and not output.is_file():
        raise SweepFileError(output, "is not a regular file")
    workers = args.workers or _cores()
    print(f"sweep {spec.name!r}: {spec.size} points of scene {spec.base_scene.name!r}, solver {spec.solver}, "
          f"protocol {spec.protocol}", file=sys.stderr)
    for axis in spec.axes:
        print(f"  {axis.describe()}", file=sys.stderr)
    print(f"  validated: {spec.checked}", file=sys.stderr)
    if args.dry_run:
        print(f"  would write {output} on {describe_backend(workers, args.scheduler)}", file=sys.stderr)
        return 0
    report = SweepReport(output, spec.size, 0)
    try:
        run_sweep(spec, output, workers=workers, scheduler=args.scheduler, retry_failed=args.retry_failed,
                  overwrite=args.overwrite, progress=not args.quiet, save_interval_s=5.0 if args.save_interval is None else args.save_interval,
                  report=report)
    except KeyboardInterrupt:
        print(f"fem-rod: interrupted after {report.computed} new points; the finished ones are saved in "
              f"{output}; run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BackendError as exc:
        print(f"fem-rod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenProcessPool as exc:
        print(f"fem-rod: a worker process died ({exc}); the finished points are saved in {output}; run the "
              f"same command again to resume", file=sys.stderr)
        return EXIT_WORKER_DIED
    except SweepWriteError as exc:
        print(f"fem-rod: {exc}", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    _print_report(report)
    return 0


def _print_report(report) -> None:
    counts = report.counts
    print(f"{report.total} points: {report.already_done} already in the file, {report.computed} computed now "
          f"in {report.wall_time_s:.1f} s; {counts['completed']} completed, {counts['failed']} failed, "
          f"{counts['error']} errors, {counts['pending']} pending; results in {report.output}")
    for label, status, message in report.problems[:SHOWN_PROBLEMS]:
        print(f"  {status} at {label}: {message}")
    if len(report.problems) > SHOWN_PROBLEMS:
        print(f"  ... and {len(report.problems) - SHOWN_PROBLEMS} more (see the status and message variables)")


def _cores() -> int:
    return os.cpu_count() or 1
