"""The paper's studies (fem_rod.paper.studies): what their sweeps compute, and figures from small runs."""
from __future__ import annotations

import json

import numpy as np
import pytest

xarray = pytest.importorskip("xarray")
pytest.importorskip("distributed")

from fem_rod.protocols import measure_run  # noqa: E402
from fem_rod.io.scenes import load_scene  # noqa: E402
from fem_rod.paper import studies as paper  # noqa: E402

COARSE = {"N": 21, "dt": 0.04, "periods": 3, "run.measure_periods": 2}


def _png_shape(path) -> tuple[int, int]:
    """(rows, columns) of a PNG, which must be a real picture: more than one colour in it."""
    import imageio.v3 as iio

    image = iio.imread(path)
    assert image.ndim == 3 and image.std() > 1.0
    return image.shape[:2]


def _scene(spec, flat):
    return load_scene(spec.scene_path, spec.overrides(flat))


def test_sensitivity_varies_one_scene_value_by_half_at_each_region(tmp_path):
    nominal = load_scene(paper.NOMINAL)
    values = {"kappa2": lambda s: s.ground.kappa2, "Q": lambda s: s.actuation.amplitude, "EI": lambda s: s.body.EI}
    specs = paper.sensitivity_specs(tmp_path)
    assert set(specs) == set(values)
    for name, spec in specs.items():
        seen = set()
        for flat in range(spec.size):
            scene = _scene(spec, flat)
            region = paper.region_at(scene.body.alpha, scene.ground.kappa1)        # every point is a region
            factor = values[name](scene) / values[name](nominal)
            others = [other for other in values if other != name]
            assert all(values[o](scene) == values[o](nominal) for o in others), (name, flat)
            seen.add((scene.run.protocol, region.label, round(factor, 12)))
        assert seen == {(p, r.label, f) for p in paper.PROTOCOLS for r in paper.REGIONS for f in (0.5, 1.0, 1.5)}
        assert all(len(task) == 1 for task in spec.tasks(list(range(spec.size))))  # cold starts, no chains
    # The four regions lie in the four quadrants split at α~ = 1, κ1 = 0.5.
    assert len({(r.alpha > 1.0, r.kappa1 > 0.5) for r in paper.REGIONS}) == 4


@pytest.mark.parametrize("build", [paper.damping_slice_spec, paper.map_spec])
def test_the_steady_points_follow_the_cycle_in_increasing_damping(tmp_path, build):
    spec = build(tmp_path, 5)
    tasks = spec.tasks(list(range(spec.size)))
    for task in tasks:
        scenes = [_scene(spec, flat) for flat in task]
        protocols = {s.run.protocol for s in scenes}
        if len(task) == 1:
            assert protocols == {"finite"}
            continue
        assert protocols == {"steady"} and len(task) == 5
        alphas = [s.body.alpha for s in scenes]
        assert alphas == sorted(alphas) and alphas[0] == pytest.approx(1e-2) and alphas[-1] == pytest.approx(1e2)
        assert len({s.ground.kappa1 for s in scenes}) == 1                      # one chain per κ1 row
    finite = sum(len(t) == 1 for t in tasks)
    assert finite * 2 == spec.size                                           # every finite point on its own


@pytest.mark.slow
def test_small_damping_slice_and_its_figure(tmp_path, saved_figures):
    ds = paper.run(paper.damping_slice_spec(tmp_path, points=3, fixed=COARSE), workers=1, progress=False)
    assert np.all(ds.status.values == "completed") and list(ds.protocol.values) == ["finite", "steady"]
    # Finite runs from rest and limit cycles differ once the damping is large.
    assert ds.stride.sel(protocol="steady").values[-1] < ds.stride.sel(protocol="finite").values[-1] - 0.1
    direct = measure_run(load_scene(paper.NOMINAL, ["alpha=1.0", "kappa1=0.0", *(f"{k}={v}" for k, v in COARSE.items())]),
                         "box")
    assert ds.stride.sel(protocol="finite", alpha=1.0).item() == direct.data["stride"]
    path = paper.plot_damping_slice(ds, tmp_path / "slice.png")
    # what the figure draws: one line per protocol in each panel, through the sweep file's own values
    written = xarray.load_dataset(tmp_path / "damping_slice.nc")
    (figure,) = saved_figures
    axes = figure.axes
    assert [ax.get_xscale() for ax in axes] == ["log"] * 3 and axes[2].get_xlabel() == "damping α~"
    for ax, name in zip(axes, ("stride", "efficiency", "shape_ratio")):
        lines = {line.get_label(): line for line in ax.lines if not line.get_label().startswith("_")}
        assert set(lines) == {"finite", "steady"}, name
        for protocol, line in lines.items():
            np.testing.assert_array_equal(line.get_xdata(), written.alpha.values)
            np.testing.assert_array_equal(line.get_ydata(), written[name].sel(protocol=protocol).values)
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["finite", "steady"]
    assert _png_shape(path) == (round(8 * 130), round(5.5 * 130))     # figsize 5.5 x 8 in at 130 dpi


@pytest.mark.slow
def test_sensitivity_triples_are_the_strides_of_the_varied_scenes(tmp_path, saved_figures):
    specs = paper.sensitivity_specs(tmp_path, fixed=COARSE, protocols=("finite",))
    datasets = {name: paper.run(spec, workers=1, progress=False) for name, spec in specs.items()}
    triples = paper.sensitivity_triples(datasets)
    region = paper.REGIONS[1]
    direct = measure_run(paper.region_scene(region, "finite", ["Q=99.0", *(f"{k}={v}" for k, v in COARSE.items())]),
                         "box")
    assert triples["finite"][region.label]["Q"][2] == direct.data["stride"]
    path = paper.plot_sensitivity(datasets, tmp_path / "sensitivity.png")
    # the bars: the relative stride change at -50 % and +50 % of each parameter, per region, from the files
    (figure,) = saved_figures
    (ax,) = figure.axes
    bars = {round(bar.get_x() + 0.5 * bar.get_width(), 9): bar.get_height() for bar in ax.patches}
    expected = {}
    for r, region in enumerate(paper.REGIONS):
        for p, name in enumerate(paper.SENSITIVITY):
            written = xarray.load_dataset(tmp_path / f"sensitivity_{name}.nc")
            low, mid, high = written.sel(protocol="finite", alpha=region.alpha, kappa1=region.kappa1).stride.values
            for offset, value in ((-0.13, low), (0.13, high)):
                expected[round(r + (p - 1) * 0.28 + offset * 0.8, 9)] = (value - mid) / abs(mid)
    assert len(ax.patches) == 24 and bars.keys() == expected.keys()
    assert [bars[x] for x in sorted(bars)] == pytest.approx([expected[x] for x in sorted(expected)], rel=1e-12)
    assert [t.get_text() for t in ax.get_xticklabels()] == [f"({g.label}) α~={g.alpha:g}, κ1={g.kappa1:g}"
                                                            for g in paper.REGIONS]
    assert "κ2 (μ_n) -50 %" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert _png_shape(path) == (round(3.6 * 130), 8 * 130)


@pytest.mark.slow
def test_region_gaits_are_written_with_their_figures(tmp_path, saved_figures):
    overview = paper.measure_regions(tmp_path, protocols=("finite",), overrides=[f"{k}={v}" for k, v in COARSE.items()],
                                     echo=None)
    saved = json.loads((tmp_path / "regions.json").read_text())
    assert saved == json.loads(json.dumps(overview)) and set(saved) == {r.label for r in paper.REGIONS}
    assert all(saved[label]["finite"]["status"] == "completed" for label in saved)
    (figure,) = saved_figures
    columns = np.array(figure.axes[:16]).reshape(4, 4).T      # the colour bars come after the 16 panels
    for region, panels in zip(paper.REGIONS, columns):
        stride = saved[region.label]["finite"]["stride"]
        assert panels[0].get_title().startswith(f"({region.label}) α~={region.alpha:g}") and \
            panels[0].get_title().endswith(f"λ = {stride:+.3f}")
        assert panels[0].get_xlabel() == "x (L)" and panels[2].get_xlabel().startswith("s (L")
        # the centre of mass at the period starts, as drawn: its last two displacements are the stride
        (starts,) = [line for line in panels[0].lines if line.get_label() == "start of a period"]
        marks = np.column_stack([starts.get_xdata(), starts.get_ydata()])
        assert len(marks) == COARSE["periods"] + 1
        moved = np.linalg.norm(np.diff(marks[-3:], axis=0), axis=1)
        assert moved.mean() == pytest.approx(abs(stride), rel=1e-9)
    assert _png_shape(tmp_path / "gaits_finite.png") == (12 * 110, round(4.2 * 4 * 110))
