"""ParaView export and pictures: the files read back with the fields and times written."""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.cli import main
from fem_rod.io.results import read_result
from fem_rod.io.vtk import read_pvd
from tests.conftest import SCENES, SOLVERS

NOMINAL = str(SCENES / "nominal.toml")
FIELDS = {"Omega", "moment", "tension", "velocity", "friction", "torque", "strain", "curvature", "radius", "s"}


@pytest.mark.parametrize("solver", SOLVERS)
def test_vtk_series_reads_back_with_fields_and_times(tmp_path, solver):
    assert main(["run", NOMINAL, "--solver", solver, "--periods", "1", "--quiet", "--out", str(tmp_path),
                 "--vtk", "--vtk-every", "10"]) == 0
    scene, traj, _ = read_result(tmp_path / "result.npz")
    series = read_pvd(tmp_path / "vtk" / "body.pvd")
    times = [t for t, _ in series]
    np.testing.assert_allclose(times, traj.t[::10])
    last_time, last = series[-1]
    assert FIELDS <= set(last.point_data.keys())
    assert last.n_points == scene.numerics.N and last.n_cells == 1          # one polyline
    index = int(np.argmin(np.abs(traj.t - last_time)))
    np.testing.assert_allclose(last.points, traj["r"][index], atol=1e-6)     # VTK stores float32 points
    np.testing.assert_allclose(last.point_data["tension"], traj["T"][index], rtol=1e-12)
    np.testing.assert_allclose(last.point_data["radius"], scene.body.radius)


def test_vtk_needs_out(capsys):
    assert main(["run", NOMINAL, "--periods", "1", "--vtk"]) == 2
    assert "--vtk needs --out" in capsys.readouterr().err


def test_animate_writes_gif_and_figure(tmp_path):
    import imageio.v3 as iio

    assert main(["run", NOMINAL, "--periods", "2", "--quiet", "--out", str(tmp_path)]) == 0
    assert main(["animate", str(tmp_path / "result.npz"), "--frames", "6"]) == 0
    frames = iio.imread(tmp_path / "body.gif", index=None)
    assert frames.shape[0] == 6 and frames.shape[-1] in (3, 4)
    assert frames.std() > 1.0                                               # not a blank picture
    figure = iio.imread(tmp_path / "gait.png")
    assert figure.ndim == 3 and figure.shape[0] > 1000


@pytest.mark.parametrize("solver", SOLVERS)
def test_vtk_and_animation_in_3d(tmp_path, solver):
    import imageio.v3 as iio

    scene = str(SCENES / "tumbling_rod_3d.toml")
    assert main(["run", scene, "--solver", solver, "--periods", "0.5", "--quiet", "--out", str(tmp_path), "--vtk",
                 "--vtk-every", "20"]) == 0
    _, traj, _ = read_result(tmp_path / "result.npz")
    series = read_pvd(tmp_path / "vtk" / "body.pvd")
    last_time, last = series[-1]
    index = int(np.argmin(np.abs(traj.t - last_time)))
    assert np.ptp(last.points[:, 2]) > 1e-3                                  # it has left the plane
    np.testing.assert_allclose(last.points, traj["r"][index], atol=1e-6)
    assert main(["animate", str(tmp_path / "result.npz"), "--frames", "4"]) == 0
    assert iio.imread(tmp_path / "body.gif", index=None).shape[0] == 4


@pytest.mark.parametrize("name", ["tumbling_rod_3d", "crawler_out_of_plane_3d", "bent_cantilever_3d",
                                  "cantilever_end_moment", "cantilever_tip_load"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_demo_scenes_run(name, solver, capsys):
    import json

    assert main(["run", str(SCENES / f"{name}.toml"), "--solver", solver, "--json", "--periods", "1",
                 "--set", "run.measure_periods=1"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "completed"
