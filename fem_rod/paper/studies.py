"""The studies of Van Stratum, Clark & Shoele (docs/theory/steady_states.md#theory-paper-studies): specs, regions and figures.

* the damping slice at κ1 = 0 (stride, efficiency, shape ratio against α~);
* the 40 × 40 maps of stride and shape ratio over α~ ∈ [1e-2, 1e2] (log) × κ1 ∈ [0, 1];
* the four regions of the maps and their gaits (trajectory, co-moving shapes,
  Ω_b and F_e·t_v̄ kymographs);
* the sensitivity of the stride to ±50 % in κ2 (μ_n), Q~ and EI~ in each region.

Every sweep study (slice, maps, sensitivity) is one sweep (:mod:`fem_rod.studies.sweep`)
with the measurement protocol as its first axis (docs/theory/steady_states.md#theory-steady-states): ``finite`` (20
periods from rest) and ``steady`` (the limit cycle; the steady points follow it by
continuation along α~ where α~ is an axis). So each runs in parallel, resumes after
an interruption and stores labelled arrays in one file. The scripts in
``demos/paper/`` call these functions and write figures and data;
``fem-rod reproduce`` (:mod:`fem_rod.paper.reproduction`) runs them all.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from fem_rod.studies.sweep import run_sweep
from fem_rod.studies.sweep_spec import SweepSpec, override_text, sweep_spec_from_dict
from fem_rod.studies.sweep_store import read_sweep

NOMINAL = Path(__file__).resolve().parents[2] / "demos" / "scenes" / "nominal.toml"
PROTOCOLS = ("finite", "steady")
GAIT_OBSERVABLES = ["stride", "efficiency", "shape_ratio", "max_curvature", "curvature_amplitude",
                    "amplitude_to_wavelength", "curvature_wave_direction", "periodicity_residual", "steady",
                    "wall_time_s", "rejected_steps"]


@dataclass(frozen=True)
class Region:
    """A representative point of one quadrant of the (α~, κ1) plane (docs/theory/steady_states.md#theory-paper-studies)."""

    label: str
    alpha: float
    kappa1: float
    description: str


# The paper's quadrants split at κ1 ≈ 0.5 and α~ ≈ 1; one point well inside each. They form
# a 2 × 2 grid, so the sensitivity sweeps cover them as the axes α~ × κ1.
REGIONS = (
    Region("a", 0.05, 0.8, "high tangential friction, low damping"),
    Region("b", 30.0, 0.8, "high tangential friction, high damping"),
    Region("c", 0.05, 0.1, "normal-dominated friction, low damping"),
    Region("d", 30.0, 0.1, "normal-dominated friction, high damping"),
)
SENSITIVITY = {"kappa2": "κ2 (μ_n)", "Q": "Q~", "EI": "EI~"}


def _spec(name: str, axes: dict, out: Path, fixed: Optional[dict] = None, protocols: Sequence[str] = PROTOCOLS,
          continuation: bool = True, observables: Optional[list] = None, solver: str = "box") -> SweepSpec:
    """A sweep of the nominal scene with ``protocol`` as its first axis (one file for both protocols)."""
    data = {"scene": str(NOMINAL), "output": str(out / f"{name}.nc"), "solver": solver,
            "axes": {"protocol": {"values": list(protocols)}, **axes}, "set": fixed or {},
            "observables": observables or GAIT_OBSERVABLES}
    if continuation and "steady" in protocols and "alpha" in axes:
        data["continuation"] = "alpha"
    return sweep_spec_from_dict(data, name=name, source=f"paper study {name}")


def damping_slice_spec(out: Path, points: int = 20, fixed: Optional[dict] = None,
                       protocols: Sequence[str] = PROTOCOLS) -> SweepSpec:
    """α~ from 1e-2 to 1e2 (log) at κ1 = 0, both protocols: ``damping_slice.nc``."""
    axes = {"alpha": {"start": 1e-2, "stop": 1e2, "num": points, "scale": "log"}}
    return _spec("damping_slice", axes, out, {"kappa1": 0.0, **(fixed or {})}, protocols)


def map_spec(out: Path, points: int = 40, fixed: Optional[dict] = None,
             protocols: Sequence[str] = PROTOCOLS) -> SweepSpec:
    """κ1 ∈ [0, 1] × α~ ∈ [1e-2, 1e2] (log), ``points`` each, both protocols: ``map.nc``."""
    axes = {"kappa1": {"start": 0.0, "stop": 1.0, "num": points},
            "alpha": {"start": 1e-2, "stop": 1e2, "num": points, "scale": "log"}}
    return _spec("map", axes, out, fixed, protocols)


def region_axes() -> dict:
    """The regions as the grid α~ × κ1 (they must form one: checked here)."""
    alphas = sorted({r.alpha for r in REGIONS})
    kappas = sorted({r.kappa1 for r in REGIONS})
    if len(alphas) * len(kappas) != len(REGIONS):
        raise ValueError("the REGIONS must form a full grid of α~ × κ1 values")
    return {"alpha": {"values": alphas}, "kappa1": {"values": kappas}}


def region_at(alpha: float, kappa1: float) -> Region:
    return next(r for r in REGIONS if r.alpha == alpha and r.kappa1 == kappa1)


def sensitivity_specs(out: Path, fixed: Optional[dict] = None,
                      protocols: Sequence[str] = PROTOCOLS) -> dict[str, SweepSpec]:
    """±50 % in each of κ2, Q~, EI~ (one at a time) at the four regions: one sweep per parameter,
    ``sensitivity_<name>.nc`` over protocol × α~ × κ1 × (0.5, 1, 1.5) × nominal.

    The limit cycles start cold at every point (no continuation): α~ jumps from 0.05 to 30.
    """
    from fem_rod.io.scenes import load_scene

    base = load_scene(NOMINAL, [override_text(k, v) for k, v in (fixed or {}).items()])
    nominal = {"kappa2": base.ground.kappa2, "Q": base.actuation.amplitude, "EI": base.body.EI}
    return {name: _spec(f"sensitivity_{name}", {**region_axes(), name: {"values": [0.5 * value, value,
                                                                                  1.5 * value]}},
                        out, fixed, protocols, continuation=False)
            for name, value in nominal.items()}


def run(spec: SweepSpec, workers: Optional[int] = None, progress: bool = True, output: Optional[Path] = None,
        overwrite: bool = False):
    """Compute what the spec's file does not hold yet, and return the dataset."""
    report = run_sweep(spec, output, workers=workers, progress=progress, overwrite=overwrite)
    return read_sweep(report.output)


# --- figures -----------------------------------------------------------------------------------

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def matplotlib_colors():
    import matplotlib.colors

    return matplotlib.colors


def plot_damping_slice(ds, path: Path) -> Path:
    """Stride, efficiency and shape ratio against α~ (log), one line per protocol (``damping_slice.nc``)."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(5.5, 8), sharex=True, constrained_layout=True)
    for protocol in ds.protocol.values:
        part = ds.sel(protocol=protocol)
        style = "o-" if protocol == "finite" else "s--"
        for ax, name in zip(axes, ("stride", "efficiency", "shape_ratio")):
            ax.semilogx(part.alpha.values, part[name].values, style, ms=3, label=str(protocol))
    axes[0].axhline(0.0, color="0.5", lw=0.7)
    axes[0].set_ylabel("stride λ [L/period]\n(+ = with the wave)")
    axes[1].set_ylabel("efficiency η")
    axes[2].set_ylabel("shape ratio d_tail/d_head")
    axes[2].set_xlabel("damping α~")
    axes[0].legend(fontsize=8)
    axes[0].set_title("damping slice, κ1 = 0")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _mark_regions(ax, colour="k") -> None:
    for region in REGIONS:
        ax.plot(region.alpha, region.kappa1, "+", color=colour, ms=9)
        ax.annotate(f"({region.label})", (region.alpha, region.kappa1), xytext=(4, 4),
                    textcoords="offset points", fontsize=9, color=colour)


def plot_maps(ds, path: Path) -> Path:
    """Stride and shape ratio over (α~, κ1), one row per protocol; the regions marked (``map.nc``)."""
    plt = _pyplot()
    protocols = list(ds.protocol.values)
    fig, axes = plt.subplots(len(protocols), 2, figsize=(10, 4.2 * len(protocols)), squeeze=False,
                             constrained_layout=True)
    for row, protocol in enumerate(protocols):
        part = ds.sel(protocol=protocol)
        alpha, kappa1 = part.alpha.values, part.kappa1.values
        stride = part.stride.values
        limit = np.nanmax(np.abs(stride)) or 1.0
        # Strides span four decades between κ1 = 0 and κ1 = 1: a symmetric log scale shows both.
        stride_norm = matplotlib_colors().SymLogNorm(linthresh=1e-4, vmin=-limit, vmax=limit)
        panels = ((stride, "stride λ (+ = with the wave)", "RdBu_r", stride_norm),
                  (part.shape_ratio.values, "shape ratio d_tail/d_head", "viridis", None))
        for ax, (values, title, cmap, norm) in zip(axes[row], panels):
            image = ax.pcolormesh(alpha, kappa1, values, cmap=cmap, norm=norm, shading="auto")
            ax.set_xscale("log")
            ax.set_xlabel("damping α~")
            ax.set_ylabel("friction ratio κ1 = μ_τ/μ_n")
            ax.set_title(f"{title} — {protocol}")
            plt.colorbar(image, ax=ax)
            _mark_regions(ax)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_log_maps(ds, path: Path) -> Path:
    """log10 |stride| over (α~, κ1), one panel per protocol, with the paper's quadrant lines.

    The paper's map is of |stride|; the linear scale of :func:`plot_maps` hides everything
    above κ1 ≈ 0.05. Positive strides are hatched; dashed lines at κ1 = 0.5 and α~ = 1.
    """
    plt = _pyplot()
    protocols = list(ds.protocol.values)
    fig, axes = plt.subplots(1, len(protocols), figsize=(5.5 * len(protocols), 4.4), squeeze=False,
                             constrained_layout=True)
    for ax, protocol in zip(axes[0], protocols):
        part = ds.sel(protocol=protocol)
        alpha, kappa1, stride = part.alpha.values, part.kappa1.values, part.stride.values
        with np.errstate(divide="ignore"):
            magnitude = np.log10(np.abs(stride))
        image = ax.pcolormesh(alpha, kappa1, magnitude, cmap="magma", vmin=-8, vmax=0, shading="auto")
        positive = np.ma.masked_where(~(stride > 0), np.ones_like(stride))
        ax.pcolor(alpha, kappa1, positive, hatch="xx", alpha=0.0, shading="auto")
        levels = [-6, -4, -3, -2, -1, np.log10(0.5)]
        lines = ax.contour(alpha, kappa1, magnitude, levels=levels, colors="w", linewidths=0.6)
        ax.clabel(lines, fmt=lambda v: f"{10 ** v:.0e}" if v < -0.5 else "0.5", fontsize=6)
        ax.axvline(1.0, color="c", ls="--", lw=0.8)
        ax.axhline(0.5, color="c", ls="--", lw=0.8)
        _mark_regions(ax, "w")
        ax.set_xscale("log")
        ax.set_xlabel("damping α~")
        ax.set_ylabel("friction ratio κ1 = μ_τ/μ_n")
        ax.set_title(f"log10 |stride| — {protocol} ({int((stride > 0).sum())} strides > 0, hatched)")
        plt.colorbar(image, ax=ax)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def sensitivity_triples(datasets: dict) -> dict:
    """``{protocol: {region: {parameter: (stride at -50 %, nominal, +50 %)}}}`` from the sensitivity files."""
    triples: dict = {}
    for name, ds in datasets.items():
        for protocol in ds.protocol.values:
            for region in REGIONS:
                values = ds.sel(protocol=protocol, alpha=region.alpha, kappa1=region.kappa1).stride.values
                triples.setdefault(str(protocol), {}).setdefault(region.label, {})[name] = \
                    tuple(float(v) for v in values)
    return triples


def region_elasticities(overrides=(), solver: str = "box") -> dict:
    """``{region: {parameter: p/λ · dλ/dp}}``: the exact elasticities of the signed stride at each region's
    limit cycle (:mod:`fem_rod.studies.sensitivity`) for κ2, Q~, EI~; NaN where the cycle or its
    derivatives could not be computed."""
    from fem_rod.studies.sensitivity import SensitivityError, cycle_sensitivities

    out = {}
    for region in REGIONS:
        try:
            result = cycle_sensitivities(region_scene(region, "steady", overrides), list(SENSITIVITY), solver)
            out[region.label] = {name: _nan_if_none(result.elasticity(name, "stride")) for name in SENSITIVITY}
        except SensitivityError:
            out[region.label] = {name: np.nan for name in SENSITIVITY}
    return out


def _nan_if_none(value):
    return np.nan if value is None else float(value)


def plot_sensitivity(datasets: dict, path: Path, elasticities: Optional[dict] = None) -> Path:
    """Bars: relative stride change for -50 % and +50 % in κ2, Q~, EI~, per region and protocol.

    ``datasets[parameter]`` is the sweep file ``sensitivity_<parameter>.nc``. ``elasticities``
    (:func:`region_elasticities`) adds, on the steady protocol's panel, the exact linear
    prediction ``±0.5 · elasticity · sign(λ)`` of each bar as a black diamond.
    """
    plt = _pyplot()
    results = sensitivity_triples(datasets)
    protocols = list(results)
    fig, axes = plt.subplots(len(protocols), 1, figsize=(8, 3.6 * len(protocols)), squeeze=False,
                             constrained_layout=True)
    colours = {"kappa2": "gold", "Q": "tab:blue", "EI": "tab:red"}
    for ax, protocol in zip(axes[:, 0], protocols):
        for r, region in enumerate(REGIONS):
            for p, name in enumerate(SENSITIVITY):
                low, mid, high = results[protocol][region.label][name]
                for offset, value, hatch in ((-0.13, low, "//"), (0.13, high, "")):
                    x = r + (p - 1) * 0.28 + offset * 0.8
                    change = (value - mid) / abs(mid) if mid else np.nan
                    ax.bar(x, change, width=0.1, color=colours[name], hatch=hatch, edgecolor="k", lw=0.4,
                           label=f"{SENSITIVITY[name]} {'-50 %' if offset < 0 else '+50 %'}" if r == 0 else None)
                    if elasticities is not None and protocol == "steady":
                        # (λ' - λ)/|λ| to first order: ±0.5 · elasticity · sign(λ)
                        linear = np.sign(offset) * 0.5 * elasticities[region.label][name] * np.sign(mid)
                        ax.plot(x, linear, "kD", ms=3.5,
                                label="exact elasticity: linear prediction" if r == 0 and p == 0 and offset > 0 else None)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xticks(range(len(REGIONS)), [f"({g.label}) α~={g.alpha:g}, κ1={g.kappa1:g}" for g in REGIONS],
                      fontsize=7)
        ax.set_ylabel("relative change of the signed stride")
        ax.set_title(f"sensitivity of the stride — {protocol}")
        ax.legend(fontsize=6, ncol=3)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def region_scene(region: Region, protocol: str, overrides=()):
    from fem_rod.io.scenes import load_scene

    return load_scene(NOMINAL, [f"alpha={region.alpha}", f"kappa1={region.kappa1}", f"protocol={protocol}",
                                *overrides])


def plot_gaits(measurements: dict, path: Path, protocol: str) -> Path:
    """The gait figure: one column per region (trajectory, shapes, Ω_b and force kymographs)."""
    from fem_rod.viz.figures import draw_gait

    plt = _pyplot()
    fig, axes = plt.subplots(4, len(REGIONS), figsize=(4.2 * len(REGIONS), 12), constrained_layout=True)
    for column, region in enumerate(REGIONS):
        measured = measurements[region.label]
        draw_gait(axes[:, column], measured.result.trajectory, measured.result.scene, measured.gait,
                  title=f"({region.label}) α~={region.alpha:g}, κ1={region.kappa1:g}: "
                        f"λ = {measured.gait.stride:+.3f}")
    fig.suptitle(f"gaits in the four regions — {protocol} protocol")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


REGION_OBSERVABLES = ("stride", "efficiency", "shape_ratio", "max_curvature", "curvature_amplitude",
                      "amplitude_to_wavelength", "curvature_wave_direction", "thrust", "drag",
                      "periodicity_residual", "steady", "wall_time_s")


def measure_regions(out: Path, figures: Optional[Path] = None, protocols: Sequence[str] = PROTOCOLS,
                    overrides: Sequence[str] = (), echo=print) -> dict:
    """The gait of every region under each protocol: ``regions.json`` in ``out`` and the gait figures
    ``gaits_<protocol>.png`` in ``figures`` (default ``out``). Returns the JSON's content."""
    import json

    from fem_rod.io.results import atomic_write
    from fem_rod.protocols import measure_run

    figures = figures or out
    figures.mkdir(parents=True, exist_ok=True)
    overview: dict = {}
    for protocol in protocols:
        measurements = {}
        for region in REGIONS:
            measured = measure_run(region_scene(region, protocol, overrides), "box")
            measurements[region.label] = measured
            entry = overview.setdefault(region.label, {"alpha": region.alpha, "kappa1": region.kappa1,
                                                       "description": region.description})
            entry[protocol] = {key: measured.data.get(key) for key in REGION_OBSERVABLES}
            entry[protocol]["status"] = measured.result.status
            if echo:
                echo(f"({region.label}) {protocol:6s} stride {measured.data['stride']:+.4g} shape ratio "
                     f"{measured.data['shape_ratio']:.3f} curvature wave {measured.data['curvature_wave_direction']}")
        if all(m.gait is not None for m in measurements.values()):
            plot_gaits(measurements, figures / f"gaits_{protocol}.png", protocol)
    text = json.dumps(overview, indent=1) + "\n"
    atomic_write(out / "regions.json", lambda tmp: tmp.write_text(text))
    return overview
