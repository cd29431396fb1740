"""Command line ``fem-rod`` (see ``fem-rod --help``); one module per subcommand.

Exit codes (README): 0 done; 2 bad input, nothing was run; 3 the run did not
finish as asked (the solver failed, or its results could not be written where
asked: what was computed is kept, in ``--out`` or in the fallback file the
message names); 130 interrupted (Ctrl-C: the message says whether rerunning the
same command resumes; a SIGTERM, as a batch scheduler sends at a time limit, is
treated as Ctrl-C); 1 an internal error, which is a bug. No traceback is
shown unless ``--debug`` is given. Each subcommand module has
``register(subparsers)``; add new ones to :data:`SUBCOMMANDS`.
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import traceback

from fem_rod.cli.common import EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED

SUBCOMMANDS = ["fem_rod.cli.run", "fem_rod.cli.describe", "fem_rod.cli.sweep", "fem_rod.cli.animate", "fem_rod.cli.convergence",
               "fem_rod.cli.warm", "fem_rod.cli.demo", "fem_rod.cli.reproduce", "fem_rod.cli.optimize"]
DEBUG_HELP = "show Python tracebacks of errors (for bug reports)"
MEMORY_HELP = ("the memory budget of a run, GB (default: half the machine's memory, at most 16): a scene whose "
               "estimate (obstacles, samples, reports) exceeds it is refused before the solve")
OUTPUT_HELP = "the output budget of a run, GB (default 10): the ParaView series of --vtk"


def _add_budget_options(parser, default) -> None:
    from fem_rod.cli.options import number

    parser.add_argument("--max-memory", type=number(float, gt=0, le=1e6), metavar="GB", default=default,
                        help=MEMORY_HELP)
    parser.add_argument("--max-output", type=number(float, gt=0, le=1e6), metavar="GB", default=default,
                        help=OUTPUT_HELP)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fem-rod", description="Visco-elastic rods crawling on frictional ground",
        epilog="exit codes: 0 done, 2 bad input (nothing run), 3 the run did not finish (solver failed or results "
               "could not be written; what was computed is kept), 130 interrupted, 1 internal error (a bug)")
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    _add_budget_options(parser, None)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    for subparser in sub.choices.values():   # also accepted after the subcommand
        subparser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=DEBUG_HELP)
        _add_budget_options(subparser, argparse.SUPPRESS)
    return parser


def _terminate_as_interrupt(signum, frame) -> None:
    """SIGTERM stops a time loop at the end of its step (it saves), even where SIGINT is ignored (a
    background job of a script); elsewhere it goes through the SIGINT handler in force."""
    from fem_rod.simulation import stop_at_step_end

    if stop_at_step_end():
        return
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signal.SIGINT, frame)
    else:
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _terminate_as_interrupt)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:   # --help (0) or a usage error (2), already printed by argparse
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    debug = getattr(args, "debug", False)
    from fem_rod.io.files import InputFileError
    from fem_rod.scene import SceneError
    from fem_rod.validation.resources import limits

    try:
        with limits(memory_gb=getattr(args, "max_memory", None), output_gb=getattr(args, "max_output", None)):
            return args.handler(args)
    except (SceneError, InputFileError) as exc:
        if debug:
            traceback.print_exc()
        print(f"fem-rod: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print("fem-rod: interrupted; nothing more was saved", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:   # the reader of stdout went away (`fem-rod run ... | head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # noqa: BLE001 -- the last line of defence: a message, never a bare traceback
        if debug:
            traceback.print_exc()
        print(f"fem-rod: internal error ({type(exc).__name__}: {exc}); this is a bug: rerun with --debug for the "
              f"traceback and report it", file=sys.stderr)
        return EXIT_INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
