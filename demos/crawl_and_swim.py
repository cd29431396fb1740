# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # One proprioceptive controller, crawling and swimming (docs/actuation.md §6)
#
# The controller of `demos/scenes/proprioceptive_crawler.toml` (units switched by the curvature
# ahead of them, a self-oscillating head) drives the same body on frictional ground (the paper's
# crawler) and in a resistive-force medium (docs/environment.md §4) whose drag we sweep over four
# decades, with C_n/C_t = 1.5 (a Newtonian liquid). Frequency, wavelength and speed are not
# inputs: they emerge. Fang-Yen et al. (2010, PNAS 107:20323) measured C. elegans' undulation
# frequency and wavelength both falling continuously as the external load rises from water
# towards agar. The table says whether this model does the same, and the text after it why.
# Run it with `.venv/bin/python demos/crawl_and_swim.py` (about a minute).

# +
import numpy as np

from fem_rod.protocols import measure_run
from fem_rod.io.scenes import load_scene

CRAWLER = "demos/scenes/proprioceptive_crawler.toml"
DRAGS = [0.1, 1.0, 10.0, 100.0, 1000.0, 1.0e4, 3.0e4]   # C_n in m c/L; C_t = C_n/1.5
KEYS = ("frequency", "wavelength", "wave_speed_body", "speed", "slip", "stride")
# The scene's controller, and one with weaker, faster muscles (active moments of 20 m L c²) and a
# larger self-oscillating head (0.3 L, flipping at 1/L), whose bending the medium can slow.
SETTINGS = {
    "scene controller": [],
    "weak muscles": ['actuation.controller.mode="active_moment"', "actuation.controller.amplitude=20",
                     "actuation.controller.head_fraction=0.3", "actuation.controller.head_threshold=1.0",
                     "actuation.controller.muscle_time=0.02"],
}


def crawling(extra):
    return load_scene(CRAWLER, ["periods=8", *extra])


def swimming(c_n: float, extra):
    raw = crawling(extra).model_dump(exclude_none=True)
    raw.pop("ground")
    raw["environment"] = {"medium": {"C_n": c_n, "C_t": c_n / 1.5}}
    raw["name"] = f"swim_Cn_{c_n:g}"
    return load_scene(raw)


def measured(scene):
    data = measure_run(scene, "box").data
    return data["status"], [np.nan if data[k] is None else data[k] for k in KEYS]


def rank_correlation(values) -> float:
    """Spearman's ρ of the values against their order in the sweep (-1: falling throughout)."""
    ranks = np.argsort(np.argsort(np.asarray(values, dtype=float)))
    return float(np.corrcoef(ranks, np.arange(len(values)))[0, 1])


if __name__ == "__main__":
    for name, extra in SETTINGS.items():
        print(f"\n{name}")
        print(f"{'case':18s} {'status':10s} " + " ".join(f"{k:>15s}" for k in KEYS))
        status, values = measured(crawling(extra))
        print(f"{'crawl (ground)':18s} {status:10s} " + " ".join(f"{v:15.4f}" for v in values))
        swim = []
        for c_n in DRAGS:
            status, values = measured(swimming(c_n, extra))
            swim.append(values)
            print(f"{f'swim C_n = {c_n:g}':18s} {status:10s} " + " ".join(f"{v:15.4f}" for v in values))
        swim = np.array(swim)
        for k, key in enumerate(KEYS[:2]):
            change = swim[-1, k] / swim[0, k] - 1
            print(f"{key}: rank correlation with the drag {rank_correlation(swim[:, k]):+.2f}, "
                  f"change over the sweep {100 * change:+.1f} % (Fang-Yen et al. 2010: both fall continuously)")
# -
