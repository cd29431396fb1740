"""`make demo`'s entry point (fem_rod.cli.demo.main) on a 2-period nominal crawler: the files it names
are what its README says (the VTK series' samples and fields, pictures of the stated size), its
table's strides are those its result files give when measured again and agree between the
solvers, and its animation shows motion where, and only where, the body moved."""
from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.cli.demo import main
from fem_rod.io.results import read_result
from fem_rod.io.vtk import read_pvd
from fem_rod.observables.gait import centre_of_mass
from fem_rod.viz.animate import HEAD_DOT, WINDOW_SIZE, drawn_radius, frame_indices, path_view
from tests.conftest import SCENES, needs_dolfinx

pytestmark = [pytest.mark.fem, needs_dolfinx]

NOMINAL = SCENES / "nominal.toml"
SHORT = ["--set", "N=25", "--set", "dt=0.04", "--set", "run.measure_periods=1"]   # 2 periods, 50 steps
FRAMES = 6
POINT_DATA = ("curvature", "Omega", "moment", "tension", "velocity", "friction", "torque", "strain", "radius", "s")
TEXT_BAND = (40, 420)          # rows, columns of the upper-left time label, which changes every frame


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    printed = io.StringIO()
    with redirect_stdout(printed):
        code = main([str(NOMINAL), "--periods", "2", "--out", str(out), "--frames", str(FRAMES),
                     "--camera", "path", *SHORT])
    return code, out, printed.getvalue()


@pytest.mark.compat
@pytest.mark.slow
def test_demo_writes_and_names_its_files(demo):
    code, out, printed = demo
    assert code == 0
    named = ["vtk/body.pvd", "body.gif", "gait.png", "README.txt"]
    for name in named:
        assert (out / name).is_file(), name
    last_lines = printed.strip().splitlines()[-len(named):]
    assert [line.split()[0] for line in last_lines] == named
    readme = (out / "README.txt").read_text()
    assert "ParaView" in readme and "body.pvd" in readme and "Tube" in readme
    _, traj, attrs = read_result(out / "result_fem.npz")
    assert attrs["solver"] == "fem"
    # the series the README promises: 25 samples a period, each with the point data it lists
    assert "25 a period" in readme and all(name in readme for name in POINT_DATA)
    series = read_pvd(out / "vtk" / "body.pvd")
    np.testing.assert_allclose([t for t, _ in series], np.arange(2 * 25 + 1) / 25, rtol=0, atol=1e-12)
    for (t, mesh), index in zip(series, range(traj.t.size)):
        assert set(POINT_DATA) <= set(mesh.point_data.keys()) and mesh.n_points == 25
        np.testing.assert_allclose(mesh.points, traj["r"][index], rtol=0, atol=1e-6)
    # gait.png: the figure of 9 x 9.5 in at 130 dpi; body.gif: FRAMES frames of the window
    import imageio.v3 as iio

    figure = iio.imread(out / "gait.png")
    assert figure.shape[:2] == (round(9.5 * 130), 9 * 130) and figure.std() > 1.0
    frames = iio.imread(out / "body.gif", index=None)
    assert frames.shape[:3] == (FRAMES, WINDOW_SIZE[1], WINDOW_SIZE[0]) and frames.std() > 1.0


def test_table_holds_both_strides_and_their_gap(demo):
    _, out, printed = demo
    summary = json.loads((out / "summary.json").read_text())
    rows = {line.split()[0]: line for line in printed.splitlines() if line.startswith(("fem ", "box "))}
    strides = {solver: summary["runs"][solver]["stride"] for solver in ("fem", "box")}
    for solver, stride in strides.items():
        assert f"{stride:+.5f}" in rows[solver]
    # each summary's stride is its result file's, measured again: the centre of mass's displacement over
    # the last period (run.measure_periods = 1), negative as it moves against the wave (towards -x)
    for solver, stride in strides.items():
        scene, traj, attrs = read_result(out / f"result_{solver}.npz")
        assert attrs["solver"] == solver and attrs["metrics"]["stride"] == stride
        centre = trapezoid(traj["r"], traj.s, axis=1)
        moved = centre[np.isclose(traj.t, 2.0)][0] - centre[np.isclose(traj.t, 1.0)][0]
        assert moved[0] < 0 and stride == pytest.approx(-np.linalg.norm(moved), rel=1e-12), solver
    # the two solvers agree: at N = 25, T/25 the gaps are 0.43 % (stride), 0.21 % (efficiency), 0.49 %
    # (shape ratio); 0.12 %, 0.08 %, 0.02 % at the demo's N = 50, T/50 (README)
    for key in ("stride", "efficiency", "shape_ratio"):
        fem, box = (summary["runs"][solver][key] for solver in ("fem", "box"))
        assert summary["relative_gap"][key] == pytest.approx(abs(fem - box) / abs(box), rel=1e-12)
        assert summary["relative_gap"][key] < 0.01, key
    gap = summary["relative_gap"]["stride"]
    gap_line = next(line for line in printed.splitlines() if line.startswith("relative gap"))
    assert f"{100 * gap:.2g} %" in gap_line


def test_animation_changes_where_the_body_moved_and_nowhere_else(demo):
    import imageio.v3 as iio

    _, out, _ = demo
    frames = iio.imread(out / "body.gif", index=None)[..., :3].astype(int)
    assert frames.shape == (FRAMES, WINDOW_SIZE[1], WINDOW_SIZE[0], 3)
    scene, traj, _ = read_result(out / "result_fem.npz")
    view = path_view(traj["r"], WINDOW_SIZE)           # the fixed camera of --camera path
    rc = centre_of_mass(traj)
    indices = frame_indices(traj.t, FRAMES)
    rows, cols = np.mgrid[0:WINDOW_SIZE[1], 0:WINDOW_SIZE[0]]
    outside_text = ~((rows < TEXT_BAND[0]) & (cols < TEXT_BAND[1]))
    margin = HEAD_DOT * drawn_radius(scene, view.pixel_size) / view.pixel_size + 2   # pixels: the head's dot
    for k in range(FRAMES - 1):
        changed = np.any(frames[k + 1] != frames[k], axis=-1)
        moved = np.vstack([traj["r"][indices[k]], traj["r"][indices[k + 1]], rc[indices[k]: indices[k + 1] + 1]])
        (c0, r0), (c1, r1) = view.pixels(moved).min(axis=0) - margin, view.pixels(moved).max(axis=0) + margin
        near = (cols >= c0) & (cols <= c1) & (rows >= r0) & (rows <= r1)
        assert changed[near].sum() > 100, k                   # the body moved there
        assert not changed[~near & outside_text].any(), k     # ground, grid, path and colour bar stay put
        assert (~near & outside_text).mean() > 0.5            # and that is most of the picture
