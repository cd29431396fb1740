"""``fem-rod animate RESULT``: a GIF/MP4 of the body (pyvista, off-screen) and PNG figures.

The result file is read by the guarded reader (a damaged, partial or foreign
file is refused with exit code 2); a failed run's result is drawn, with a
warning that it stops where the solver failed. ``--out`` must end in .gif or
.mp4 and its folder must be writable (it is created if missing); an animation
that was not written is reported as an error, never as a file.
"""
from __future__ import annotations

import sys
from pathlib import Path

from fem_rod.cli.common import EXIT_SOLVER_FAILED, flags_excluding, refuse_flags
from fem_rod.cli.options import number
from fem_rod.cli.options import path as path_option

MOVIE_SUFFIXES = (".gif", ".mp4")


def register(sub) -> None:
    parser = sub.add_parser("animate", help="render a result file: animation (GIF/MP4) and gait figure (PNG)")
    parser.add_argument("result", type=path_option, help="result.npz written by 'fem-rod run --out'")
    parser.add_argument("--out", type=path_option, help="animation file (.gif or .mp4); default body.gif next to the result")
    parser.add_argument("--frames", type=number(int, ge=1, le=100000),
                        help="about this many frames, spread over the run (>= 1; default 120)")
    parser.add_argument("--fps", type=number(int, ge=1, le=1000), help="frames per second (>= 1; default 20)")
    parser.add_argument("--camera", choices=["follow", "path"],
                        help="follow the body, or frame the whole path with a fixed camera")
    parser.add_argument("--no-animation", action="store_true", help="only the PNG figure")
    parser.set_defaults(handler=_animate)


def _animate(args) -> int:
    from fem_rod.io.output import check_output_dir, check_output_file
    from fem_rod.io.results import read_result
    from fem_rod.viz.figures import gait_figure

    refuse_flags(flags_excluding(args, "no_animation", ("out", "frames", "fps", "camera"),
                                 "they set the animation that --no-animation leaves out"))
    scene, traj, attrs = read_result(args.result)
    folder = args.result.parent
    movie = None
    if not args.no_animation:
        movie = check_output_file(args.out or folder / "body.gif", "--out", MOVIE_SUFFIXES)
    check_output_dir(folder, "the folder of the result (gait.png goes there)")
    if attrs["status"] != "completed":
        print(f"fem-rod: warning: {args.result} is the result of a run that {attrs['status']}"
              f"{': ' + attrs['message'] if attrs['message'] else ''}; the pictures stop where it stopped",
              file=sys.stderr)
    if scene.run.mode == "static" or traj.t[-1] - traj.t[0] < scene.period:
        print("figure: skipped (the gait figure needs a dynamic run of at least one period)")
    else:
        print(f"figure: {gait_figure(traj, scene, folder / 'gait.png')}")
    if movie is not None:
        from fem_rod.viz.animate import animate

        movie.parent.mkdir(parents=True, exist_ok=True)
        try:
            written = animate(traj, scene, movie, frames=args.frames or 120, fps=args.fps or 20,
                              camera=args.camera or "follow")
        except RuntimeError as exc:   # the renderer (a subprocess) failed
            print(f"fem-rod: {exc}", file=sys.stderr)
            return EXIT_SOLVER_FAILED
        if not Path(written).is_file() or Path(written).stat().st_size == 0:
            print(f"fem-rod: the animation {written} was not written", file=sys.stderr)
            return EXIT_SOLVER_FAILED
        print(f"animation: {written}")
    return 0
