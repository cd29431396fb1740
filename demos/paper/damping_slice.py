"""The damping slice at κ1 = 0 (docs/theory/steady_states.md#theory-paper-studies): stride, efficiency and shape ratio against α~.

Both protocols (finite run of 20 periods from rest; periodic steady state), in one
sweep file with a protocol axis. Writes out/paper/damping_slice.png and
damping_slice.nc; rerunning resumes. Usage:
python demos/paper/damping_slice.py [--out DIR] [--points 20] [--workers N]
"""
import argparse
from pathlib import Path

from fem_rod.paper import studies as paper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/paper"))
    parser.add_argument("--points", type=int, default=20)
    parser.add_argument("--workers", type=int)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    ds = paper.run(paper.damping_slice_spec(args.out, args.points), args.workers)
    for protocol in ds.protocol.values:
        part = ds.sel(protocol=protocol)
        print(f"{protocol}:")
        for a, lam, eta, ratio in zip(part.alpha.values, part.stride.values, part.efficiency.values,
                                      part.shape_ratio.values):
            print(f"  alpha {a:9.4g}  stride {lam:+.5f}  efficiency {eta:.3e}  shape ratio {ratio:.3f}")
    print("figure:", paper.plot_damping_slice(ds, args.out / "damping_slice.png"))


if __name__ == "__main__":   # the sweep workers are spawned: they re-import this file
    main()
