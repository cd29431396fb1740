"""``fem-rod optimize`` (fem_rod.studies.optimize, docs/optimisation.md): bad specs, the history file,
resume after kill -9 without recomputing, failed evaluations, and the optimisers landing on an
optimum located by a dense sweep."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fem_rod.studies.optimize import run_optimization
from fem_rod.studies.optimize_spec import optimize_spec_from_dict
from tests.conftest import SCENES, fem_rod_in_this_process

NOMINAL = SCENES / "nominal.toml"
TINY = {"N": 11, "periods": 2, "run.measure_periods": 1}     # finite runs of ~0.1 s


def _spec(tmp_path, **changes):
    data = {"scene": str(NOMINAL), "output": str(tmp_path / "history.json"), "protocol": "finite",
            "method": "nelder-mead", "budget": 10, "objective": {"observable": "muscle_power", "sense": "maximize"},
            "set": dict(TINY), "parameters": {"Q": {"lower": 10.0, "upper": 100.0, "start": 30.0}}}
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


def _write(tmp_path, data, name="spec.toml"):
    import tomli_w

    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def _cli(*args, **options):
    return subprocess.run([sys.executable, "-m", "fem_rod", *map(str, args)], capture_output=True, text=True,
                          timeout=600, **options)


def _trace(path):
    """What a history says about each evaluation, without its clock time."""
    data = json.loads(path.read_text())
    return [(e["kind"], e["parameters"], e["status"], e["objective"], e["penalised"]) for e in data["evaluations"]]


def _refused(done) -> list[str]:
    """The problem lines of a spec refused before anything ran: exit 2, no traceback, no history."""
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    return [line[len("  - "):] for line in done.stderr.splitlines() if line.startswith("  - ")]


@pytest.mark.parametrize("changes, field, named", [
    ({"parameters": {"kappa3": {"lower": 0.0, "upper": 1.0}}}, "parameters.kappa3", []),
    ({"parameters": {"Q": {"lower": 100.0, "upper": 10.0}}}, "parameters.Q", []),
    ({"parameters": {"Q": {"lower": float("nan"), "upper": 10.0}}}, "parameters.Q.lower", []),
    ({"objective": {"observable": "colour", "sense": "maximize"}}, "objective.observable", ["'colour'", "stride"]),
    ({"method": "l-bfgs-b", "protocol": "steady", "parameters": {"scheme": {"lower": 0.0, "upper": 1.0}}},
     "parameters.scheme", ["l-bfgs-b"]),
    ({"method": "l-bfgs-b", "protocol": "finite"}, "method", ["'steady'"]),
    ({"method": "l-bfgs-b", "protocol": "steady", "objective": {"observable": "amplitude_to_wavelength"},
      "constraints": {"periodicity_residual": {"max": 1.0}}}, "constraints.periodicity_residual", ["l-bfgs-b"]),
    ({"parameters": {"kappa2": {"lower": -1.0, "upper": 10.0}}}, "parameters.kappa2.lower", ["ground.kappa2"]),  # κ2 > 0
    ({"parameters": {"Q": {"lower": -1.0, "upper": 10.0, "scale": "log"}}}, "parameters.Q", []),
    ({"budget": 0}, "budget", ["100000"]),                                  # the allowed range
    ({"metod": "cma"}, "'metod'", ["'method'"]),                            # did you mean 'method'?
    ({"constraints": {"max_curvature": {"below": 2.0}}}, "constraints.max_curvature", ["max", "min"]),
])
def test_bad_specs_exit_2_before_anything_runs(tmp_path, changes, field, named):
    spec = _write(tmp_path, _spec(tmp_path, **changes))
    (problem,) = _refused(fem_rod_in_this_process("optimize", spec))        # one fault, one line
    assert field in problem and all(name in problem for name in named), problem
    assert not (tmp_path / "history.json").exists()


def test_a_history_of_another_optimisation_is_refused(tmp_path):
    first = _spec(tmp_path, budget=2)
    run_optimization(optimize_spec_from_dict(first, tmp_path), tmp_path / "history.json", progress=False, plots=False)
    spec = _write(tmp_path, _spec(tmp_path, budget=2, objective={"observable": "stride", "sense": "minimize"}))
    done = _cli("optimize", spec)
    assert done.returncode == 2
    assert "objective, sense" in done.stderr                                # the fields that differ


def test_history_resume_without_recomputing_and_outputs(tmp_path):
    data = _spec(tmp_path, budget=6)
    spec = optimize_spec_from_dict(data, tmp_path)
    report = run_optimization(spec, tmp_path / "history.json", progress=False)
    assert report.computed == len(report.history.evaluations) >= 5
    first = _trace(tmp_path / "history.json")
    again = run_optimization(spec, tmp_path / "history.json", progress=False)
    assert again.computed == 0 and again.reused == again.asked == report.asked
    assert _trace(tmp_path / "history.json") == first
    stored = json.loads((tmp_path / "history.json").read_text())
    best = stored["evaluations"][stored["best"]]
    assert best["objective"] == max(e[3] for e in first if e[2] == "completed")
    assert stored["parameters"] == ["Q"] and stored["objective"] == "muscle_power"
    toml = (tmp_path / "history.best.toml").read_text()
    assert f"amplitude = {best['parameters']['Q']!r}" in toml
    assert (tmp_path / "history.convergence.png").stat().st_size > 1000


@pytest.mark.slow
def test_failed_evaluations_are_recorded_not_fatal(tmp_path):
    # Newton gets 5 iterations and no halving: Q~ = 1 converges, Q~ >= 30 does not.
    fixed = dict(TINY, **{"numerics.newton_max_iter": 5, "numerics.max_halvings": 0})
    data = _spec(tmp_path, budget=8, set=fixed, method="cma", seed=2, options={"popsize": 4, "sigma0": 0.5},
                 parameters={"Q": {"lower": 1.0, "upper": 100.0, "start": 10.0, "scale": "log"},
                             "kappa2": {"lower": 5.0, "upper": 10.0}})
    done = _cli("optimize", _write(tmp_path, data), "--no-plots")
    assert done.returncode == 0, done.stderr
    evaluations = json.loads((tmp_path / "history.json").read_text())["evaluations"]
    statuses = {e["status"] for e in evaluations}
    assert statuses == {"completed", "failed"}
    failed = next(e for e in evaluations if e["status"] == "failed")
    assert failed["objective"] is None and "failed" in failed["message"]
    assert "best: muscle_power" in done.stdout


@pytest.mark.slow
def test_resume_after_kill_9_gives_the_same_history(tmp_path):
    data = _spec(tmp_path, budget=14, method="cma", seed=7, options={"popsize": 4},
                 parameters={"Q": {"lower": 10.0, "upper": 100.0}, "kappa2": {"lower": 4.0, "upper": 12.0}})
    reference = tmp_path / "reference.json"
    run_optimization(optimize_spec_from_dict(data, tmp_path), reference, progress=False, plots=False)
    spec = _write(tmp_path, data)
    history = tmp_path / "history.json"
    process = subprocess.Popen([sys.executable, "-m", "fem_rod", "optimize", str(spec), "--workers", "1",
                                "--no-plots", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if history.exists() and len(json.loads(history.read_text())["evaluations"]) >= 5:
            break
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    partial = len(json.loads(history.read_text())["evaluations"])
    assert 5 <= partial < len(_trace(reference))
    done = _cli("optimize", spec, "--workers", "1", "--no-plots")
    assert done.returncode == 0, done.stderr
    assert "from the history" in done.stdout
    assert _trace(history) == _trace(reference)


# -- the optimisers find a known optimum ------------------------------------------------
# Stride of the nominal crawler's limit cycle against n_w near 1 (N = 15): a smooth valley with
# its minimum (the fastest backward crawl) near n_w = 1.005, located by a dense sweep. A transient of
# 3 periods is enough to start the shooting (the cycle is the same to 1e-9 as from 20 periods).
VALLEY = {"N": 15, "periods": 3, "run.measure_periods": 1}
VALLEY_RANGE = (0.985, 1.02)


@pytest.fixture(scope="module")
def valley_minimum():
    from fem_rod.protocols import measure_run
    from fem_rod.io.scenes import load_scene

    grid = np.linspace(*VALLEY_RANGE, 15)
    strides = [measure_run(load_scene(NOMINAL, [f"{k}={v}" for k, v in VALLEY.items()] +
                                      ['protocol="steady"', f"n_w={n}"]), "box").data["stride"] for n in grid]
    best = int(np.argmin(strides))
    assert 0 < best < grid.size - 1           # an interior minimum
    return grid[best], grid[1] - grid[0], min(strides)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["nelder-mead", "l-bfgs-b", "cma"])
def test_optimisers_land_on_the_swept_minimum(tmp_path, valley_minimum, method):
    where, resolution, lowest = valley_minimum
    parameters = {"n_w": {"lower": VALLEY_RANGE[0], "upper": VALLEY_RANGE[1], "start": 0.99}}
    options = {}
    if method == "cma":   # CMA-ES needs two parameters: Q~ barely moves the stride here
        parameters["Q"] = {"lower": 60.0, "upper": 70.0, "start": 66.0}
        options = {"popsize": 4, "sigma0": 0.3}
    data = _spec(tmp_path, method=method, protocol="steady", budget=16, seed=5,
                 objective={"observable": "stride", "sense": "minimize"}, set=dict(VALLEY), parameters=parameters,
                 options=options)
    report = run_optimization(optimize_spec_from_dict(data, tmp_path), tmp_path / "history.json", progress=False,
                              plots=False)
    best = report.history.best()
    assert abs(best.parameters["n_w"] - where) <= resolution
    assert best.objective <= lowest + 1e-3


def test_unit_box_maps_and_constraint_slopes_are_consistent():
    from fem_rod.studies.optimize_spec import Constraint, Parameter

    log = Parameter("Q", 20.0, 120.0, "log", 66.0)
    linear = Parameter("n_w", 0.6, 1.6, "linear", 1.0)
    for p in (log, linear):
        assert p.value(0.0) == pytest.approx(p.lower) and p.value(1.0) == pytest.approx(p.upper)
        assert p.value(p.unit(p.start)) == pytest.approx(p.start, rel=1e-14)
        u, h = 0.37, 1e-6
        assert p.slope(u) == pytest.approx((p.value(u + h) - p.value(u - h)) / (2 * h), rel=1e-8)
    assert log.value(0.5) == pytest.approx(np.sqrt(20.0 * 120.0))
    bound = Constraint("muscle_power", max=40.0, min=10.0)
    assert bound.violation(30.0) == 0.0 and bound.violation(44.0) == pytest.approx(0.1)
    assert bound.violation(5.0) == pytest.approx(0.5) and bound.violation(float("nan")) == float("inf")
    assert bound.violation_slope(44.0) == pytest.approx(1 / 40.0) and bound.violation_slope(5.0) == pytest.approx(-0.1)


@pytest.mark.slow
def test_cma_generations_on_local_processes_and_on_dask_record_the_serial_evaluations(tmp_path):
    import distributed

    data = _spec(tmp_path, budget=8, method="cma", seed=11, options={"popsize": 4},
                 parameters={"Q": {"lower": 10.0, "upper": 100.0}, "kappa2": {"lower": 4.0, "upper": 12.0}})
    spec = optimize_spec_from_dict(data, tmp_path)
    serial = run_optimization(spec, tmp_path / "serial.json", progress=False, plots=False)
    parallel = run_optimization(spec, tmp_path / "parallel.json", workers=2, progress=False, plots=False)
    # one worker thread in this process behind a tcp scheduler: the --scheduler path (Client, executor, futures)
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                                       host="127.0.0.1", dashboard_address=None, silence_logs=40)
    try:
        dask = run_optimization(spec, tmp_path / "dask.json", scheduler=cluster.scheduler_address, progress=False,
                                plots=False)
    finally:
        cluster.close()
    assert dask.computed == parallel.computed == serial.computed == 8       # two generations: the second
    reference = sorted(map(repr, _trace(tmp_path / "serial.json")))       # depends on the first's values
    assert sorted(map(repr, _trace(tmp_path / "parallel.json"))) == reference
    assert sorted(map(repr, _trace(tmp_path / "dask.json"))) == reference
    assert len({repr(e[1]) for e in _trace(tmp_path / "dask.json")}) == 8


# -- scenes with an [environment] ----------------------------------------------------------
PEGS = SCENES / "peg_array.toml"


def _pegs(tmp_path, **changes):
    return _spec(tmp_path, **{"scene": str(PEGS), "set": {"N": 11, "periods": 2, "run.measure_periods": 1,
                                                         "peg_spacing": 0.3},
                              "objective": {"observable": "speed", "sense": "maximize"}, **changes})


@pytest.mark.parametrize("changes, field, named", [
    ({"method": "l-bfgs-b"}, "method", ["[environment]", "cma"]),           # and a derivative-free method
    ({"protocol": "steady"}, "protocol", ["environment.obstacles", "'finite'"]),
])
def test_environment_scenes_refuse_gradients_and_the_steady_protocol(tmp_path, changes, field, named):
    problems = _refused(fem_rod_in_this_process("optimize", _write(tmp_path, _pegs(tmp_path, **changes))))
    # the spec's field, or the scene's (the steady protocol's refusals are the scene's own, run.protocol)
    assert any((p.startswith(field) or f"run.{field}" in p) and all(name in p for name in named) for p in problems), \
        problems
    assert not (tmp_path / "history.json").exists()


def test_the_steady_protocol_refuses_surroundings_that_depend_on_position(tmp_path):
    done = fem_rod_in_this_process("run", PEGS, "--protocol", "steady", "--set", "N=11")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "run.protocol" in done.stderr and "environment.obstacles" in done.stderr
    from fem_rod.io.scenes import load_scene
    from fem_rod.protocols.steady import steady_environment_problems

    swimming = load_scene(NOMINAL, ["C_t=1.0", "C_n=2.0"])      # a uniform medium looks the same everywhere
    assert swimming.environment is not None and steady_environment_problems(swimming) == []


def test_a_peg_array_gait_is_optimised_with_finite_runs(tmp_path):
    from fem_rod.protocols import measure_run

    spec = optimize_spec_from_dict(_pegs(tmp_path, budget=3), tmp_path)
    report = run_optimization(spec, tmp_path / "history.json", progress=False)
    assert [e.status for e in report.history.evaluations] == ["completed"] * 3
    best = report.history.best()
    direct = measure_run(spec.scene_at(best.parameters), "box").data
    assert best.objective == direct["speed"] > 0
    assert "[environment.obstacles]" in (tmp_path / "history.best.toml").read_text()


# -- objectives: every real-valued gait observable of the run JSON ----------------------------
def test_every_real_gait_observable_of_the_run_json_is_an_objective(tmp_path):
    from fem_rod.protocols import measure_run
    from fem_rod.io.scenes import load_scene
    from fem_rod.studies.optimize_spec import OBJECTIVES

    data = measure_run(load_scene(NOMINAL, ["N=11", "periods=3", "run.measure_periods=3"]), "box").data
    metrics = {"stride", "speed", "thrust", "drag", "muscle_power", "efficiency", "shape_ratio", "max_curvature",
               "curvature_amplitude", "amplitude_to_wavelength", "periodicity_residual", "drift_estimate",
               "cost_of_transport", "slip", "wavelength", "frequency", "wave_speed_body"}     # issue 13's too
    assert metrics <= set(OBJECTIVES)
    for name in OBJECTIVES:
        assert isinstance(data[name], float), name      # in the JSON, a number at this run
    # neither was in the old hand-kept list: now they are objectives, measured as the run measures them
    for observable in ("drift_estimate", "cost_of_transport"):
        spec = optimize_spec_from_dict(_spec(tmp_path, budget=2, set={"N": 11, "periods": 3, "run.measure_periods": 3},
                                             objective={"observable": observable, "sense": "minimize"},
                                             parameters={"Q": {"lower": 60.0, "upper": 70.0, "start": 66.0}}),
                                       tmp_path)
        report = run_optimization(spec, tmp_path / f"{observable}.json", progress=False, plots=False)
        first = report.history.evaluations[0]
        assert first.parameters == {"Q": 66.0} and first.objective == data[observable]
