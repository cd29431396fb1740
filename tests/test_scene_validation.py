"""Bad scene input is rejected before any solve, with the field and its allowed range named (the names
and values are checked, not the wording: tests.conftest.assert_names)."""
from __future__ import annotations

import math

import numpy as np

import pytest

from fem_rod.io.scenes import load_scene
from fem_rod.scene import SceneError, dimensionless_groups, scene_from_dict
from tests.conftest import SCENES, assert_names, make_scene

NOMINAL = SCENES / "nominal.toml"


def problems(source, overrides=()):
    with pytest.raises(SceneError) as info:
        load_scene(source, overrides)
    return " | ".join(info.value.problems)


def test_nominal_scene_loads_with_paper_groups():
    scene = load_scene(NOMINAL)
    groups = dimensionless_groups(scene)
    assert groups["EI"] == 13.0 and groups["Q"] == 66.0 and groups["kappa2"] == 7.8
    assert groups["kappa1"] == 0.0 and groups["alpha"] == 0.1
    assert scene.numerics.N == 50 and scene.period == 1.0


def test_unknown_key_is_named_with_suggestion():
    assert_names(problems({"body": {"EIx": 1.0}}), "EIx", "[body]", "'EI'")     # 'EI': the suggestion


def test_unknown_section_is_rejected():
    assert_names(problems({"grund": {"kappa2": 1.0}}), "grund")


def test_missing_required_si_value():
    assert_names(problems({"units": "SI", "body": {"length": 1.0, "EI": 1.0}}), "body.mass_per_length")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values(value):
    assert_names(problems({"body": {"EI": value}}), "body.EI", repr(value), "0", "1e+09")   # the allowed range


@pytest.mark.parametrize("field", ["EI", "EA", "GJ"])
def test_non_positive_stiffness(field):
    assert_names(problems({"body": {field: 0.0}}), f"body.{field}", "0.0")


def test_non_positive_mass_si():
    text = problems({"units": "SI", "body": {"length": 1.0, "mass_per_length": -2.0, "EI": 1.0}})
    assert_names(text, "body.mass_per_length", "-2.0", "0")


def test_too_few_nodes():
    assert_names(problems(NOMINAL, ["N=1"]), "numerics.N", "1", "2")      # 2: the least allowed


@pytest.mark.parametrize("dt", ["0", "-0.01"])
def test_non_positive_time_step(dt):
    assert_names(problems(NOMINAL, [f"dt={dt}"]), "numerics.dt", dt)


@pytest.mark.parametrize("override,names", [
    ("N=2.5", ["numerics.N", "2.5"]),
    ('kappa1="high"', ["ground.kappa1", "high"]),
    ("scheme=rk4", ["numerics.scheme", "rk4"]),
    ("body.inextensible=3", ["body.inextensible", "3"]),
])
def test_wrong_types(override, names):
    assert_names(problems(NOMINAL, [override]), *names)


def test_negative_damping_and_friction():
    assert_names(problems(NOMINAL, ["alpha=-1"]), "body.alpha", "-1")
    assert_names(problems(NOMINAL, ["kappa1=-0.5"]), "ground.kappa1", "-0.5")


def test_unknown_override_name_suggests():
    assert_names(problems(NOMINAL, ["kapa1=0.2"]), "kapa1", "'kappa1'")     # 'kappa1': the suggestion


def test_override_without_equals():
    assert_names(problems(NOMINAL, ["alpha"]), "alpha", "NAME=VALUE")


def test_bad_units_value():
    assert_names(problems({"units": "imperial"}), "units", "imperial")


def test_envelope_knots_must_increase():
    assert_names(problems({"actuation": {"envelope": [[0.0, 1.0], [0.0, 2.0]]}}), "actuation", "envelope")


def test_directional_friction_needs_both():
    assert_names(problems({"ground": {"kappa1_forward": 0.1}}), "ground", "kappa1_forward", "kappa1_backward")


def test_directional_and_plain_ratio_conflict():
    text = problems({"ground": {"kappa1": 0.1, "kappa1_forward": 0.1, "kappa1_backward": 0.2}})
    assert_names(text, "ground", "kappa1", "kappa1_forward", "kappa1_backward")


def test_missing_file_and_bad_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[body\nEI = 1")
    for path, names in ((tmp_path / "nope.toml", []), (bad, ["TOML"])):
        with pytest.raises(SceneError) as info:
            load_scene(path)
        assert_names(str(info.value), path, *names)


def test_all_problems_reported_together():
    with pytest.raises(SceneError) as info:
        load_scene({"body": {"EI": -1.0, "alpha": -2.0}, "numerics": {"N": 0}})
    assert len(info.value.problems) == 3


def test_si_scene_converts_to_groups():
    # L = 0.5 m, m = 0.2 kg/m, c = 0.25 m/s: EI~ = EI/(m L² c²) etc.
    scene = load_scene({
        "units": "SI",
        "body": {"length": 0.5, "mass_per_length": 0.2, "EI": 13 * 0.2 * 0.25 * 0.0625, "EA": 1e4 * 0.2 * 0.0625,
                 "alpha": 0.1 * 0.5 / 0.25},
        "ground": {"mu_n": 7.8 * 0.0625 / (9.81 * 0.5), "mu_t": 0.5 * 7.8 * 0.0625 / (9.81 * 0.5), "g": 9.81,
                   "eps_v": 1e-3 * 0.25},
        "actuation": {"amplitude": 66 * 0.2 * 0.0625, "wave_speed": 0.25},
        "numerics": {"dt": 0.02 * 0.5 / 0.25},
    })
    groups = dimensionless_groups(scene)
    for name, expected in {"EI": 13, "EA": 1e4, "alpha": 0.1, "kappa2": 7.8, "kappa1": 0.5, "Q": 66,
                           "eps_v": 1e-3}.items():
        assert groups[name] == pytest.approx(expected, rel=1e-12), name
    assert scene.numerics.dt == pytest.approx(0.02)
    assert scene.scales.units == "SI" and scene.scales.length == 0.5


def test_group_override_applies_to_si_scene():
    scene = load_scene({"units": "SI", "body": {"length": 2.0, "mass_per_length": 1.0, "EI": 4.0},
                        "actuation": {"amplitude": 1.0, "wave_speed": 1.0}}, ["EI=13"])
    assert scene.body.EI == 13.0


def test_dotted_override_applies_to_file_keys():
    scene = load_scene(NOMINAL, ["body.EA=1e8", "run.measure_periods=2"])
    assert scene.body.EA == 1e8 and scene.run.measure_periods == 2


def test_scene_without_ground_or_actuation():
    scene = make_scene(body={"EI": 1.0})
    assert scene.ground is None and scene.actuation is None and scene.period == 1.0


def test_end_condition_shorthand_and_table():
    scene = load_scene({"ends": {"tail": "clamped", "head": {"kind": "free", "moment": [0.0, 0.0, 1.0]}}})
    assert scene.ends.tail.kind == "clamped" and scene.ends.head.moment == [0.0, 0.0, 1.0]
    assert not scene.ends.free and load_scene(NOMINAL).ends.free


@pytest.mark.parametrize("end,names", [
    ({"kind": "hinged"}, ["ends.tail.kind", "hinged"]),
    ({"kind": "clamped", "force": [1.0, 0.0, 0.0]}, ["ends.tail", "force", "kind", "free"]),
    ({"kind": "free", "velocity": [1.0, 0.0, 0.0]}, ["ends.tail", "velocity", "amplitude", "frequency", "prescribed"]),
    ({"kind": "prescribed", "amplitude": [0.1, 0.0, 0.0]}, ["ends.tail", "amplitude", "frequency"]),
    ({"kind": "free", "force": [1.0, 0.0]}, ["ends.tail", "force", "3"]),
])
def test_bad_end_conditions(end, names):
    assert_names(problems({"ends": {"tail": end}}), *names)


def test_unsupported_features_are_refused_before_solving():
    """The box solver has no rotary inertia of bending: refused, naming the field, before any solve.
    (Static solves it does have: a free rod with an end moment builds; with ground it is refused for
    the ground, which no solver allows in a static solve.)"""
    from fem_rod.solvers import make_solver
    from fem_rod.solvers.base import UnsupportedScene

    with pytest.raises(UnsupportedScene) as refused:
        make_solver("box", load_scene(NOMINAL, ["body.bending_inertia=0.01"]))
    assert_names(" | ".join(refused.value.problems), "body.bending_inertia", "0.01", "box")
    static = {"run": {"mode": "static"}, "ends": {"tail": "clamped", "head": {"moment": [0.0, 0.0, 1.0]}}}
    assert make_solver("box", make_scene(**static)).static
    with pytest.raises(SceneError) as refused:     # refused as it loads
        load_scene(NOMINAL, ["run.mode=\"static\""])
    (ground,) = [p for p in refused.value.problems if p.startswith("ground")]
    assert_names(ground, "ground", "static")


def test_si_end_loads_convert_to_groups():
    """The conversion alone (scene_from_dict: the data; a planar scene with gz is refused by validation)."""
    # m = 2 kg/m, L = 0.5 m, c = 0.25 m/s: force unit m c² = 0.125 N, moment unit m L c² = 0.0625 N m.
    scene = scene_from_dict({"units": "SI", "body": {"length": 0.5, "mass_per_length": 2.0, "EI": 1.0},
                        "actuation": {"amplitude": 1.0, "wave_speed": 0.25},
                        "ends": {"head": {"kind": "free", "force": [0.125, 0.0, 0.0], "moment": [0.0, 0.0, 0.0625]}},
                        "loads": {"gravity": [0.0, 0.0, -9.81]}})
    assert scene.ends.head.force == pytest.approx([1.0, 0.0, 0.0])
    assert scene.ends.head.moment == pytest.approx([0.0, 0.0, 1.0])
    assert scene.loads.gravity == pytest.approx([0.0, 0.0, -9.81 * 0.5 / 0.0625])


def test_si_body_takes_inertia_and_natural_curvature_and_defaults_agree():
    # L = 0.5 m, m = 2 kg/m, c = 0.25 m/s: I~ = ρI/(m L²), Ω0~ = Ω0 L, EA~ defaults to 1e4, dt~ to 0.005.
    scene = scene_from_dict({"units": "SI", "body": {"length": 0.5, "mass_per_length": 2.0, "EI": 1.0,
                                                "bending_inertia": 0.01, "natural_curvature": [0.0, 0.0, 4.0]},
                        "actuation": {"amplitude": 1.0, "wave_speed": 0.25}})
    assert scene.body.bending_inertia == pytest.approx(0.01 / (2.0 * 0.25))
    assert scene.body.natural_curvature == pytest.approx([0.0, 0.0, 2.0])
    assert scene.body.EA == 1e4 and scene.numerics.dt == 0.005
    assert scene.body.EA == scene_from_dict({"body": {}}).body.EA


def test_si_initial_state_takes_every_field_of_the_dimensionless_one():
    # L = 0.5 m, c = 0.25 m/s: an angular rate in rad/s times L/c; shapes, axes and mode numbers carry over.
    si = scene_from_dict({"units": "SI", "dim": 3,
                     "body": {"length": 0.5, "mass_per_length": 2.0, "EI": 1.0, "natural_curvature": [0.0, 0.0, 4.0]},
                     "actuation": {"amplitude": 1.0, "wave_speed": 0.25},
                     "initial": {"shape": "natural", "spin": 1.0, "spin_axis": [1.0, 0.0, 0.0], "mode": 2,
                                 "mode_velocity": 0.05, "mode_direction": [0.0, 0.0, 1.0], "twist_mode": 1,
                                 "twist_velocity": 3.0}})
    initial = si.initial
    assert initial.shape == "natural" and initial.spin_axis == [1.0, 0.0, 0.0]
    assert initial.mode_direction == [0.0, 0.0, 1.0] and initial.twist_mode == 1
    assert initial.spin == pytest.approx(1.0 * 0.5 / 0.25) and initial.twist_velocity == pytest.approx(3.0 * 0.5 / 0.25)
    assert initial.mode_velocity == pytest.approx(0.05 / 0.25)
    from fem_rod.scene.units import si_keys
    assert set(si_keys(type(initial))) == set(type(initial).model_fields)   # nothing an SI scene cannot say


def test_set_none_removes_a_key_or_a_section():
    scene = load_scene(NOMINAL, ["ground.kappa1=none", "ground.kappa1_forward=0.1", "ground.kappa1_backward=0.4"])
    groups = dimensionless_groups(scene)
    assert scene.ground.kappa1 is None and groups["kappa1_forward"] == 0.1 and groups["kappa1_backward"] == 0.4
    assert "kappa1" not in groups
    assert load_scene(NOMINAL, ["ground=none"]).ground is None
    assert load_scene(NOMINAL, ["kappa1=none"]).ground.forward_ratio == 0.0    # the default of an optional field


def test_envelope_holds_its_end_values_and_may_be_negative():
    """Documented behaviours (model.Actuation.envelope): outside its knots the envelope keeps the end values;
    a negative factor reverses the wave there (the amplitude itself stays a magnitude, >= 0)."""
    from fem_rod.physics.actuation import as_components, component_envelope

    scene = load_scene(NOMINAL, ["actuation.envelope=[[0.25, 0.5], [0.75, -1.0]]"])
    values = component_envelope(as_components(scene.actuation)[0], np.array([0.0, 0.25, 0.5, 0.75, 1.0]))
    np.testing.assert_allclose(values, [0.5, 0.5, -0.25, -1.0, -1.0])
    assert_names(problems(NOMINAL, ["Q=-1"]), "actuation.amplitude", "-1")


def test_si_errors_quote_the_users_value_and_unit():
    si = {"units": "SI", "body": {"length": 1.0, "mass_per_length": 0.5, "EI": 0.8},
          "actuation": {"amplitude": 2.0, "wave_speed": 0.5}, "numerics": {"dt": 100.0}}
    assert_names(problems(si), "numerics.dt", "100.0 s", "20 s")     # the value and its bound, in seconds
    # a group override is dimensionless, so its error stays dimensionless
    text = problems(si, ["EI=-1", "dt=0.01"])
    assert_names(text, "body.EI", "-1")
    assert "N m^2" not in text


def test_si_ground_defaults_and_keys():
    # L = 0.5 m, c = 0.25 m/s: an SI ground without eps_v has 1e-3 m/s (not 1e-3 c), and writes the
    # coefficients, not the groups; --set of an SI key sets its group (two of one field clash)
    si = {"units": "SI", "body": {"length": 0.5, "mass_per_length": 2.0, "EI": 1.0},
          "ground": {"mu_n": 0.5, "g": 8.0}, "actuation": {"amplitude": 1.0, "wave_speed": 0.25}}
    scene = load_scene(si)
    assert scene.ground.eps_v == 1e-3 / 0.25 and scene.ground.kappa2 == 8.0 * 0.5 * 0.5 / 0.25 ** 2
    assert "unknown key 'kappa2' in [ground]" in problems({**si, "ground": {"mu_n": 0.5, "kappa2": 7.8}})
    assert "both set ground.kappa2" in problems(si, ["kappa2=1", "ground.mu_n=0.2"])
    assert load_scene(si, ["ground.mu_t=0.25"]).ground.kappa1 == 0.5


@pytest.mark.parametrize("path", ["make_solver", "simulate", "measure_run"])
def test_a_scene_built_in_python_is_checked_on_every_path(path):
    """A Scene constructed directly (no loader) with dt = T/2 is refused naming numerics.dt, before any solve."""
    from fem_rod.protocols import measure_run
    from fem_rod.scene.model import Scene
    from fem_rod.simulation import simulate
    from fem_rod.solvers import make_solver

    scene = Scene(body={"EI": 13.0}, ground={"kappa2": 7.8}, actuation={"amplitude": 66.0},
                  numerics={"N": 20, "dt": 0.5})
    run = {"make_solver": lambda: make_solver("box", scene), "simulate": lambda: simulate(scene, "box"),
           "measure_run": lambda: measure_run(scene, "box")}[path]
    with pytest.raises(SceneError) as refused:
        run()
    assert any(problem.startswith("numerics.dt = 0.5") for problem in refused.value.problems)
