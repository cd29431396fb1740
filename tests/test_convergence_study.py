"""The refinement-study machinery: orders, Richardson estimates, resume, CLI, and the literate demo."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from fem_rod.cli import main
from fem_rod.studies.convergence import Level, format_table, observed_order, richardson, table
from tests.conftest import REPO, SCENES, assert_names


@pytest.mark.parametrize("order", [1.0, 2.0, 3.0])
def test_observed_order_and_richardson_are_exact_on_power_laws(order):
    values = [0.7 + 0.3 * h ** order for h in (0.4, 0.2, 0.1)]
    p = observed_order(values)
    assert p == pytest.approx(order, rel=1e-12)
    assert richardson(values, p, declared=2.0) == pytest.approx(0.7, abs=1e-12)


def test_order_is_none_when_not_measurable():
    assert observed_order([1.0, 1.0, 1.0]) is None and observed_order([1.0, 2.0]) is None


def test_the_table_says_when_the_declared_order_replaced_the_observed_one():
    """Stride differences 0.1, 0.09 (observed order 0.15, outside [0.5, 6]): the reference uses the
    declared p = 2 and every row of that sequence says so; the efficiency, second order, says "observed"."""
    def level(n, stride):
        return Level("box", "bdf2", n, 0.01, "completed", stride, 0.5 + 0.1 / n ** 2, 0.0, 0.0, 1.0, 10)

    levels = {lv.key: lv for lv in (level(13, 0.5), level(25, 0.6), level(49, 0.69))}
    rows = table([("space", "box", "bdf2", [(13, 0.01), (25, 0.01), (49, 0.01)])], levels)
    strides = [r for r in rows if r.quantity == "stride"]
    assert strides[-1].order == pytest.approx(np.log2(0.1 / 0.09))
    assert [r.extrapolation for r in strides] == ["declared p = 2"] * 3
    assert all(r.extrapolation == "observed" for r in rows if r.quantity == "efficiency")
    declared = [r for r in rows if r.extrapolation != "observed"]   # the stride and the (constant) head rows
    text = format_table(rows)
    assert text.count("declared p = 2") == len(declared) == 9
    assert f"note: {len(declared)} rows" in text and "outside [0.5, 6]" in text


def test_cli_study_resumes_from_its_cache(tmp_path, capsys):
    args = ["convergence", str(SCENES / "nominal.toml"), "--solver", "box", "--schemes", "bdf2", "--periods", "1",
            "--nodes", "13,25,49", "--steps-per-period", "10,20,40", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 0
    first = capsys.readouterr().out
    cached = sorted((tmp_path / "runs").glob("*.json"))
    assert len(cached) == 7                       # 3 space + 3 time + 3 joint levels, 2 shared
    stamps = {p: p.stat().st_mtime_ns for p in cached}
    assert main(args) == 0
    assert capsys.readouterr().out == first       # same table, nothing rerun
    assert all(p.stat().st_mtime_ns == stamps[p] for p in cached)
    rows = json.loads((tmp_path / "convergence.json").read_text())
    space = [r for r in rows if r["sequence"] == "space" and r["quantity"] == "efficiency"]
    # One period from rest is pre-asymptotic (orders 2-3 here); the machinery is what is tested.
    assert 1.5 < space[0]["order"] < 3.5
    errors = [r["error"] for r in space]
    assert errors[0] > errors[1] > errors[2]
    assert (tmp_path / "work_precision.png").stat().st_size > 10_000


def test_cli_rejects_bad_levels(capsys):
    assert main(["convergence", str(SCENES / "nominal.toml"), "--nodes", "13,25"]) == 2
    assert_names(capsys.readouterr().err, "--nodes", "--steps-per-period")


@pytest.mark.slow
def test_literate_demo_runs_as_a_script(tmp_path):
    env = {**os.environ, "FEM_ROD_DEMO_PERIODS": "1", "FEM_ROD_DEMO_OUT": str(tmp_path)}
    completed = subprocess.run([sys.executable, str(REPO / "demos" / "convergence_study.py")], env=env,
                               capture_output=True, text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    assert "work-precision plot" in completed.stdout and (tmp_path / "work_precision.png").is_file()


def test_demo_is_a_jupytext_light_script():
    jupytext = pytest.importorskip("jupytext")
    notebook = jupytext.read(REPO / "demos" / "convergence_study.py")
    kinds = [cell.cell_type for cell in notebook.cells]
    assert kinds.count("markdown") >= 4 and kinds.count("code") >= 3
