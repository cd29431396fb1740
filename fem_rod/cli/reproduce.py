"""``fem-rod reproduce``: regenerate the data, figures and tables of docs/reproduction.md (issue 10 §6).

Runs the studies of :mod:`fem_rod.paper.reproduction` (all, or ``--only``), resuming
where the code is unchanged, then writes the report from the data files
(:mod:`fem_rod.paper.report`). ``--quick`` computes a small subset and
compares it with the committed reference numbers instead.

Exit codes: 0 done (``--quick``: the subset matches the reference), 1 ``--quick``
differs from the reference, 2 bad input (nothing was run: a contradictory or
meaningless combination of options, :func:`flag_problems`, or ``--report-only``
without the data), 3 a study left points pending or the report could not be
written after the studies ran (missing data), 130 interrupted (the finished
points are saved; run the same command again to resume).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from fem_rod.cli.common import EXIT_BAD_INPUT, EXIT_SOLVER_FAILED, flags_excluding, flags_needing, refuse_flags
from fem_rod.cli.options import number
from fem_rod.cli.options import path as path_option

EXIT_DIFFERS = 1
EXIT_INTERRUPTED = 130


def register(sub) -> None:
    # The studies load (xarray, the sweep engine) only when the command runs: every fem-rod call starts faster.
    parser = sub.add_parser(
        "reproduce", help="regenerate every table and figure of docs/reproduction.md from the code",
        description="Run the reproduction studies (resumable; a study whose data come from other code is "
                    "computed again), write the manifest, then the report's figures and tables from the data "
                    "files. --list names the studies.")
    parser.add_argument("--only", metavar="STUDY[,STUDY]", help="run only these studies (then write the report "
                                                                 "from all the data present)")
    parser.add_argument("--fresh", action="store_true", help="discard the selected studies' data and compute "
                                                              "them again even if the code is unchanged")
    parser.add_argument("--report-only", action="store_true", help="compute nothing: write the figures and the "
                                                                    "report from the data files as they are")
    parser.add_argument("--no-report", action="store_true", help="run the studies only")
    parser.add_argument("--quick", action="store_true", help="compute a small subset (3 slice points, coarse "
                                                              "numerics, box, both protocols; seconds) and "
                                                              "compare it with the committed reference numbers")
    parser.add_argument("--update-reference", action="store_true",
                        help="--quick: write the subset over the committed reference (when a change of the "
                             "numbers is meant; commit it with the reason)")
    parser.add_argument("--list", action="store_true", help="list the studies and the state of their data")
    parser.add_argument("--workers", type=number(int, ge=1, le=4096),
                        help="local worker processes for the sweeps (default: every core)")
    parser.add_argument("--data", type=path_option, help="data directory (default demos/reproduction/data)")
    parser.add_argument("--docs", type=path_option, help="where reproduction.md and figures/ go (default docs/)")
    parser.add_argument("--out", type=path_option,
                        help="--quick: where the subset's sweep file goes (default out/reproduction-quick)")
    parser.set_defaults(handler=_reproduce)


def _missing_extra(exc: ImportError) -> int:
    print(f"fem-rod: reproduce needs the sweep extra ({exc}); install it with pip install -e .[sweep]",
          file=sys.stderr)
    return EXIT_BAD_INPUT


def _log(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _reproduce(args) -> int:
    try:
        from fem_rod.paper import reproduction
    except ImportError as exc:   # the sweep extra (xarray, dask) is not installed
        return _missing_extra(exc)

    refuse_flags(flag_problems(args))
    args.data = args.data or reproduction.DEFAULT_DATA
    args.docs = args.docs or reproduction.DEFAULT_DOCS
    args.out = args.out or Path("out/reproduction-quick")
    if args.quick:
        return _quick(args)
    try:
        studies = reproduction.select(args.only.split(",") if args.only else None)
    except ValueError as exc:
        print(f"fem-rod: --only: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.list:
        return _list(args)
    status = 0
    if not args.report_only:
        started = time.perf_counter()
        summary = reproduction.RunSummary()
        try:
            reproduction.run_studies(studies, args.data, args.docs / "figures", args.workers, args.fresh, _log,
                                     summary)
        except KeyboardInterrupt:
            _print_summary(summary, time.perf_counter() - started)
            print("fem-rod: interrupted; the finished points are saved; run the same command again to resume",
                  file=sys.stderr)
            return EXIT_INTERRUPTED
        _print_summary(summary, time.perf_counter() - started)
        if not summary.complete:
            print("fem-rod: some studies left points pending (see above); run the same command again",
                  file=sys.stderr)
            status = EXIT_SOLVER_FAILED
    if args.no_report:
        return status
    return _report(args) or status


def flag_problems(args) -> list[str]:
    """Contradictory or meaningless combinations of reproduce's options (refused before any work)."""
    problems = flags_needing(args, "quick", ("update_reference", "out"), "they concern the quick subset; the full "
                                                                          "reproduction has no reference to update")
    problems += flags_excluding(args, "quick", ("only", "fresh", "report_only", "no_report", "list", "data", "docs"),
                                "--quick computes its own subset and compares it; it reads no study data and "
                                "writes no report")
    problems += flags_excluding(args, "report_only", ("fresh", "no_report", "only", "workers"),
                                "--report-only computes nothing")
    problems += flags_excluding(args, "list", ("fresh", "report_only", "no_report", "workers", "docs"),
                                "--list only shows the studies and the state of their data")
    return problems


def _report(args) -> int:
    from fem_rod.paper.report import MissingData, write_report

    try:
        written = write_report(args.data, args.docs, log=_log)
    except MissingData as exc:
        print(f"fem-rod: the report needs data that are not there yet:\n{exc}", file=sys.stderr)
        # --report-only was asked to draw from data that are not there: bad input, nothing was run
        return EXIT_BAD_INPUT if args.report_only else EXIT_SOLVER_FAILED
    _warn_other_code(args.data)
    failed = [check for check in written.checks if not check.holds]
    print(f"report: {written.path} ({len(written.checks)} statements checked against the data, "
          f"{len(failed)} do not hold); figures in {written.figures}", file=sys.stderr)
    for check in failed:
        print(f"  does not hold any more: {check.statement}", file=sys.stderr)
    return 0


def _warn_other_code(data: Path) -> None:
    from fem_rod.paper.reproduction import code_state, read_manifest

    fingerprint = code_state()["source_fingerprint"]
    stale = [name for name, entry in read_manifest(data)["studies"].items()
             if entry.get("source_fingerprint") != fingerprint]
    if stale:
        print(f"note: the data of {', '.join(stale)} were computed by other code than the current sources; "
              "`fem-rod reproduce` computes them again", file=sys.stderr)


def _quick(args) -> int:
    from fem_rod.paper.reproduction import QUICK_REFERENCE, run_quick

    problems = run_quick(args.out, workers=args.workers or 1, log=_log, update_reference=args.update_reference)
    if problems:
        print(f"fem-rod: the quick subset differs from {QUICK_REFERENCE}:", file=sys.stderr)
        for problem in problems:
            print(f"  {problem}", file=sys.stderr)
        return EXIT_DIFFERS
    print(f"quick subset: matches {QUICK_REFERENCE}", file=sys.stderr)
    return 0


def _list(args) -> int:
    from fem_rod.paper.reproduction import STUDIES, code_state, read_manifest

    manifest = read_manifest(args.data)
    fingerprint = code_state()["source_fingerprint"]
    for study in STUDIES:
        entry = manifest["studies"].get(study.name)
        if entry is None:
            state = "no data"
        else:
            code = "same code" if entry.get("source_fingerprint") == fingerprint else "OTHER CODE"
            state = f"{entry['status']}, {entry.get('points', '?')} points, {entry['wall_time_s']:.0f} s, {code}"
        print(f"{study.name:20s} {study.title}\n{'':20s} {state}; files: {', '.join(study.files)}")
    return 0


def _print_summary(summary, wall: float) -> None:
    print(f"{'study':20s} {'wall time':>10s} {'computed':>9s} {'points':>7s}  state", file=sys.stderr)
    for run in summary.runs:
        state = "complete" if run.complete else "incomplete"
        print(f"{run.name:20s} {run.wall_time_s:9.1f}s {run.computed:9d} {run.total:7d}  {state}"
              f"{' (recomputed)' if run.recomputed else ''}", file=sys.stderr)
    print(f"{'total':20s} {wall:9.1f}s", file=sys.stderr)
