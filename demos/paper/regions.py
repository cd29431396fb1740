"""The four regions of the (α~, κ1) plane and their gaits (docs/theory/steady_states.md#theory-paper-studies; the paper's gait figure).

For each region point: trajectory, body shapes in the frame moving with v̄, the
Ω_b(s, t) kymograph and the F_e·t_v̄(s, t) kymograph; one figure per protocol,
plus an overview table. Writes out/paper/gaits_{finite,steady}.png and
regions.json. Usage: python demos/paper/regions.py [--out DIR]
"""
import argparse
from pathlib import Path

from fem_rod.paper import studies as paper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/paper"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    paper.measure_regions(args.out)
    print("written:", args.out / "regions.json", *(args.out / f"gaits_{p}.png" for p in paper.PROTOCOLS))


if __name__ == "__main__":
    main()
