"""The reproduction study behind ``docs/reproduction.md``: every study in one command, with a manifest.

``fem-rod reproduce`` (:mod:`fem_rod.cli.reproduce`) runs :func:`run_studies` and then
writes the report (:mod:`fem_rod.paper.report`). The studies
(:data:`STUDIES`, selectable by name):

* the paper's studies (:mod:`fem_rod.paper.studies`): ``slice``, ``maps``, ``regions``,
  ``sensitivity``;
* the cross-checks of the two solvers, ``solvers``;
* the hypotheses for the failed claims (docs/theory/steady_states.md#theory-paper-studies): ``protocol`` (a), ``actuation``
  (b), ``direction`` (c), ``scheme`` (d), ``friction`` (e), ``amplitude`` (f), and
  ``sensitivity_kappa0`` (the claim Q1 on the κ1 = 0 line).

Their sweep specs are ``demos/reproduction/specs/*.toml`` (the protocol is an axis of
each) and the functions of :mod:`fem_rod.paper.studies`. Data go to one directory
(default ``demos/reproduction/data``): the sweep files (netCDF), a few JSON files and
``manifest.json``, which records for every study the code it was computed with (the
git commit, uncommitted changes, and a fingerprint of the source files that can change
a number), the package versions, the machine, the wall time and the points computed.

Resuming: a study whose data were computed by the same source fingerprint continues
where it stopped (the sweeps resume point by point; a finished study computes
nothing). A study whose data come from other code is computed again from scratch, as
is every selected study with ``fresh``.
"""
from __future__ import annotations

import dataclasses

import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from fem_rod.io.files import InputFileError, read_json
from fem_rod.io.results import atomic_write
from fem_rod.paper import studies as paper

REPO = Path(__file__).resolve().parents[2]
SPECS = REPO / "demos" / "reproduction" / "specs"
DEFAULT_DATA = REPO / "demos" / "reproduction" / "data"
DEFAULT_DOCS = REPO / "docs"
QUICK_REFERENCE = REPO / "demos" / "reproduction" / "quick_reference.nc"
MANIFEST = "manifest.json"
MANIFEST_FORMAT = "fem_rod-reproduction-manifest-1"

# What can change a number: the package without its command line, figures and report writer,
# the forms, the scenes and the specs. A change elsewhere (docs, tests, the report's prose)
# keeps the data valid.
FINGERPRINT_PATHS = ("fem_rod", "forms", "demos/scenes", "demos/reproduction/specs", "pyproject.toml")
FINGERPRINT_EXCLUDED = ("fem_rod/cli", "fem_rod/viz", "fem_rod/paper/report.py")
PACKAGES = ("numpy", "scipy", "numba", "xarray", "matplotlib", "pydantic", "fenics-dolfinx", "petsc4py",
            "fenics-ufl", "fenics-ffcx", "mpi4py", "dask", "distributed")


@dataclass
class Context:
    """Where a study writes, and how it runs."""

    data: Path
    figures: Path
    workers: Optional[int] = None
    overwrite: bool = False
    log: Callable[[str], None] = print


@dataclass
class Outcome:
    """What one run of a study did."""

    computed: int = 0        # points (or runs) computed now
    total: int = 0           # points (or runs) the study has
    complete: bool = True    # nothing pending any more


@dataclass(frozen=True)
class Study:
    """One study: a name for ``--only``, what it tests, the files it writes, and how to run it."""

    name: str
    title: str
    files: tuple[str, ...]
    run: Callable[[Context], Outcome]
    figures: tuple[str, ...] = ()     # written by the study itself (not from the data files)
    # Added after the main data were computed, by newer code (the report names it and its code);
    # a full `fem-rod reproduce --fresh` computes every study with one code again.
    supplement: bool = False


# --- sweep studies --------------------------------------------------------------------------------

def spec_file(name: str):
    from fem_rod.studies.sweep_spec import load_sweep_spec

    return load_sweep_spec(SPECS / f"{name}.toml")


def _run_sweeps(specs: Sequence, context: Context) -> Outcome:
    from fem_rod.studies.sweep import run_sweep

    outcome = Outcome()
    for spec in specs:
        output = context.data / f"{spec.name}.nc"
        context.log(f"  sweep {spec.name}: {spec.size} points -> {output}")
        report = run_sweep(spec, output, workers=context.workers, overwrite=context.overwrite, progress=True)
        outcome.computed += report.computed
        outcome.total += report.total
        outcome.complete &= report.finished
        failed = report.counts.get("failed", 0) + report.counts.get("error", 0)
        context.log(f"  sweep {spec.name}: {report.computed} computed in {report.wall_time_s:.1f} s, "
                    f"{report.already_done} already done" + (f", {failed} failed (kept as data)" if failed else ""))
    return outcome


def _spec_study(name: str, title: str, spec_names: Sequence[str]) -> Study:
    return Study(name, title, tuple(f"{s}.nc" for s in spec_names),
                 lambda context: _run_sweeps([spec_file(s) for s in spec_names], context))


def _paper_study(name: str, title: str, names: Sequence[str], build: Callable[[Path], list]) -> Study:
    return Study(name, title, tuple(f"{n}.nc" for n in names),
                 lambda context: _run_sweeps(build(context.data), context))


# --- studies that are not sweeps -----------------------------------------------------------------

def _write_json(path: Path, content) -> None:
    text = json.dumps(content, indent=1, sort_keys=False) + "\n"
    atomic_write(path, lambda tmp: tmp.write_text(text))


def _regions(context: Context) -> Outcome:
    path = context.data / "regions.json"
    figures = [context.figures / f"gaits_{p}.png" for p in paper.PROTOCOLS]
    runs = len(paper.REGIONS) * len(paper.PROTOCOLS)
    if path.exists() and all(f.exists() for f in figures) and not context.overwrite:
        return Outcome(0, runs)
    paper.measure_regions(context.data, context.figures, echo=lambda line: context.log("  " + line))
    return Outcome(runs, runs)


MIRROR_POINTS = ((0.01, 0.0), (0.1, 0.0), (1.0, 0.0), (10.0, 0.0), (0.01, 0.5), (0.1, 0.5))
MIRROR_STEPS = (0.02, 0.01, 0.005)


def mirror_check(alpha: float, kappa1: float, dt: Optional[float] = None) -> dict:
    """The wave from tail to head (heading 0) against the wave from head to tail on the body turned
    by 180°: relabelled ``s → 1 - s`` they are one motion, ``r'(s) = r(1 - s) - (1, 0)``."""
    from fem_rod.observables.gait import bending_curvature
    from fem_rod.protocols import measure_run
    from fem_rod.io.scenes import load_scene

    common = [f"alpha={alpha}", f"kappa1={kappa1}", "protocol=\"finite\""] + ([f"dt={dt}"] if dt else [])
    forward = measure_run(load_scene(paper.NOMINAL, common), "box")
    mirrored = measure_run(load_scene(paper.NOMINAL, common + ['actuation.direction="head_to_tail"',
                                                                "initial.heading=180"]), "box")
    a, b = forward.result.trajectory, mirrored.result.trajectory
    shifted = a["r"][:, ::-1, :2] - np.array([1.0, 0.0])
    return {"alpha": alpha, "kappa1": kappa1, "dt": forward.result.scene.numerics.dt,
            "stride_forward": forward.gait.stride, "stride_mirrored": mirrored.gait.stride,
            "shape_ratio_forward": forward.gait.shape_ratio, "shape_ratio_mirrored": mirrored.gait.shape_ratio,
            "position_mismatch": float(np.max(np.abs(b["r"][:, :, :2] - shifted))),
            "curvature_mismatch": float(np.max(np.abs(bending_curvature(b) + bending_curvature(a)[:, ::-1]))),
            "velocity_mismatch": float(np.max(np.abs(b["V"] - a["V"][:, ::-1])))}


def _direction(context: Context) -> Outcome:
    outcome = _run_sweeps([spec_file("wave_direction")], context)
    path = context.data / "wave_direction_mirror.json"
    runs = 2 * (len(MIRROR_POINTS) + len(MIRROR_STEPS) - 1)
    outcome.total += runs
    if path.exists() and not context.overwrite:
        return outcome
    context.log("  mirror check: the wave head to tail on the body turned by 180°, relabelled s -> 1 - s")
    checks = [mirror_check(alpha, kappa1) for alpha, kappa1 in MIRROR_POINTS]
    refinement = [mirror_check(MIRROR_POINTS[0][0], MIRROR_POINTS[0][1], dt) for dt in MIRROR_STEPS[1:]]
    _write_json(path, {"points": checks, "refinement": [checks[0]] + refinement})
    outcome.computed += runs
    return outcome


def sinusoid_wavelength(ratio: float) -> float:
    """λ/L of a sinusoid ``y = A sin 2πx/λ`` with ``A/λ = ratio`` carrying one wavelength along an arc of length 1."""
    from scipy.integrate import quad

    slope = 2.0 * np.pi * ratio
    stretch = quad(lambda u: np.sqrt(1.0 + (slope * np.cos(u)) ** 2), 0.0, 2.0 * np.pi)[0] / (2.0 * np.pi)
    return 1.0 / stretch


def sinusoid_max_curvature(ratio: float) -> float:
    """Maximum curvature (units 1/L) of that sinusoid: ``4π² (A/λ)/λ`` at the crests."""
    return 4.0 * np.pi ** 2 * ratio / sinusoid_wavelength(ratio)


def sine_consistency() -> dict:
    """Hypothesis (f): can 'curvature ≈ 2' and 'amplitude/wavelength ≈ 0.2' both hold for n_w = 1?"""
    from scipy.optimize import brentq

    ratio_for_2 = brentq(lambda r: sinusoid_max_curvature(r) - 2.0, 1e-4, 0.3)
    return {
        "table": [{"ratio": r, "wavelength": sinusoid_wavelength(r), "max_curvature": sinusoid_max_curvature(r)}
                  for r in (0.02, 0.04, 0.048, 0.05, 0.1, 0.15, 0.2, 0.25)],
        "ratio_for_curvature_2": ratio_for_2,
        "wavelength_for_curvature_2": sinusoid_wavelength(ratio_for_2),
        "curvature_at_ratio_0.2": sinusoid_max_curvature(0.2),
        "wavelength_at_ratio_0.2": sinusoid_wavelength(0.2),
        "curvature_at_peak_to_peak_0.2": sinusoid_max_curvature(0.1),
        # small-slope estimate: A/λ = 0.2 with max κ = 2 needs λ = 4π²·0.2/2 body lengths
        "wavelength_for_both": 4.0 * np.pi ** 2 * 0.2 / 2.0,
    }


def _amplitude(context: Context) -> Outcome:
    outcome = _run_sweeps([spec_file("torque_amplitude"), spec_file("damping_slice_Q260")], context)
    _write_json(context.data / "sine_consistency.json", sine_consistency())
    return outcome


STUDIES: tuple[Study, ...] = (
    _paper_study("slice", "damping slice at κ1 = 0 (claims S1–S9)", ["damping_slice"],
                 lambda out: [paper.damping_slice_spec(out)]),
    Study("regions", "gaits of the four regions", ("regions.json",), _regions,
          figures=tuple(f"gaits_{p}.png" for p in paper.PROTOCOLS)),
    _paper_study("sensitivity", "±50 % in κ2, Q~, EI~ at the regions (claims Q1, Q2)",
                 [f"sensitivity_{p}" for p in paper.SENSITIVITY], lambda out: list(paper.sensitivity_specs(out).values())),
    _spec_study("solvers", "box against FEM: slice, regions, limit cycles",
                ["solvers_slice_box", "solvers_slice_fem", "solvers_regions_box", "solvers_regions_fem",
                 "solvers_cycle_box", "solvers_cycle_fem"]),
    _spec_study("protocol", "hypothesis (a): run length against the limit cycle", ["protocol_length", "long_runs"]),
    _spec_study("actuation", "hypothesis (b): muscle couples and a preferred curvature",
                ["actuation_active_moment", "actuation_active_moment_matched", "actuation_curvature"]),
    dataclasses.replace(
        _spec_study("damped_curvature", "hypothesis (b): a preferred curvature whose damping resists the deviation",
                    ["actuation_damped_curvature"]), supplement=True),
    Study("direction", "hypothesis (c): wave direction, sign and end conventions",
          ("wave_direction.nc", "wave_direction_mirror.json"), _direction),
    _spec_study("scheme", "hypothesis (d): time scheme and step", ["scheme_dt"]),
    _spec_study("friction", "hypothesis (e): friction regularisation and the (1+ε) powers",
                ["friction_eps", "moment_balance"]),
    Study("amplitude", "hypothesis (f): the torque amplitude and the paper's shape",
          ("torque_amplitude.nc", "damping_slice_Q260.nc", "sine_consistency.json"), _amplitude),
    _spec_study("sensitivity_kappa0", "claim Q1 on the κ1 = 0 line, both protocols",
                ["sensitivity_kappa0_kappa2", "sensitivity_kappa0_Q", "sensitivity_kappa0_EI"]),
    # The heaviest last (about 15 + 12 min on 2 cores), so that the others are ready first.
    _paper_study("maps", "40 × 40 maps over (α~, κ1) (claims M1–M5)", ["map"], lambda out: [paper.map_spec(out)]),
)
STUDY_NAMES = tuple(study.name for study in STUDIES)


def select(only: Optional[Sequence[str]]) -> list[Study]:
    """The studies named in ``only`` (every study when None), in the order of :data:`STUDIES`."""
    if not only:
        return list(STUDIES)
    unknown = [name for name in only if name not in STUDY_NAMES]
    if unknown:
        raise ValueError(f"unknown stud{'y' if len(unknown) == 1 else 'ies'} {', '.join(map(repr, unknown))}; "
                         f"allowed: {', '.join(STUDY_NAMES)}")
    return [study for study in STUDIES if study.name in only]


# --- provenance ------------------------------------------------------------------------------------

def utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _git(*args: str) -> Optional[str]:
    try:
        done = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def _fingerprint_files() -> list[Path]:
    files = []
    for entry in FINGERPRINT_PATHS:
        path = REPO / entry
        candidates = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
        for file in candidates:
            relative = file.relative_to(REPO).as_posix()
            if "__pycache__" in relative or relative.endswith(".pyc") or \
                    any(relative == ex or relative.startswith(ex + "/") for ex in FINGERPRINT_EXCLUDED):
                continue
            files.append(file)
    return files


def source_fingerprint() -> str:
    """SHA-256 over the names and contents of the source files that can change a number."""
    digest = hashlib.sha256()
    for file in _fingerprint_files():
        digest.update(file.relative_to(REPO).as_posix().encode() + b"\0" + file.read_bytes() + b"\0")
    return digest.hexdigest()


def code_state() -> dict:
    """Commit, uncommitted changes to the fingerprinted sources, and the fingerprint."""
    commit = (_git("rev-parse", "HEAD") or "").strip() or None
    status = _git("status", "--porcelain", "--", *FINGERPRINT_PATHS) or ""
    dirty = sorted(line[3:] for line in status.splitlines() if line.strip())
    return {"commit": commit, "uncommitted": dirty, "source_fingerprint": source_fingerprint()}


def _package_version(name: str) -> Optional[str]:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def environment() -> dict:
    """Python, the package versions and the machine (no host name)."""
    from fem_rod import __version__

    return {"python": platform.python_version(), "fem_rod": __version__,
            "packages": {name: _package_version(name) for name in PACKAGES},
            "machine": {"system": f"{platform.system()} {platform.release()}", "architecture": platform.machine(),
                        "cpu": _cpu_model(), "cores": os.cpu_count()}}


def read_manifest(data: Path) -> dict:
    path = data / MANIFEST
    if not path.exists():
        return {"format": MANIFEST_FORMAT, "studies": {}}
    manifest = read_json(path, "reproduction manifest", dict)
    if manifest.get("format") != MANIFEST_FORMAT or not isinstance(manifest.get("studies"), dict):
        raise InputFileError(path, f"not a reproduction manifest (format {manifest.get('format')!r}, expected "
                                   f"{MANIFEST_FORMAT!r} with a 'studies' table)")
    return manifest


def write_manifest(data: Path, manifest: dict) -> None:
    manifest["updated_at"] = utc_now()
    _write_json(data / MANIFEST, manifest)


# --- running ---------------------------------------------------------------------------------------

@dataclass
class StudyRun:
    name: str
    wall_time_s: float
    computed: int
    total: int
    complete: bool
    recomputed: bool


@dataclass
class RunSummary:
    runs: list[StudyRun] = field(default_factory=list)
    interrupted: bool = False

    @property
    def complete(self) -> bool:
        return not self.interrupted and all(r.complete for r in self.runs)


def run_studies(studies: Sequence[Study], data: Path = DEFAULT_DATA, figures: Path = DEFAULT_DOCS / "figures",
                workers: Optional[int] = None, fresh: bool = False, log: Callable[[str], None] = print,
                summary: Optional[RunSummary] = None) -> RunSummary:
    """Run ``studies`` into ``data`` (resuming where the code is unchanged) and keep the manifest.

    The manifest is saved after every study, and also when a study is interrupted
    (``KeyboardInterrupt`` is re-raised; ``summary``, if given, is filled in by then).
    """
    summary = summary if summary is not None else RunSummary()
    data.mkdir(parents=True, exist_ok=True)
    figures.mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(data)
    state, env = code_state(), environment()
    if state["uncommitted"]:
        log(f"note: uncommitted changes to the sources ({', '.join(state['uncommitted'][:5])}"
            f"{' …' if len(state['uncommitted']) > 5 else ''}): the manifest records them")
    for number, study in enumerate(studies, 1):
        entry = manifest["studies"].get(study.name)
        same_code = entry is not None and entry.get("source_fingerprint") == state["source_fingerprint"]
        recompute = fresh or not same_code
        if recompute:
            reason = "--fresh" if fresh else ("no data yet" if entry is None else "the code changed since its data")
            entry = {"title": study.title, **state, "environment": env, "sessions": [], "wall_time_s": 0.0,
                     "status": "running", "files": list(study.files) + [f"figures/{f}" for f in study.figures]}
            manifest["studies"][study.name] = entry
        else:
            reason = "resuming (same code)"
        log(f"[{number}/{len(studies)}] {study.name}: {study.title} — {reason}  ({utc_now()})")
        context = Context(data, figures, workers, overwrite=recompute, log=log)
        started, started_at = time.perf_counter(), utc_now()
        outcome, interrupted = Outcome(complete=False), False
        try:
            outcome = study.run(context)
        except KeyboardInterrupt:
            interrupted = True
        wall = time.perf_counter() - started
        if outcome.computed or recompute or interrupted:
            entry["sessions"].append({"started_at": started_at, "wall_time_s": round(wall, 1),
                                      "computed": outcome.computed, "workers": workers or os.cpu_count(),
                                      "commit": state["commit"], "uncommitted": len(state["uncommitted"])})
            entry["wall_time_s"] = round(sum(s["wall_time_s"] for s in entry["sessions"]), 1)
            entry.update({k: v for k, v in state.items()}, environment=env)
        entry["status"] = "complete" if outcome.complete and not interrupted else "incomplete"
        entry["points"] = outcome.total or entry.get("points", 0)
        write_manifest(data, manifest)
        summary.runs.append(StudyRun(study.name, wall, outcome.computed, outcome.total,
                                     outcome.complete and not interrupted, recompute))
        if interrupted:
            summary.interrupted = True
            log(f"[{number}/{len(studies)}] {study.name}: interrupted after {wall:.0f} s; run the same command "
                "again to resume")
            raise KeyboardInterrupt
        log(f"[{number}/{len(studies)}] {study.name}: done in {wall:.1f} s ({outcome.computed} of "
            f"{outcome.total} computed now; study total {entry['wall_time_s']:.0f} s)")
    return summary


# --- the quick subset, checked against committed numbers -------------------------------------------

QUICK_OBSERVABLES = ("stride", "efficiency", "shape_ratio", "max_curvature", "amplitude_to_wavelength",
                     "curvature_wave_direction", "periodicity_residual", "steady")
QUICK_TOLERANCE = {"rtol": 1e-6, "atol": 1e-9}   # round-off and the 1e-8 shooting tolerance, not a change
QUICK_RESIDUAL_FLOOR = 1e-7                     # residuals below this are compared as "small", not digit by digit


QUICK_SET = {"kappa1": 0.0, "N": 21, "dt": 0.04, "periods": 6, "run.measure_periods": 2}


def quick_spec(out: Path, fixed: Optional[dict] = None):
    """A small subset of the damping slice: α~ = 0.01, 0.1, 1 at κ1 = 0, coarse numerics, box, both protocols
    (``fixed``: more overrides, e.g. to see the comparison fail)."""
    from fem_rod.studies.sweep_spec import sweep_spec_from_dict

    return sweep_spec_from_dict({
        "scene": str(paper.NOMINAL), "output": str(out / "quick.nc"), "solver": "box", "continuation": "alpha",
        "set": {**QUICK_SET, **(fixed or {})},
        "axes": {"protocol": {"values": list(paper.PROTOCOLS)}, "alpha": {"values": [0.01, 0.1, 1.0]}},
        "observables": list(QUICK_OBSERVABLES)}, name="quick", source="fem-rod reproduce --quick")


def compare_with_reference(ds, reference) -> list[str]:
    """Every difference between the quick sweep ``ds`` and the committed ``reference`` beyond round-off."""
    problems = []
    for coordinate in ("protocol", "alpha"):
        if list(ds[coordinate].values) != list(reference[coordinate].values):
            problems.append(f"{coordinate}: {list(ds[coordinate].values)} against the reference's "
                            f"{list(reference[coordinate].values)}")
    if problems:
        return problems
    status, expected_status = ds.status.values, reference.status.values
    for index in np.ndindex(status.shape):
        if status[index] != expected_status[index]:
            problems.append(f"status at {_label(ds, index)}: {status[index]} (reference {expected_status[index]})")
    for name in QUICK_OBSERVABLES:
        got, want = ds[name].values.astype(float), reference[name].values.astype(float)
        for index in np.ndindex(got.shape):
            g, w = got[index], want[index]
            if name == "periodicity_residual" and max(abs(g), abs(w)) < QUICK_RESIDUAL_FLOOR:
                continue
            if math.isnan(g) and math.isnan(w):
                continue
            if not np.isclose(g, w, **QUICK_TOLERANCE):
                problems.append(f"{name} at {_label(ds, index)}: {g:.10g}, reference {w:.10g} "
                                f"(relative difference {abs(g - w) / max(abs(w), 1e-300):.2e})")
    return problems


def _label(ds, index) -> str:
    return ", ".join(f"{dim}={ds[dim].values[i]}" for dim, i in zip(ds.stride.dims, index))


def run_quick(out: Path, workers: Optional[int] = 1, reference: Path = QUICK_REFERENCE,
              log: Callable[[str], None] = print, update_reference: bool = False) -> list[str]:
    """Compute the quick subset into ``out/quick.nc`` (from scratch) and compare it with the reference.

    ``update_reference``: write the result over the reference instead (after a change of the
    numbers that is meant; commit it with the reason).
    """
    import shutil

    from fem_rod.studies.sweep import run_sweep
    from fem_rod.studies.sweep_store import read_sweep

    spec = quick_spec(out)
    started = time.perf_counter()
    run_sweep(spec, workers=workers, overwrite=True, progress=False)
    log(f"quick subset: {spec.size} points in {time.perf_counter() - started:.1f} s -> {spec.output}")
    if update_reference:
        shutil.copyfile(spec.output, reference)
        log(f"quick subset: written over the reference {reference}")
        return []
    return compare_with_reference(read_sweep(spec.output), read_sweep(reference))


__all__ = ["STUDIES", "STUDY_NAMES", "Study", "select", "run_studies", "RunSummary", "read_manifest",
           "code_state", "environment", "source_fingerprint", "quick_spec", "run_quick", "compare_with_reference",
           "mirror_check", "sine_consistency"]


if __name__ == "__main__":   # pragma: no cover
    sys.exit("use: fem-rod reproduce")
