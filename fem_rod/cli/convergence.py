"""``fem-rod convergence SCENE``: refine N and dt, print errors and orders, plot error against run time.

Every option is checked before any run: the levels are numbers (and each one resolves
the forcing, :mod:`fem_rod.validation.resolution`), ``--head-time`` lies within the run,
``--out`` is a writable folder. The folder's ``runs/`` cache belongs to one study
(the scene and the head time, kept in ``study.json`` beside it): a cache of another study
is refused unless ``--overwrite`` clears it, so no level of another scene is reused.
"""
from __future__ import annotations

import csv
import json
import sys
from dataclasses import asdict
from pathlib import Path

from fem_rod.cli.common import EXIT_INTERRUPTED, EXIT_SOLVER_FAILED, add_set_option, load_from_args
from fem_rod.cli.options import choice_list, head_time_problems, increasing_problems, level_problems, number, number_list
from fem_rod.cli.options import path as path_option
from fem_rod.scene.model import Run

SCHEMES = ("backward_euler", "bdf2")


def register(sub) -> None:
    parser = sub.add_parser("convergence", help="mesh/step refinement study with a work-precision plot")
    parser.add_argument("scene")
    parser.add_argument("--solver", default="both", choices=["box", "fem", "both"])
    parser.add_argument("--schemes", type=choice_list(SCHEMES), default=list(SCHEMES),
                        help="comma-separated time schemes")
    parser.add_argument("--nodes", type=number_list(int, ge=3, le=20000), default=[13, 25, 49, 97],
                        help="comma-separated N (nodes), coarse to fine")
    parser.add_argument("--steps-per-period", type=number_list(float, gt=0, le=1e7), default=[25.0, 50.0, 100.0, 200.0],
                        help="comma-separated steps per period, coarse to fine")
    parser.add_argument("--periods", type=number(float, field=Run.model_fields["periods"]),
                        help="run this many periods (overrides run.periods)")
    parser.add_argument("--head-time", type=number(float, gt=0, le=1e9),
                        help="time of the head-position quantity, within the run (default: one period)")
    add_set_option(parser)
    parser.add_argument("--out", type=path_option, default=Path("out/convergence"),
                        help="directory for runs/ (resume cache), convergence.csv and work_precision.png")
    parser.add_argument("--overwrite", action="store_true", help="clear a runs/ cache made for another study")
    parser.add_argument("--quiet", action="store_true")
    parser.set_defaults(handler=_convergence)


def _convergence(args) -> int:
    from fem_rod.io.files import InputFileError, read_json
    from fem_rod.io.output import OutputPathError, check_output_dir
    from fem_rod.io.results import json_text
    from fem_rod.scene.text import scene_to_toml
    from fem_rod.scene import SceneError
    from fem_rod.solvers.base import node_problems
    from fem_rod.studies.convergence import format_table, run_study, table, work_precision

    scene = load_from_args(args)
    nodes = args.nodes
    steps = [scene.period / float(v) for v in args.steps_per_period]
    solvers = ["box", "fem"] if args.solver == "both" else [args.solver]
    problems = []
    if len(nodes) < 3 or len(steps) < 3:
        problems.append("give at least three levels in --nodes and --steps-per-period (orders need three)")
    problems += increasing_problems("--nodes", nodes) + increasing_problems("--steps-per-period", args.steps_per_period)
    for solver in solvers:
        for n in sorted(set(nodes)):
            level = scene.model_copy(update={"numerics": scene.numerics.model_copy(update={"N": n})})
            problems += [f"--nodes {n}: {p}" for p in node_problems(level, solver)]
    problems += level_problems(scene, nodes, steps)
    problems += head_time_problems(args.head_time, scene.duration)
    if problems:
        raise SceneError(problems, "command line")
    check_output_dir(args.out)
    identity = {"scene": scene_to_toml(scene), "head_time": args.head_time if args.head_time is not None
                else scene.period}
    marker = args.out / "study.json"
    if marker.is_file() or (args.out / "runs").is_dir():
        try:
            stored = read_json(marker, "convergence study marker") if marker.is_file() else None
        except InputFileError:
            stored = None   # unreadable: another study's, or none (refused below without --overwrite)
        if stored != identity:
            if not args.overwrite:
                raise OutputPathError(args.out, "--out holds the runs/ cache of another convergence study (another "
                                                "scene or head time, or an unmarked one); use another --out, or "
                                                "--overwrite to clear runs/")
            for cached in (args.out / "runs").glob("*.json"):
                cached.unlink()
            print(f"fem-rod: --overwrite: cleared {args.out / 'runs'}", file=sys.stderr)
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(json.dumps(identity))
    try:
        sequences, levels = run_study(scene, solvers, args.schemes, nodes, steps, args.out, args.head_time,
                                      progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"fem-rod: interrupted; the levels finished so far are cached in {args.out / 'runs'}: run the same "
              f"command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    rows = table(sequences, levels)
    print(format_table(rows))
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "convergence.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(asdict(rows[0])))
        writer.writeheader()
        writer.writerows(asdict(row) for row in rows)
    (args.out / "convergence.json").write_text(json_text([asdict(row) for row in rows], indent=1))
    plot = work_precision(sequences, levels, args.out / "work_precision.png")
    print(f"table: {args.out / 'convergence.csv'}; plot: {plot}")
    failed = [level for level in levels.values() if level.status != "completed"]
    if failed:   # a level that failed leaves its sequences' errors and orders undefined: not done as asked
        named = "; ".join(f"{lv.solver} {lv.scheme} N = {lv.N} dt = {lv.dt:.4g}" for lv in failed[:5])
        print(f"fem-rod: {len(failed)} of {len(levels)} levels failed ({named}); their rows are kept in the table "
              f"as failed", file=sys.stderr)
        return EXIT_SOLVER_FAILED
    return 0
