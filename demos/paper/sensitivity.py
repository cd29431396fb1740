"""Sensitivity of the stride to ±50 % in κ2 (μ_n), Q~ and EI~ around the four regions (docs/theory/steady_states.md#theory-paper-studies).

Both protocols; bars of the relative change of the signed stride, and on the steady panel the
exact elasticities at each region's limit cycle (docs/sensitivities.md) as the linear prediction
±0.5 × elasticity of each bar. Writes
out/paper/sensitivity.png and the sweep files sensitivity_{kappa2,Q,EI}.nc (axes
protocol × α~ × κ1 × parameter). Usage: python demos/paper/sensitivity.py [--out DIR] [--workers N]
"""
import argparse
from pathlib import Path

from fem_rod.paper import studies as paper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/paper"))
    parser.add_argument("--workers", type=int)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    datasets = {name: paper.run(spec, args.workers, progress=False)
                for name, spec in paper.sensitivity_specs(args.out).items()}
    for protocol, regions in paper.sensitivity_triples(datasets).items():
        for label, parameters in regions.items():
            for name, triple in parameters.items():
                print(f"{protocol:6s} ({label}) {name:6s} strides at -50 %, 0, +50 %: "
                      + ", ".join(f"{v:+.5g}" for v in triple))
    elasticities = paper.region_elasticities()
    for label, values in elasticities.items():
        print(f"steady ({label}) exact elasticities of the stride: "
              + ", ".join(f"{name} {value:+.4g}" for name, value in values.items()))
    print("figure:", paper.plot_sensitivity(datasets, args.out / "sensitivity.png", elasticities))


if __name__ == "__main__":   # the sweep workers are spawned: they re-import this file
    main()
