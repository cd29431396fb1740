"""The 40 × 40 maps of stride and shape ratio over α~ ∈ [1e-2, 1e2] (log) × κ1 ∈ [0, 1] (docs/theory/steady_states.md#theory-paper-studies).

Both protocols in one sweep file (map.nc, a protocol axis); the four regions of
demos/paper/regions.py are marked. Writes out/paper/maps.png and maps_log_stride.png;
rerunning resumes. The finite map takes about 9 minutes on 2 cores, the steady one 12.
Usage: python demos/paper/maps.py [--points 40] [--protocols finite,steady] [--out DIR]
"""
import argparse
from pathlib import Path

from fem_rod.paper import studies as paper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/paper"))
    parser.add_argument("--points", type=int, default=40)
    parser.add_argument("--protocols", default="finite,steady")
    parser.add_argument("--workers", type=int)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    ds = paper.run(paper.map_spec(args.out, args.points, protocols=args.protocols.split(",")), args.workers)
    for protocol in ds.protocol.values:
        part = ds.sel(protocol=protocol)
        stride = part.stride.values
        print(f"{protocol}: stride min {stride.min():+.4f}, max {stride.max():+.4f}; positive at "
              f"{(stride > 0).sum()} of {stride.size} points; not steady at {(part.steady.values < 1).sum()}")
    print("figures:", paper.plot_maps(ds, args.out / "maps.png"), paper.plot_log_maps(ds, args.out / "maps_log_stride.png"))


if __name__ == "__main__":   # the sweep workers are spawned: they re-import this file
    main()
