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


@pytest.mark.compat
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


@pytest.mark.slow
@pytest.mark.parametrize("camera", ["follow", "path"])
def test_animate_writes_gif_and_figure(tmp_path, camera):
    import imageio.v3 as iio

    assert main(["run", NOMINAL, "--periods", "2", "--quiet", "--out", str(tmp_path)]) == 0
    assert main(["animate", str(tmp_path / "result.npz"), "--frames", "6", "--camera", camera]) == 0
    frames = iio.imread(tmp_path / "body.gif", index=None)
    assert frames.shape[0] == 6 and frames.shape[-1] in (3, 4)
    assert frames.std() > 1.0                                               # not a blank picture
    corner = frames[:, -60:-30, 300:400]                                    # ground and grid, under the text
    assert len(np.unique(corner.reshape(-1, corner.shape[-1]), axis=0)) >= 2   # the grid is drawn there
    # the grid slides under a followed body; a fixed camera keeps it still
    assert (np.ptp(corner, axis=0).max() > 0) == (camera == "follow")
    figure = iio.imread(tmp_path / "gait.png")
    assert figure.ndim == 3 and figure.shape[0] > 1000


def si_crawler(periods=2):
    """The nominal crawler written in SI units: L = 0.5 m, m = 0.2 kg/m, c = 0.25 m/s (T = 2 s)."""
    from fem_rod.io.scenes import load_scene

    return load_scene({
        "units": "SI",
        "body": {"length": 0.5, "mass_per_length": 0.2, "EI": 13 * 0.2 * 0.25 ** 2 * 0.5 ** 2,
                 "EA": 1e4 * 0.2 * 0.25 ** 2, "alpha": 0.1 * 0.5 / 0.25},
        "ground": {"mu_n": 7.8 * 0.25 ** 2 / (9.81 * 0.5), "mu_t": 0.0, "g": 9.81},
        "actuation": {"amplitude": 66 * 0.2 * 0.25 ** 2, "wave_speed": 0.25},
        "numerics": {"dt": 0.04, "N": 25},
        "run": {"periods": periods, "measure_periods": 1},
    })


def test_labels_in_body_lengths_and_periods_or_si():
    from fem_rod.io.scenes import load_scene
    from fem_rod.viz.labels import length_label, time_label

    nominal = load_scene(NOMINAL, [])
    assert time_label(1.5, nominal) == "t = 1.50 T" and length_label(0.2, nominal) == "0.2 L"
    si = si_crawler()
    assert si.scales.time == pytest.approx(2.0)
    assert time_label(1.5, si) == "t = 1.50 T = 3 s" and length_label(0.2, si) == "0.1 m"


@pytest.mark.parametrize("units", ["dimensionless", "SI"])
def test_gait_figure_axes_fit_the_data(units):
    import matplotlib.pyplot as plt

    from fem_rod.observables.gait import measure_gait
    from fem_rod.io.scenes import load_scene
    from fem_rod.simulation import simulate
    from fem_rod.viz.figures import draw_gait

    scene = si_crawler() if units == "SI" else load_scene(NOMINAL, ["periods=2", "N=25", "dt=0.04",
                                                                     "run.measure_periods=1"])
    traj = simulate(scene, "box").trajectory
    gait = measure_gait(traj, scene.period, 1)
    fig, axes = plt.subplots(4, 1, figsize=(6, 12))
    draw_gait(axes, traj, scene, gait)
    fig.canvas.draw()
    metres, unit = (0.5, "m") if units == "SI" else (1.0, "L")
    y = traj["r"][..., 1] * metres
    low, high = axes[0].get_ylim()
    assert low <= y.min() and high >= y.max()
    assert high - low < 2.0 * np.ptp(y)                                 # scaled to the data, not to ±0.8 L
    x_low, x_high = axes[0].get_xlim()
    assert x_high - x_low < 1.2 * np.ptp(traj["r"][..., 0] * metres)
    assert axes[1].get_aspect() == 1.0                                  # body shapes to scale
    assert all(f"({unit}" in label for label in (axes[0].get_xlabel(), axes[0].get_ylabel(),
                                                  axes[1].get_xlabel(), axes[2].get_xlabel()))
    plt.close(fig)


@pytest.mark.slow
@pytest.mark.compat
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
