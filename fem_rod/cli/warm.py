"""``fem-rod warm SCENE...``: compile the solvers' kernels and forms for these scenes (set-up does it)."""
from __future__ import annotations

from fem_rod.cli.options import choice_list, number

SOLVERS = ("box", "fem")


def register(sub) -> None:
    parser = sub.add_parser("warm", help="compile the numba kernels and FEM forms the given scenes need "
                                         "(caches: __pycache__ beside the sources, ~/.cache/fenics)")
    parser.add_argument("scenes", nargs="+", help="scene TOML files")
    parser.add_argument("--solvers", type=choice_list(SOLVERS), default=list(SOLVERS),
                        help="comma-separated solvers (default box,fem)")
    parser.add_argument("--workers", type=number(int, ge=1, le=4096), default=2, help="worker processes (default 2)")
    parser.set_defaults(handler=_warm)


def _warm(args) -> int:
    from fem_rod.warm import warm

    seconds = warm(args.scenes, tuple(args.solvers), workers=args.workers)
    print(f"warm: {len(args.scenes)} scenes in {seconds:.1f} s")
    return 0
