"""The paper's studies (MODEL.md §10): what their sweeps compute, and figures from small runs."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("xarray")
pytest.importorskip("distributed")

from fem_rod.protocols import measure_run  # noqa: E402
from fem_rod.io.scenes import load_scene  # noqa: E402
from fem_rod.paper import studies as paper  # noqa: E402

COARSE = {"N": 21, "dt": 0.04, "periods": 3, "run.measure_periods": 2}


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
def test_small_damping_slice_and_its_figure(tmp_path):
    ds = paper.run(paper.damping_slice_spec(tmp_path, points=3, fixed=COARSE), workers=1, progress=False)
    assert np.all(ds.status.values == "completed") and list(ds.protocol.values) == ["finite", "steady"]
    # Finite runs from rest and limit cycles differ once the damping is large (MODEL.md §11).
    assert ds.stride.sel(protocol="steady").values[-1] < ds.stride.sel(protocol="finite").values[-1] - 0.1
    direct = measure_run(load_scene(paper.NOMINAL, ["alpha=1.0", "kappa1=0.0", *(f"{k}={v}" for k, v in COARSE.items())]),
                         "box")
    assert ds.stride.sel(protocol="finite", alpha=1.0).item() == direct.data["stride"]
    figure = paper.plot_damping_slice(ds, tmp_path / "slice.png")
    assert figure.stat().st_size > 20_000


@pytest.mark.slow
def test_sensitivity_triples_are_the_strides_of_the_varied_scenes(tmp_path):
    specs = paper.sensitivity_specs(tmp_path, fixed=COARSE, protocols=("finite",))
    datasets = {name: paper.run(spec, workers=1, progress=False) for name, spec in specs.items()}
    triples = paper.sensitivity_triples(datasets)
    region = paper.REGIONS[1]
    direct = measure_run(paper.region_scene(region, "finite", ["Q=99.0", *(f"{k}={v}" for k, v in COARSE.items())]),
                         "box")
    assert triples["finite"][region.label]["Q"][2] == direct.data["stride"]
    assert paper.plot_sensitivity(datasets, tmp_path / "sensitivity.png").stat().st_size > 20_000


@pytest.mark.slow
def test_region_gaits_are_written_with_their_figures(tmp_path):
    overview = paper.measure_regions(tmp_path, protocols=("finite",), overrides=[f"{k}={v}" for k, v in COARSE.items()],
                                     echo=None)
    saved = json.loads((tmp_path / "regions.json").read_text())
    assert saved == json.loads(json.dumps(overview)) and set(saved) == {r.label for r in paper.REGIONS}
    assert all(saved[label]["finite"]["status"] == "completed" for label in saved)
    assert (tmp_path / "gaits_finite.png").stat().st_size > 50_000
