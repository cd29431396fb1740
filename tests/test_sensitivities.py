"""Exact derivatives of limit-cycle observables (fem_rod.studies.sensitivity, docs/sensitivities.md).

The derivatives are checked against central finite differences of the converged steady state:
each side's cycle is found by Newton on its own period map from the base cycle (the residual is
the solver's real period map, so the root does not depend on how the Jacobian was found) to a
periodicity residual of 1e-13, then measured as the steady protocol measures it. The FD step is 1e-5 of max(|p|, 1): at 1e-3 the
truncation error of the difference itself is 2e-3 (n_w), at 1e-4 the positive parts of the muscle
power (sampled in time) still show (2e-2); at 1e-5 every observable agrees to a few 1e-6, and
the FD round-off (1e-13 / 1e-5, times the cycle's conditioning) is below 1e-6.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from fem_rod.scene import SceneError

from fem_rod.io.scenes import load_scene
from fem_rod.studies.parameters import override_texts, resolve_parameter, resolve_parameters
from fem_rod.studies.sensitivity import OBSERVABLES, cycle_observables, cycle_sensitivities, refine_cycle
from fem_rod.protocols.steady import periodic_steady_state
from tests.conftest import SCENES, assert_names, fem_rod_in_this_process

NOMINAL = SCENES / "nominal.toml"
COARSE = ["N=21", "dt=0.02", "run.measure_periods=2"]
PARAMETERS = ["alpha", "Q", "EI", "kappa1", "kappa2", "n_w"]
FD_STEP = {"box": 1e-5, "fem": 1e-6}   # relative; the FEM's thrust has kinks (positive parts) 1e-5 apart
FD_TOL = {"box": 1e-13, "fem": 1e-11}   # the FEM period map's floor is ~4e-13 (SNES's stopping test)


def _fd_derivatives(scene, exact, name, solver="box"):
    """Central differences of the observables of the steady state: each side's cycle by a chord
    iteration on its own period map (the base cycle's monodromy as the matrix) to FD_TOL."""
    parameter = resolve_parameter(name, scene)
    value = parameter.value(scene)
    h = FD_STEP[solver] * max(abs(value), 1.0)
    sides = []
    for sign in (1.0, -1.0):
        shifted = parameter.set(scene, value + sign * h)
        scale = shifted.period / scene.period   # n_w: the same phase of the forcing on the new clock
        side = SimpleNamespace(state=exact.state, start_time=exact.start_time * scale, step=exact.step * scale)
        tol = FD_TOL[solver]
        state, residual = refine_cycle(shifted, side, solver, tol=tol, monodromy=exact.monodromy)
        assert residual <= tol
        sides.append(cycle_observables(shifted, state, side.start_time, side.step, solver))
    return {k: (sides[0][k] - sides[1][k]) / (2 * h) for k in OBSERVABLES if sides[0][k] is not None}


def _cycle(solver, tol=1e-8):
    scene = load_scene(NOMINAL, COARSE)
    steady = periodic_steady_state(scene, solver, tol=tol)
    assert steady.converged
    return scene, steady, cycle_sensitivities(scene, PARAMETERS, solver, steady=steady)


@pytest.fixture(scope="module")
def nominal_cycle():
    return _cycle("box")


@pytest.fixture(scope="module")
def fem_cycle():
    return _cycle("fem", tol=1e-6)   # the FEM shooting is slow at kappa1 = 0; Newton polishes the rest


CHECKED = ("stride", "speed", "efficiency", "shape_ratio", "max_curvature", "curvature_amplitude", "muscle_power")


@pytest.mark.slow
@pytest.mark.parametrize("name", PARAMETERS)
def test_box_cycle_derivatives_match_central_differences_of_the_steady_state(nominal_cycle, name):
    scene, steady, exact = nominal_cycle
    fd = _fd_derivatives(scene, exact, name)
    for observable in CHECKED:
        assert exact.derivatives[name][observable] == pytest.approx(fd[observable], rel=1e-4), observable


@pytest.mark.fem
@pytest.mark.slow
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.compat) if n == "alpha" else n
                                  for n in PARAMETERS])
def test_fem_cycle_derivatives_match_central_differences_of_the_steady_state(fem_cycle, name):
    scene, steady, exact = fem_cycle
    fd = _fd_derivatives(scene, exact, name, "fem")
    for observable in CHECKED:
        assert exact.derivatives[name][observable] == pytest.approx(fd[observable], rel=1e-4), observable


@pytest.mark.fem
@pytest.mark.slow
def test_box_and_fem_cycle_derivatives_agree_to_one_percent():
    # N = 41: the two discretisations' strides differ by 0.2 %, their derivatives by < 1 % (at N = 21: 1.8 %)
    scene = load_scene(NOMINAL, ["N=41", "dt=0.02", "run.measure_periods=2"])
    box, fem = (cycle_sensitivities(scene, PARAMETERS, solver,
                                    steady=periodic_steady_state(scene, solver, tol=1e-6 if solver == "fem" else 1e-8))
                for solver in ("box", "fem"))
    for name in PARAMETERS:
        assert fem.derivatives[name]["stride"] == pytest.approx(box.derivatives[name]["stride"], rel=0.01), name


def test_the_polished_cycle_is_periodic_to_the_sensitivity_tolerance(nominal_cycle):
    scene, steady, exact = nominal_cycle
    assert exact.cycle_residual <= 1e-11 < steady.residual
    # Newton on the period map and Anderson's shooting (to 1e-10 from the polished cycle) find one cycle
    state, _ = refine_cycle(scene, steady, tol=FD_TOL["box"])
    shot = periodic_steady_state(scene, tol=1e-10, start=state)
    assert shot.converged
    assert np.max(np.abs(shot.state - state)) <= 1e-8 * np.max(np.abs(state))
    # the polished cycle moves the stride by less than the shooting's residual allows
    assert exact.values["stride"] == pytest.approx(steady.gait.stride, rel=1e-7)
    assert exact.values["stride"] < 0   # the nominal crawler moves against the wave


LOG_STEP = 2e-3   # relative step of the two separate runs of the elasticity checks
LOG_TOL = 2e-5    # absolute, on p/f df/dp (see test_elasticities_match_log_differences_of_two_separate_steady_runs)


def _log_difference(plus: float, minus: float) -> float:
    """d ln f / d ln p from f at p (1 + LOG_STEP) and p (1 - LOG_STEP)."""
    return math.log(plus / minus) / math.log((1.0 + LOG_STEP) / (1.0 - LOG_STEP))


def test_elasticities_match_log_differences_of_two_separate_steady_runs(nominal_cycle):
    """elasticity_f = d ln f / d ln p, against the central difference of ln f over two steady runs of their
    own at Q~ (1 ± h), h = 2e-3 (each shot to the protocol's periodicity residual 1e-8 from the base cycle).
    The difference's error: truncation O(h²) (measured at h = 1e-2: <= 6e-6 on every observable here but the
    efficiency, so <= 3e-7 at 2e-3) plus the cycles' residual 1e-8 over 2h (~3e-6); measured <= 4e-7. LOG_TOL
    = 2e-5 is 1e-4 of the elasticities (0.04-0.14): a derivative 1e-4 off, or one of p, f or the sign
    wrong, fails."""
    scene, steady, exact = nominal_cycle
    out = exact.to_dict()
    assert set(out) == set(PARAMETERS) and out["Q"]["value"] == 66.0
    sides = [periodic_steady_state(load_scene(NOMINAL, COARSE + [f"Q={66.0 * (1.0 + sign * LOG_STEP)!r}"]),
                                   start=steady.state) for sign in (1.0, -1.0)]
    assert all(side.converged and side.residual <= 1e-8 for side in sides)
    for observable in ("stride", "speed", "efficiency", "shape_ratio"):
        fd = _log_difference(*(getattr(side.gait, observable) for side in sides))
        assert out["Q"]["elasticity_" + observable] == pytest.approx(fd, abs=LOG_TOL), observable
    assert all(entry["d" + k] is not None and np.isfinite(entry["d" + k])
               for entry in out.values() for k in ("stride", "efficiency"))


def test_parameter_names_follow_set_and_bad_names_are_all_reported():
    scene = load_scene(NOMINAL, COARSE)
    assert [p.path for p in resolve_parameters(["alpha", "body.alpha_axial", "ground.eps_v"], scene)] == [
        ("body", "alpha"), ("body", "alpha_axial"), ("ground", "eps_v")]
    with pytest.raises(SceneError) as caught:
        resolve_parameters(["N", "kappa3", "numerics.dt", "alpha", "body.alpha", "body.nothing",
                            "actuation.envelope[0]"], scene)
    text = "\n".join(caught.value.problems)
    assert "'N': not a continuous parameter" in text
    assert "'kappa3': unknown short name" in text
    assert "'numerics.dt'" in text and "[numerics] holds no physical parameter" in text
    assert "names body.alpha again" in text
    assert "no field body.nothing" in text
    assert "'actuation.envelope[0]'" in text   # the nominal wave has no envelope


def test_override_texts_merge_envelope_knots_into_one_set():
    scene = load_scene(NOMINAL, COARSE + ["actuation.envelope=[[0.0, 1.0], [1.0, 0.5]]"])
    texts = override_texts({"Q": 50.0, "envelope[1]": 0.25, "actuation.envelope[0]": 0.75}, scene)
    assert texts[0] == "Q=50.0"
    changed = load_scene(NOMINAL, COARSE + texts)
    assert changed.actuation.envelope == [[0.0, 0.75], [1.0, 0.25]]
    assert changed.actuation.amplitude == 50.0


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "fem_rod", *args], capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_run_prints_sensitivities_in_its_json():
    done = _cli("run", str(NOMINAL), "--protocol", "steady", "--sensitivities", "alpha,Q", "--json",
                *[f"--set={s}" for s in COARSE])
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    entry = data["sensitivities"]["alpha"]
    assert {"dstride", "defficiency", "elasticity_stride"} <= set(entry)
    assert data["sensitivity_cycle_residual"] <= 1e-11
    # against two separate steady runs (cold starts) at alpha (1 ± h): see LOG_TOL
    sides = [json.loads(fem_rod_in_this_process("run", NOMINAL, "--protocol", "steady", "--json",
                                                *[f"--set={s}" for s in COARSE],
                                                f"--set=alpha={0.1 * (1.0 + sign * LOG_STEP)!r}").stdout)
             for sign in (1.0, -1.0)]
    assert all(side["steady"] and side["periodicity_residual"] <= 1e-8 for side in sides)
    assert entry["dstride"] == pytest.approx((sides[0]["stride"] - sides[1]["stride"]) / (0.2 * LOG_STEP), rel=5e-4)
    for observable in ("stride", "efficiency", "shape_ratio"):
        fd = _log_difference(sides[0][observable], sides[1][observable])
        assert entry["elasticity_" + observable] == pytest.approx(fd, abs=LOG_TOL), observable


@pytest.mark.parametrize("args, names", [
    (["--sensitivities", "alpha"], ["--sensitivities", "--protocol", "steady"]),
    (["--protocol", "steady", "--sensitivities", "alpha,dt"], ["--sensitivities", "dt"]),
    (["--protocol", "steady", "--sensitivities", "alpha,body.colour"], ["--sensitivities", "body.colour"]),
    # the scene itself is refused first: the steady protocol is planar (validation/combinations.steady_problems)
    (["--protocol", "steady", "--sensitivities", "alpha", "--set", "dim=3"], ["run.protocol", "dim = 3"]),
])
def test_bad_sensitivity_requests_exit_2_before_any_solve(args, names):
    done = fem_rod_in_this_process("run", str(NOMINAL), *args)
    assert done.returncode == 2 and done.stdout == ""
    assert_names(done.stderr, *names)
    assert "Traceback" not in done.stderr
