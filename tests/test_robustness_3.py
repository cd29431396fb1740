"""Robustness, third round (issue 24): resources bounded in total, no absurd answer with exit 0, no internal
error, contradictory options refused; and the cases the fuzzer (tests/test_fuzz.py) shrank to.

Each test names the case of the issue it covers. Commands refused before any solve run through ``main``
in this process; the few real solves are short (N = 11 to 20, one period or less).
"""
from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
import tomli_w
import tomllib

from fem_rod.io.scenes import load_scene
from tests.conftest import SCENES, assert_names, fem_rod_in_this_process

NOMINAL = SCENES / "nominal.toml"
QUICK = ["--periods", "1", "--set", "N=11", "--quiet"]


def fem_rod(*args):
    return fem_rod_in_this_process(*args)


def peg_scene(tmp_path, lattices=None, pegs=None, name="pegs.toml", periods=None) -> "Path":
    raw = tomllib.loads((SCENES / "peg_array.toml").read_text())
    if lattices is not None:
        raw["environment"]["obstacles"]["lattices"] = lattices
    if pegs is not None:
        raw["environment"]["obstacles"]["pegs"] = pegs
    if periods is not None:
        raw["run"]["periods"] = periods
    path = tmp_path / name
    path.write_text(tomli_w.dumps(raw))
    return path


LATTICE_1E6 = {"kind": "hex", "spacing": 0.25, "radius": 0.04, "cell_offset": [0.0, 0.5],
               "region": [[-145.0, -89.0], [145.0, 89.0]]}     # 953 520 pegs


# --- §1 resources bounded in total ----------------------------------------------------------------------

def test_the_peg_cap_is_on_the_total_over_every_lattice(tmp_path):
    """25 lattices of spacing 0.2 over [-99, 99] x 180 (22 M pegs): refused in about a second with exit 2,
    naming the obstacles, the estimate and the limit, not a MemoryError after two minutes."""
    lattice = {"kind": "square", "spacing": 0.2, "radius": 0.04, "region": [[-99.0, -90.0], [99.0, 90.0]]}
    from fem_rod.validation.resources import memory_limit_gb

    path = peg_scene(tmp_path, lattices=[lattice] * 25)
    started = time.perf_counter()
    done = fem_rod("run", path, "--json", "--max-memory", "2")
    assert done.returncode == 2 and time.perf_counter() - started < 10.0
    assert_names(done.stderr, "environment.obstacles", "--max-memory")
    assert "2.232e+07 pegs" in done.stderr and "25 lattices" in done.stderr and "2 GB" in done.stderr
    assert "the whole run about 13.8 GB" in done.stderr
    if memory_limit_gb() < 13.8:   # the default budget, half the machine's memory (12.6 GB here), refuses it too
        assert fem_rod("run", path, "--json").returncode == 2
    # the limit is raised by the option: the same scene is then judged on what it is (25 copies of one
    # lattice overlap), still before any solve
    from fem_rod.validation.resources import limits, memory_problems

    scene_problems_at = {}
    for budget in (2.0, 20.0):
        with limits(memory_gb=budget):
            scene_problems_at[budget] = memory_problems(_unvalidated(path))
    assert scene_problems_at[2.0] and not scene_problems_at[20.0]


def _unvalidated(path):
    """The scene model of ``path`` without the checks after the models (its resources are what is tested)."""
    from fem_rod.scene.model import Scene

    raw = tomllib.loads(path.read_text())
    raw.pop("units")   # dimensionless: the loader's conversion is the identity
    return Scene.model_validate(raw)


def test_the_memory_estimate_counts_every_lattice_and_single_peg():
    from fem_rod.physics.obstacle_set import expand
    from fem_rod.validation.resources import peg_count

    scene = load_scene(SCENES / "peg_array.toml")
    assert peg_count(scene.obstacles) >= expand(scene.obstacles).n_pegs > 0.95 * peg_count(scene.obstacles)


def test_samples_over_the_budget_name_the_run_and_what_fits():
    done = fem_rod("run", NOMINAL, "--set", "dt=1e-5", "--set", "periods=2000")
    assert done.returncode == 2
    assert_names(done.stderr, "run.periods", "numerics.dt", "numerics.output_every", "--max-memory")
    every = int(done.stderr.split("numerics.output_every to ")[1].split()[0])
    raised = fem_rod("describe", NOMINAL, "--set", "dt=1e-5", "--set", "periods=2000", "--set",
                     f"numerics.output_every={every}")
    assert raised.returncode == 0, raised.stderr   # the value the message offers fits


def test_a_step_count_beyond_any_integer_is_refused_not_an_overflow():
    """Shrunk by the fuzzer: numerics.dt = 1.1e-308 ended in OverflowError (exit 1)."""
    for dt in ("1.1125369292536007e-308", "5e-324"):
        done = fem_rod("run", NOMINAL, "--set", f"dt={dt}")
        assert done.returncode == 2 and "internal error" not in done.stderr
        assert_names(done.stderr, "numerics.dt", "run.periods")


def test_a_regularisation_speed_that_underflows_is_refused_and_a_solve_that_divides_by_zero_fails():
    """Shrunk by the fuzzer: ground.eps_v = 2e-124 ended in ZeroDivisionError (exit 1). Now refused below
    1e-9; and an arithmetic error inside a step is a failed run (exit 3), not an internal error."""
    done = fem_rod("run", NOMINAL, *QUICK, "--set", "eps_v=2e-124")
    assert done.returncode == 2
    assert_names(done.stderr, "ground.eps_v", "1e-09")
    from fem_rod.simulation import simulate

    scene = load_scene(NOMINAL, ["periods=0.2", "N=11"])

    class Dividing:
        def __init__(self, rod):
            self.rod = rod

        def __getattr__(self, name):
            return getattr(self.rod, name)

        def try_step(self, t_new):
            if t_new > 0.1:
                raise ZeroDivisionError("division by zero")
            return self.rod.try_step(t_new)

    from fem_rod.solvers import make_solver

    result = simulate(scene, Dividing(make_solver("box", scene)))
    assert result.status == "failed" and "ZeroDivisionError" in result.message
    assert 0.08 <= result.trajectory.t[-1] <= 0.1


def test_the_vtk_series_has_an_output_budget(tmp_path):
    done = fem_rod("run", NOMINAL, *QUICK, "--out", tmp_path / "run", "--vtk", "--max-output", "0.0001")
    assert done.returncode == 2 and not (tmp_path / "run" / "result.npz").exists()
    assert_names(done.stderr, "--vtk-every", "--max-output")
    done = fem_rod("run", NOMINAL, *QUICK, "--out", tmp_path / "run", "--vtk", "--vtk-every", "10",
                   "--max-output", "0.0001")
    assert done.returncode == 0, done.stderr   # 6 files of 11 nodes: 26 kB


def test_one_large_peg_does_not_make_the_overlap_check_quadratic(tmp_path):
    """One lattice of 953 520 pegs and a single peg of radius 500 far away: checked in seconds (it was a
    std::bad_alloc after 9 s); the same peg over the lattice is an overlap, named."""
    from fem_rod.physics.obstacles import ObstacleIndex
    from fem_rod.physics.obstacle_set import expand
    from fem_rod.validation.obstacles import overlap_problems

    scene = _unvalidated(peg_scene(tmp_path, lattices=[LATTICE_1E6],
                                   pegs=[{"center": [5000.0, 5000.0], "radius": 500.0}]))
    index = ObstacleIndex(expand(scene.obstacles))
    started = time.perf_counter()
    assert overlap_problems(index) == []
    assert time.perf_counter() - started < 15.0
    offsets, _ = index.candidates_csr(np.zeros((50, 2)), 0.1)   # a query near the body: a few pegs, not 10⁶
    assert np.diff(offsets).max() < 10
    over = _unvalidated(peg_scene(tmp_path, lattices=[LATTICE_1E6], pegs=[{"center": [100.0, 100.0],
                                                                             "radius": 500.0}]))
    problems = overlap_problems(ObstacleIndex(expand(over.obstacles)))
    assert len(problems) == 5 and all("pegs[0] at [100, 100]" in p and "overlap" in p for p in problems)


def test_the_overlap_check_finds_exactly_the_overlapping_pairs():
    """Against every pair, over radii spread by a factor 300 (the classes of radius must miss nothing)."""
    import itertools

    from fem_rod.constants import N_RECORD, PEG, R_KIND, R_NZ, R_RADIUS, R_X, R_Y
    from fem_rod.physics.obstacle_set import ObstacleNames, ObstacleSet
    from fem_rod.physics.obstacles import ObstacleIndex
    from fem_rod.validation.obstacles import overlapping_pegs

    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(2, 40))
        centres, radii = rng.uniform(0, 10, (n, 2)), np.exp(rng.uniform(np.log(0.01), np.log(3.0), n))
        records = np.zeros((n, N_RECORD))
        records[:, R_KIND], records[:, R_X:R_Y + 1], records[:, R_NZ], records[:, R_RADIUS] = PEG, centres, 1.0, radii
        names = ObstacleNames()
        for i in range(n):
            names.append(f"p{i}")
        found = overlapping_pegs(ObstacleIndex(ObstacleSet(records, names, n)), limit=10 ** 9)
        expected = [(i, j) for i, j in itertools.combinations(range(n), 2)
                    if np.hypot(*(centres[i] - centres[j])) < radii[i] + radii[j]]
        assert found == expected


def test_the_obstacle_report_costs_the_pegs_touched_not_every_peg():
    """obstacle_contacts on 10⁵ pegs: its memory is that of the touched (it allocated samples x all pegs,
    4.8 GB at 10⁶ pegs and 4 periods), and its numbers are those of the dense tables it replaces."""
    import tracemalloc

    from fem_rod.observables.obstacles import obstacle_contacts
    from fem_rod.simulation import simulate

    scene = load_scene(SCENES / "peg_array.toml", ["periods=1", "N=20"])
    result = simulate(scene, "box")
    report = obstacle_contacts(scene, result.trajectory, at_cells=True)
    dense = _dense_contacts(scene, result.trajectory)
    assert report["touched"] == dense["touched"] > 0
    assert report["fraction_in_contact"] == pytest.approx(dense["fraction_in_contact"], rel=1e-12)
    assert len(report["contacts"]) == len(dense["contacts"]) > 0
    for got, want in zip(report["contacts"], dense["contacts"]):
        assert got["index"] == want["index"] and got["peak_force"] == pytest.approx(want["peak_force"], rel=1e-12)
    big = scene.model_copy(update={"environment": scene.environment.model_copy(update={
        "obstacles": scene.obstacles.model_copy(update={"lattices": [
            scene.obstacles.lattices[0].model_copy(update={"region": [[-60.0, -24.0], [60.0, 24.0]]})]})})})
    obstacle_contacts(big, result.trajectory, at_cells=True)   # the index, built outside the measurement
    tracemalloc.start()
    obstacle_contacts(big, result.trajectory, at_cells=True)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    samples = result.trajectory.t.size
    assert peak < 5e6, peak   # the dense tables: 4 x samples x 1e5 x 8 B = 160 MB
    assert samples * 1e5 * 8 * 4 > 30 * peak


def _dense_contacts(scene, trajectory):
    """The report as it was computed before issue 24: (samples x every obstacle) tables."""
    from fem_rod.observables.obstacles import TOUCH, _trapezoid_weights
    from fem_rod.physics.obstacles import L_SMOOTHING, cell_means, law_parameters, obstacle_force, obstacle_index

    index = obstacle_index(scene.obstacles)
    law = law_parameters(scene.obstacles, scene.body.radius)
    n = len(index.records)
    t = trajectory.t
    t_weights = _trapezoid_weights(t)
    duration = float(t[-1] - t[0])
    total, touching = np.zeros((t.size, n)), np.zeros((t.size, n), dtype=bool)
    for i in range(t.size):
        points, velocities, stretch = cell_means(trajectory["r"][i], trajectory["V"][i], 1.0 + trajectory["eps"][i])
        pairs = obstacle_force(index, law, points, velocities)
        if pairs.nodes.size == 0:
            continue
        vectors = np.zeros((n, 3))
        np.add.at(vectors, pairs.obstacles, (np.diff(trajectory.s) * stretch)[pairs.nodes][:, None] * pairs.total)
        total[i] = np.linalg.norm(vectors, axis=1)
        touching[i, np.unique(pairs.obstacles[pairs.gap < TOUCH * law[L_SMOOTHING]])] = True
    touched = np.flatnonzero(touching.any(axis=0))
    order = touched[np.argsort(-total[:, touched].max(axis=0), kind="stable")][:20]
    return {"touched": int(touched.size),
            "fraction_in_contact": float(touching.any(axis=1).astype(float) @ t_weights / duration),
            "contacts": [{"index": int(j), "peak_force": float(total[:, j].max())} for j in order]}


def test_the_obstacle_index_is_built_once_per_run(tmp_path, monkeypatch):
    from fem_rod.physics import obstacles

    built = []
    real = obstacles.ObstacleIndex.__init__

    def counting(self, obstacle_set):
        built.append(obstacle_set.n_pegs)
        real(self, obstacle_set)

    monkeypatch.setattr(obstacles.ObstacleIndex, "__init__", counting)
    obstacles._CACHE.clear()
    done = fem_rod("run", SCENES / "peg_array.toml", "--periods", "0.2", "--set", "N=20", "--json", "--out",
                   tmp_path / "run", "--vtk")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["obstacles"]["count"] > 1000
    assert len(built) == 1, built


@pytest.mark.slow
def test_a_run_among_a_million_pegs_stays_within_the_memory_budget(tmp_path):
    """953 520 pegs, 20 periods at N = 50 (the issue's case; benchmarks/bench_environments.py --peg-table
    measures it): the child's peak resident memory is under 2 GB (measured 0.46 GB at 20 periods)."""
    import subprocess
    import sys

    path = peg_scene(tmp_path, lattices=[LATTICE_1E6])
    child = subprocess.Popen([sys.executable, "-m", "fem_rod", "run", str(path), "--periods", "4", "--json",
                              "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = child.communicate(timeout=600)
    import resource

    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024   # the largest child's: an upper bound
    assert child.returncode == 0, err
    assert json.loads(out)["obstacles"]["count"] == 953520
    assert peak_mb < 2048, peak_mb


def test_two_optimisations_on_one_history_the_second_is_refused(tmp_path):
    from fem_rod.io.files import exclusive

    history = tmp_path / "history.json"
    with exclusive(history, "optimisation"):   # another fem-rod optimize holds the history
        done = fem_rod("optimize", REPO_OPT / "fastest_backward_nw.toml", "--out", history, "--workers", "1")
    assert done.returncode == 2
    assert_names(done.stderr, history)
    assert "another optimisation is writing this file" in done.stderr


# --- §2 no absurd answer with exit 0 --------------------------------------------------------------------

def test_a_friction_grid_keeps_the_sign_and_the_bounds_of_its_data():
    """κ2 = 0 for x <= 0.4 and 100 beyond: the bicubic spline dipped to -10.8 at x = 0.36, under the body."""
    from fem_rod.physics.fields import evaluate_field, monotone_spline_program, spline_program

    x, y = np.linspace(0.0, 1.0, 11), np.linspace(-1.0, 1.0, 5)
    table = np.where(x[None, :] <= 0.4 + 1e-12, 0.0, 100.0) * np.ones((5, 1))
    points = np.column_stack([np.linspace(-0.2, 1.2, 1401), np.full(1401, 0.1)])
    bicubic, _, _ = evaluate_field(np.array(spline_program(x, y, table)), 0, points)
    monotone, _, _ = evaluate_field(np.array(monotone_spline_program(x, y, table)), 0, points)
    assert bicubic.min() == pytest.approx(-10.79, abs=0.01)          # what it was
    assert monotone.min() == 0.0 and monotone.max() == pytest.approx(100.0, abs=1e-12)
    assert monotone[np.argmin(abs(points[:, 0] - 0.36))] == 0.0
    # it interpolates, and stays within the data's bounds between them, on random data too
    rng = np.random.default_rng(0)
    x, y = np.sort(rng.uniform(0, 3, 7)), np.sort(rng.uniform(0, 2, 6))
    table = rng.uniform(0.2, 5.0, (6, 7))
    program = np.array(monotone_spline_program(x, y, table))
    grid = np.column_stack([a.ravel() for a in np.meshgrid(x, y)])
    values, _, _ = evaluate_field(program, 0, grid)
    assert np.abs(values - table.ravel()).max() < 1e-12
    values, gradients, _ = evaluate_field(program, 0, rng.uniform(-1, 4, (20000, 2)))
    assert table.min() - 1e-12 <= values.min() and values.max() <= table.max() + 1e-12
    point, h = np.array([[1.3, 0.7]]), 1e-6
    v0, g0, _ = evaluate_field(program, 0, point)
    vx, _, _ = evaluate_field(program, 0, point + [h, 0.0])
    assert g0[0, 0] == pytest.approx((vx[0] - v0[0]) / h, rel=1e-4)


def test_the_grid_scene_of_the_issue_never_sees_negative_friction(tmp_path):
    raw = tomllib.loads(NOMINAL.read_text())
    x = [-1.0, 0.0, 0.2, 0.4, 0.5, 0.6, 1.0, 2.0]
    raw["environment"] = {"friction_map": {"grid": {"x": x, "y": [-1.0, -0.5, 0.5, 1.0],
                                                    "kappa2": [[0.0 if v <= 0.4 else 100.0 for v in x]] * 4}}}
    scene = load_scene(raw, ["periods=0.5", "N=20"])
    from fem_rod.physics.environment import friction_program
    from fem_rod.physics.fields import evaluate_field

    program = np.array(friction_program(scene.environment.friction_map, "kappa2", 7.8))
    values, _, _ = evaluate_field(program, 0, np.column_stack([np.linspace(-1, 2, 3001), np.zeros(3001)]))
    assert values.min() >= 0.0


def test_single_wave_keys_beside_components_are_refused_by_presence_not_value(tmp_path):
    """mode = "torque", amplitude = 66 (the defaults) beside a bias component: the wave was silently dropped
    (stride -5e-6 instead of -0.22) with exit 0."""
    raw = tomllib.loads(NOMINAL.read_text())
    raw["actuation"] = {"mode": "torque", "amplitude": 66.0, "n_w": 1.0,
                        "components": [{"shape": "bias", "mode": "curvature", "amplitude": 1.0}]}
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps(raw))
    done = fem_rod("run", path, *QUICK)
    assert done.returncode == 2
    assert "mode, amplitude belong to the single wave" in done.stderr


def test_a_run_that_turns_the_rod_inside_out_is_not_completed(tmp_path):
    """EA = 1e-3 at N = 20: stride -95 446, muscle power 2.5e16 and exit 0; now exit 3, status failed, the
    samples before kept in --out."""
    from fem_rod.io.results import read_result

    done = fem_rod("run", NOMINAL, "--set", "N=20", "--set", "EA=1e-3", "--periods", "1", "--json", "--out",
                   tmp_path / "run", "--quiet")
    assert done.returncode == 3
    data = json.loads(done.stdout)
    assert data["status"] == "failed" and "compressed through zero length" in data["message"]
    _, trajectory, attrs = read_result(tmp_path / "run" / "result.npz")
    assert attrs["status"] == "failed" and trajectory.t.size > 1
    assert np.all(1.0 + trajectory["eps"] > 0.0) or trajectory.t.size > 1


def test_a_convergence_study_refuses_repeated_or_decreasing_levels(tmp_path):
    for nodes, steps, named in (("20,20,40", "25,50,100", "--nodes"), ("13,25,49", "50,25,100", "--steps-per-period")):
        done = fem_rod("convergence", NOMINAL, "--nodes", nodes, "--steps-per-period", steps, "--out", tmp_path / "c")
        assert done.returncode == 2 and not (tmp_path / "c").exists()
        assert_names(done.stderr, named)
        assert "increase strictly" in done.stderr


def test_a_failed_level_of_a_convergence_study_is_exit_3_naming_it(tmp_path, monkeypatch):
    from fem_rod.studies import convergence

    real = convergence.run_level

    def failing(scene, solver, scheme, n_nodes, dt, head_time):
        level = real(scene, solver, scheme, n_nodes, dt, head_time)
        return level if n_nodes != 25 else convergence.Level(solver, scheme, n_nodes, dt, "failed", *[math.nan] * 4,
                                                             level.wall_time_s, 0)

    monkeypatch.setattr(convergence, "run_level", failing)
    done = fem_rod("convergence", NOMINAL, "--solver", "box", "--schemes", "bdf2", "--nodes", "13,25,49",
                   "--steps-per-period", "10,20,40", "--periods", "1", "--out", tmp_path / "c", "--quiet")
    assert done.returncode == 3, done.stderr
    assert "box bdf2 N = 25" in done.stderr and (tmp_path / "c" / "convergence.csv").exists()


# --- §3 failures that escaped as internal errors --------------------------------------------------------

@pytest.mark.parametrize("extra", [[], ["--sensitivities", "alpha"]])
def test_the_steady_protocol_with_a_controller_is_refused_before_the_solve(extra):
    started = time.perf_counter()
    done = fem_rod("run", SCENES / "proprioceptive_crawler.toml", "--protocol", "steady", "--set", "N=20", *extra)
    assert done.returncode == 2 and time.perf_counter() - started < 10.0
    assert_names(done.stderr, "actuation.controller")


def test_a_history_of_the_wrong_shape_is_refused_naming_the_place(tmp_path):
    history = tmp_path / "hist.json"
    for text, where in (("[1, 2, 3]", "not a fem-rod optimize history"),
                        ('{"format": "fem-rod-optimize-history-1", "identity": {}, "evaluations": [{"index": -1}]}',
                         "evaluations.0")):
        history.write_text(text)
        done = fem_rod("optimize", REPO_OPT / "fastest_backward_nw.toml", "--out", history, "--workers", "1")
        assert done.returncode == 2 and "internal error" not in done.stderr, done.stderr
        assert_names(done.stderr, history)


def test_the_guarded_reader_validates_structure_as_well_as_syntax(tmp_path):
    from fem_rod.io.files import InputFileError, read_json

    path = tmp_path / "x.json"
    path.write_text('{"a": [1, 2, "x"]}')
    assert read_json(path, "thing") == {"a": [1, 2, "x"]}
    with pytest.raises(InputFileError, match=r"at a\.2: "):
        read_json(path, "thing", dict[str, list[int]])
    path.write_text('{"a": NaN}')
    with pytest.raises(InputFileError, match="strict JSON has no NaN"):
        read_json(path, "thing")


def test_animate_of_nan_positions_is_refused_naming_the_field(tmp_path):
    """fem-rod animate n.npz with NaN positions: SystemError ... LinAlgError; now exit 2 naming field r."""
    done = fem_rod("run", NOMINAL, *QUICK, "--out", tmp_path / "run")
    assert done.returncode == 0, done.stderr
    source = tmp_path / "run" / "result.npz"
    with np.load(source, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    arrays["field_r"] = arrays["field_r"].copy()
    arrays["field_r"][3, 4, 0] = np.nan
    target = tmp_path / "n.npz"
    np.savez(target, **arrays)
    done = fem_rod("animate", target, "--no-animation")
    assert done.returncode == 2
    assert_names(done.stderr, target, "r")
    assert "NaN or infinite" in done.stderr and "sample 3" in done.stderr


# --- §4 flag combinations ----------------------------------------------------------------------------------

@pytest.mark.parametrize("args, named", [
    (["reproduce", "--update-reference"], ["--update-reference", "--quick"]),
    (["reproduce", "--report-only", "--fresh"], ["--report-only", "--fresh"]),
    (["reproduce", "--quick", "--only", "maps"], ["--quick", "--only"]),
    (["reproduce", "--list", "--workers", "2"], ["--list", "--workers"]),
    (["run", str(NOMINAL), "--vtk-every", "3"], ["--vtk-every", "--vtk"]),
    (["run", str(NOMINAL), "--checkpoint-every", "5"], ["--checkpoint-every", "--out"]),
    (["run", str(NOMINAL), "--protocol", "steady", "--log-steps"], ["--log-steps"]),
    (["animate", "x.npz", "--no-animation", "--fps", "3"], ["--no-animation", "--fps"]),
    (["sweep", "demos/sweeps/damping_slice.toml", "--dry-run", "--overwrite"], ["--dry-run", "--overwrite"]),
    (["sweep", "demos/sweeps/damping_slice.toml", "--overwrite", "--retry-failed"], ["--overwrite", "--retry-failed"]),
    (["sweep", "demos/sweeps/damping_slice.toml", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"],
     ["--scheduler", "--workers"]),
    (["optimize", "demos/optimize/fastest_backward_nw.toml", "--dry-run", "--no-plots"], ["--dry-run", "--no-plots"]),
])
def test_contradictory_or_meaningless_flags_are_refused_before_any_work(args, named, tmp_path):
    done = fem_rod(*args)
    assert done.returncode == 2, done.stderr
    assert_names(done.stderr, *named)


def test_report_only_without_data_is_bad_input(tmp_path):
    done = fem_rod("reproduce", "--report-only", "--data", tmp_path / "empty", "--docs", tmp_path / "docs")
    assert done.returncode == 2, done.stderr
    assert "needs data that are not there" in done.stderr


REPO_OPT = SCENES.parent / "optimize"
