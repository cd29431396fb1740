"""`make demo`'s entry point (fem_rod.cli.demo.main) on a 2-period nominal crawler: the files it
names exist, its table holds both solvers' strides, and its animation shows motion where,
and only where, the body moved."""
from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import numpy as np
import pytest

from fem_rod.cli.demo import main
from fem_rod.io.results import read_result
from fem_rod.io.vtk import read_pvd
from fem_rod.observables.gait import centre_of_mass
from fem_rod.protocols import measure_run
from fem_rod.io.scenes import load_scene
from fem_rod.viz.animate import HEAD_DOT, WINDOW_SIZE, drawn_radius, frame_indices, path_view
from tests.conftest import SCENES, needs_dolfinx

pytestmark = [pytest.mark.fem, needs_dolfinx]

NOMINAL = SCENES / "nominal.toml"
SHORT = ["--set", "N=25", "--set", "dt=0.04", "--set", "run.measure_periods=1"]   # 2 periods, 50 steps
FRAMES = 6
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
    times = [t for t, _ in read_pvd(out / "vtk" / "body.pvd")]
    np.testing.assert_allclose(times, traj.t)         # 25 samples a period at dt = 0.04: all written
    assert traj.t[-1] == pytest.approx(2.0)


def test_table_holds_both_strides_and_their_gap(demo):
    _, out, printed = demo
    summary = json.loads((out / "summary.json").read_text())
    rows = {line.split()[0]: line for line in printed.splitlines() if line.startswith(("fem ", "box "))}
    strides = {solver: summary["runs"][solver]["stride"] for solver in ("fem", "box")}
    for solver, stride in strides.items():
        assert f"{stride:+.5f}" in rows[solver]
    scene = load_scene(NOMINAL, ["periods=2", *SHORT[1::2]])
    assert measure_run(scene, "box").data["stride"] == strides["box"]        # the box row is the box run
    gap = abs(strides["fem"] - strides["box"]) / abs(strides["box"])
    assert summary["relative_gap"]["stride"] == pytest.approx(gap)
    assert gap < 0.05                                                        # the cross-check holds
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
