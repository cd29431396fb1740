"""ParaView export and pictures: the files read back with the fields and times written."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.cli import main
from fem_rod.io.results import read_result
from fem_rod.io.vtk import read_pvd
from tests.conftest import SCENES, SOLVERS, assert_names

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
    assert_names(capsys.readouterr().err, "--vtk", "--out")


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
    frames = iio.imread(tmp_path / "body.gif", index=None)[..., :3].astype(int)
    assert frames.shape == (4, 600, 800, 3)
    # the drawing, without the text above and below and the colour bar on the right
    drawing = frames[:, 40:560, :640]
    dot = np.all(drawing < 80, axis=-1)                      # the head's black dot (and the short path)
    assert (dot.sum(axis=(1, 2)) > 100).all()
    where = [np.argwhere(d).mean(axis=0) for d in dot]
    assert np.linalg.norm(where[-1] - where[0]) > 20         # pixels: the tumbling head moved
    # the tube is coloured by its curvature: grey while the rod is straight (t = 0), red and blue once bent
    coloured = (np.abs(drawing[..., 0] - drawing[..., 2]) > 60).sum(axis=(1, 2))
    assert coloured[0] < 20 and coloured[-1] > 1000 and np.all(np.diff(coloured) >= 0)   # measured 0, 0, 1799, 3783


# The demo scenes' VTK series, read back against the run and against what each scene is known to do.
# Sampling: every 20th of the tumbling rod's 201 samples, every 5th of the crawler's 51, every load step of
# the static cantilevers.
VTK_EVERY = {"tumbling_rod_3d": 20, "crawler_out_of_plane_3d": 5, "bent_cantilever_3d": 1,
             "cantilever_end_moment": 1, "cantilever_tip_load": 1}
VTK_FIELDS = {"Omega": "Omega", "moment": "M", "tension": "T", "velocity": "V", "friction": "F", "torque": "Q",
              "strain": "eps"}          # VTK point data -> result.npz field
MATTIASSON = {1.0: (0.05643, 0.30172), 2.0: (0.16064, 0.49346), 5.0: (0.38763, 0.71379), 10.0: (0.55500, 0.81061)}
BEND_TIP = np.array([-23.5585, -13.6040, 53.4718]) / (100.0 * np.pi / 4)   # the shooting (tests/test_ends_and_loads)


def _scene_physics(name, solver, series, data):
    """What each scene does, from the VTK files alone (tolerances: 2-4 times the error measured at the
    scene's N = 41 or 50)."""
    times = np.array([t for t, _ in series])
    points = np.array([mesh.points for _, mesh in series])
    s = series[0][1].point_data["s"]
    centre = trapezoid(points, s, axis=1)
    if name == "tumbling_rod_3d":          # free, no load: the centre of mass flies at the initial velocity
        drift = centre - centre[0] - np.outer(times, [0.2, 0.0, 0.1])
        assert np.abs(drift).max() < 5e-4                   # measured 1.2e-4 box, 1.5e-4 FEM
        assert np.ptp(points[:, :, 2]) > 0.05               # it flexes and tumbles out of the plane
    elif name == "crawler_out_of_plane_3d":   # the period's stride is the centre's displacement
        assert np.linalg.norm(centre[-1] - centre[0]) == pytest.approx(abs(data["stride"]), rel=1e-9)
        assert data["stride"] < 0                           # against the wave, as the planar crawler
    elif name == "bent_cantilever_3d":     # Bathe-Bolourchi's bend under its tip load
        assert points[0, -1] == pytest.approx([np.sin(np.pi / 4) * 4 / np.pi, (1 - np.cos(np.pi / 4)) * 4 / np.pi, 0],
                                              abs=1e-12)
        tolerance = {"box": 2e-4, "fem": 6e-5}[solver]      # L; measured 9e-5 box, 2e-5 FEM (0.007, 0.0017 in)
        np.testing.assert_allclose(points[-1, -1] - points[0, -1], BEND_TIP, rtol=0, atol=tolerance)
    elif name == "cantilever_end_moment":  # the moment λ 2π EI/L bends it uniformly: Ω_b = 2π λ, a circle at λ = 1
        curvature = np.array([mesh.point_data["curvature"] for _, mesh in series])
        np.testing.assert_allclose(curvature, 2 * np.pi * times[:, None] * np.ones_like(s), rtol=0, atol=1e-10)
        radius = 1.0 / (2 * np.pi)
        gap = {"box": 5e-3, "fem": 1e-6}[solver]            # measured: 1.6e-3 box, 4.5e-8 FEM
        assert np.abs(np.linalg.norm(points[-1] - [0.0, radius, 0.0], axis=1) - radius).max() < gap
    else:                                  # Mattiasson's elastica at P L²/EI = 10 λ
        tolerance = {"box": 5e-4, "fem": 2e-5}[solver]      # measured: 1.5e-4 box, 4.3e-6 FEM
        checked = 0
        for t, tip in zip(times, points[:, -1]):
            if round(10 * t, 9) in MATTIASSON:
                u, w = MATTIASSON[round(10 * t, 9)]
                np.testing.assert_allclose(tip, [1 - u, -w, 0.0], rtol=0, atol=tolerance)
                checked += 1
        assert checked == 4


@pytest.mark.parametrize("name", ["tumbling_rod_3d", "crawler_out_of_plane_3d", "bent_cantilever_3d",
                                  "cantilever_end_moment", "cantilever_tip_load"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_demo_scenes_write_vtk_series_of_the_run_and_of_their_physics(name, solver, tmp_path, capsys):
    import json

    every = VTK_EVERY[name]
    assert main(["run", str(SCENES / f"{name}.toml"), "--solver", solver, "--json", "--periods", "1",
                 "--set", "run.measure_periods=1", "--out", str(tmp_path), "--vtk", "--vtk-every", str(every)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "completed" and data["vtk"] == str(tmp_path / "vtk" / "body.pvd")
    scene, traj, _ = read_result(tmp_path / "result.npz")
    series = read_pvd(tmp_path / "vtk" / "body.pvd")
    sampled = np.arange(0, traj.t.size, every)
    assert len(series) == sampled.size == len(list((tmp_path / "vtk").glob("body_*.vtp")))
    np.testing.assert_array_equal([t for t, _ in series], traj.t[sampled])
    assert traj.t[-1] == pytest.approx(1.0) and series[-1][0] == pytest.approx(1.0)   # the last sample is in it
    n = scene.numerics.N
    for index, (_, mesh) in zip(sampled, series):
        assert mesh.n_points == n and mesh.n_cells == 1
        np.testing.assert_allclose(mesh.points, traj["r"][index], rtol=0, atol=1e-6)   # float32 would do
        for label, field in VTK_FIELDS.items():
            assert mesh.point_data[label].shape == traj[field][index].shape == ((n, 3) if field != "eps" else (n,))
            np.testing.assert_array_equal(mesh.point_data[label], traj[field][index])
        np.testing.assert_array_equal(mesh.point_data["s"], traj.s)
        np.testing.assert_array_equal(mesh.point_data["radius"], np.full(n, scene.body.radius))
        assert mesh.point_data["curvature"].shape == (n,)
    _scene_physics(name, solver, series, data)
