"""The command line, result files and failure handling (no NaN ever passes silently)."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.cli import main
from fem_rod.io.results import ResultFileError, read_result
from fem_rod.observables import measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate
from tests.conftest import SCENES, assert_names

NOMINAL = str(SCENES / "nominal.toml")
JSON_KEYS = {"solver", "protocol", "stride", "stride_per_period", "travel_direction", "efficiency", "shape_ratio",
             "max_curvature", "period", "periodic", "steady", "wall_time_s", "n_steps", "newton_iterations"}


def test_run_json_has_the_documented_keys(capsys):
    assert main(["run", NOMINAL, "--periods", "3", "--json", "--set", "alpha=1"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert JSON_KEYS <= data.keys()
    assert data["solver"] == "box" and data["protocol"] == "finite" and data["groups"]["alpha"] == 1.0
    assert data["n_steps"] == 150 and len(data["stride_per_period"]) == 3
    assert data["stride"] == pytest.approx(np.mean(data["stride_per_period"]), rel=1e-14)


def test_log_steps_lines_add_up_to_the_reported_totals(capsys):
    """--log-steps prints one line per nonlinear solve; their iterations sum to newton_iterations and
    every line carries the scaled residual and Newton step that made it converge."""
    assert main(["run", NOMINAL, "--periods", "1", "--json", "--log-steps"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    lines = [line for line in captured.err.splitlines() if line.startswith("t = ")]
    assert len(lines) == data["n_steps"] == data["substeps"] == 50
    assert sum(int(line.split()[6]) for line in lines) == data["newton_iterations"]
    residuals = [float(line.split("residual ")[1].split()[0]) for line in lines]
    steps = [float(line.split("Newton step ")[1].split()[0]) for line in lines]
    assert max(residuals) <= 1e-8 and max(steps) <= 1e-9
    (reason, outcome), = data["solve_outcomes"].items()
    assert reason == "converged" and outcome["count"] == 50
    assert outcome["max_residual"] == pytest.approx(max(residuals), rel=0.01)


def test_run_text_summary(capsys):
    assert main(["run", NOMINAL, "--periods", "2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "stride" in out and "shape ratio" in out and "efficiency" in out


def test_out_writes_result_and_period_csv(tmp_path):
    assert main(["run", NOMINAL, "--periods", "2", "--quiet", "--out", str(tmp_path)]) == 0
    scene, traj, attrs = read_result(tmp_path / "result.npz")
    assert scene.name == "nominal" and scene.run.periods == 2 and attrs["status"] == "completed"
    assert traj.t[-1] == pytest.approx(2.0) and traj["r"].shape == (traj.t.size, 50, 3)
    # The stored metrics are those of the stored trajectory, measured again; the CSV rows are its periods.
    assert measure_gait(traj, 1.0, 2).stride == attrs["metrics"]["stride"]
    rows = list(csv.DictReader(open(tmp_path / "periods.csv")))
    assert [int(r["period"]) for r in rows] == [0, 1]
    centre = trapezoid(traj["r"], traj.s, axis=1)
    for row, (start, end) in zip(rows, ((0.0, 1.0), (1.0, 2.0))):
        moved = centre[np.isclose(traj.t, end)][0] - centre[np.isclose(traj.t, start)][0]
        assert float(row["dx"]) == pytest.approx(moved[0], abs=1e-12)
        assert abs(float(row["stride"])) == pytest.approx(np.linalg.norm(moved), rel=1e-12)


def test_bad_override_exits_2_without_running(capsys):
    assert main(["run", NOMINAL, "--set", "EI=-3"]) == 2
    assert_names(capsys.readouterr().err, NOMINAL, "body.EI", "-3", "0")    # the field, the value, the bound


def test_describe_prints_groups_and_si(capsys):
    assert main(["describe", NOMINAL]) == 0
    out = capsys.readouterr().out
    assert "kappa2" in out and "7.8" in out and "mu_n" in out and "N m^2" in out


def test_final_newton_failure_keeps_results_and_says_where(tmp_path, capsys):
    # One Newton iteration and no halving: the first step cannot converge.
    code = main(["run", NOMINAL, "--quiet", "--out", str(tmp_path), "--set", "numerics.newton_max_iter=1",
                 "--set", "numerics.max_halvings=0"])
    assert code == 3
    assert_names(capsys.readouterr().err, "t = 0", "0.02", tmp_path)     # where, the step, the results so far
    scene, traj, attrs = read_result(tmp_path / "result.npz")
    assert attrs["status"] == "failed" and traj.t.size == 1


def test_step_halving_recovers_and_is_counted():
    scene = load_scene(NOMINAL, ["periods=1", "numerics.newton_max_iter=5"])
    result = simulate(scene, "box")
    assert result.completed and result.stats.rejected_steps > 0
    assert result.stats.substeps > result.stats.n_steps
    assert np.all(np.isfinite(result.trajectory["r"]))


@pytest.mark.parametrize("damage", ["truncate", "garbage", "wrong_format"])
def test_damaged_result_files_are_detected(tmp_path, damage):
    assert main(["run", NOMINAL, "--periods", "1", "--quiet", "--out", str(tmp_path)]) == 0
    path = tmp_path / "result.npz"
    if damage == "truncate":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        data = bytearray(path.read_bytes())
        data[len(data) // 2: len(data) // 2 + 4096] = b"\xff" * 4096
        path.write_bytes(bytes(data))
    else:
        scene, traj, attrs = read_result(path)
        np.savez(path, t=traj.t, s=traj.s, meta=np.array(json.dumps({"format": "something-else"})))
    with pytest.raises(ResultFileError):
        read_result(path)
