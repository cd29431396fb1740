"""A property-based fuzzer of the command line (issue 24 §5): scenes and options drawn from the scene schema.

Each example starts from one of a few small valid scenes (the nominal crawler at N = 11 over one
period, with a friction grid, among pegs, with composed actuation), changes a few fields, chosen
by walking the pydantic models of :mod:`fem_rod.scene.model`, to values that are valid, on a
boundary, or hostile (NaN, ±inf, negative, huge, a wrong type, an unknown key), adds a few
command-line options drawn the same way, and runs ``fem-rod run SCENE --json --out DIR`` in this
process. Every example must end in one of three ways:

* exit 0 with one strict JSON object (no NaN, no infinity) whose observables are finite and within
  physical bounds (:func:`check_done`);
* exit 2 with a message naming the field or option that was changed (every problem on one line of
  its own);
* exit 3 with its results kept: ``DIR/result.npz`` with ``status = failed``, or the summary printed;

never exit 1, never a traceback, never over the memory budget (the resource estimate refuses first).

Budget: ``make test`` runs :data:`EXAMPLES` (200) derandomised examples, about 30 s; ``make fuzz``
sets ``FEM_ROD_FUZZ_EXAMPLES`` (default there 5000) and ``FEM_ROD_FUZZ_SOLVE_COST`` (larger scenes
are solved) and draws new examples each time. A scene that would cost more than
:data:`SOLVE_COST` node-steps is only validated (``fem-rod describe``: exit 0 or 2), so the cheap
budget stays cheap. Shrunk failing cases go into ``tests/test_robustness_3.py`` as regression tests.
"""
from __future__ import annotations

import copy
import json
import math
import os
import typing
from pathlib import Path

import pydantic
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fem_rod.scene.model import Scene
from tests.conftest import fem_rod_in_this_process

EXAMPLES = int(os.environ.get("FEM_ROD_FUZZ_EXAMPLES", "200"))
SOLVE_COST = float(os.environ.get("FEM_ROD_FUZZ_SOLVE_COST", "4000"))   # N × steps solved in the cheap budget
STRIDE_BOUND = 100.0   # body lengths a period: no crawler of these scenes comes near

BASE = {
    "name": "fuzz", "units": "dimensionless",
    "body": {"EI": 13.0, "EA": 1.0e4, "alpha": 0.1},
    "ground": {"kappa1": 0.0, "kappa2": 7.8, "eps_v": 1.0e-3},
    "actuation": {"mode": "torque", "amplitude": 66.0, "n_w": 1.0},
    "numerics": {"N": 11, "dt": 0.04, "scheme": "bdf2"},
    "run": {"periods": 1.0, "measure_periods": 1, "protocol": "finite"},
}


def _with(**sections) -> dict:
    scene = copy.deepcopy(BASE)
    for name, value in sections.items():
        scene[name] = value
    return scene


TEMPLATES = [
    BASE,
    _with(environment={"friction_map": {"grid": {
        "x": [-1.0, 0.0, 0.4, 0.6, 2.0], "y": [-1.0, -0.5, 0.5, 1.0],
        "kappa2": [[0.0, 0.0, 0.0, 100.0, 100.0]] * 4}}}),
    _with(body={"EI": 13.0, "EA": 1.0e4, "alpha": 0.1, "radius": 0.02},
          environment={"obstacles": {"stiffness": 1.0e3, "smoothing": 1.0e-3, "friction": 0.1,
                                     "contact_eps_v": 1.0e-2, "lattices": [{
                                         "kind": "hex", "spacing": 0.25, "radius": 0.04, "cell_offset": [0.0, 0.5],
                                         "region": [[-2.0, -0.8], [2.0, 0.8]]}]}}),
    _with(actuation={"n_w": 1.0, "components": [
        {"shape": "wave", "mode": "torque", "amplitude": 66.0},
        {"shape": "bias", "mode": "curvature", "amplitude": 1.0}]}),
]


# --- the schema: every leaf field of the scene models, with its type and bounds ---------------------------

def _leaves(model: type[pydantic.BaseModel], prefix: str = "", depth: int = 0) -> list[tuple[str, object]]:
    """(dotted path, FieldInfo) of every leaf of ``model`` (sub-models walked; lists of models are leaves)."""
    leaves = []
    for name, info in model.model_fields.items():
        args = typing.get_args(info.annotation) or (info.annotation,)
        sub = [a for a in args if isinstance(a, type) and issubclass(a, pydantic.BaseModel)]
        if sub and depth < 3:
            leaves += _leaves(sub[0], f"{prefix}{name}.", depth + 1)
        else:
            leaves.append((f"{prefix}{name}", info))
    return leaves


SKIPPED = ("scales.", "name", "description", "environment.height", "environment.contact", "ends.", "dim",
           "numerics.fem_elements", "numerics.linear_solver", "run.protocol", "run.mode", "body.bending_inertia")
LEAVES = [(path, info) for path, info in _leaves(Scene) if not path.startswith(SKIPPED)]


def _bounds(info) -> tuple[float | None, float | None, bool, bool]:
    low = high = None
    open_low = open_high = False
    for item in info.metadata:
        for attr, is_low, is_open in (("ge", True, False), ("gt", True, True), ("le", False, False),
                                      ("lt", False, True)):
            value = getattr(item, attr, None)
            if value is not None:
                if is_low:
                    low, open_low = value, is_open
                else:
                    high, open_high = value, is_open
    return low, high, open_low, open_high


HOSTILE = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, -1e300, 1e300, 0.0, 10 ** 30, "12", "nan", True,
                           [1.0], {"x": 1.0}, [], -0.0, 5e-324])


def _values(info) -> st.SearchStrategy:
    """Valid, boundary and hostile values for one field."""
    annotation = info.annotation
    args = typing.get_args(annotation)
    literal = [a for a in ([annotation] + list(args)) if typing.get_origin(a) is typing.Literal]
    if literal:
        return st.one_of(st.sampled_from(typing.get_args(literal[0])), HOSTILE, st.text(max_size=8))
    low, high, open_low, open_high = _bounds(info)
    kinds = set(args) | {annotation}
    if int in kinds and float not in kinds:
        lo = int(low if low is not None else -10) + (1 if open_low else 0)
        hi = int(min(high if high is not None else 100, 10 ** 6)) - (1 if open_high else 0)
        return st.one_of(st.integers(lo, max(lo, min(hi, lo + 60))), st.sampled_from([lo, hi, lo - 1, hi + 1]),
                         HOSTILE)
    if float in kinds:
        lo = -1e3 if low is None else float(low)
        hi = 1e3 if high is None else float(high)
        edges = [lo, hi, math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)]
        near = st.floats(lo, min(hi, lo + 10.0 * (1.0 + abs(lo))), allow_nan=False, allow_infinity=False,
                         exclude_min=open_low, exclude_max=open_high)
        return st.one_of(near, st.sampled_from(edges), HOSTILE)
    if bool in kinds:
        return st.one_of(st.booleans(), HOSTILE)
    # lists and others: a few shapes
    return st.one_of(HOSTILE, st.lists(st.floats(-10, 10), max_size=4),
                     st.lists(st.lists(st.floats(-10, 10), min_size=2, max_size=2), max_size=3))


def _set(scene: dict, path: str, value) -> None:
    """Set ``scene[a][b]... = value`` along a dotted path (a list of tables: its first item)."""
    parts = path.split(".")
    node = scene
    for part in parts[:-1]:
        child = node.get(part)
        if isinstance(child, list):
            child = child[0] if child and isinstance(child[0], dict) else None
            if child is None:
                node[part] = [{}]
                child = node[part][0]
        elif not isinstance(child, dict):
            child = node[part] = {}
        node = child
    node[parts[-1]] = value


@st.composite
def cases(draw):
    """(scene dict, the paths changed, extra command-line options, what each option names)."""
    scene = copy.deepcopy(draw(st.sampled_from(TEMPLATES)))
    changed = []
    for _ in range(draw(st.integers(0, 3))):
        path, info = draw(st.sampled_from(LEAVES))
        value = draw(_values(info))
        _set(scene, path, value)
        changed.append(path)
    if draw(st.integers(0, 9)) == 0:   # an unknown key, in a known section or at the top
        section = draw(st.sampled_from(["", "body.", "numerics.", "run.", "ground."]))
        key = draw(st.sampled_from(["EII", "stiffness", "dtt", "perods", "kapa2", "__class__"]))
        _set(scene, section + key, 1.0)
        changed.append(section + key)
    options = []
    for _ in range(draw(st.integers(0, 2))):
        option = draw(st.sampled_from(["--periods", "--set", "--vtk-every", "--checkpoint-every", "--vtk",
                                       "--protocol", "--max-memory", "--restart"]))
        if option in ("--vtk", "--restart"):
            options.append([option])
        elif option == "--set":
            name = draw(st.sampled_from(["alpha", "EI", "EA", "Q", "N", "dt", "kappa2", "periods", "peg_spacing",
                                         "body.radius", "nonsense", "numerics.output_every"]))
            value = draw(st.sampled_from(["1", "0", "-1", "nan", "inf", "1e308", "'text'", "[1, 2]", "none", "3",
                                          "0.5", "20", "1e-9"]))
            options.append(["--set", f"{name}={value}"])
        elif option == "--protocol":
            options.append([option, draw(st.sampled_from(["finite", "bogus"]))])
        else:
            options.append([option, draw(st.sampled_from(["1", "0", "-3", "nan", "inf", "1e9", "2.5", "x"]))])
    return scene, changed, options


def _named(message: str, path: str) -> bool:
    """The changed field is named: its dotted path, its table's (a new table lacks its required keys), or
    its last key as a word of its own."""
    import re

    leaf = path.split(".")[-1]
    table = path.rsplit(".", 1)[0] if path.count(".") >= 2 else None
    if path in message or (table is not None and table in message):
        return True
    return re.search(r"(?<![\w-])" + re.escape(leaf) + r"(?![\w-])", message) is not None


def _initial_speed(scene: dict) -> float:
    """The largest speed the initial state gives a section (a launched or spun body may slide far)."""
    initial = scene.get("initial") if isinstance(scene.get("initial"), dict) else {}
    speed = 0.0
    for key in ("spin", "mode_velocity", "twist_velocity"):
        value = initial.get(key, 0.0)
        speed += abs(value) if isinstance(value, (int, float)) and math.isfinite(value) else 0.0
    velocity = initial.get("velocity")
    if isinstance(velocity, list):
        speed += sum(abs(v) for v in velocity if isinstance(v, (int, float)) and math.isfinite(v))
    return speed


def check_done(data: dict, initial_speed: float = 0.0) -> None:
    """Exit 0: finite numbers and physical bounds (a stride of at most STRIDE_BOUND body lengths a period,
    more for a body launched at ``initial_speed``)."""
    bound = STRIDE_BOUND * (1.0 + initial_speed)
    assert data["status"] == "completed", data
    for key in ("stride", "efficiency", "shape_ratio", "max_curvature"):
        value = data.get(key)
        assert value is None or (isinstance(value, (int, float)) and math.isfinite(value)), (key, value)
    if data.get("stride") is not None:
        assert abs(data["stride"]) <= bound, data["stride"]
    for value in data.get("stride_per_period") or []:
        assert value is None or abs(value) <= bound, data["stride_per_period"]


def _strict(text: str):
    def refuse(constant):
        raise AssertionError(f"not strict JSON: {constant}")
    return json.loads(text, parse_constant=refuse)


def _solve_cost(scene_path: Path, options: list[list[str]]) -> float | None:
    """N × steps of the scene with the options' overrides, or None when it does not load (then run it: exit 2)."""
    from fem_rod.io.scenes import load_scene
    from fem_rod.io.files import InputFileError
    from fem_rod.scene import SceneError

    overrides = [value for option in options if option[0] == "--set" for value in option[1:]]
    periods = [option[1] for option in options if option[0] == "--periods"]
    try:
        scene = load_scene(scene_path, overrides + [f"periods={p}" for p in periods])
    except (SceneError, InputFileError, ValueError, TypeError):
        return None
    return float(scene.numerics.N) * scene.n_steps


def run_case(tmp: Path, scene: dict, changed: list[str], options: list[list[str]]) -> None:
    scene_path = tmp / "scene.toml"
    try:
        text = tomli_w.dumps(scene)
    except (TypeError, ValueError):   # TOML cannot hold it (NaN keys, None): write it as a broken file
        text = json.dumps(scene, default=str)
    scene_path.write_text(text)
    out = tmp / "out"
    flat = [item for option in options for item in option]
    cost = _solve_cost(scene_path, options)
    if cost is not None and cost > SOLVE_COST:
        done = fem_rod_in_this_process("describe", scene_path)   # validated only: the cheap budget
        assert done.returncode in (0, 2), (done.returncode, done.stderr)
        return
    done = fem_rod_in_this_process("run", scene_path, "--json", "--out", out, *flat)
    code, err = done.returncode, done.stderr
    assert code in (0, 2, 3), f"exit {code}: {err}"
    if code == 0:
        check_done(_strict(done.stdout), _initial_speed(scene))
    elif code == 2:
        # ours: "fem-rod: ..." (a header and one line a problem); argparse's: the usage, then one error line
        assert err.startswith("fem-rod: ") or (err.startswith("usage: ") and "error: argument" in err), err
        named = changed + [item for option in options for item in option if item.startswith("--")]
        named += [option[1].split("=")[0] for option in options if option[0] == "--set"]
        message = err.replace(str(scene_path), "SCENE")   # the header names the file: not a field
        if named:
            assert any(_named(message, path) for path in named), (named, err)
    else:
        from fem_rod.io.results import read_result

        if (out / "result.npz").exists():
            _, _, attrs = read_result(out / "result.npz")
            assert attrs.get("status") in ("failed", "completed"), attrs
        else:
            assert done.stdout.strip(), "exit 3 without results kept"


@settings(max_examples=EXAMPLES, deadline=None, derandomize="FEM_ROD_FUZZ_EXAMPLES" not in os.environ,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
                                 HealthCheck.function_scoped_fixture])
@given(case=cases())
def test_every_case_ends_in_0_2_or_3(case, tmp_path_factory):
    """The property of the module docstring over drawn scenes and options."""
    scene, changed, options = case
    import time
    started = time.perf_counter()
    run_case(tmp_path_factory.mktemp("fuzz"), scene, changed, options)
    if os.environ.get("FUZZ_SLOW") and time.perf_counter() - started > 1.0:
        with open(os.environ["FUZZ_SLOW"], "a") as log:
            log.write(f"{time.perf_counter() - started:.1f} {json.dumps(case, default=str)}\n")


@pytest.mark.parametrize("path", ["body.EI", "numerics.N", "run.periods", "environment.obstacles.lattices.spacing",
                                  "actuation.amplitude"])
def test_the_schema_walk_finds_the_fields_with_their_bounds(path):
    """The fuzzer draws from the real schema: its fields and their bounds (a test of the fuzzer itself)."""
    info = dict(LEAVES)[path]
    low, high, _, _ = _bounds(info)
    assert low is not None and high is not None and low < high
