"""``fem-rod demo``: both solvers on the nominal crawler, a table and pictures (:mod:`fem_rod.demo`)."""
from __future__ import annotations

import argparse

from fem_rod.cli.options import number
from fem_rod.cli.options import path as path_option
from fem_rod.demo import FRAMES_PER_PERIOD, NOMINAL
from fem_rod.scene.model import Run


def register(sub) -> None:
    parser = sub.add_parser("demo", help="the nominal crawler with the FEM and the box solver: table, VTK, GIF, figure")
    add_arguments(parser)
    parser.set_defaults(handler=handle)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", nargs="?", type=path_option, default=NOMINAL, help="scene TOML file (default: nominal)")
    parser.add_argument("--out", type=path_option, help="output folder (default: out/<scene name>)")
    parser.add_argument("--periods", type=number(float, field=Run.model_fields["periods"]),
                        help="run this many periods (overrides run.periods)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a scene value, as in 'fem-rod run --set'")
    parser.add_argument("--frames", type=number(int, ge=2, le=100000),
                        help=f"animation frames (default: {FRAMES_PER_PERIOD} a period)")
    parser.add_argument("--camera", choices=("follow", "path"), default="follow",
                        help="animation camera: follow the body, or frame the whole path")


def handle(args: argparse.Namespace) -> int:
    from fem_rod.demo import run

    return run(args.scene, args.out, args.periods, args.set, args.frames, args.camera)


def main(argv: list[str] | None = None) -> int:
    """The demo as its own command (``python -m fem_rod.cli.demo``)."""
    parser = argparse.ArgumentParser(prog="fem-rod demo", description="one crawler, both solvers, numbers and pictures")
    add_arguments(parser)
    return handle(parser.parse_args(argv))
