# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Two environment studies: crawling uphill, and the same gait crawling and swimming
#
# The results users ask for first (docs/environment.md):
#
# 1. **Uphill speed against the slope angle, up to the angle where it fails.** The nominal
#    crawler (`demos/scenes/slope.toml`: EI~ 13, Q~ 66, κ2 7.8, κ1 0, α~ 0.1, gravity
#    g~ = 15.6 so that μ_n = 0.5) on a ground tilted by φ. At this low damping it crawls tail
#    first, towards -x, so the scene puts uphill at -x. Gravity's in-plane part g~ sin φ pulls
#    it back; with κ1 = 0 nothing resists sliding along the body except the lateral friction on
#    its bends.
# 2. **The same gait crawling and swimming.** The nominal gait on the paper's ground against the
#    same gait in a resistive-force medium (`demos/scenes/swimming_rft.toml`: Lighthill's
#    coefficients for μ~ = 2, C_t = 5.72, C_n = 9.32), on both solvers.
#
# Run: `.venv/bin/python demos/environment_studies.py [--fem]` (box only unless `--fem`: the FEM
# adds its column to the second table). Each run is 20 periods; the stride is the mean over
# the last 4 (L per period; negative = towards -x).

# +
import argparse
import time
from pathlib import Path

from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

SCENES = Path(__file__).resolve().parent / "scenes"
SLOPES = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0)


def run(scene_name, overrides=(), solver="box"):
    scene = load_scene(SCENES / f"{scene_name}.toml", list(overrides))
    started = time.perf_counter()
    result = simulate(scene, solver)
    wall = time.perf_counter() - started
    if not result.completed:
        return None, wall
    return measure_gait(result.trajectory, scene.period, scene.run.measure_periods), wall


def uphill_table():
    print("uphill crawling (slope.toml, box): uphill speed = -stride (L per period, + = uphill)")
    print(f"{'slope (deg)':>12} {'uphill speed':>13} {'efficiency':>11}")
    for slope in SLOPES:
        gait, _ = run("slope", [f"slope={slope}"])
        verdict = "" if gait.stride < 0 else "   slides back: fails"
        print(f"{slope:12.2f} {-gait.stride:13.4f} {gait.efficiency:11.5f}{verdict}")


def swim_and_crawl_table(solvers):
    print("\nthe nominal gait crawling and swimming")
    print(f"{'environment':>32} {'solver':>6} {'stride':>9} {'speed':>8} {'efficiency':>11} {'wall (s)':>9}")
    for label, scene_name in (("ground (nominal.toml)", "nominal"), ("RFT medium (swimming_rft.toml)",
                                                                     "swimming_rft")):
        for solver in solvers:
            gait, wall = run(scene_name, solver=solver)
            print(f"{label:>32} {solver:>6} {gait.stride:9.5f} {gait.speed:8.5f} {gait.efficiency:11.3g} {wall:9.2f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fem", action="store_true", help="also run the FEM in the second table")
    args = parser.parse_args()
    uphill_table()
    swim_and_crawl_table(("box", "fem") if args.fem else ("box",))
# -
