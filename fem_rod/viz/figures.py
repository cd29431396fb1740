"""Matplotlib figures of one run (docs/theory/rod.md#theory-observables; the paper's gait figure).

:func:`draw_gait` fills four axes: the trajectory in the ground plane (centre
of mass, head and tail paths, a dot at the centre of mass at the start of every
period, so the stride shows as the spacing of the dots), the body shapes over
the last period in the frame moving with the mean velocity ``v̄``, and the
kymographs ``Ω_b(s, t)`` and ``F_e·t_v̄(s, t)`` over the last period.

Axes are scaled to the data. The trajectory panel stretches the lateral axis to
show the undulation (its ticks say by how much); the body shapes are drawn to
scale (equal aspect). Lengths are in body lengths ``L``, or in metres for SI
scenes (:mod:`fem_rod.viz.labels`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fem_rod.observables.gait import GaitMetrics, centre_of_mass, kymographs, measure_gait  # noqa: E402
from fem_rod.scene.model import Scene  # noqa: E402
from fem_rod.trajectory import Trajectory  # noqa: E402
from fem_rod.viz.labels import length_unit  # noqa: E402

SHAPES = 8                     # body shapes drawn over the last period


def draw_gait(axes, traj: Trajectory, scene: Scene, gait: GaitMetrics, title: str = "") -> None:
    """Fill four axes (trajectory, co-moving shapes, Ω_b kymograph, force kymograph)."""
    period = scene.period
    metres, unit = length_unit(scene)
    r = traj["r"] * metres
    rc = centre_of_mass(traj) * metres

    ax = axes[0]
    ax.plot(r[:, -1, 0], r[:, -1, 1], "-", lw=0.6, color="tab:red", label="head")
    ax.plot(r[:, 0, 0], r[:, 0, 1], "-", lw=0.6, color="tab:blue", label="tail")
    ax.plot(rc[:, 0], rc[:, 1], "k-", lw=1.2, label="centre of mass")
    starts = [np.argmin(np.abs(traj.t - k * period)) for k in range(int(traj.t[-1] / period + 1e-9) + 1)]
    ax.plot(rc[starts, 0], rc[starts, 1], "ko", ms=3, label="start of a period")
    ax.plot(r[0, :, 0], r[0, :, 1], "-", color="0.6", lw=2, label="body at t = 0")
    ax.margins(x=0.02, y=0.15)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.set_title(title or f"stride {gait.stride:+.3f} L/period")
    wide = ax.bbox.width / ax.figure.dpi > 6.0                                 # inches
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=5 if wide else 3, frameon=False)

    ax = axes[1]
    t_end = gait.window[1]
    window = traj.window(t_end - period, t_end)
    direction = np.array(gait.travel_direction or [1.0, 0.0, 0.0])
    lateral = np.cross([0.0, 0.0, 1.0], direction)
    drift = np.outer(window.t - window.t[0], gait.mean_velocity)
    origin = centre_of_mass(window)[0]
    colours = plt.cm.coolwarm(np.linspace(0, 1, SHAPES))
    shapes = []
    for colour, index in zip(colours, np.linspace(0, window.t.size - 1, SHAPES, endpoint=False).astype(int)):
        rel = (window["r"][index] - drift[index] - origin) * metres
        shapes.append(np.column_stack([rel @ direction, rel @ lateral]))
        ax.plot(*shapes[-1].T, color=colour, lw=1.2)
        ax.plot(*shapes[-1][-1], "o", color=colour, ms=3)
    # to scale, framed by the data; at least a quarter of the body's length across, so that a
    # nearly straight body is drawn as the straight line it is
    lo, hi = np.min(shapes, axis=(0, 1)), np.max(shapes, axis=(0, 1))
    half = 0.5 * (hi - lo) * 1.08
    half[1] = max(half[1], 0.25 * half[0])
    ax.set_xlim((lo + hi)[0] / 2 - half[0], (lo + hi)[0] / 2 + half[0])
    ax.set_ylim((lo + hi)[1] / 2 - half[1], (lo + hi)[1] / 2 + half[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"x' along v̄ ({unit})")
    ax.set_ylabel(f"y' ({unit})")
    ax.set_title("body over the last period, moving with v̄ (blue → red; dot: head)", fontsize=9)

    kymo = kymographs(traj, period, gait.travel_direction)
    si = scene.scales.units == "SI"
    force = (scene.scales.force / scene.scales.length, "N/m") if si else (1.0, "m c²/L")
    for ax, values, label, name in (
            (axes[2], kymo.curvature / metres, f"Ω_b (1/{unit})", "curvature Ω_b(s, t)"),
            (axes[3], kymo.ground_force * force[0], f"F_e·t_v̄ ({force[1]})", "ground force along v̄")):
        ax.set_title(name, fontsize=9)
        limit = np.max(np.abs(values)) or 1.0
        image = ax.pcolormesh(kymo.s * metres, (kymo.t - kymo.t[0]) / period, values, cmap="RdBu_r",
                              vmin=-limit, vmax=limit, shading="auto")
        ax.set_xlabel(f"s ({unit}, tail → head)")
        ax.set_ylabel("t / T (last period)")
        ax.figure.colorbar(image, ax=ax, label=label, fraction=0.1, pad=0.02)


def gait_figure(traj: Trajectory, scene: Scene, path: str | Path, gait: Optional[GaitMetrics] = None,
                title: str = "") -> Path:
    """``path`` (PNG): the trajectory and the shapes across the page, the two kymographs below."""
    gait = gait or measure_gait(traj, scene.period, scene.run.measure_periods)
    fig = plt.figure(figsize=(9, 9.5), layout="constrained")
    rows = fig.subfigures(3, 1, height_ratios=[1.0, 0.75, 1.25])    # each row lays out on its own
    axes = [rows[0].subplots(), rows[1].subplots(), *rows[2].subplots(1, 2)]
    efficiency = "n/a" if gait.efficiency is None else f"{gait.efficiency:.3g}"
    shape = "n/a" if gait.shape_ratio is None else f"{gait.shape_ratio:.3g}"
    draw_gait(axes, traj, scene, gait, title=title or f"{scene.name}: stride {gait.stride:+.4f} L/period, "
                                                      f"efficiency {efficiency}, shape ratio {shape}")
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
