"""The reproduction study (issue 10 §6): its specs, resuming, the manifest, and numbers that can be checked."""
from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

pytest.importorskip("xarray")
pytest.importorskip("distributed")

from fem_rod.paper import reproduction, studies as paper  # noqa: E402
from fem_rod.studies.sweep import run_sweep  # noqa: E402
from fem_rod.studies.sweep_spec import load_sweep_spec, sweep_spec_from_dict  # noqa: E402
from fem_rod.studies.sweep_store import read_sweep  # noqa: E402
from tests.conftest import assert_names  # noqa: E402


def test_the_quick_subset_matches_the_committed_numbers(tmp_path):
    assert reproduction.run_quick(tmp_path, log=lambda line: None) == []


def test_the_comparison_sees_a_change_of_the_physics(tmp_path):
    spec = reproduction.quick_spec(tmp_path, fixed={"eps_v": 2e-3})   # the friction law slightly different
    run_sweep(spec, workers=1, progress=False)
    problems = reproduction.compare_with_reference(read_sweep(spec.output), read_sweep(reproduction.QUICK_REFERENCE))
    assert any(p.startswith("stride at protocol=finite, alpha=1.0") for p in problems)
    reference = read_sweep(reproduction.QUICK_REFERENCE)
    nudged = reference.copy(deep=True)
    nudged["shape_ratio"][1, 0] = nudged.shape_ratio.values[1, 0] * (1 + 1e-5)
    assert [p.split(":")[0] for p in reproduction.compare_with_reference(nudged, reference)] == \
        ["shape_ratio at protocol=steady, alpha=0.01"]


def _slice(tmp_path, name, protocols, continuation):
    axes = {"alpha": {"values": [0.01, 0.3, 3.0]}}
    if len(protocols) > 1:
        axes = {"protocol": {"values": list(protocols)}, **axes}
    data = {"scene": str(paper.NOMINAL), "output": str(tmp_path / f"{name}.nc"), "axes": axes,
            "set": dict(reproduction.QUICK_SET), "observables": ["stride", "shape_ratio", "steady"]}
    if len(protocols) == 1:
        data["protocol"] = protocols[0]
    if continuation:
        data["continuation"] = "alpha"
    spec = sweep_spec_from_dict(data, name=name)
    run_sweep(spec, workers=1, progress=False)
    return spec, read_sweep(spec.output)


@pytest.mark.slow
def test_a_protocol_axis_gives_the_numbers_of_separate_sweeps(tmp_path):
    both_spec, both = _slice(tmp_path, "both", ("finite", "steady"), continuation=True)
    _, finite = _slice(tmp_path, "finite", ("finite",), continuation=False)
    _, steady = _slice(tmp_path, "steady", ("steady",), continuation=True)
    for protocol, alone in (("finite", finite), ("steady", steady)):
        for name in ("stride", "shape_ratio", "steady"):
            assert np.array_equal(both[name].sel(protocol=protocol).values, alone[name].values), (protocol, name)
    # Only the steady points chain (in ascending α~); the finite ones are single tasks.
    tasks = both_spec.tasks(list(range(both_spec.size)))
    assert sorted(tasks) == [(0,), (1,), (2,), (3, 4, 5)]
    assert both.attrs["protocol"] == "varies (axis)"


def test_every_spec_is_valid_and_run_by_exactly_one_study():
    specs = sorted(reproduction.SPECS.glob("*.toml"))
    used = [f for study in reproduction.STUDIES for f in study.files if f.endswith(".nc")]
    assert len(used) == len(set(used))
    for path in specs:
        spec = load_sweep_spec(path)                                  # validates every grid point
        assert f"{path.stem}.nc" in used, f"{path.name} is run by no study"
        text = tomllib.loads(path.read_text())
        if "continuation" in text:                                   # chains only where there are cycles
            assert any(spec.point_protocol(flat) == "steady" for flat in range(spec.size))
    # No _finite/_steady pairs: a spec covering both protocols has them as an axis.
    stems = {p.stem for p in specs}
    assert not {s for s in stems if s.endswith("_finite") and s[:-7] + "_steady" in stems}


def _tiny_study(counter):
    def run(context):
        counter.append(context.overwrite)
        spec = reproduction.quick_spec(context.data)
        report = run_sweep(spec, context.data / "quick.nc", workers=1, overwrite=context.overwrite, progress=False)
        return reproduction.Outcome(report.computed, report.total, report.finished)
    return reproduction.Study("tiny", "a tiny study", ("quick.nc",), run)


@pytest.mark.slow
def test_studies_resume_with_the_same_code_and_restart_with_other_code(tmp_path, monkeypatch):
    calls = []
    study = _tiny_study(calls)
    first = reproduction.run_studies([study], tmp_path, tmp_path / "figures", workers=1, log=lambda line: None)
    manifest = reproduction.read_manifest(tmp_path)
    entry = manifest["studies"]["tiny"]
    assert first.runs[0].computed == 6 and entry["status"] == "complete" and entry["points"] == 6
    assert entry["source_fingerprint"] == reproduction.source_fingerprint()
    assert entry["environment"]["packages"]["numpy"] == np.__version__ and len(entry["sessions"]) == 1
    wall = entry["wall_time_s"]
    second = reproduction.run_studies([study], tmp_path, tmp_path / "figures", workers=1, log=lambda line: None)
    entry = reproduction.read_manifest(tmp_path)["studies"]["tiny"]
    # Same code: nothing computed, and the recorded wall time stays that of the run that computed it.
    assert second.runs[0].computed == 0 and entry["wall_time_s"] == wall and len(entry["sessions"]) == 1
    monkeypatch.setattr(reproduction, "source_fingerprint", lambda: "other code")
    third = reproduction.run_studies([study], tmp_path, tmp_path / "figures", workers=1, log=lambda line: None)
    entry = reproduction.read_manifest(tmp_path)["studies"]["tiny"]
    assert third.runs[0].computed == 6 and entry["source_fingerprint"] == "other code"
    assert calls == [True, False, True]                              # recompute, resume, recompute


def test_an_unknown_study_is_refused_with_the_allowed_names():
    with pytest.raises(ValueError, match="unknown study 'map'.*maps"):
        reproduction.select(["map"])


def test_sine_consistency_numbers():
    # A one-wavelength sinusoid with A/λ = 0.2 is 0.757 L long and bends to κ = 10.4/L at its crests.
    sine = reproduction.sine_consistency()
    assert sine["wavelength_at_ratio_0.2"] == pytest.approx(0.757, abs=1e-3)
    assert sine["curvature_at_ratio_0.2"] == pytest.approx(10.43, abs=0.01)
    small = reproduction.sinusoid_max_curvature(1e-4)
    assert small == pytest.approx(4 * np.pi ** 2 * 1e-4, rel=1e-6)   # small slopes: λ = L
    assert json.loads(json.dumps(sine)) == sine


# --- the report, written from the committed data ------------------------------------------------------

def test_the_committed_page_is_what_the_committed_data_give():
    from fem_rod.paper.report import REPORT, render

    text, checks = render(reproduction.DEFAULT_DATA)
    committed = (reproduction.DEFAULT_DOCS / REPORT).read_text()
    assert text == committed, "docs/reproduction.md differs from its data: run `fem-rod reproduce --report-only`"
    assert len(checks) > 40
    assert [c.statement for c in checks if not c.holds] == []     # the committed prose agrees with its numbers


def _copy_data(tmp_path):
    import shutil

    data = tmp_path / "data"
    shutil.copytree(reproduction.DEFAULT_DATA, data)
    return data


def test_a_changed_number_changes_the_page_and_fails_its_check(tmp_path):
    from fem_rod.paper.report import render
    from fem_rod.studies.sweep_store import ENGINE

    data = _copy_data(tmp_path)
    ds = read_sweep(data / "damping_slice.nc")
    stride = ds.stride.values.copy()
    stride[0, 10] = 0.125                       # a finite stride with the wave, at α~ = 1.27
    ds["stride"] = (ds.stride.dims, stride)
    ds.to_netcdf(data / "damping_slice.nc", engine=ENGINE)
    text, checks = render(data)
    failed = {c.statement for c in checks if not c.holds}
    assert "S1: the stride is negative at every α~ of the slice, under both protocols and both solvers" in failed
    assert "S5: the stride does not cross zero anywhere on the slice (either protocol)" in failed
    assert "| S7 | α~ > 1: stride grows *with* the wave, then drops to 0 |" in text
    s7 = next(line for line in text.splitlines() if line.startswith("| S7 "))
    assert "**holds**" in s7 and "1 of 20 slice points positive" in s7
    assert "do not: the prose around them is out of date" in text


def test_missing_data_name_the_studies_to_run(tmp_path):
    from fem_rod.paper.report import MissingData, render

    data = _copy_data(tmp_path)
    (data / "long_runs.nc").unlink()
    with pytest.raises(MissingData, match="fem-rod reproduce --only protocol"):
        render(data)


@pytest.mark.slow
def test_the_command_line(tmp_path, capsys):
    from fem_rod.cli import main

    assert main(["reproduce", "--only", "nosuch"]) == 2
    assert_names(capsys.readouterr().err, "--only", "nosuch", "slice")     # the option, the value, what is allowed
    assert main(["reproduce", "--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "quick.nc").exists()
    docs = tmp_path / "docs"
    assert main(["reproduce", "--report-only", "--data", str(reproduction.DEFAULT_DATA), "--docs", str(docs)]) == 0
    assert (docs / "reproduction.md").read_text() == (reproduction.DEFAULT_DOCS / "reproduction.md").read_text()
    assert {p.name for p in (docs / "figures").iterdir()} >= {"damping_slice.png", "maps.png", "hypotheses_slice.png"}
