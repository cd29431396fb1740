"""Seconds per frame of the animation (fem_rod.viz.animate), nominal crawler, 800 × 600 GIF.

Runs the box solver for the trajectory (not timed), then renders it repeatedly in
this process with each camera and prints, per camera, the median over repeats of
the median time per frame (move the body, render, map to the GIF palette) and of
the all-in time per frame (set-up and writing the file included).
Run: ``python benchmarks/bench_animate.py [--frames 120] [--repeats 3]``.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from fem_rod.viz.animate import CAMERAS, WINDOW_SIZE, render_movie

NOMINAL = Path(__file__).resolve().parents[1] / "demos" / "scenes" / "nominal.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    scene = load_scene(NOMINAL, ["periods=6"])
    traj = simulate(scene, "box").trajectory
    print(f"animation of the nominal crawler: {args.frames} frames, {WINDOW_SIZE[0]} × {WINDOW_SIZE[1]}, "
          f"GIF, {args.repeats} repeats")
    print(f"{'camera':8s} {'per frame [s]':>14s} {'all-in per frame [s]':>21s} {'file [MB]':>10s}")
    with tempfile.TemporaryDirectory() as scratch:
        for camera in CAMERAS:
            per_frame, all_in = [], []
            path = Path(scratch) / f"{camera}.gif"
            for _ in range(args.repeats):
                started = time.perf_counter()
                stats = render_movie(traj, scene, path, frames=args.frames, camera=camera)
                all_in.append((time.perf_counter() - started) / len(stats.frame_s))
                per_frame.append(statistics.median(stats.frame_s))
            print(f"{camera:8s} {statistics.median(per_frame):14.3f} {statistics.median(all_in):21.3f} "
                  f"{path.stat().st_size / 1e6:10.2f}")


if __name__ == "__main__":
    main()
