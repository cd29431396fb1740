"""The report ``docs/reproduction.md``, written from the data files of the reproduction study.

Nothing here computes a simulation: every number, table and verdict of the report
comes from the sweep files, JSON files and manifest that :mod:`fem_rod.paper.reproduction`
wrote. The prose is the template ``demos/reproduction/report_template.md``; its
``${name}`` placeholders are filled from the data (:class:`string.Template`, so a
missing value is an error, never a blank). Each statement of the prose that the
numbers could contradict is a :class:`Check`, evaluated here and listed at the end of
the report: if the data change so that a sentence no longer holds, the report says so.

Verdicts on the paper's claims follow stated rules (:data:`CLOSE`, :data:`ROUGH`): a
claimed number holds within 10 %, holds roughly within 25 %, and fails beyond.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from string import Template
from typing import Callable

import numpy as np

from fem_rod.io.files import read_json
from fem_rod.paper import studies as paper
from fem_rod.paper.reproduction import MANIFEST, REPO, STUDIES, read_manifest

TEMPLATE = REPO / "demos" / "reproduction" / "report_template.md"
REPORT = "reproduction.md"
FIGURES = ("damping_slice.png", "maps.png", "maps_log_stride.png", "sensitivity.png", "hypotheses_slice.png")
CLOSE, ROUGH = 0.10, 0.25           # relative distance to a claimed number: holds / roughly / fails
SPLIT_ALPHA, SPLIT_KAPPA1 = 1.0, 0.5   # the paper's quadrant boundaries
STEADY_TOL = 1e-8                   # a limit cycle with a larger residual is marked "ns"
TRANSIENT = 1e-3                    # a finite run with ρ₁ above this is still a transient


class MissingData(Exception):
    """Data files the report needs are not there (the message names the studies to run)."""


@dataclass
class Check:
    statement: str
    holds: bool


@dataclass
class Written:
    path: Path
    figures: Path
    checks: list[Check] = field(default_factory=list)


# --- formatting ------------------------------------------------------------------------------------

MINUS = "\u2212"


def _minus(text: str) -> str:
    return text.replace("-", MINUS) if not text.startswith("e") else text


def sci(value: float, digits: int = 1) -> str:
    """``3.3e-3`` (the mantissa's sign as a typographic minus, a plain exponent)."""
    if value is None or not np.isfinite(value):
        return "—"
    mantissa, exponent = f"{value:.{digits}e}".split("e")
    return _minus(mantissa) + "e" + str(int(exponent))


def fix(value: float, decimals: int = 4, sign: bool = False) -> str:
    """Fixed decimals with a typographic minus (``+`` shown with ``sign``)."""
    if value is None or not np.isfinite(value):
        return "—"
    text = f"{value:+.{decimals}f}" if sign else f"{value:.{decimals}f}"
    return _minus(text)


def num(value: float, digits: int = 4) -> str:
    """A stride-like number: fixed with ``digits`` decimals when |v| >= 10^-(digits-1), else scientific."""
    if value is None or not np.isfinite(value):
        return "—"
    if value != 0 and abs(value) < 10 ** (1 - digits):
        return sci(value, 1)
    return fix(value, digits)


def sig(value: float, digits: int = 3) -> str:
    """``digits`` significant digits, plain (``0.0477``, ``1.62``, ``23.4``, ``8.9e-6``)."""
    if value is None or not np.isfinite(value):
        return "—"
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
        return sci(value, digits - 1)
    return _minus(f"{value:.{digits}g}")


def alpha_text(value: float) -> str:
    return _minus(f"{value:.3g}")


def ratio(value: float, decimals: int = 3) -> str:
    return "—" if value is None or not np.isfinite(value) else f"{value:.{decimals}f}"


def percent(value: float, decimals: int = 0) -> str:
    return _minus(f"{100 * value:.{decimals}f} %")


def span(low: str, high: str, unit: str = "") -> str:
    """``low–high`` (one value when both read the same)."""
    return f"{low}{unit}" if low == high else f"{low}–{high}{unit}"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def closeness(value: float, claimed: float) -> tuple[str, float]:
    """(holds | roughly | fails, relative difference) for a claimed number."""
    if value is None or not np.isfinite(value):
        return "fails", math.nan
    gap = value / claimed - 1.0
    return ("holds" if abs(gap) <= CLOSE else "roughly" if abs(gap) <= ROUGH else "fails"), gap


# --- the data ----------------------------------------------------------------------------------------

class Data:
    """The data directory: sweep files and JSON, loaded once; a missing one raises :class:`MissingData`."""

    def __init__(self, directory: Path):
        self.directory = directory
        self._cache: dict[str, object] = {}
        owners = {f: s.name for s in STUDIES for f in s.files}
        missing = sorted({owners[f] for f in owners if not (directory / f).exists()})
        if missing or not (directory / MANIFEST).exists():
            files = [f for f in owners if not (directory / f).exists()]
            raise MissingData(f"  missing in {directory}: {', '.join(files) or MANIFEST}\n"
                              f"  run: fem-rod reproduce --only {','.join(missing) or ','.join(s.name for s in STUDIES)}")
        self.manifest = read_manifest(directory)

    def nc(self, name: str):
        from fem_rod.studies.sweep_store import read_sweep

        if name not in self._cache:
            self._cache[name] = read_sweep(self.directory / f"{name}.nc")
        return self._cache[name]

    def json(self, name: str):
        if name not in self._cache:
            self._cache[name] = read_json(self.directory / f"{name}.json", "study result")
        return self._cache[name]

    def sweep_names(self) -> list[str]:
        return [f[:-3] for s in STUDIES for f in s.files if f.endswith(".nc")]


def at(ds, name: str, **where) -> float:
    """One value of ``ds[name]`` at coordinates (floats matched to 1e-9 relative)."""
    index = {}
    for dim, wanted in where.items():
        values = ds[dim].values
        if isinstance(wanted, str):
            matches = [i for i, v in enumerate(values) if v == wanted]
        else:
            matches = [i for i, v in enumerate(values) if math.isclose(float(v), wanted, rel_tol=1e-9, abs_tol=1e-12)]
        if len(matches) != 1:
            raise KeyError(f"{dim} = {wanted!r} not in {ds.attrs.get('name')} ({list(values)})")
        index[dim] = matches[0]
    return float(ds[name].isel(index).values)


def series(ds, name: str, **where) -> np.ndarray:
    part = ds
    for dim, wanted in where.items():
        values = part[dim].values
        i = [k for k, v in enumerate(values) if (v == wanted if isinstance(wanted, str)
                                                 else math.isclose(float(v), wanted, rel_tol=1e-9))]
        part = part.isel({dim: i[0]})
    return part[name].values.astype(float)


def _flag(ds, value_text: str, **where) -> str:
    """Append " ns" to a steady value whose cycle stayed above the residual tolerance."""
    if where.get("protocol", ds.attrs.get("protocol")) != "steady":
        return value_text
    return value_text + ("" if at(ds, "periodicity_residual", **where) <= STEADY_TOL else " ns")


# --- the sections --------------------------------------------------------------------------------------

class Report:
    """Fills ``values`` (the template's placeholders) and ``checks`` from the data."""

    def __init__(self, data: Data):
        self.data = data
        self.values: dict[str, str] = {}
        self.checks: list[Check] = []

    def check(self, statement: str, holds) -> bool:
        self.checks.append(Check(statement, bool(holds)))
        return bool(holds)

    def set(self, **values) -> None:
        self.values.update({k: str(v) for k, v in values.items()})

    # .. setup and provenance .........................................................................
    def setup(self) -> None:
        from fem_rod.io.scenes import load_scene

        scene = load_scene(paper.NOMINAL)
        n = scene.numerics
        self.set(EI=f"{scene.body.EI:g}", Q=f"{scene.actuation.amplitude:g}", kappa2=f"{scene.ground.kappa2:g}",
                 EA=f"{scene.body.EA:g}", eps_v=f"{scene.ground.eps_v:g}", n_w=f"{scene.actuation.n_w:g}",
                 N=n.N, scheme={"bdf2": "BDF2", "backward_euler": "backward Euler"}.get(n.scheme, n.scheme),
                 dt_fraction=f"T/{round(scene.period / n.dt)}", periods=f"{scene.run.periods:g}",
                 measure_periods=scene.run.measure_periods, steady_tol=sci(STEADY_TOL, 0))
        studies = self.data.manifest["studies"]
        rows, commits, total = [], set(), 0.0
        for study in STUDIES:
            entry = studies[study.name]
            commits.add(entry.get("commit") or "none")
            total += entry["wall_time_s"]
            extra = f" + {len(entry['uncommitted'])} uncommitted files" if entry.get("uncommitted") else ""
            sessions = len(entry.get("sessions", []))
            rows.append([f"`{study.name}`", study.title, f"{entry.get('points', 0)}", _duration(entry["wall_time_s"]),
                         f"{sessions}", entry["status"], f"`{(entry.get('commit') or 'none')[:10]}`{extra}",
                         f"`{entry['source_fingerprint'][:10]}`"])
        self.set(provenance_table=table(["study", "what", "points", "wall time", "sessions", "state", "commit",
                                         "source fingerprint"], rows),
                 total_wall=_duration(total))
        env = studies[STUDIES[0].name]["environment"]
        packages = ", ".join(f"{k} {v}" for k, v in env["packages"].items() if v)
        machine = env["machine"]
        self.set(environment=f"Python {env['python']}, fem_rod {env['fem_rod']}; {packages}",
                 machine=f"{machine['cpu']}, {machine['cores']} cores, {machine['system']} ({machine['architecture']})",
                 commits=", ".join(f"`{c[:10]}`" for c in sorted(commits)))
        main = [s for s in STUDIES if not s.supplement]
        supplements = [s for s in STUDIES if s.supplement]
        self.set(supplement_note=(" Supplementary studies, added after the main data by newer code (their own "
                                  "fingerprint in the table): " + ", ".join(f"`{s.name}`" for s in supplements)
                                  + "; `fem-rod reproduce --fresh` computes everything with one code again.")
                 if supplements else "")
        self.check("every study's data were computed by the same code (one source fingerprint), the "
                   "supplementary studies each by one code",
                   len({studies[s.name]["source_fingerprint"] for s in main}) == 1)
        self.check("every study's data were computed without uncommitted changes to the sources",
                   all(not studies[s.name].get("uncommitted") for s in STUDIES))
        self.check("every study is complete (no pending points)",
                   all(studies[s.name]["status"] == "complete" for s in STUDIES))
        envs = {json.dumps(studies[s.name]["environment"], sort_keys=True) for s in STUDIES}
        self.check("every study ran with the same package versions on the same kind of machine", len(envs) == 1)

    # .. the damping slice ..............................................................................
    def slice(self) -> None:
        d = self.data
        sl, box, fem = d.nc("damping_slice"), d.nc("solvers_slice_box"), d.nc("solvers_slice_fem")
        cyc_box, cyc_fem = d.nc("solvers_cycle_box"), d.nc("solvers_cycle_fem")
        alpha = sl.alpha.values
        f = {name: series(sl, name, protocol="finite") for name in sl.data_vars if name not in ("message", "status",
                                                                                                 "finished_at")}
        s = {name: series(sl, name, protocol="steady") for name in f}
        a0 = alpha[0]
        # S1
        all_negative = bool(np.all(f["stride"] < 0) and np.all(s["stride"] < 0) and np.all(fem.stride.values < 0))
        self.set(S1_f=f"{num(f['stride'][0])} (α~ = {alpha_text(a0)})", S1_s=num(s["stride"][0]),
                 S1_fem=num(at(fem, "stride", alpha=a0)),
                 S1_verdict="**holds**" if f["stride"][0] < 0 and s["stride"][0] < 0 and at(fem, "stride", alpha=a0) < 0
                 else "**fails**")
        self.check("S1: the stride is negative at every α~ of the slice, under both protocols and both solvers",
                   all_negative)
        # S2
        verdict, gap = closeness(f["shape_ratio"][0], 0.8)
        mirror = d.json("wave_direction_mirror")["points"][0]
        amp = d.nc("torque_amplitude")
        q_ratio = series(amp, "shape_ratio", alpha=a0)
        q_values = amp.Q.values
        best = int(np.argmin(np.abs(q_ratio - 0.8)))
        self.set(S2_f=ratio(f["shape_ratio"][0]), S2_s=ratio(s["shape_ratio"][0]),
                 S2_fem=ratio(at(fem, "shape_ratio", alpha=a0)), S2_verdict=f"**{verdict}**",
                 S2_mirrored=ratio(mirror["shape_ratio_mirrored"], 2),
                 S2_Q=f"{q_values[best]:g}", S2_Q_ratio=ratio(q_ratio[best], 2))
        self.check("S2: no Q~ of the amplitude sweep below 200 gives the paper's shape ratio 0.8 (±10 %)",
                   not np.any(np.abs(q_ratio[q_values < 200] / 0.8 - 1) <= CLOSE))
        # S3
        verdict, gap = closeness(f["max_curvature"][0], 2.0)
        q_curv = series(amp, "max_curvature", alpha=a0)
        near2 = int(np.argmin(np.abs(q_curv - 2.0)))
        self.set(S3_f=f"max \\|Ω_b\\| {sig(f['max_curvature'][0], 4)} (mean half-range "
                      f"{sig(f['curvature_amplitude'][0], 4)})",
                 S3_s=sig(s["max_curvature"][0], 4), S3_fem=sig(at(fem, "max_curvature", alpha=a0), 4),
                 S3_verdict=f"**{verdict}** ({percent(gap)})", S3_Q=f"{q_values[near2]:g}",
                 S3_Q_curvature=sig(q_curv[near2], 3), S3_max=sig(f["max_curvature"][0], 3))
        # S4
        verdict, gap = closeness(f["amplitude_to_wavelength"][0], 0.2)
        sine = d.json("sine_consistency")
        self.set(S4_f=sig(f["amplitude_to_wavelength"][0], 3), S4_s=sig(s["amplitude_to_wavelength"][0], 3),
                 S4_fem=sig(at(fem, "amplitude_to_wavelength", alpha=a0), 3),
                 S4_verdict=f"**{verdict}** ({0.2 / f['amplitude_to_wavelength'][0]:.0f}× smaller)",
                 S4_sine=sig(sine["curvature_at_ratio_0.2"], 3))
        # S5: a zero crossing near α~ = 1
        crossings = [float(alpha[i]) for i in range(alpha.size - 1) for strides in (f["stride"], s["stride"])
                     if strides[i] * strides[i + 1] <= 0]
        near_one = any(0.3 <= a <= 3.0 for a in crossings)
        imin_f, imin_s = int(np.argmin(np.abs(f["stride"]))), int(np.argmin(np.abs(s["stride"])))
        self.set(S5_f=f"{num(at(box, 'stride', alpha=1.0))} (α~ = 1)",
                 S5_s=num(at(cyc_box, "stride", alpha=1.0)),
                 S5_fem=f"{num(at(fem, 'stride', alpha=1.0))} (s {num(at(cyc_fem, 'stride', alpha=1.0))})",
                 S5_verdict="**holds**" if near_one else "**fails**",
                 S5_min_f=sig(abs(f["stride"][imin_f]), 2), S5_min_f_alpha=alpha_text(alpha[imin_f]),
                 S5_min_s=sig(abs(s["stride"][imin_s]), 3), S5_min_s_alpha=alpha_text(alpha[imin_s]))
        self.check("S5: the stride does not cross zero anywhere on the slice (either protocol)", not crossings)
        # S6
        verdict, gap = closeness(max(np.max(f["shape_ratio"]), np.max(s["shape_ratio"])), 4.0)
        self.set(S6_f=f"{ratio(at(box, 'shape_ratio', alpha=1.0))} at α~ = 1; max {ratio(np.max(f['shape_ratio']))}",
                 S6_s=f"max {ratio(np.max(s['shape_ratio']))}", S6_fem=ratio(at(fem, "shape_ratio", alpha=1.0)),
                 S6_verdict=f"**{verdict}**", S6_max=ratio(np.max(f["shape_ratio"])))
        # S7
        high = alpha > 1.0
        positive_high = int(np.sum(f["stride"][high] > 0) + np.sum(s["stride"][high] > 0))
        positive_all = int(np.sum(f["stride"] > 0) + np.sum(s["stride"] > 0))
        first = int(np.argmax(high))
        self.set(S7_f=f"{num(f['stride'][first], 3)} → {num(f['stride'][-1], 2)} (α~ {alpha_text(alpha[first])} → "
                      f"{alpha_text(alpha[-1])})",
                 S7_s=f"{num(s['stride'][first], 3)} → {num(s['stride'][-1], 3)}",
                 S7_fem=f"{num(at(fem, 'stride', alpha=10.0))} (α~ = 10; s {num(at(cyc_fem, 'stride', alpha=10.0))})",
                 S7_verdict="**holds**" if positive_high else "**fails**", S7_positive=positive_all,
                 S7_points=alpha.size, S7_plateau=num(float(np.mean(s["stride"][high])), 3))
        self.check("S7: finite strides fall in magnitude monotonically for α~ > 1 (they only \"drop to 0\")",
                   np.all(np.diff(np.abs(f["stride"][high])) < 0))
        self.check("S7: limit-cycle strides for α~ > 1 stay within 0.2 % of their mean",
                   np.ptp(s["stride"][high]) <= 2e-3 * abs(np.mean(s["stride"][high])))
        # S8
        peak_f, peak_s = int(np.argmax(f["efficiency"])), int(np.argmax(s["efficiency"]))
        i9 = int(np.argmin(np.abs(np.log(alpha / 10.0))))
        monotone = bool(np.all(np.diff(f["efficiency"]) < 0) and np.all(np.diff(s["efficiency"]) < 0))
        peak_near_10 = 3.0 <= alpha[peak_f] <= 30.0 or 3.0 <= alpha[peak_s] <= 30.0
        self.set(S8_f=f"η max {sci(f['efficiency'][peak_f])} at α~ = {alpha_text(alpha[peak_f])}"
                      f"{', monotone' if monotone else ''}; {sci(f['efficiency'][i9])} at α~ = {alpha_text(alpha[i9])}",
                 S8_s=f"{'same' if peak_s == peak_f else 'max at ' + alpha_text(alpha[peak_s])}, "
                      f"{sci(s['efficiency'][i9])} at α~ = {alpha_text(alpha[i9])}",
                 S8_fem=f"{sci(at(fem, 'efficiency', alpha=10.0))} at α~ = 10",
                 S8_verdict="**holds**" if peak_near_10 else "**fails**",
                 S8_factor=f"{f['efficiency'][0] / f['efficiency'][i9]:.0f}", S8_alpha=alpha_text(alpha[i9]))
        self.check("S8: the efficiency falls monotonically with α~ on the slice under both protocols", monotone)
        # S9
        late = alpha >= 3.0
        f_ok = bool(np.all(np.abs(f["shape_ratio"][late] - 1) <= CLOSE))
        s_ok = bool(np.all(np.abs(s["shape_ratio"][late] - 1) <= CLOSE))
        verdict = {(True, True): "holds", (True, False): "finite only", (False, True): "steady only",
                   (False, False): "fails"}[(f_ok, s_ok)]
        self.set(S9_f=f"{span(ratio(np.min(f['shape_ratio'][late]), 2), ratio(np.max(f['shape_ratio'][late]), 2))} "
                      f"for α~ ≥ {alpha_text(alpha[late][0])}",
                 S9_s=span(ratio(np.min(s["shape_ratio"][late]), 2), ratio(np.max(s["shape_ratio"][late]), 2)),
                 S9_fem=f"{ratio(at(fem, 'shape_ratio', alpha=10.0))} (α~ = 10)", S9_verdict=f"**{verdict}**",
                 S9_start=ratio(f["shape_ratio"][0], 2), S9_steady=ratio(float(np.mean(s["shape_ratio"][late])), 2))
        self.check("S9: the finite shape ratio rises from low damping towards 1 (nothing to come back from)",
                   f["shape_ratio"][0] < np.min(f["shape_ratio"][late]))
        # the slice table (every other point)
        rows = []
        for i in range(0, alpha.size, 2):
            rows.append([alpha_text(alpha[i]), num(f["stride"][i]),
                         num(s["stride"][i]) + ("" if s["periodicity_residual"][i] <= STEADY_TOL else " ns"),
                         sci(f["efficiency"][i], 2), sci(s["efficiency"][i], 2), ratio(f["shape_ratio"][i]),
                         ratio(s["shape_ratio"][i]), ratio(f["max_curvature"][i]),
                         fix(f["amplitude_to_wavelength"][i], 4), sci(f["periodicity_residual"][i]),
                         sci(s["periodicity_residual"][i])])
        self.set(slice_table=table(["α~", "stride finite", "stride steady", "η finite", "η steady",
                                    "d_tail/d_head finite", "steady", "max κ finite", "A/λ finite", "ρ₁ finite",
                                    "ρ steady"], rows),
                 slice_points=alpha.size, slice_shown=len(rows))
        transient = alpha[f["periodicity_residual"] > TRANSIENT]
        self.set(transient_alpha=alpha_text(transient.min()) if transient.size else "—")
        self.check(f"the finite slice is a transient (ρ₁ > {sci(TRANSIENT, 0)}) exactly from its smallest such α~ on",
                   transient.size and np.all(f["periodicity_residual"][alpha >= transient.min()] > TRANSIENT))
        plateau = alpha >= 2.0
        spread = np.ptp(s["stride"][plateau]) / abs(np.mean(s["stride"][plateau]))
        self.set(plateau_spread=percent(spread, 2))
        self.check("on the limit cycle the stride varies by less than 1 % for α~ ≥ 2", spread < 0.01)
        scaled = s["max_curvature"][plateau] * alpha[plateau]
        self.check("on the limit cycle the body's curvature scales as 1/α~ for α~ ≥ 2 (α~ max κ within 10 %)",
                   np.ptp(scaled) <= 0.1 * np.mean(scaled))
        self.solvers(box, fem, cyc_box, cyc_fem)

    def solvers(self, box, fem, cyc_box, cyc_fem) -> None:
        d = self.data
        rows, gaps = [], {}

        def row(label, where_box, where_fem, key):
            b, e = at(box_ds, "stride", **where_box), at(fem_ds, "stride", **where_fem)
            gap = (e - b) / abs(b)
            gaps[key] = gap
            rows.append([label, num(b, 5), num(e, 5), sci(gap), f"{ratio(at(box_ds, 'shape_ratio', **where_box))} / "
                         f"{ratio(at(fem_ds, 'shape_ratio', **where_fem))}",
                         f"{sig(at(box_ds, 'max_curvature', **where_box), 4)} / "
                         f"{sig(at(fem_ds, 'max_curvature', **where_fem), 4)}",
                         f"{sci(at(box_ds, 'efficiency', **where_box), 3)} / "
                         f"{sci(at(fem_ds, 'efficiency', **where_fem), 3)}"])

        box_ds, fem_ds = box, fem
        for a in box.alpha.values:
            row(f"α~ {alpha_text(a)}, κ1 0", {"alpha": float(a)}, {"alpha": float(a)}, ("slice", float(a)))
        box_ds, fem_ds = d.nc("solvers_regions_box"), d.nc("solvers_regions_fem")
        for region in paper.REGIONS:
            where = {"alpha": region.alpha, "kappa1": region.kappa1}
            row(f"({region.label}) α~ {region.alpha:g}, κ1 {region.kappa1:g}", where, where, region.label)
        self.set(fem_table=table(["point", "stride box", "stride FEM", "relative gap", "d_tail/d_head box / FEM",
                                  "max κ box / FEM", "η box / FEM"], rows))
        slice_gap = max(abs(v) for k, v in gaps.items() if isinstance(k, tuple))
        regions = d.json("regions")
        self.set(fem_slice_gap=percent(slice_gap, 2), fem_gap_c=percent(abs(gaps["c"]), 1),
                 fem_gap_a=percent(abs(gaps["a"]), 1),
                 fem_stride_a=percent(abs(regions["a"]["finite"]["stride"]), 1))
        verdicts_agree = all(np.sign(at(d.nc("solvers_regions_box"), "stride", alpha=r.alpha, kappa1=r.kappa1)) ==
                             np.sign(at(d.nc("solvers_regions_fem"), "stride", alpha=r.alpha, kappa1=r.kappa1))
                             for r in paper.REGIONS) and np.all(np.sign(box.stride.values) == np.sign(fem.stride.values))
        self.check("box and FEM strides have the same sign at every cross-check point", verdicts_agree)
        self.check("box and FEM differ by less than 0.5 % on the slice", slice_gap < 5e-3)
        rows = []
        for a in cyc_box.alpha.values:
            b, e = at(cyc_box, "stride", alpha=float(a)), at(cyc_fem, "stride", alpha=float(a))
            rows.append([alpha_text(a), _flag(cyc_box, fix(b, 6), alpha=float(a)),
                         _flag(cyc_fem, fix(e, 6), alpha=float(a)), sci((e - b) / abs(b)),
                         f"{sci(at(cyc_box, 'periodicity_residual', alpha=float(a)))} / "
                         f"{sci(at(cyc_fem, 'periodicity_residual', alpha=float(a)))}",
                         f"{at(cyc_box, 'wall_time_s', alpha=float(a)):.0f} s / "
                         f"{at(cyc_fem, 'wall_time_s', alpha=float(a)):.0f} s"])
        self.set(fem_cycle_table=table(["α~", "stride box s", "stride FEM s", "relative gap", "residual box / FEM",
                                        "wall time box / FEM"], rows))
        gaps_cycle = [abs(at(cyc_fem, "stride", alpha=float(a)) / at(cyc_box, "stride", alpha=float(a)) - 1)
                      for a in cyc_box.alpha.values]
        self.check("the FEM's limit cycles agree with the box's to 0.2 %", max(gaps_cycle) < 2e-3)

    # .. the maps ........................................................................................
    def maps(self) -> None:
        ds = self.data.nc("map")
        alpha, kappa1 = ds.alpha.values, ds.kappa1.values
        quadrants = (("low α~, low κ1", alpha < SPLIT_ALPHA, kappa1 < SPLIT_KAPPA1),
                     ("high α~, low κ1", alpha >= SPLIT_ALPHA, kappa1 < SPLIT_KAPPA1),
                     ("low α~, high κ1", alpha < SPLIT_ALPHA, kappa1 >= SPLIT_KAPPA1),
                     ("high α~, high κ1", alpha >= SPLIT_ALPHA, kappa1 >= SPLIT_KAPPA1))
        m = {p: np.abs(ds.stride.sel(protocol=p).values) for p in paper.PROTOCOLS}   # (kappa1, alpha)
        signed = {p: ds.stride.sel(protocol=p).values for p in paper.PROTOCOLS}

        def where(p, mask_k=None, mask_a=None):
            block = m[p].copy()
            if mask_k is not None:
                block[~mask_k, :] = np.nan
            if mask_a is not None:
                block[:, ~mask_a] = np.nan
            i = np.unravel_index(np.nanargmax(block), block.shape)
            j = np.unravel_index(np.nanargmin(block), block.shape)
            return i, j

        def loc(i):
            return f"({alpha_text(alpha[i[1]])}, {sig(kappa1[i[0]], 2)})"

        rows, qmax = [], {}
        for name, amask, kmask in quadrants:
            cells = [name]
            for p in paper.PROTOCOLS:
                i, _ = where(p, kmask, amask)
                qmax[(name, p)] = i
                cells.append(f"{sig(m[p][i], 4)} {loc(i)}")
            block = {p: m[p][np.ix_(kmask, amask)] for p in paper.PROTOCOLS}
            cells.append(f"{sci(np.median(block['finite']))} / {sci(np.median(block['steady']))}")
            rows.append(cells)
        self.set(map_table=table(["quadrant", "finite: max \\|stride\\| at (α~, κ1)",
                                  "steady: max \\|stride\\| at (α~, κ1)", "finite / steady: median \\|stride\\|"], rows),
                 map_size=f"{kappa1.size} × {alpha.size}", map_points=kappa1.size * alpha.size,
                 split_alphas="/".join(alpha_text(v) for v in (alpha[alpha < SPLIT_ALPHA].max(),
                                                               alpha[alpha >= SPLIT_ALPHA].min())),
                 split_kappas="/".join(sig(v, 3) for v in (kappa1[kappa1 < SPLIT_KAPPA1].max(),
                                                           kappa1[kappa1 >= SPLIT_KAPPA1].min())))
        # interior minima along κ1 (each column) and along α~ (each row)
        minima = {}
        for p in paper.PROTOCOLS:
            mag = m[p]
            columns = [(j, i) for i in range(alpha.size) for j in range(1, kappa1.size - 1)
                       if mag[j, i] < mag[j - 1, i] and mag[j, i] < mag[j + 1, i]]
            dips = [(i, j, 1 - mag[i, j] / min(mag[i, j - 1], mag[i, j + 1])) for i in range(kappa1.size)
                    for j in range(1, alpha.size - 1) if mag[i, j] < mag[i, j - 1] and mag[i, j] < mag[i, j + 1]]
            minima[p] = (columns, dips)
        columns_f, dips_f = minima["finite"]
        columns_s, dips_s = minima["steady"]
        big_dips = [d for p in paper.PROTOCOLS for d in minima[p][1] if m[p][d[0], d[1]] > 1e-8]
        tiny_dips = [(p, d) for p in paper.PROTOCOLS for d in minima[p][1] if m[p][d[0], d[1]] <= 1e-8]
        dip_rows = sorted({d[0] for d in big_dips})
        dip_alphas = [alpha[d[1]] for d in big_dips]
        dips_text = "no row has a dip" if not big_dips else (
            f"{len(dip_rows)} rows (all with κ1 ≥ {sig(min(kappa1[r] for r in dip_rows), 2)}) have dips at "
            f"α~ ≈ {span(alpha_text(min(dip_alphas)), alpha_text(max(dip_alphas)))}, all less than "
            f"{percent(max(d[2] for d in big_dips), 2)} deep")
        deciding = "no dips" if not big_dips else (
            f"dips < {percent(max(d[2] for d in big_dips), 2)} at α~ ≈ "
            f"{span(alpha_text(min(dip_alphas)), alpha_text(max(dip_alphas)))}")
        self.set(M1_columns_f=len(columns_f), M1_columns_s=len(columns_s), M1_columns=alpha.size,
                 M1_dips=dips_text, M1_deciding=deciding,
                 M1_tiny_dips="; ".join(f"{p}: α~ = {alpha_text(alpha[d[1]])}, κ1 = {sig(kappa1[d[0]], 2)}, "
                                         f"\\|stride\\| = {sci(m[p][d[0], d[1]])}" for p, d in tiny_dips) or "none")
        four_quadrants = (sum(1 for j, i in columns_f if 0.3 <= kappa1[j] <= 0.7) >= alpha.size / 2 and
                          sum(1 for i, j, _ in dips_f if 0.3 <= alpha[j] <= 3.0) >= kappa1.size / 2)
        self.set(M1_verdict="**holds**" if four_quadrants else "**fails**")
        self.check("M1: no column of either map has an interior minimum of |stride| along κ1",
                   not columns_f and not columns_s)
        self.check("M1: every dip of |stride| along α~ above 1e-8 is shallower than 0.2 % and sits at α~ < 0.05",
                   all(d[2] < 2e-3 and alpha[d[1]] < 0.05 for d in big_dips))
        # M2–M5
        gi = {p: where(p)[0] for p in paper.PROTOCOLS}
        mi = {p: where(p)[1] for p in paper.PROTOCOLS}
        in_quadrant = lambda i, high_a, high_k: (alpha[i[1]] >= SPLIT_ALPHA) == high_a and \
            (kappa1[i[0]] >= SPLIT_KAPPA1) == high_k  # noqa: E731
        regions = self.data.nc("solvers_regions_fem")
        fem_region = {r.label: at(regions, "stride", alpha=r.alpha, kappa1=r.kappa1) for r in paper.REGIONS}
        hq = qmax[("high α~, low κ1", "finite")]
        m2 = {p: in_quadrant(gi[p], True, False) for p in paper.PROTOCOLS}
        def m2_text(p):
            if not m2[p]:
                return f"{p}: fails"
            row_only = np.nanmax(m[p][1, alpha >= SPLIT_ALPHA]) < 0.01 * m[p][gi[p]]
            return f"{p}: on the κ1 = 0 row only" if row_only else f"{p}: holds"

        m2_verdict = "; ".join(m2_text(p) for p in paper.PROTOCOLS)
        self.set(M2_f=f"global max {sig(m['finite'][gi['finite']], 4)} at {loc(gi['finite'])}; high-α~ quadrant max "
                      f"{sig(m['finite'][hq], 3)} at its edge α~ = {alpha_text(alpha[hq[1]])}",
                 M2_s=f"global max {sig(m['steady'][gi['steady']], 4)} at {loc(gi['steady'])}",
                 M2_fem=f"region d: {num(fem_region['d'])}", M2_verdict=f"**{m2_verdict}**",
                 M2_plateau=num(float(signed["steady"][0, alpha >= SPLIT_ALPHA].mean()), 3),
                 M2_second_kappa=sig(kappa1[1], 2), M2_second=num(float(signed["steady"][1, -1])))
        self.check("M2: the finite map's high-α~ quadrant peaks at its edge nearest α~ = 1",
                   hq[1] == int(np.argmax(alpha >= SPLIT_ALPHA)))
        # M3: a separate local maximum in the low/low quadrant
        local = {p: _local_maxima(m[p]) for p in paper.PROTOCOLS}
        lowlow = {p: [i for i in local[p] if in_quadrant(i, False, False) and i != gi[p]] for p in paper.PROTOCOLS}
        ll = qmax[("low α~, low κ1", "steady")]
        self.set(M3_f="this is the global maximum" if in_quadrant(gi["finite"], False, False) else
                 f"{sig(m['finite'][qmax[('low α~, low κ1', 'finite')]], 4)}",
                 M3_s=f"{sig(m['steady'][ll], 4)} at {loc(ll)}, the quadrant edge of the same plateau"
                 if alpha[ll[1]] == alpha[alpha < SPLIT_ALPHA].max() else f"{sig(m['steady'][ll], 4)} at {loc(ll)}",
                 M3_fem=f"region c: {num(fem_region['c'])}",
                 M3_verdict="**holds**" if lowlow["finite"] or lowlow["steady"] else "**fails**")
        # M4
        lh = qmax[("low α~, high κ1", "finite")]
        lowhigh = {p: [i for i in local[p] if in_quadrant(i, False, True)] for p in paper.PROTOCOLS}
        corner = lh[1] == 0 and kappa1[lh[0]] == kappa1[kappa1 >= SPLIT_KAPPA1].min()
        self.set(M4_f=f"quadrant max {sig(m['finite'][lh], 3)} at {loc(lh)}{', the grid corner' if corner else ''}",
                 M4_s="same" if qmax[("low α~, high κ1", "steady")] == lh else
                 f"{sig(m['steady'][qmax[('low α~, high κ1', 'steady')]], 3)}",
                 M4_fem=f"region a: {num(fem_region['a'])}",
                 M4_verdict="**holds**" if lowhigh["finite"] or lowhigh["steady"] else "**fails** as a local maximum",
                 M4_fraction=f"1/{m['finite'][gi['finite']] / m['finite'][lh]:.0f}")
        self.check("M4: |stride| falls monotonically with κ1 in the map's first column (α~ = 0.01), both protocols",
                   all(np.all(np.diff(m[p][:, 0]) < 0) for p in paper.PROTOCOLS))
        # M5
        m5 = all(in_quadrant(mi[p], True, True) for p in paper.PROTOCOLS)
        self.set(M5_f=f"{sci(m['finite'][mi['finite']])} at {loc(mi['finite'])}",
                 M5_s=f"{sci(m['steady'][mi['steady']])} at {loc(mi['steady'])}",
                 M5_fem=f"region b: {num(fem_region['b'])}", M5_verdict="**holds**" if m5 else "**fails**")
        # bullets
        profile = [(float(kappa1[i]), float(np.nanmax(m["finite"][i]))) for i in range(kappa1.size)]
        picks = [profile[i] for i in sorted({0, 1, 4, 12, 18, 36} & set(range(len(profile))))]
        self.set(map_profile=", ".join(f"{v:#.2g} at κ1 = {sig(k, 2)}" for k, v in picks))
        both = m["finite"][1:], m["steady"][1:]
        late = alpha >= SPLIT_ALPHA
        rel = np.abs(both[0] - both[1]) / np.maximum(both[1], 1e-300)
        small_late = max(np.nanmax(m[p][1:, late]) for p in paper.PROTOCOLS)
        self.set(map_late_max=sci(small_late), map_differ=int(np.sum(rel > 0.01)),
                 map_median_rel=sci(float(np.median(rel))),
                 map_differ_max=sci(float(np.max(m["finite"][1:][rel > 0.01]))) if np.any(rel > 0.01) else "—")
        rho = {p: ds.periodicity_residual.sel(protocol=p).values for p in paper.PROTOCOLS}
        transient = rho["finite"] > TRANSIENT
        cols = [i for i in range(alpha.size) if np.all(transient[:, i])]
        row0 = np.flatnonzero(transient[0])
        self.set(map_transient=int(transient.sum()),
                 map_transient_alpha=alpha_text(alpha[cols[0]]) if cols else "—",
                 map_transient_columns=len(cols) * kappa1.size,
                 map_transient_row=f"{alpha_text(alpha[row0.min()])} ≤ α~ ≤ {alpha_text(alpha[max(set(row0) - set(cols))])}"
                 if len(set(row0) - set(cols)) else "none",
                 map_ns=int(np.sum(rho["steady"] > STEADY_TOL)), map_ns_max=sci(float(np.max(rho["steady"]))),
                 map_ns_where=_where_text(rho["steady"] > STEADY_TOL, alpha, kappa1))
        self.check("the finite map is a transient (ρ₁ > 1e-3) in every column from some α~ on",
                   bool(cols) and all(c in cols for c in range(cols[0], alpha.size)))
        for p in paper.PROTOCOLS:
            r = ds.shape_ratio.sel(protocol=p).values
            self.set(**{f"map_ratio_{p}": f"{ratio(np.nanmin(r), 2)}–{ratio(np.nanmax(r), 2)}"})
        r = ds.shape_ratio.sel(protocol="finite").values
        ext = np.unravel_index(np.nanargmax(np.abs(np.log(r))), r.shape)
        self.check("the finite map's most extreme shape ratio sits where the body does not move (|stride| < 1e-6)",
                   m["finite"][ext] < 1e-6)
        self.set(map_ratio_extreme=f"κ1 = {sig(kappa1[ext[0]], 2)}, α~ = {alpha_text(alpha[ext[1]])}",
                 map_curvature_against=int(np.sum(ds.curvature_wave_direction.values < 0)))
        self.check("neither map has a ridge of the shape ratio near α~ = 1 (no value above 2 for 0.3 ≤ α~ ≤ 3)",
                   not np.any(ds.shape_ratio.values[..., (alpha >= 0.3) & (alpha <= 3)] > 2))

    # .. sensitivity .........................................................................................
    def sensitivity(self) -> None:
        d = self.data
        triples = paper.sensitivity_triples({p: d.nc(f"sensitivity_{p}") for p in paper.SENSITIVITY})
        k0 = {p: d.nc(f"sensitivity_kappa0_{p}") for p in paper.SENSITIVITY}

        def ratios(t):
            low, mid, high = t
            return high / mid, low / mid

        rows = []
        for region in paper.REGIONS:
            per = {p: [ratios(triples[pr][region.label][p]) for pr in paper.PROTOCOLS] for p in paper.SENSITIVITY}
            same = all(np.allclose(per[p][0], per[p][1], rtol=1e-3) for p in paper.SENSITIVITY)
            for k, protocol in enumerate(paper.PROTOCOLS if not same else ("finite = steady",)):
                cells = [f"({region.label}) α~ {region.alpha:g}, κ1 {region.kappa1:g}" if k == 0 else f"({region.label})",
                         protocol]
                cells += [f"{ratio(per[p][k][0])} / {ratio(per[p][k][1])}" for p in paper.SENSITIVITY]
                rows.append(cells)
        k0_ratio = {}
        for alpha, protocols in ((10.0, paper.PROTOCOLS), (31.622776601683796, ("steady",))):
            for protocol in protocols:
                cells = [f"α~ {alpha_text(alpha)}, κ1 0", protocol]
                for p in paper.SENSITIVITY:
                    t = series(k0[p], "stride", protocol=protocol, alpha=alpha)
                    k0_ratio[(alpha, protocol, p)] = ratios(t)
                    text = f"{ratio(t[2] / t[1])} / {ratio(t[0] / t[1])}"
                    flags = series(k0[p], "periodicity_residual", protocol=protocol, alpha=alpha)
                    if protocol == "steady" and np.any(flags > STEADY_TOL):
                        text += " ns"
                    cells.append(f"**{text}**" if protocol == "steady" and alpha == 10.0 else text)
                rows.append(cells)
        self.set(sensitivity_table=table(["point", "protocol", "κ2 (μ_n)", "Q~", "EI~"], rows))
        reg = d.json("regions")
        self.set(nominal_a=sig(reg["a"]["finite"]["stride"], 3), nominal_b_f=sci(reg["b"]["finite"]["stride"]),
                 nominal_b_s=sci(reg["b"]["steady"]["stride"]), nominal_c=sig(reg["c"]["finite"]["stride"], 3),
                 nominal_d=sci(reg["d"]["finite"]["stride"]),
                 nominal_k0_f=num(series(k0["Q"], "stride", protocol="finite", alpha=10.0)[1]),
                 nominal_k0_s=num(series(k0["Q"], "stride", protocol="steady", alpha=10.0)[1]))
        # Q1 at region d and on the κ1 = 0 cycle
        d_f = {p: ratios(triples["finite"]["d"][p]) for p in paper.SENSITIVITY}
        d_s = {p: ratios(triples["steady"]["d"][p]) for p in paper.SENSITIVITY}
        only_mu = lambda r: all(abs(r["kappa2"][0] - 1) > 5 * abs(r[p][0] - 1) for p in ("Q", "EI"))  # noqa: E731
        doubles = lambda r: r["kappa2"][0] >= 1.8  # noqa: E731
        cyc = {p: k0_ratio[(10.0, "steady", p)] for p in paper.SENSITIVITY}
        verdict = "holds" if only_mu(d_f) and doubles(d_f) else (
            "fails at region d; qualitatively at κ1 = 0 on the limit cycle" if only_mu(cyc) else "fails")
        self.set(Q1_f=f"region d (α~ 30, κ1 0.1): κ2 ±50 % → ×{ratio(d_f['kappa2'][0])}/×{ratio(d_f['kappa2'][1])}; "
                      f"Q~ → ×{ratio(d_f['Q'][0], 2)}/×{ratio(d_f['Q'][1])}; "
                      f"EI~ → ×{ratio(d_f['EI'][0])}/×{ratio(d_f['EI'][1], 2)}",
                 Q1_s=f"same: ×{ratio(d_s['kappa2'][0])}/×{ratio(d_s['kappa2'][1])}; ×{ratio(d_s['Q'][0], 2)}; "
                      f"×{ratio(d_s['EI'][0])}",
                 Q1_verdict=f"**{verdict}**",
                 Q1_k0=f"κ2 +50 % → ×{ratio(cyc['kappa2'][0])}, −50 % → ×{ratio(cyc['kappa2'][1])}; Q~, EI~ → "
                       f"×{ratio(cyc['Q'][0])}",
                 Q1_k0_up=ratio(cyc["kappa2"][0], 2), Q1_k0_down=ratio(cyc["kappa2"][1], 2))
        self.check("Q1: on the κ1 = 0 limit cycle (α~ = 10) Q~ and EI~ change the stride by less than 0.1 %",
                   all(abs(cyc[p][k] - 1) < 1e-3 for p in ("Q", "EI") for k in (0, 1)))
        self.check("Q1: at region d, Q~ and EI~ change the stride more than κ2 does (both protocols)",
                   all(abs(r[p][0] - 1) > abs(r["kappa2"][0] - 1) for r in (d_f, d_s) for p in ("Q", "EI")))
        # Q2 at regions a and c
        a, c = ({p: ratios(triples["finite"][g][p]) for p in paper.SENSITIVITY} for g in ("a", "c"))
        rises = {"Q": a["Q"][0] > 1 + 0.05 and c["Q"][0] > 1 + 0.05,
                 "EI": a["EI"][1] > 1 + 0.05 and c["EI"][1] > 1 + 0.05,
                 "kappa2": a["kappa2"][0] > 1 + 0.05 and c["kappa2"][0] > 1 + 0.05}
        negligible = abs(a["kappa2"][0] - 1) < 0.05 and abs(c["kappa2"][0] - 1) < 0.05
        parts = [name for name, key in (("Q~", "Q"), ("EI~", "EI"), ("μ_n", "kappa2")) if rises[key]]
        self.set(Q2_f=f"Q~ +50 %: ×{ratio(a['Q'][0], 2)} (a), ×{ratio(c['Q'][0], 2)} (c); EI~ −50 %: "
                      f"×{ratio(a['EI'][1], 2)}, ×{ratio(c['EI'][1], 2)}; κ2 +50 %: ×{ratio(a['kappa2'][0])}, "
                      f"×{ratio(c['kappa2'][0])}",
                 Q2_s="identical (already periodic)" if all(
                     np.allclose(triples["finite"][g][p], triples["steady"][g][p], rtol=1e-4)
                     for g in ("a", "c") for p in paper.SENSITIVITY) else "see the table",
                 Q2_verdict=f"**{'holds' if all(rises.values()) else 'holds for ' + ' and '.join(parts) if parts else 'fails'}"
                            f"{'; μ_n effect negligible' if negligible else ''}**",
                 Q2_c_down=ratio(c["kappa2"][1]))
        self.check("Q2: at (c) both −50 % and +50 % in μ_n make the reverse gait faster (not monotone)",
                   c["kappa2"][0] > 1 and c["kappa2"][1] > 1)

    # .. further statements of the paper ....................................................................
    def further(self) -> None:
        d = self.data
        directions, positive, files, points = [], [], 0, 0
        for name in d.sweep_names():
            ds = d.nc(name)
            files += 1
            points += int(ds.status.size)
            if "curvature_wave_direction" in ds:
                directions.append(ds.curvature_wave_direction.values.ravel())
            stride = ds.stride.values
            for index in zip(*np.nonzero(stride > 0)):
                coords = {dim: ds[dim].values[i] for dim, i in zip(ds.stride.dims, index)}
                positive.append((name, coords, float(stride[index])))
        directions = np.concatenate(directions)
        defined = directions[np.isfinite(directions)]
        reg = d.json("regions")
        self.set(curvature_with=int(np.sum(defined > 0)), curvature_defined=defined.size,
                 curvature_against=int(np.sum(defined < 0)), data_files=files, data_points=points,
                 positive_count=len(positive),
                 region_c=num(reg["c"]["finite"]["stride"]), region_d=sci(reg["d"]["finite"]["stride"]),
                 region_b_curvature=sig(reg["b"]["finite"]["max_curvature"], 2),
                 region_b_stride=sci(reg["b"]["finite"]["stride"]))
        self.check("the curvature wave travels with the torque wave at every point of every sweep file",
                   defined.size and np.all(defined > 0))
        self.check("regions (c) and (d) move the same way (both against the wave)",
                   reg["c"]["finite"]["stride"] < 0 and reg["d"]["finite"]["stride"] < 0)
        if positive:
            kappas = sorted({float(c.get("kappa1", math.nan)) for _, c, _ in positive})
            alphas = [float(c.get("alpha", math.nan)) for _, c, _ in positive]
            names = sorted({n for n, _, _ in positive})
            who = "It sits" if len(positive) == 1 else "Both sit" if len(positive) == 2 else f"All {len(positive)} sit"
            self.set(positive_text=f"{who} in {', '.join(f'`{n}.nc`' for n in names)} at κ1 = "
                                   f"{', '.join(sig(k, 2) for k in kappas)} with α~ ≥ {alpha_text(min(alphas))} and "
                                   f"measure at most {sci(max(v for _, _, v in positive))} body lengths per period, "
                                   "which is noise.")
            self.check("every positive stride in the data is below 1e-6 body lengths per period",
                       max(v for _, _, v in positive) < 1e-6)
        else:
            self.set(positive_text="")
        wave = d.nc("wave_direction")
        self.set(direction_positive=int(np.sum(wave.stride.values > 0)), direction_points=int(wave.stride.size))

    # .. hypotheses ............................................................................................
    def protocol(self) -> None:
        d = self.data
        lengths, long_runs, scheme = d.nc("protocol_length"), d.nc("long_runs"), d.nc("scheme_dt")
        alphas = [float(a) for a in lengths.alpha.values]
        cycle = {a: at(scheme, "stride", protocol="steady", scheme="bdf2", dt=0.02, alpha=a) for a in alphas}
        rows = []
        for periods in lengths.periods.values:
            rows.append([f"{periods}"] + [num(at(lengths, "stride", periods=int(periods), alpha=a)) for a in alphas])
        for periods in long_runs.periods.values:
            rows.append([f"{periods}"] + [num(at(long_runs, "stride", periods=int(periods), alpha=a))
                                          if a in [float(x) for x in long_runs.alpha.values] else "" for a in alphas])
        rows.append(["limit cycle (`scheme_dt`, BDF2, T/50)"] +
                    [_flag(scheme, num(cycle[a]), protocol="steady", scheme="bdf2", dt=0.02, alpha=a) for a in alphas])
        self.set(protocol_table=table(["periods \\ α~"] + [alpha_text(a) for a in alphas], rows))
        ratio20 = [at(lengths, "shape_ratio", periods=20, alpha=a) for a in alphas]
        cycle_ratios = [at(scheme, "shape_ratio", protocol="steady", scheme="bdf2", dt=0.02, alpha=a) for a in alphas]
        longest = int(max(long_runs.periods.values))
        self.set(ratios_20=", ".join(ratio(r) for r in ratio20),
                 ratios_long=", ".join(f"{ratio(at(long_runs, 'shape_ratio', periods=longest, alpha=float(a)))} "
                                       f"(α~ = {alpha_text(a)})" for a in long_runs.alpha.values),
                 longest=longest,
                 ratios_cycle=span(ratio(min(cycle_ratios), 2), ratio(max(cycle_ratios), 2)))
        every = [at(lengths, "stride", periods=int(p), alpha=a) for p in lengths.periods.values for a in alphas] + \
            [float(v) for v in long_runs.stride.values.ravel()]
        self.check("(a) no run length gives a positive stride", all(v < 0 for v in every))
        approach = all(np.all(np.diff(series(lengths, "stride", alpha=a)) <= 1e-4) for a in alphas if a >= 0.1)
        self.check("(a) for α~ ≥ 0.1 the finite strides grow in magnitude with the run length (towards the cycle)",
                   approach)

        def efold(alpha, n1, n2, source1, source2):
            s_inf = cycle[alpha]
            g1 = s_inf - at(source1, "stride", periods=n1, alpha=alpha)
            g2 = s_inf - at(source2, "stride", periods=n2, alpha=alpha)
            return (n2 - n1) / math.log(g1 / g2) if g1 / g2 > 1 else math.nan

        tau1 = efold(1.0, 50, 200, lengths, lengths)
        tau3 = efold(3.16, 1000, 3000, long_runs, long_runs)
        tau10 = efold(10.0, 1000, 3000, long_runs, long_runs)
        self.set(tau_1=f"{tau1:.0f}", tau_3=f"{tau3:.0f}", tau_10=f"{tau10:.0f}",
                 tau_exponent=f"{math.log(tau10 / tau1) / math.log(10.0):.1f}",
                 half_10=percent(at(long_runs, "stride", periods=longest, alpha=10.0) / cycle[10.0]))
        twenty = [at(lengths, "stride", periods=20, alpha=a) for a in (3.16, 10.0, 31.6, 100.0)]
        self.set(halfdecade=", ".join(f"{twenty[i] / twenty[i + 1]:.1f}" for i in range(3)),
                 long_1=", ".join(num(at(long_runs, "stride", periods=int(p), alpha=1.0)) for p in long_runs.periods.values),
                 cycle_1=num(cycle[1.0]))
        drifting = (long_runs.periodicity_residual.values <= TRANSIENT) & (long_runs.steady.values == 0)
        arrived = long_runs.steady.values == 1
        self.set(long_drifting=int(drifting.sum()), long_arrived=int(arrived.sum()),
                 long_drifting_alpha=" and ".join(alpha_text(a) for a in long_runs.alpha.values[drifting.any(axis=0)]),
                 long_arrived_alpha=" and ".join(alpha_text(a) for a in long_runs.alpha.values[arrived.any(axis=0)]))
        self.check("(a) the long runs that are not at the limit cycle repeat their period (ρ₁ ≤ 1e-3) and are still "
                   "not steady; those flagged steady have the limit cycle's stride to 1e-4",
                   drifting.sum() > 0 and all(abs(v - cycle[float(a)]) < 1e-4 for row in range(long_runs.periods.size)
                                              for a, v, ok in zip(long_runs.alpha.values, long_runs.stride.values[row],
                                                                  arrived[row]) if ok))
        self.check("(a) at α~ = 1 the runs of 1000 and 3000 periods reach the limit-cycle stride to 1e-4",
                   all(abs(at(long_runs, "stride", periods=int(p), alpha=1.0) - cycle[1.0]) < 1e-4
                       for p in long_runs.periods.values))

    def actuation(self) -> None:
        d = self.data
        torque_f, scheme = d.nc("damping_slice"), d.nc("scheme_dt")
        am, matched, curv = d.nc("actuation_active_moment"), d.nc("actuation_active_moment_matched"), \
            d.nc("actuation_curvature")
        columns = (0.01, 0.1, 1.0, 10.0, 100.0)
        lengths = d.nc("protocol_length")

        def row(label, ds, protocol, source=None):
            cells = [label, protocol]
            for a in columns:
                if source == "torque":
                    value = at(lengths, "stride", periods=20, alpha=a) if protocol == "finite" else \
                        at(scheme, "stride", protocol="steady", scheme="bdf2", dt=0.02, alpha=a)
                    cells.append(num(value))
                else:
                    cells.append(_flag(ds, num(at(ds, "stride", protocol=protocol, alpha=a)), protocol=protocol, alpha=a))
            if source == "torque":
                first = at(lengths, "shape_ratio", periods=20, alpha=0.01) if protocol == "finite" else \
                    at(scheme, "shape_ratio", protocol="steady", scheme="bdf2", dt=0.02, alpha=0.01)
                last = at(lengths, "shape_ratio", periods=20, alpha=10.0) if protocol == "finite" else \
                    at(scheme, "shape_ratio", protocol="steady", scheme="bdf2", dt=0.02, alpha=10.0)
            else:
                first, last = (at(ds, "shape_ratio", protocol=protocol, alpha=a) for a in (0.01, 10.0))
            cells.append(f"{ratio(first)} / {ratio(last)}")
            return cells

        amplitude = lambda ds: json.loads(ds.attrs["fixed"])["actuation.amplitude"]  # noqa: E731
        rows = [row("torque (66)", None, p, "torque") for p in paper.PROTOCOLS]
        rows += [row(f"active moment ({amplitude(matched):.4g})", matched, p) for p in paper.PROTOCOLS]
        rows += [row(f"active moment ({amplitude(am):.5g})", am, p) for p in paper.PROTOCOLS]
        rows += [row(f"curvature κ0 ({amplitude(curv):.3g})", curv, p) for p in paper.PROTOCOLS]
        damped = d.nc("actuation_damped_curvature")
        rows += [row(f"damped curvature κ0 ({amplitude(damped):.3g})", damped, p) for p in paper.PROTOCOLS]
        self.set(actuation_table=table(["mode (amplitude)", "protocol"] + [f"α~ = {alpha_text(a)}" for a in columns] +
                                       ["d_tail/d_head (0.01 / 10)"], rows),
                 am_amplitude=f"{amplitude(am):.5g}", matched_amplitude=f"{amplitude(matched):.4g}",
                 curv_amplitude=f"{amplitude(curv):.3g}",
                 am_curvature=sig(at(am, "max_curvature", protocol="finite", alpha=0.01), 3),
                 matched_curvature=sig(at(matched, "max_curvature", protocol="finite", alpha=0.01), 4),
                 torque_curvature=sig(at(torque_f, "max_curvature", protocol="finite", alpha=0.01), 4),
                 matched_stride=num(at(matched, "stride", protocol="finite", alpha=0.01), 2),
                 torque_stride=num(at(torque_f, "stride", protocol="finite", alpha=0.01), 2))
        same = max(float(np.nanmax(np.abs(curv[n].values / am[n].values - 1)))
                   for n in ("stride", "shape_ratio", "max_curvature"))
        self.set(curvature_same=sci(same))
        # The damped preferred curvature (issue 13): the damping resists Ω_b − κ0, not Ω_b.
        steady_damped = series(damped, "stride", protocol="steady")
        self.set(damped_low=num(at(damped, "stride", protocol="finite", alpha=0.01)),
                 damped_high=num(at(damped, "stride", protocol="finite", alpha=100.0)),
                 curv_high=num(at(curv, "stride", protocol="finite", alpha=100.0)),
                 damped_cycle_min=num(float(np.nanmin(steady_damped))),
                 damped_cycle_max=num(float(np.nanmax(steady_damped))),
                 damped_cycle_curvature=sig(at(damped, "max_curvature", protocol="steady", alpha=100.0), 3),
                 damped_shape_max=ratio(float(np.nanmax(damped.shape_ratio.values))))
        self.check("(b) the damped preferred curvature keeps the finite-run stride at high damping "
                   "(|stride| at α~ = 100 above half its value at α~ = 0.01) and never reverses it",
                   abs(at(damped, "stride", protocol="finite", alpha=100.0))
                   > 0.5 * abs(at(damped, "stride", protocol="finite", alpha=0.01))
                   and np.all(damped.stride.values < 0))
        self.check("(b) the curvature mode equals the active moment A = EI~ κ0 to 1e-6 under both protocols",
                   same < 1e-6)
        strides = np.concatenate([ds.stride.values.ravel() for ds in (am, matched, curv)])
        self.check("(b) no actuation mode gives a positive stride", np.all(strides < 0))
        self.check("(b) no actuation mode gives a shape ratio above 2 or an efficiency that peaks at α~ > 1",
                   all(np.nanmax(ds.shape_ratio.values) < 2 and
                       all(ds.alpha.values[int(np.nanargmax(series(ds, "efficiency", protocol=p)))] <= 1.0
                           for p in paper.PROTOCOLS) for ds in (am, matched, curv)))
        self.check("(b) with the curvature-matched muscle couples the crawler is faster than with the torque",
                   at(matched, "stride", protocol="finite", alpha=0.01) < at(torque_f, "stride", protocol="finite",
                                                                             alpha=0.01))
        ns = [float(a) for a in matched.alpha.values if at(matched, "periodicity_residual", protocol="steady",
                                                           alpha=float(a)) > STEADY_TOL]
        self.set(matched_ns=", ".join(alpha_text(a) for a in ns) or "none")

    def direction(self) -> None:
        d = self.data
        wave, mirror = d.nc("wave_direction"), d.json("wave_direction_mirror")
        rows = []
        for point in mirror["points"]:
            a, k = point["alpha"], point["kappa1"]

            def s(direction, heading, phase=0.0):
                return at(wave, "stride", **{"actuation.direction": direction, "initial.heading": heading,
                                             "actuation.phase": phase, "kappa1": k, "alpha": a})

            def r(direction, heading):
                return at(wave, "shape_ratio", **{"actuation.direction": direction, "initial.heading": heading,
                                                  "actuation.phase": 0.0, "kappa1": k, "alpha": a})
            rows.append([f"{alpha_text(a)}, {k:g}", num(s("tail_to_head", 0.0), 5), num(s("head_to_tail", 180.0), 5),
                         num(s("head_to_tail", 0.0), 5), num(s("tail_to_head", 0.0, math.pi), 5),
                         f"{ratio(r('tail_to_head', 0.0))} / {ratio(r('head_to_tail', 180.0))}",
                         sci(point["position_mismatch"])])
        self.set(direction_table=table(["α~, κ1", "tail → head, heading 0", "head → tail, heading 180",
                                        "head → tail, heading 0", "tail → head, phase π", "d_tail/d_head t→h / h→t",
                                        "max\\|r_h→t(s) − r_t→h(1−s) + (1,0)\\|"], rows))
        values = wave.stride
        heading_same = float(np.nanmax(np.abs(values.sel({"initial.heading": 0.0}).values -
                                              values.sel({"initial.heading": 180.0}).values)))
        phase_same = float(np.nanmax(np.abs(values.sel({"actuation.phase": 0.0}).values -
                                            values.sel({"actuation.phase": math.pi}, method="nearest").values)))
        directions_gap = max(abs(p["stride_mirrored"] - p["stride_forward"]) for p in mirror["points"])
        self.set(heading_gap=sci(heading_same), phase_gap=sci(phase_same), mirror_gap=sci(directions_gap),
                 mirror_dynamics=sci(max(max(p["curvature_mismatch"], p["velocity_mismatch"])
                                         for p in mirror["points"])),
                 refine="; ".join(f"{sci(p['position_mismatch'])} at dt = T/{round(1 / p['dt'])}"
                                  for p in mirror["refinement"]))
        self.check("(c) the heading does not change the stride by more than 1e-9", heading_same < 1e-9)
        self.check("(c) flipping the wave's sign (phase π) leaves every stride unchanged to 1e-12", phase_same < 1e-12)
        self.check("(c) the mirrored run has the same dynamics (Ω_b, V) to 1e-10",
                   all(max(p["curvature_mismatch"], p["velocity_mismatch"]) < 1e-10 for p in mirror["points"]))
        mism = [p["position_mismatch"] for p in mirror["refinement"]]
        self.check("(c) the mirror's position mismatch falls as dt is refined", all(np.diff(mism) < 0))
        first = mirror["points"][0]
        self.check("(c) neither wave direction gives a low-damping shape ratio within 10 % of 0.8",
                   all(abs(r / 0.8 - 1) > CLOSE for r in (first["shape_ratio_forward"], first["shape_ratio_mirrored"])))
        self.check("(c) no wave direction, heading or phase gives a positive stride relative to the wave",
                   np.all(values.values < 0))

    def scheme(self) -> None:
        ds = self.data.nc("scheme_dt")
        columns = (0.01, 0.316, 1.0, 10.0, 100.0)
        rows = []
        for protocol in paper.PROTOCOLS:
            for scheme, label in (("backward_euler", "BE"), ("bdf2", "BDF2")):
                for dt in (0.02, 0.01):
                    where = dict(protocol=protocol, scheme=scheme, dt=dt)
                    rows.append([f"{label}, T/{round(1 / dt)}", protocol] +
                                [_flag(ds, num(at(ds, "stride", alpha=a, **where)), alpha=a, **where) for a in columns] +
                                [ratio(at(ds, "shape_ratio", alpha=0.01, **where))])
        self.set(scheme_table=table(["scheme, dt", "protocol"] + [f"α~ = {alpha_text(a)}" for a in columns] +
                                    ["d_tail/d_head at 0.01"], rows))
        be, bdf = (series(ds, "stride", protocol="finite", scheme=s, dt=0.02) for s in ("backward_euler", "bdf2"))
        be_r, bdf_r = (series(ds, "shape_ratio", protocol="finite", scheme=s, dt=0.02) for s in ("backward_euler", "bdf2"))
        alphas = ds.alpha.values
        low = alphas <= 0.1

        def first_be(dt):
            return at(ds, "stride", protocol="finite", scheme="backward_euler", dt=dt, alpha=0.01)
        self.set(be_stride=percent(float(np.max(be / bdf - 1)), 1),
                 be_ratio=span(percent(float(np.min(be_r[low] / bdf_r[low] - 1)), 0)[:-2],
                               percent(float(np.max(be_r[low] / bdf_r[low] - 1)), 0)[:-2], " %"),
                 be_sequence=f"{num(first_be(0.02))}, then {num(first_be(0.01))}, towards "
                             f"{num(at(ds, 'stride', protocol='finite', scheme='bdf2', dt=0.01, alpha=0.01))}")
        ns = ds.periodicity_residual.sel(protocol="steady").values
        flagged = ns[ns > STEADY_TOL]
        self.set(scheme_ns=f"{sci(flagged.min())} and {sci(flagged.max())}" if flagged.size else "—")
        e1 = abs(at(ds, "stride", protocol="finite", scheme="backward_euler", dt=0.02, alpha=0.01) -
                 at(ds, "stride", protocol="finite", scheme="bdf2", dt=0.01, alpha=0.01))
        e2 = abs(at(ds, "stride", protocol="finite", scheme="backward_euler", dt=0.01, alpha=0.01) -
                 at(ds, "stride", protocol="finite", scheme="bdf2", dt=0.01, alpha=0.01))
        self.check("(d) backward Euler converges to BDF2 at first order (halving dt halves the gap, ±30 %)",
                   1.4 < e1 / e2 < 2.6)
        self.check("(d) no scheme or step changes the sign of a stride", np.all(ds.stride.values < 0))

    def friction(self) -> None:
        eps, moment = self.data.nc("friction_eps"), self.data.nc("moment_balance")
        columns = (0.01, 1.0, 10.0, 31.6, 100.0)
        rows = []
        for protocol in paper.PROTOCOLS:
            for value in eps.eps_v.values:
                if protocol == "steady" and float(value) not in (0.1, 1e-4):
                    continue
                rows.append([f"ε_v = {float(value):g}", protocol] +
                            [_flag(eps, num(at(eps, "stride", protocol=protocol, eps_v=float(value), alpha=a)),
                                   protocol=protocol, eps_v=float(value), alpha=a) for a in columns])
        for protocol in paper.PROTOCOLS:
            where = {"protocol": protocol, "body.moment_balance": "kirchhoff"}
            rows.append(["Kirchhoff powers", protocol] +
                        [_flag(moment, num(at(moment, "stride", alpha=a, **where)), alpha=a, **where) for a in columns])
        self.set(friction_table=table(["variant", "protocol"] + [f"α~ = {alpha_text(a)}" for a in columns], rows))
        steady = eps.stride.sel(protocol="steady").values
        spread = float(np.max(np.ptp(steady, axis=0) / np.abs(np.mean(steady, axis=0))))
        fin = lambda v, a: at(eps, "stride", protocol="finite", eps_v=v, alpha=a)  # noqa: E731
        self.set(eps_steady=percent(spread, 1), eps_10=percent(abs(fin(1e-4, 10.0) / fin(1e-3, 10.0) - 1), 1),
                 eps_100=percent(abs(fin(1e-4, 100.0) / fin(1e-3, 100.0) - 1), 0))
        powers = float(np.nanmax(np.abs(moment.stride.sel({"body.moment_balance": "kirchhoff"}).values /
                                        moment.stride.sel({"body.moment_balance": "tjavaras"}).values - 1)))
        self.set(powers_change=percent(powers, 1))
        self.check("(e) on the limit cycle ε_v from 1e-1 to 1e-4 changes the stride by less than 1 %", spread < 0.01)
        self.check("(e) the (1+ε) powers change the strides by less than 0.5 %", powers < 5e-3)
        self.check("(e) no regularisation or moment balance changes the sign of a stride",
                   np.all(eps.stride.values < 0) and np.all(moment.stride.values < 0))

    def amplitude(self) -> None:
        d = self.data
        amp, q260, sine = d.nc("torque_amplitude"), d.nc("damping_slice_Q260"), d.json("sine_consistency")
        qs = [float(q) for q in amp.Q.values if q <= 400]
        rows = [["stride"] + [num(at(amp, "stride", alpha=0.01, Q=q), 3) for q in qs],
                ["max κ"] + [fix(at(amp, "max_curvature", alpha=0.01, Q=q), 2) for q in qs],
                ["A/λ"] + [fix(at(amp, "amplitude_to_wavelength", alpha=0.01, Q=q), 3) for q in qs],
                ["d_tail/d_head"] + [ratio(at(amp, "shape_ratio", alpha=0.01, Q=q)) for q in qs]]
        self.set(amplitude_table=table(["Q~ (α~ = 0.01)"] + [f"{q:g}" for q in qs], rows))

        def crossing(name, target, alpha):
            x = np.array([float(q) for q in amp.Q.values])
            y = series(amp, name, alpha=alpha)
            return float(np.interp(target, y, x)) if np.all(np.diff(y) > 0) else math.nan

        q2, q2b = crossing("max_curvature", 2.0, 0.01), crossing("max_curvature", 2.0, 0.1)
        qa, qab = crossing("amplitude_to_wavelength", 0.2, 0.01), crossing("amplitude_to_wavelength", 0.2, 0.1)
        x = np.array([float(q) for q in amp.Q.values])
        self.set(Q_curv2=f"{q2:.0f}", Q_curv2_b=f"{q2b:.0f}", Q_ratio02=f"{qa:.0f}", Q_ratio02_b=f"{qab:.0f}",
                 ratio_at_qa=ratio(float(np.interp(qa, x, series(amp, "shape_ratio", alpha=0.01))), 2),
                 curv_at_qa=fix(float(np.interp(qa, x, series(amp, "max_curvature", alpha=0.01))), 1))
        self.check("(f) max κ and A/λ grow monotonically with Q~ at α~ = 0.01 and 0.1",
                   all(np.all(np.diff(series(amp, n, alpha=a)) > 0) for n in ("max_curvature", "amplitude_to_wavelength")
                       for a in (0.01, 0.1)))
        self.set(sine_lambda=fix(sine["wavelength_at_ratio_0.2"], 3), sine_kappa=fix(sine["curvature_at_ratio_0.2"], 1),
                 sine_ratio2=fix(sine["ratio_for_curvature_2"], 4), sine_ptp=fix(sine["curvature_at_peak_to_peak_0.2"], 1),
                 sine_lambda_both=fix(sine["wavelength_for_both"], 1),
                 sine_units=fix(sine["curvature_at_ratio_0.2"] / (2 * math.pi), 2),
                 sine_nominal=fix(sine["table"][2]["max_curvature"], 2),
                 nominal_ratio=fix(at(d.nc("damping_slice"), "amplitude_to_wavelength", protocol="finite", alpha=0.01), 3),
                 nominal_curv=fix(at(d.nc("damping_slice"), "max_curvature", protocol="finite", alpha=0.01), 2))
        columns = (0.01, 0.1, 0.316, 1.0, 3.16, 10.0, 100.0)
        rows = []
        for name, label in (("stride", "stride"), ("shape_ratio", "d_tail/d_head")):
            for protocol in paper.PROTOCOLS:
                rows.append([f"{label}, {protocol}"] +
                            [_flag(q260, num(at(q260, name, protocol=protocol, alpha=a)) if name == "stride" else
                                   ratio(at(q260, name, protocol=protocol, alpha=a)), protocol=protocol, alpha=a)
                             for a in columns])
        self.set(q260_table=table(["α~"] + [alpha_text(a) for a in columns], rows),
                 q260_ratio=ratio(at(q260, "shape_ratio", protocol="finite", alpha=0.01), 2),
                 q260_aw=fix(at(q260, "amplitude_to_wavelength", protocol="finite", alpha=0.01), 3),
                 q260_curv=fix(at(q260, "max_curvature", protocol="finite", alpha=0.01), 1),
                 q260_eta0=sci(at(q260, "efficiency", protocol="finite", alpha=0.01)),
                 q260_eta_f=sci(at(q260, "efficiency", protocol="finite", alpha=100.0)),
                 q260_eta_s=sci(at(q260, "efficiency", protocol="steady", alpha=100.0)))
        eff = [series(q260, "efficiency", protocol=p) for p in paper.PROTOCOLS]
        self.check("(f) at Q~ = 260 the efficiency falls monotonically with α~ under both protocols",
                   all(np.all(np.diff(e) < 0) for e in eff))
        self.check("(f) at Q~ = 260 no stride is positive and no shape ratio is near 4",
                   np.all(q260.stride.values < 0) and np.all(q260.shape_ratio.values < 2))

    def problems(self) -> None:
        d = self.data
        slice_steady = at(d.nc("damping_slice"), "stride", protocol="steady", alpha=100.0)
        chain9 = at(d.nc("scheme_dt"), "stride", protocol="steady", scheme="bdf2", dt=0.02, alpha=100.0)
        fine = at(d.nc("scheme_dt"), "stride", protocol="steady", scheme="bdf2", dt=0.01, alpha=100.0)
        self.set(loose_20=num(slice_steady), loose_9=num(chain9), loose_fine=num(fine),
                 loose_spread=percent(abs(slice_steady / chain9 - 1), 1))

    def build(self) -> None:
        for section in (self.setup, self.slice, self.maps, self.sensitivity, self.further, self.protocol,
                        self.actuation, self.direction, self.scheme, self.friction, self.amplitude, self.problems):
            section()
        holds = [c for c in self.checks if c.holds]
        self.set(checks_table=table(["", "statement of this page, checked against the data"],
                                    [["✓" if c.holds else "**✗ does not hold**", c.statement.replace("|", "\\|")]
                                     for c in self.checks]),
                 checks_summary=f"{len(holds)} of {len(self.checks)} hold" +
                 ("" if len(holds) == len(self.checks) else
                  f"; **{len(self.checks) - len(holds)} do not: the prose around them is out of date**"))


def _local_maxima(values: np.ndarray) -> list[tuple[int, int]]:
    """Strict local maxima over the 8 neighbours, the grid's edges included."""
    found = []
    rows, cols = values.shape
    for i in range(rows):
        for j in range(cols):
            neighbours = [values[a, b] for a in range(max(0, i - 1), min(rows, i + 2))
                          for b in range(max(0, j - 1), min(cols, j + 2)) if (a, b) != (i, j)]
            if all(values[i, j] > v for v in neighbours):
                found.append((i, j))
    return found


def _where_text(mask: np.ndarray, alpha: np.ndarray, kappa1: np.ndarray) -> str:
    if not mask.any():
        return "none"
    k, a = np.nonzero(mask)
    return f"κ1 ≤ {sig(kappa1[k].max(), 2)} and α~ ≤ {alpha_text(alpha[a].max())}"


def _duration(seconds: float) -> str:
    minutes, rest = divmod(int(round(seconds)), 60)
    return f"{minutes} min {rest:02d} s" if minutes else f"{rest} s"


def hypotheses_figure(data: Data, path: Path) -> Path:
    """The damping slice (κ1 = 0) under every hypothesis: stride and shape ratio, three rows.

    Top: the measurement protocol (finite runs of 5 … 3000 periods against the limit cycle).
    Middle: the variants (scheme and dt, ε_v, moment balance, actuation mode, Q~ = 260) on the
    limit cycle; bottom: the same as finite runs of 20 periods. Limit cycles whose residual stayed
    above 1e-5 are left out.
    """
    plt = paper._pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(10, 10.5), sharex=True, constrained_layout=True)
    slice_ds, lengths, long_runs = data.nc("damping_slice"), data.nc("protocol_length"), data.nc("long_runs")

    def line(ax, ds, name, label, style, protocol=None, **where):
        part = ds
        if protocol is not None:
            part = part.sel(protocol=protocol)
        for dim, value in where.items():
            part = part.sel({dim: value})
        y = part[name].values.astype(float)
        if protocol == "steady":
            y = np.where(part.periodicity_residual.values <= 1e-5, y, np.nan)
        ax.semilogx(part.alpha.values, y, style, ms=3, label=label)

    for column, name in enumerate(("stride", "shape_ratio")):
        ax = axes[0, column]
        for periods in lengths.periods.values:
            line(ax, lengths, name, f"finite, {periods} periods", "o-", periods=periods)
        for periods in long_runs.periods.values:
            line(ax, long_runs, name, f"finite, {periods} periods", "D-", periods=periods)
        line(ax, slice_ds, name, "limit cycle (steady)", "k-", protocol="steady")
        ax.set_title(f"{name}: protocol (box, BDF2, dt = T/50)")
    variants = (("scheme_dt", "BE, dt = T/50", dict(scheme="backward_euler", dt=0.02)),
                ("scheme_dt", "BE, dt = T/100", dict(scheme="backward_euler", dt=0.01)),
                ("scheme_dt", "BDF2, dt = T/100", dict(scheme="bdf2", dt=0.01)),
                ("friction_eps", "ε_v = 0.1", dict(eps_v=0.1)),
                ("friction_eps", "ε_v = 1e-4", dict(eps_v=1e-4)),
                ("moment_balance", "Kirchhoff (1+ε) powers", {"body.moment_balance": "kirchhoff"}),
                ("actuation_active_moment_matched", "active moment 21.04", {}),
                ("damping_slice_Q260", "Q~ = 260", {}))
    for row, protocol in ((1, "steady"), (2, "finite")):
        for column, name in enumerate(("stride", "shape_ratio")):
            ax = axes[row, column]
            line(ax, slice_ds, name, "nominal (torque, Q~ = 66)", "k-", protocol=protocol)
            for stem, label, where in variants:
                line(ax, data.nc(stem), name, label, ".--", protocol=protocol, **where)
            ax.set_title(f"{name}: variants, {'limit cycle' if protocol == 'steady' else 'finite 20 periods'}")
    for ax in axes[:, 0]:
        ax.axhline(0.0, color="0.5", lw=0.7)
        ax.set_ylabel("stride λ (+ = with the wave)")
    for ax in axes[:, 1]:
        ax.set_ylabel("d_tail/d_head")
    for ax in axes[-1]:
        ax.set_xlabel("damping α~ (κ1 = 0)")
    axes[0, 0].legend(fontsize=6, ncol=2)
    axes[1, 0].legend(fontsize=6, ncol=2)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_figures(data: Data, figures: Path) -> None:
    figures.mkdir(parents=True, exist_ok=True)
    paper.plot_damping_slice(data.nc("damping_slice"), figures / "damping_slice.png")
    paper.plot_maps(data.nc("map"), figures / "maps.png")
    paper.plot_log_maps(data.nc("map"), figures / "maps_log_stride.png")
    paper.plot_sensitivity({p: data.nc(f"sensitivity_{p}") for p in paper.SENSITIVITY}, figures / "sensitivity.png")
    hypotheses_figure(data, figures / "hypotheses_slice.png")


def render(data_dir: Path) -> tuple[str, list[Check]]:
    """The report's markdown and its checks, from the data in ``data_dir``."""
    report = Report(Data(data_dir))
    report.build()
    text = Template(TEMPLATE.read_text()).substitute(report.values)
    return text, report.checks


def write_report(data_dir: Path, docs_dir: Path, figures: bool = True,
                 log: Callable[[str], None] = print) -> Written:
    """Write ``docs_dir/reproduction.md`` and (with ``figures``) the figures in ``docs_dir/figures``."""
    from fem_rod.io.results import atomic_write

    text, checks = render(data_dir)
    if figures:
        log(f"figures: {', '.join(FIGURES)} -> {docs_dir / 'figures'}")
        write_figures(Data(data_dir), docs_dir / "figures")
    path = docs_dir / REPORT
    atomic_write(path, lambda tmp: tmp.write_text(text))
    return Written(path, docs_dir / "figures", checks)


__all__ = ["write_report", "render", "MissingData", "Check", "Written", "TEMPLATE"]
