"""Parameter sweeps (issue 5): spec validation, recording of failures, resume after a real kill,
and identical values from every backend (serial, local processes, a Dask LocalCluster)."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

# The sweep extra (pip install -e .[sweep], installed by scripts/bootstrap.sh); a venv without it
# (e.g. the FEM-only venv of current DOLFINx) skips this module instead of failing to collect it.
for module in ("xarray", "distributed"):
    pytest.importorskip(module, reason="needs the sweep extra: pip install -e .[sweep]")

from fem_rod.cli import main  # noqa: E402
from fem_rod.observables import measure_gait  # noqa: E402
from fem_rod.report import summary  # noqa: E402
from fem_rod.io.scenes import load_scene  # noqa: E402
from fem_rod.simulation import simulate  # noqa: E402
from fem_rod.studies import SweepSpecError, load_sweep_spec, run_sweep, sweep_spec_from_dict  # noqa: E402
from fem_rod.studies.point import INPUT_OBSERVABLES, OBSERVABLES, OUTPUT_OBSERVABLES, measure_point  # noqa: E402
from fem_rod.studies.sweep_spec import axis_values, override_text  # noqa: E402
from fem_rod.studies.sweep_store import SweepFileError, exclusive, read_sweep  # noqa: E402
from tests.conftest import REPO, SCENES  # noqa: E402

NOMINAL = str(SCENES / "nominal.toml")
TINY = {"periods": 1, "N": 11}          # a point takes a few hundredths of a second
TIMING = {"wall_time_s", "setup_time_s", "finished_at"}  # the only variables allowed to differ between runs


def tiny_spec(tmp_path, axes=None, fixed=None, **extra):
    data = {"scene": NOMINAL, "output": "sweep.nc", "set": {**TINY, **(fixed or {})},
            "axes": axes or {"alpha": {"values": [0.1, 1.0, 10.0]}, "kappa1": {"values": [0.0, 0.5]}}, **extra}
    return sweep_spec_from_dict(data, tmp_path, name="tiny")


def assert_same_values(a, b):
    """Every variable except timings equal bit for bit (NaNs in the same places)."""
    assert set(a.data_vars) == set(b.data_vars)
    for name in set(a.data_vars) - TIMING:
        x, y = a[name].values, b[name].values
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), name
        else:
            assert np.array_equal(x, y), name
    for name in a.coords:
        assert np.array_equal(a[name].values, b[name].values), name


@pytest.fixture(scope="module")
def serial_reference(tmp_path_factory):
    spec = tiny_spec(tmp_path_factory.mktemp("serial"))
    report = run_sweep(spec, workers=1, progress=False)
    return spec, report, read_sweep(report.output)


# --- the spec ------------------------------------------------------------------------------------

def test_axis_values_linear_log_list_and_integer():
    assert axis_values({"start": 0.0, "stop": 1.0, "num": 5}) == (0.0, 0.25, 0.5, 0.75, 1.0)
    log = axis_values({"start": 1e-2, "stop": 1e2, "num": 20, "scale": "log"})
    assert len(log) == 20 and log[0] == 1e-2 and log[-1] == 1e2
    assert np.allclose(np.diff(np.log10(log)), 4 / 19)
    assert axis_values({"start": 11, "stop": 51, "num": 5}) == (11, 21, 31, 41, 51)
    assert all(isinstance(v, int) for v in axis_values({"start": 11, "stop": 51, "num": 5}))
    assert axis_values({"values": [0, 0.5, 1]}) == (0.0, 0.5, 1.0)


def test_override_text_round_trips_the_exact_value():
    awkward = 0.1 + 0.2
    scene = load_scene(NOMINAL, [override_text("alpha", awkward), override_text("scheme", "backward_euler")])
    assert scene.body.alpha == awkward and scene.numerics.scheme == "backward_euler"


def test_grid_scenes_carry_fixed_and_axis_values(tmp_path):
    spec = tiny_spec(tmp_path, protocol="finite")
    assert spec.shape == (3, 2) and spec.size == 6 and len(spec.scenes) == 6
    flat = 5   # C order: alpha = 10, kappa1 = 0.5
    assert spec.coordinates(flat) == {"alpha": 10.0, "kappa1": 0.5}
    scene = spec.scenes[flat]
    assert scene.body.alpha == 10.0 and scene.ground.kappa1 == 0.5
    assert scene.numerics.N == 11 and scene.run.periods == 1 and scene.run.protocol == "finite"
    assert spec.protocol == "finite" and spec.observables == OUTPUT_OBSERVABLES
    assert spec.overrides(flat) == ["periods=1", "N=11", 'protocol="finite"', "alpha=10.0", "kappa1=0.5"]


def refused(tmp_path, capsys, data) -> list[str]:
    """The problem lines of ``fem-rod sweep --dry-run`` on ``data``, which must exit 2 (bad input) having run nothing."""
    import tomli_w

    spec = tmp_path / "spec.toml"
    spec.write_text(tomli_w.dumps(data))
    assert main(["sweep", str(spec), "--dry-run"]) == 2
    assert not list(tmp_path.glob("*.nc"))
    problems = [line[len("  - "):] for line in capsys.readouterr().err.splitlines() if line.startswith("  - ")]
    with pytest.raises(SweepSpecError) as info:                             # the same from the API
        sweep_spec_from_dict(data, tmp_path)
    assert info.value.problems == problems
    return problems


@pytest.mark.parametrize("change, field, named", [
    ({"solver": "abaqus"}, "solver", ["'box'", "'fem'"]),
    ({"protocol": "forever"}, "protocol", ["'finite'", "'steady'"]),
    ({"axis": {}}, "'axis'", ["'axes'"]),                                   # did you mean 'axes'?
    ({"axes": {"alpha": {"start": 1.0, "stop": 10.0, "num": 3, "scale": "logarithmic"}}}, "axes.alpha.scale",
     ["'linear'", "'log'"]),
    ({"axes": {"alpha": {"start": 0.0, "stop": 10.0, "num": 3, "scale": "log"}}}, "axes.alpha", []),
    ({"axes": {"alpha": {"start": 0.1, "stop": 10.0}}}, "axes.alpha", ["num"]),
    ({"axes": {"alpha": {"values": [1.0, 1.0]}}}, "axes.alpha.values", []),
    ({"axes": {"alpha": {"values": [1.0], "num": 3}}}, "axes.alpha", []),
    ({"axes": {"alpha": {"values": [1.0]}}, "set": {"body.alpha": 2.0}}, "axes.alpha", ["set.body.alpha"]),
    ({"observables": ["stride", "strid"]}, "observables", ["'strid'", "'stride'"]),
    ({"axes": {}}, "axes", []),
])
def test_spec_errors_name_the_field_and_the_allowed_values(tmp_path, capsys, change, field, named):
    data = {"scene": NOMINAL, "output": "x.nc", "axes": {"alpha": {"values": [1.0]}}, **change}
    (problem,) = refused(tmp_path, capsys, data)                            # one fault, one line
    assert field in problem and all(name in problem for name in named), problem


def test_misspelt_axis_and_bad_values_are_caught_by_building_scenes(tmp_path, capsys):
    problems = refused(tmp_path, capsys, {"scene": NOMINAL, "output": "x.nc", "axes": {
        "alpah": {"values": [0.1, 1.0]}, "body.EI": {"values": [13.0]}}})
    from fem_rod.scene.loader import GROUP_ALIASES   # every short name, as new features add them

    (problem,) = problems                                                   # said once for every value
    assert problem.startswith("axes.alpah") and "'alpha'" in problem and all(name in problem for name in GROUP_ALIASES)
    assert list(GROUP_ALIASES)[:15] == ["alpha", "EI", "EA", "GJ", "Q", "n_w", "kappa1", "kappa2", "eps_v", "N", "dt",
                                        "scheme", "periods", "protocol", "dim"]
    problems = refused(tmp_path, capsys, {"scene": NOMINAL, "output": "x.nc",
                                          "axes": {"alpha": {"values": [-1.0, 0.5, -2.0]}}})
    assert [p.split(":")[0] for p in problems] == ["axes.alpha = -1", "axes.alpha = -2"]   # not 0.5
    assert all("body.alpha" in p and "0 <= value" in p for p in problems)


def test_bad_spec_exits_2_and_runs_nothing(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(f'scene = "{NOMINAL}"\noutput = "out.nc"\nsolver = "box"\n[axes.kappa1]\nvalues = [0.0, 1e9]\n')
    assert main(["sweep", str(spec), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "axes.kappa1 = 1e+09" in err and "ground.kappa1" in err and "<= 1000" in err   # the field's range
    assert not (tmp_path / "out.nc").exists()


def test_demo_specs_are_valid():
    slice_ = load_sweep_spec(REPO / "demos" / "sweeps" / "damping_slice.toml")
    (alpha,) = slice_.axes
    assert alpha.name == "alpha" and alpha.scale == "log" and len(alpha.values) == 20
    assert (alpha.values[0], alpha.values[-1]) == (1e-2, 1e2)
    assert slice_.base_scene.ground.kappa1 == 0.0 and slice_.base_scene.run.periods == 20
    assert load_sweep_spec(REPO / "demos" / "sweeps" / "stride_map.toml").shape == (40, 40)
    assert load_sweep_spec(REPO / "demos" / "sweeps" / "smoke.toml").shape == (3, 3)


def test_default_observables_are_the_numeric_keys_of_the_summary():
    scene = load_scene(NOMINAL, ["periods=2", "N=11"])
    result = simulate(scene, "box")
    data = summary(result, measure_gait(result.trajectory, scene.period, scene.run.measure_periods))
    numeric = {k for k, v in data.items() if isinstance(v, (bool, int, float))}
    possibly_numeric = numeric | {k for k, v in data.items() if v is None}
    assert numeric <= set(OBSERVABLES) <= possibly_numeric
    assert set(INPUT_OBSERVABLES) == {"dim", "N", "dt", "period"}


# --- running and recording -----------------------------------------------------------------------

def test_serial_sweep_equals_single_runs(serial_reference):
    spec, report, ds = serial_reference
    assert report.computed == 6 and report.counts["completed"] == 6 and report.finished
    assert ds.attrs["solver"] == "box" and ds.attrs["protocol"] == "finite"
    assert list(ds["stride"].dims) == ["alpha", "kappa1"] and list(ds["alpha"].values) == [0.1, 1.0, 10.0]
    scene = load_scene(NOMINAL, ["periods=1", "N=11", "alpha=1.0", "kappa1=0.5"])
    result = simulate(scene, "box")
    direct = summary(result, measure_gait(result.trajectory, scene.period, scene.run.measure_periods))
    point = ds.sel(alpha=1.0, kappa1=0.5)
    assert point["stride"].item() == direct["stride"]
    assert point["newton_iterations"].item() == direct["newton_iterations"]
    assert point["steady"].item() == float(direct["steady"])
    assert (point["efficiency"].item() == direct["efficiency"] or
            (direct["efficiency"] is None and math.isnan(point["efficiency"].item())))


def test_solver_failure_is_recorded_and_the_sweep_goes_on(tmp_path):
    # One Newton iteration and no step halving: the first step cannot converge.
    spec = tiny_spec(tmp_path, fixed={"numerics.max_halvings": 0},
                     axes={"numerics.newton_max_iter": {"values": [1, 25]}})
    report = run_sweep(spec, workers=1, progress=False)
    ds = read_sweep(report.output)
    failed, done = ds.isel({"numerics.newton_max_iter": 0}), ds.isel({"numerics.newton_max_iter": 1})
    assert str(failed["status"].values) == "failed" and "failed at t = 0" in str(failed["message"].values)
    assert math.isnan(failed["stride"].item()) and failed["n_steps"].item() == 0   # run statistics are kept
    assert str(done["status"].values) == "completed" and math.isfinite(done["stride"].item())
    assert report.counts == {"pending": 0, "completed": 1, "failed": 1, "error": 0}
    assert report.problems == [("numerics.newton_max_iter=1", "failed", str(failed["message"].values))]


def raise_at_unit_damping(scene, solver, observables):
    """An evaluator that crashes at alpha = 1 (importable by worker processes)."""
    if scene.body.alpha == 1.0:
        raise RuntimeError("deliberate crash at alpha = 1")
    return measure_point(scene, solver, observables)


@pytest.mark.slow
def test_python_exception_in_a_worker_process_is_recorded(tmp_path, serial_reference):
    spec = tiny_spec(tmp_path)
    report = run_sweep(spec, workers=2, progress=False, evaluate=raise_at_unit_damping)
    ds = read_sweep(report.output)
    crashed = ds.sel(alpha=1.0)
    assert list(crashed["status"].values) == ["error", "error"]
    message = str(crashed["message"].values[0])
    assert message.startswith("RuntimeError: deliberate crash at alpha = 1 (at test_sweep.py:")
    assert np.isnan(crashed["stride"].values).all()
    others = ds.sel(alpha=[0.1, 10.0])
    assert (others["status"].values == "completed").all()
    assert np.array_equal(others["stride"].values, serial_reference[2].sel(alpha=[0.1, 10.0])["stride"].values)


class InterruptAfter:
    """An evaluator that acts like Ctrl-C after ``n`` points (in-process runs only)."""

    def __init__(self, n):
        self.n, self.calls = n, 0

    def __call__(self, scene, solver, observables):
        if self.calls == self.n:
            raise KeyboardInterrupt
        self.calls += 1
        return measure_point(scene, solver, observables)


def test_interrupted_sweep_keeps_finished_points_and_resumes(tmp_path, serial_reference):
    spec = tiny_spec(tmp_path)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, workers=1, progress=False, evaluate=InterruptAfter(2), save_interval_s=3600)
    partial = read_sweep(spec.output)
    assert list(partial["status"].values.ravel()) == ["completed"] * 2 + ["pending"] * 4
    counter = InterruptAfter(10**6)
    report = run_sweep(spec, workers=1, progress=False, evaluate=counter)
    assert counter.calls == 4 and report.already_done == 2 and report.computed == 4
    final = read_sweep(spec.output)
    assert np.array_equal(final["finished_at"].values.ravel()[:2], partial["finished_at"].values.ravel()[:2])
    assert_same_values(final, serial_reference[2])
    assert run_sweep(spec, workers=1, progress=False, evaluate=counter).computed == 0


def test_retry_failed_recomputes_only_failed_points(tmp_path):
    spec = tiny_spec(tmp_path)
    run_sweep(spec, workers=1, progress=False, evaluate=raise_at_unit_damping)
    counter = InterruptAfter(10**6)
    assert run_sweep(spec, workers=1, progress=False, evaluate=counter).computed == 0
    report = run_sweep(spec, workers=1, progress=False, evaluate=counter, retry_failed=True)
    assert counter.calls == 2 and report.counts["completed"] == 6


@pytest.mark.slow
@pytest.mark.parametrize("stop_signal", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM], ids=["kill-9", "ctrl-c", "sigterm"])
def test_killed_sweep_subprocess_resumes_without_recomputing(tmp_path, stop_signal):
    """A real `fem-rod sweep` with 2 worker processes, stopped by kill -9 (or Ctrl-C, or SIGTERM) part way."""
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(f'scene = "{NOMINAL}"\noutput = "kill.nc"\n[set]\nperiods = 2\nN = 21\n'
                         f'[axes.alpha]\nstart = 0.1\nstop = 10.0\nnum = 24\nscale = "log"\n')
    output = tmp_path / "kill.nc"
    command = [sys.executable, "-c", "import sys; from fem_rod.cli import main; sys.exit(main())", "sweep",
               str(spec_path), "--workers", "2", "--quiet", "--save-interval", "0"]
    # Own session (so the kill reaches the workers too) and default Ctrl-C handling, which a
    # background shell would otherwise have switched off.
    process = subprocess.Popen(command, cwd=REPO, start_new_session=True, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and process.poll() is None:
            if output.exists() and (read_sweep(output)["status"].values == "completed").sum() >= 3:
                break
            time.sleep(0.05)
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        os.killpg(process.pid, stop_signal)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    if stop_signal in (signal.SIGINT, signal.SIGTERM):
        assert process.returncode == 130 and "run the same command again to resume" in err
    else:
        assert process.returncode == -signal.SIGKILL
    before = read_sweep(output)
    finished = before["status"].values == "completed"
    assert 3 <= finished.sum() < 24 and set(before["status"].values[~finished]) == {"pending"}

    spec = load_sweep_spec(spec_path)
    report = run_sweep(spec, workers=2, progress=False)
    after = read_sweep(output)
    assert report.already_done == finished.sum() and report.computed == 24 - finished.sum()
    assert report.counts["completed"] == 24
    for name in ("stride", "wall_time_s", "finished_at"):   # the same values: not recomputed
        assert np.array_equal(after[name].values[finished], before[name].values[finished]), name


@pytest.mark.slow
def test_local_processes_and_dask_cluster_equal_serial_bit_for_bit(tmp_path, serial_reference):
    import distributed

    spec, _, reference = serial_reference
    local = run_sweep(spec, tmp_path / "local.nc", workers=2, progress=False)
    assert local.counts["completed"] == 6
    assert_same_values(read_sweep(local.output), reference)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=None, silence_logs=40)
    try:
        report = run_sweep(spec, tmp_path / "dask.nc", scheduler=cluster.scheduler_address, progress=False)
    finally:
        cluster.close()
    assert report.counts["completed"] == 6
    assert_same_values(read_sweep(report.output), reference)


def test_a_file_resumes_only_its_own_sweep(tmp_path):
    spec = tiny_spec(tmp_path, axes={"alpha": {"values": [0.1]}})
    run_sweep(spec, workers=1, progress=False)
    other = tiny_spec(tmp_path, axes={"alpha": {"values": [0.1]}}, fixed={"N": 13})
    with pytest.raises(SweepFileError) as info:
        run_sweep(other, workers=1, progress=False)
    assert "scene: numerics.N 11 -> 13" in str(info.value) and "--overwrite" in str(info.value)
    report = run_sweep(other, workers=1, progress=False, overwrite=True)
    assert report.computed == 1 and "N = 13" in read_sweep(spec.output).attrs["scene"]


def test_two_sweeps_never_write_one_file(tmp_path):
    spec = tiny_spec(tmp_path)
    with exclusive(spec.output):
        with pytest.raises(SweepFileError, match="another sweep is writing"):
            run_sweep(spec, workers=1, progress=False)


def test_cli_sweep_prints_a_summary_and_lists_failures(tmp_path, capsys):
    spec = tmp_path / "cli.toml"
    spec.write_text(f'scene = "{NOMINAL}"\noutput = "cli.nc"\nobservables = ["stride", "status"]\n'
                    f'[set]\nperiods = 1\nN = 11\n"numerics.max_halvings" = 0\n'
                    f'[axes."numerics.newton_max_iter"]\nvalues = [1, 25]\n')
    assert main(["sweep", str(spec), "--workers", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "2 points: 0 already in the file, 2 computed now" in out and "1 completed, 1 failed" in out
    assert "failed at numerics.newton_max_iter=1: box solver failed at t = 0" in out
    ds = read_sweep(tmp_path / "cli.nc")
    assert set(ds.data_vars) == {"stride", "status", "message", "finished_at"}
    assert json.loads(ds.attrs["observables"]) == ["stride"]
    assert main(["sweep", str(spec), "--workers", "1", "--quiet"]) == 0
    assert "2 points: 2 already in the file, 0 computed now" in capsys.readouterr().out


@pytest.mark.slow
def test_continuation_chain_follows_cycles_and_is_recomputed_whole(tmp_path):
    """Steady protocol with continuation along alpha: each point starts from its neighbour's cycle.

    The cold start (α = 0.5 at N = 21) stalls near 3e-7 before its shooting's 1e-8 (the drift along
    the body relaxes slowly at κ1 = 0; where it stalls moves with the round-off of the rows); the
    warm starts from its cycle converge."""
    from fem_rod.protocols.steady import periodic_steady_state

    spec = sweep_spec_from_dict({
        "scene": str(SCENES / "nominal.toml"), "output": str(tmp_path / "chain.nc"), "protocol": "steady",
        "continuation": "alpha", "set": {"N": 21, "dt": 0.02},
        "axes": {"alpha": {"values": [0.5, 1.0, 2.0]}}})
    assert spec.tasks([1]) == [(0, 1, 2)]                      # any pending point brings its whole chain
    report = run_sweep(spec, workers=1, progress=False)
    assert report.counts["completed"] == 3
    ds = read_sweep(tmp_path / "chain.nc")
    assert ds.periodicity_residual.values[0] < 1e-6
    assert np.all(ds.periodicity_residual.values[1:] < 1e-8)
    assert ds.steady.values[1] == 1 and ds.steady.values[2] == 1   # warm starts converge to 1e-8
    # The first point is a cold start: the same as a direct steady run.
    direct = periodic_steady_state(spec.scenes[0], "box")
    assert ds.stride.values[0] == direct.gait.stride


def test_continuation_needs_an_axis_and_the_steady_protocol(tmp_path, capsys):
    base = {"scene": str(SCENES / "nominal.toml"), "output": str(tmp_path / "x.nc"),
            "axes": {"alpha": {"values": [0.5, 1.0]}}}
    (problem,) = refused(tmp_path, capsys, {**base, "protocol": "steady", "continuation": "kappa1"})
    assert problem.startswith("continuation") and "alpha" in problem          # the axes it may name
    (problem,) = refused(tmp_path, capsys, {**base, "continuation": "alpha"})   # the scene's protocol is finite
    assert problem.startswith("continuation") and "'steady'" in problem


def test_a_file_written_before_a_new_scene_field_still_resumes(tmp_path):
    """A field added to the scene model since the file was written counts only if its value differs."""
    from fem_rod.studies.sweep_store import ENGINE

    spec = tiny_spec(tmp_path)
    run_sweep(spec, workers=1, progress=False)
    ds = read_sweep(spec.output)
    lines = [line for line in ds.attrs["scene"].splitlines() if not line.startswith("step_tol")]
    ds.attrs["scene"] = "\n".join(lines)
    ds.to_netcdf(spec.output, engine=ENGINE)
    report = run_sweep(spec, workers=1, progress=False)
    assert report.computed == 0
