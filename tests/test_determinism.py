"""The same scene on the same machine gives bit-identical outputs (issue 6 §4): two separate processes
of ``fem-rod run`` (each with its own imports, compiled-kernel loads and FEM forms), not two runs in one
warm interpreter, where state left by the first run could make the second agree."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fem_rod.io.results import read_result
from tests.conftest import REPO, SCENES, SOLVERS

NOMINAL = str(SCENES / "nominal.toml")
TIMINGS = {"wall_time_s", "setup_time_s"}


def _without_timings(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if k not in TIMINGS | {"out"}}


@pytest.mark.slow            # two interpreters' start-up: 1.5 s each with the box, 2.5 s with the FEM
@pytest.mark.parametrize("solver", SOLVERS)
def test_two_processes_write_identical_results(tmp_path, solver):
    outputs, printed = [], []
    for run in ("first", "second"):
        folder = tmp_path / run
        done = subprocess.run([sys.executable, "-m", "fem_rod", "run", NOMINAL, "--solver", solver, "--periods", "2",
                               "--json", "--out", str(folder), "--set", "kappa1=0.3"],
                              capture_output=True, text=True, cwd=REPO, timeout=300)
        assert done.returncode == 0, done.stderr
        printed.append(_without_timings(json.loads(done.stdout)))
        outputs.append(read_result(folder / "result.npz"))
    (_, first, meta_a), (_, second, meta_b) = outputs
    assert np.array_equal(first.t, second.t) and first.t[-1] == pytest.approx(2.0)
    assert set(first.fields) == set(second.fields) and "r" in first.fields
    for name in first.fields:
        assert first[name].tobytes() == second[name].tobytes(), name
    metrics_a, metrics_b = _without_timings(meta_a["metrics"]), _without_timings(meta_b["metrics"])
    assert json.dumps(metrics_a, sort_keys=True) == json.dumps(metrics_b, sort_keys=True)
    assert json.dumps(printed[0], sort_keys=True) == json.dumps(printed[1], sort_keys=True)
    assert printed[0]["stride"] == metrics_a["stride"]                  # what was printed is what was stored
    csv_a = (tmp_path / "first" / "periods.csv").read_bytes()
    assert csv_a == (tmp_path / "second" / "periods.csv").read_bytes() and csv_a.count(b"\n") == 3
