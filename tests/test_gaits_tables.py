"""Actuation from data (issue 13 §2, docs/actuation.md §4): tables a(s, t) in CSV, NPZ and netCDF-3.

Known answers: a kymograph sampled from the analytic wave reproduces it to the cubic splines'
interpolation error, O(h⁴) in both s and t (the order is measured), and drives the crawler to
the analytic stride; bad tables are refused before any solve, naming the file and the fault.
"""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.physics.actuation import muscle_loads
from fem_rod.physics.actuation_table import interpolant
from fem_rod.scene.loader import SceneError
from fem_rod.io.scenes import load_scene
from tests.conftest import make_scene
from tests.test_gaits_actuation import NOMINAL, stride


def analytic(s, t):
    return np.cos(2.0 * np.pi * (s[None, :] - t[:, None]))


def write_table(path, s, t, a):
    path = str(path)
    if path.endswith(".npz"):
        np.savez(path, s=s, t=t, a=a)
    elif path.endswith(".csv"):
        rows = ["t\\s," + ",".join(repr(float(v)) for v in s)]
        rows += [repr(float(ti)) + "," + ",".join(repr(float(v)) for v in row) for ti, row in zip(t, a)]
        with open(path, "w") as handle:
            handle.write("\n".join(rows) + "\n")
    else:
        from scipy.io import netcdf_file

        with netcdf_file(path, "w") as handle:
            handle.createDimension("t", t.size)
            handle.createDimension("s", s.size)
            for name, dims, values in (("s", ("s",), s), ("t", ("t",), t), ("a", ("t", "s"), a)):
                handle.createVariable(name, "d", dims)[:] = values
    return path


def kymograph(tmp_path, cells=40, steps=40, suffix="npz", periodic=True, **table):
    s, t = np.linspace(0.0, 1.0, cells + 1), np.linspace(0.0, 1.0, steps + 1)
    path = write_table(tmp_path / f"kymo_{cells}_{steps}.{suffix}", s, t, analytic(s, t))
    return {"file": path, "periodic": periodic, "units": "scene", "time_units": "periods", **table}


def table_scene(table, amplitude=66.0, **sections):
    return make_scene(**{**NOMINAL, **sections}, actuation={"components": [
        {"shape": "table", "mode": "torque", "amplitude": amplitude, "table": table}]})


def test_the_three_formats_read_the_same_table(tmp_path):
    values = []
    for suffix in ("npz", "csv", "nc"):
        scene = table_scene(kymograph(tmp_path, 10, 12, suffix))
        values.append(muscle_loads(scene.actuation, scene.body, np.linspace(0, 1, 7), 0.3)[1][:, 2])
    assert np.array_equal(values[0], values[1]) and np.array_equal(values[0], values[2])


def test_a_kymograph_of_the_wave_converges_at_fourth_order(tmp_path):
    s = np.random.default_rng(1).uniform(0.0, 1.0, 200)
    times = np.random.default_rng(2).uniform(0.0, 3.0, 25)   # beyond one period: the table repeats
    errors = []
    for n in (10, 20, 40):
        scene = table_scene(kymograph(tmp_path, n, n), amplitude=1.0)
        spline = interpolant(scene.actuation.components[0].table, scene.period)
        errors.append(max(np.max(np.abs(spline.values(s, t) - analytic(s, np.array([t]))[0])) for t in times))
        # its time derivative is the derivative of the splines (C² in t)
        h, t = 1e-5, 0.41
        assert np.allclose(spline.rate(s, t), (spline.values(s, t + h) - spline.values(s, t - h)) / (2 * h),
                           rtol=0, atol=1e-6)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-4 and np.all(orders > 3.7), (errors, orders)


def test_the_kymograph_drives_the_crawler_to_the_analytic_stride(tmp_path):
    analytic_stride = stride(make_scene(**NOMINAL, actuation={"amplitude": 66.0}))
    got = stride(table_scene(kymograph(tmp_path, 40, 40)))
    assert got == pytest.approx(analytic_stride, rel=1e-4)
    # time in L/c and not periodic: a table that covers the run (3 periods) means the same
    s, t = np.linspace(0.0, 1.0, 41), np.linspace(0.0, 3.0, 121)
    path = write_table(tmp_path / "long.npz", s, t, analytic(s, t))
    long = table_scene({"file": path, "periodic": False, "units": "scene", "time_units": "time"})
    assert stride(long) == pytest.approx(analytic_stride, rel=1e-4)


def test_a_scene_file_names_its_table_relative_to_itself(tmp_path):
    kymograph(tmp_path, 10, 12)
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text('[body]\nEI = 13.0\n[actuation]\n[[actuation.components]]\nshape = "table"\n'
                          '[actuation.components.table]\nfile = "kymo_10_12.npz"\nperiodic = true\n'
                          'units = "scene"\ntime_units = "periods"\n')
    scene = load_scene(scene_file)
    assert scene.actuation.components[0].table.file == str(tmp_path / "kymo_10_12.npz")


def test_bad_tables_are_refused_before_any_solve(tmp_path):
    s, t = np.linspace(0.0, 1.0, 6), np.linspace(0.0, 1.0, 6)
    good = analytic(s, t)
    with_nan = good.copy()
    with_nan[2, 3] = np.nan
    cases = [
        (write_table(tmp_path / "nan.npz", s, t, with_nan), {}, "NaN"),
        (write_table(tmp_path / "nan.csv", s, t, with_nan), {}, "NaN"),
        (write_table(tmp_path / "order.npz", s[::-1], t, good), {}, "not monotone"),
        (write_table(tmp_path / "order_t.csv", s, np.r_[t[:3], t[2], t[4:]], good), {}, "not monotone"),
        (write_table(tmp_path / "short.npz", s * 0.8, t, good), {}, "cover the body"),
        (write_table(tmp_path / "shape.npz", s, t, good[:, :4]), {}, "shape"),
        (write_table(tmp_path / "nonperiodic.npz", s, t, good + t[:, None]), {}, "repeat its first"),
        (write_table(tmp_path / "short_run.npz", s, t, good), {"periodic": False}, "the run needs"),
        (str(tmp_path / "missing.npz"), {}, "no such file"),
    ]
    for path, extra, message in cases:
        table = {"file": path, "periodic": True, "units": "scene", "time_units": "periods", **extra}
        with pytest.raises(SceneError, match=message):
            table_scene(table)
    (tmp_path / "table.xlsx").write_text("x")
    with pytest.raises(SceneError, match="unknown table format"):
        table_scene({"file": str(tmp_path / "table.xlsx"), "periodic": True, "units": "scene", "time_units": "time"})
    with pytest.raises(SceneError, match="units"):   # the units must be declared
        table_scene({"file": write_table(tmp_path / "ok.npz", s, t, good), "periodic": True, "time_units": "time"})
    with pytest.raises(SceneError, match="time_units"):
        table_scene({"file": str(tmp_path / "ok.npz"), "periodic": True, "units": "scene"})


def test_the_cli_refuses_a_bad_table_with_exit_code_2(tmp_path, capsys):
    from fem_rod.cli import main

    s, t = np.linspace(0.0, 1.0, 6), np.linspace(0.0, 1.0, 6)
    values = analytic(s, t)
    values[1, 1] = np.nan
    write_table(tmp_path / "bad.csv", s, t, values)
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text('[body]\nEI = 13.0\n[actuation]\n[[actuation.components]]\nshape = "table"\n'
                          '[actuation.components.table]\nfile = "bad.csv"\nperiodic = true\n'
                          'units = "scene"\ntime_units = "periods"\n')
    assert main(["run", str(scene_file), "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "NaN" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
