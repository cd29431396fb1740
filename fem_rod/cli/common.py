"""Pieces shared by the subcommands: exit codes, ``--set``, scene loading."""
from __future__ import annotations

EXIT_INTERNAL_ERROR = 1      # a bug: the message says so; --debug shows the traceback
EXIT_BAD_INPUT = 2           # nothing was run
EXIT_SOLVER_FAILED = 3       # the run did not finish as asked; what was computed is kept
EXIT_INTERRUPTED = 130       # Ctrl-C; rerunning the same command resumes where that is possible

SET_HELP = ("override a scene value. A short name is a dimensionless group or numerics value of docs/theory/rod.md#theory-groups "
            "(alpha, EI, EA, GJ, Q, n_w, kappa1, kappa2, eps_v, N, dt, scheme, periods, protocol, dim) or of "
            "the environment (slope in degrees; C_t, C_n of a resistive-force medium, which giving them adds), in "
            "units of L, m, c and L/c whatever the file's units; a dotted key (body.EA, numerics.dt, ground.eps_v) is "
            "the file's own key in the file's units (seconds, m/s in an SI file). VALUE is TOML; 'none' removes "
            "the key (--set ground.kappa1=none, --set ground=none). Give each field once")


def add_set_option(parser) -> None:
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=SET_HELP)


def load_from_args(args):
    """The scene of ``args.scene`` with ``--set`` (and ``--periods``, ``--protocol``, if present) applied."""
    from fem_rod.io.scenes import load_scene

    overrides = list(args.set)
    if getattr(args, "periods", None) is not None:
        overrides.append(f"periods={args.periods!r}")
    if getattr(args, "protocol", None) is not None:
        overrides.append(f'protocol="{args.protocol}"')
    return load_scene(args.scene, overrides)


def refuse_flags(problems: list[str]) -> None:
    """A contradictory or meaningless combination of options: refused before any work (exit code 2)."""
    if problems:
        from fem_rod.scene import SceneError

        raise SceneError(problems, "command line")


def flag_given(args, name: str) -> bool:
    """Whether the option ``name`` (its attribute) was given: options whose default matters are None by default."""
    value = getattr(args, name, None)
    return value not in (None, False, [])


def flags_needing(args, needed: str, names: tuple[str, ...], why: str) -> list[str]:
    """``--name needs --needed`` for each of ``names`` given without ``needed``."""
    if flag_given(args, needed):
        return []
    return [f"--{n.replace('_', '-')} needs --{needed.replace('_', '-')} ({why})" for n in names if flag_given(args, n)]


def flags_excluding(args, flag: str, names: tuple[str, ...], why: str) -> list[str]:
    """``--flag and --name together`` for each of ``names`` given with ``flag``."""
    if not flag_given(args, flag):
        return []
    return [f"--{flag.replace('_', '-')} and --{n.replace('_', '-')} together: {why}" for n in names
            if flag_given(args, n)]
