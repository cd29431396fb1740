# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Driving the crawler with a kymograph (actuation from data, docs/actuation.md §4)
#
# A measured curvature kymograph (C. elegans tracking data, say) is a table a(s, t). This
# demo makes one from a *different* wave than the nominal one (1.5 waves on the body, a
# preferred curvature of amplitude 4/L with an envelope rising towards the head), samples it
# on a coarse grid (21 points along the body, 16 per period), writes it to a file in each
# format (CSV, NPZ, netCDF-3) and drives the nominal crawler with it. The stride it gives is
# the source wave's stride to the splines' interpolation error (fourth order: halving both
# grid spacings divides the error by about 16).
# Run it with `.venv/bin/python demos/kymograph_crawler.py` (about 15 s).

# +
import os
import tempfile
from pathlib import Path

import numpy as np

from fem_rod.protocols import measure_run
from fem_rod.io.scenes import load_scene

N_W, AMPLITUDE = 1.5, 4.0
ENVELOPE = [[0.0, 0.5], [1.0, 1.0]]
BASE = {"units": "dimensionless", "body": {"EI": 13.0, "alpha": 0.1},
        "ground": {"kappa1": 0.0, "kappa2": 7.8, "eps_v": 1e-3},
        "numerics": {"N": 50, "dt": 0.01}, "run": {"periods": 6, "measure_periods": 2}}


def source(s, t):
    """The wave the kymograph is made from: κ0 = A e(s) cos 2π n_w (s - t), e linear 0.5 → 1."""
    envelope = np.interp(s, [0.0, 1.0], [0.5, 1.0])
    return AMPLITUDE * envelope[None, :] * np.cos(2 * np.pi * N_W * (s[None, :] - t[:, None]))


def write_table(folder: Path, points: int, per_period: int, suffix: str) -> Path:
    period = 1.0 / N_W
    s, t = np.linspace(0.0, 1.0, points), np.linspace(0.0, period, per_period + 1)   # one period, periodic
    a = source(s, t)
    path = folder / f"kymograph_{points}x{per_period}.{suffix}"
    if suffix == "npz":
        np.savez(path, s=s, t=t, a=a)
    elif suffix == "csv":
        rows = ["t\\s," + ",".join(f"{v:.17g}" for v in s)]
        rows += [f"{ti:.17g}," + ",".join(f"{v:.17g}" for v in row) for ti, row in zip(t, a)]
        path.write_text("\n".join(rows) + "\n")
    else:
        from scipy.io import netcdf_file

        with netcdf_file(path, "w") as handle:
            handle.createDimension("t", t.size)
            handle.createDimension("s", s.size)
            for name, dims, values in (("s", ("s",), s), ("t", ("t",), t), ("a", ("t", "s"), a)):
                handle.createVariable(name, "d", dims)[:] = values
    return path


def kymograph_scene(path: Path):
    table = {"file": str(path), "periodic": True, "units": "scene", "time_units": "time"}
    return load_scene({**BASE, "actuation": {"n_w": N_W, "components": [
        {"shape": "table", "mode": "curvature", "table": table}]}})


if __name__ == "__main__":
    folder = Path(os.environ.get("FEM_ROD_DEMO_OUT", tempfile.mkdtemp(prefix="kymograph_")))
    folder.mkdir(parents=True, exist_ok=True)
    analytic = load_scene({**BASE, "actuation": {"components": [
        {"mode": "curvature", "amplitude": AMPLITUDE, "n_w": N_W, "envelope": ENVELOPE}]}})
    want = measure_run(analytic, "box").data["stride"]
    print(f"source wave (analytic):        stride {want:+.6f}")
    for points, per_period in ((11, 8), (21, 16), (41, 32)):
        for suffix in ("csv", "npz", "nc") if points == 21 else ("npz",):
            got = measure_run(kymograph_scene(write_table(folder, points, per_period, suffix)), "box").data["stride"]
            print(f"kymograph {points:>2} x {per_period:>2} ({suffix:>3}):     stride {got:+.6f}   "
                  f"relative difference {abs(got - want) / abs(want):.2e}")
    print(f"tables in {folder}")
# -
