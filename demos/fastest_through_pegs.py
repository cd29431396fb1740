"""The fastest gait through a peg array of a given spacing (issue 14 §3), beside the nominal wave.

``fem-rod optimize`` with demos/optimize/fastest_through_pegs.toml (CMA-ES over n_w and Q~, finite runs
among hexagonal pegs, box solver) at each spacing asked for; the nominal wave (n_w = 1, Q~ = 66) is run
at the same spacing with the same numerics. Writes OUT/spacing_<s>.json (each run's history,
resumable) and OUT/fastest_through_pegs.json (the table). Usage:
    python demos/fastest_through_pegs.py [--spacings 0.25] [--budget 36] [--workers 2] [--out out/fastest_through_pegs]
"""
import argparse
import json
import tomllib
from pathlib import Path

SPEC = Path(__file__).parent / "optimize" / "fastest_through_pegs.toml"


def main() -> None:
    from fem_rod.protocols import measure_run
    from fem_rod.studies.optimize import run_optimization
    from fem_rod.studies.optimize_spec import optimize_spec_from_dict

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--spacings", default="0.25")
    parser.add_argument("--budget", type=int)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/fastest_through_pegs"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    template = tomllib.loads(SPEC.read_text())
    rows = []
    for spacing in [float(s) for s in args.spacings.split(",")]:
        data = dict(template, set=dict(template["set"], peg_spacing=spacing))
        if args.budget:
            data["budget"] = args.budget
        spec = optimize_spec_from_dict(data, SPEC.parent, f"spacing_{spacing:g}", str(SPEC))
        report = run_optimization(spec, args.out / f"spacing_{spacing:g}.json", workers=args.workers, progress=False)
        best = report.history.best()
        nominal_scene, best_scene = spec.scene_at({"n_w": 1.0, "Q": 66.0}), spec.scene_at(best.parameters)
        nominal = measure_run(nominal_scene, spec.solver).data
        best_run = measure_run(best_scene, spec.solver).data
        # the same two gaits at half the time step: how much of the difference the numerics decide
        halved = [measure_run(scene.model_copy(update={"numerics": scene.numerics.model_copy(
            update={"dt": scene.numerics.dt / 2})}), spec.solver).data for scene in (nominal_scene, best_scene)]
        row = {"spacing": spacing, "evaluations": len(report.history.evaluations),
               "failed": sum(e.status != "completed" for e in report.history.evaluations), "best": best.parameters,
               "speed": best_run["speed"], "stride": best_run["stride"], "nominal_speed": nominal["speed"],
               "nominal_stride": nominal["stride"], "stride_per_period": best_run["stride_per_period"],
               "nominal_stride_per_period": nominal["stride_per_period"], "half_dt_stride": halved[1]["stride"],
               "half_dt_speed": halved[1]["speed"], "half_dt_nominal_stride": halved[0]["stride"],
               "half_dt_nominal_speed": halved[0]["speed"], "wall_time_s": report.wall_time_s}
        rows.append(row)
        print(f"spacing = {spacing:g} L: best speed {row['speed']:.4g} (nominal wave {row['nominal_speed']:.4g}) at "
              + ", ".join(f"{k} = {v:.4g}" for k, v in best.parameters.items())
              + f"; stride {row['stride']:+.4g} (nominal {row['nominal_stride']:+.4g}); {row['evaluations']} "
              f"evaluations, {row['failed']} failed, {report.wall_time_s:.0f} s; at dt/2: best speed "
              f"{row['half_dt_speed']:.4g}, stride {row['half_dt_stride']:+.4g}, nominal speed "
              f"{row['half_dt_nominal_speed']:.4g}, stride {row['half_dt_nominal_stride']:+.4g}", flush=True)
    (args.out / "fastest_through_pegs.json").write_text(json.dumps(rows, indent=1))
    print("table:", args.out / "fastest_through_pegs.json")


if __name__ == "__main__":   # the evaluation workers are spawned: they re-import this file
    main()
