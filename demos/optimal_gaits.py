"""The most efficient torque wave at each damping α~ (issue 14 §3), beside the nominal wave.

For each α~ of a small slice of the paper's damping axis (κ1 = 0), ``fem-rod optimize`` with the
spec demos/optimize/efficiency_vs_damping.toml (CMA-ES over Q~, n_w and the head's envelope
knot, mean muscle power <= 40) finds the most efficient limit cycle; the nominal wave (Q~ = 66,
n_w = 1, uniform envelope) is measured at the same α~. Does the optimum's n_w or its stride
direction change with damping?

Writes OUT/alpha_<a>.json (each run's history, resumable), OUT/optimal_gaits.json (the table)
and OUT/optimal_gaits.png. Usage:
    python demos/optimal_gaits.py [--alphas 0.1,0.3,1] [--budget 42] [--workers 2] [--out out/optimal_gaits]
"""
import argparse
import json
import tomllib
from pathlib import Path

SPEC = Path(__file__).parent / "optimize" / "efficiency_vs_damping.toml"


def main() -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fem_rod.protocols import measure_run
    from fem_rod.studies.optimize import run_optimization
    from fem_rod.studies.optimize_spec import optimize_spec_from_dict

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--alphas", default="0.1,0.3,1")
    parser.add_argument("--budget", type=int)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/optimal_gaits"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    template = tomllib.loads(SPEC.read_text())
    rows = []
    for alpha in [float(a) for a in args.alphas.split(",")]:
        data = dict(template, set=dict(template["set"], alpha=alpha))
        if args.budget:
            data["budget"] = args.budget
        spec = optimize_spec_from_dict(data, SPEC.parent, f"alpha_{alpha:g}", str(SPEC))
        report = run_optimization(spec, args.out / f"alpha_{alpha:g}.json", workers=args.workers, progress=False)
        best = report.history.best()
        nominal = measure_run(spec.scene_at({p.name: p.start for p in spec.parameters}), "box").data
        best_run = measure_run(spec.scene_at(best.parameters), "box").data
        row = {"alpha": alpha, "evaluations": len(report.history.evaluations),
               "failed": sum(e.status != "completed" for e in report.history.evaluations),
               "best": best.parameters, "efficiency": best.objective, "muscle_power": best.constraints["muscle_power"],
               "stride": best_run["stride"], "nominal_efficiency": nominal["efficiency"],
               "nominal_stride": nominal["stride"], "nominal_muscle_power": nominal["muscle_power"]}
        rows.append(row)
        print(f"alpha = {alpha:g}: best efficiency {row['efficiency']:.4g} (nominal wave {row['nominal_efficiency']:.4g})"
              f" at " + ", ".join(f"{k} = {v:.4g}" for k, v in best.parameters.items())
              + f"; stride {row['stride']:+.4g} (nominal {row['nominal_stride']:+.4g}); muscle power "
              f"{row['muscle_power']:.3g}; {row['evaluations']} evaluations, {row['failed']} failed", flush=True)
    (args.out / "optimal_gaits.json").write_text(json.dumps(rows, indent=1))
    alphas = [r["alpha"] for r in rows]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
    axes[0, 0].plot(alphas, [r["efficiency"] for r in rows], "o-", label="optimal wave")
    axes[0, 0].plot(alphas, [r["nominal_efficiency"] for r in rows], "s--", label="nominal wave")
    axes[0, 0].set_ylabel("efficiency η")
    axes[0, 0].legend()
    axes[0, 1].plot(alphas, [r["stride"] for r in rows], "o-", label="optimal wave")
    axes[0, 1].plot(alphas, [r["nominal_stride"] for r in rows], "s--", label="nominal wave")
    axes[0, 1].axhline(0, color="k", lw=0.5)
    axes[0, 1].set_ylabel("signed stride")
    axes[1, 0].plot(alphas, [r["best"]["n_w"] for r in rows], "o-")
    axes[1, 0].set_ylabel("optimal n_w")
    axes[1, 1].plot(alphas, [r["best"]["Q"] for r in rows], "o-", label="Q~")
    axes[1, 1].plot(alphas, [100 * r["best"]["actuation.envelope[1]"] for r in rows], "^-", label="100 × head knot")
    axes[1, 1].set_ylabel("optimal amplitude")
    axes[1, 1].legend()
    for ax in axes.flat:
        ax.set_xscale("log")
    for ax in axes[1]:
        ax.set_xlabel("α~")
    fig.suptitle("most efficient torque wave (muscle power ≤ 40) against damping, κ1 = 0")
    fig.tight_layout()
    fig.savefig(args.out / "optimal_gaits.png", dpi=120)
    print("table:", args.out / "optimal_gaits.json", "figure:", args.out / "optimal_gaits.png")


if __name__ == "__main__":   # the evaluation workers are spawned: they re-import this file
    main()
