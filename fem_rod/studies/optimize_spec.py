"""The optimisation spec of ``fem-rod optimize`` (issue 14 §1, docs/optimisation.md).

A TOML file, paths relative to it, validated before anything runs (every problem reported at
once, naming the field and what is allowed, as the sweep spec does)::

    scene = "../scenes/nominal.toml"      # required
    output = "../../out/optimize/x.json"   # required: the history file (JSON, written atomically)
    solver = "box"                         # box | fem
    protocol = "steady"                    # steady (default) | finite
    method = "cma"                         # cma | nelder-mead | powell | l-bfgs-b
    budget = 60                            # evaluations at most
    seed = 1                               # CMA-ES's random seed (the run is deterministic)
    description = "free text"

    [objective]
    observable = "efficiency"              # any numeric observable of `fem-rod run --json`
    sense = "maximize"                     # maximize | minimize

    [set]                                  # fixed overrides (any --set name)
    kappa1 = 0.0

    [parameters.Q]                         # one table per parameter: a --set name, a dotted key
    lower = 20.0                           # of a numeric field or an envelope knot
    upper = 120.0                          # "actuation.envelope[1]" (quoted)
    scale = "log"                          # linear | log
    start = 66.0                           # default: the scene's value, else the middle

    [constraints.muscle_power]             # observable <= max and/or >= min
    max = 40.0

    [options]
    sigma0 = 0.25                          # CMA-ES: initial step in the unit box of the parameters
    popsize = 6                            # CMA-ES: evaluations per generation (run in parallel)
    penalty = 1e3                          # weight of the squared relative constraint violations
    landscape = 7                          # two parameters: evaluate a 7 x 7 grid under the path

The optimisers work in the unit box ``u ∈ [0, 1]^n``: ``p = lower + u (upper - lower)`` (linear)
or ``p = lower (upper/lower)^u`` (log). A gradient method (``l-bfgs-b``) needs continuous
parameters of the limit cycle (:mod:`fem_rod.studies.parameters`) and the steady protocol (box
or FEM solver), and an objective and constraints that :mod:`fem_rod.studies.sensitivity` differentiates.
"""
from __future__ import annotations

import difflib
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional

from fem_rod.observables.gait import GaitMetrics
from fem_rod.scene import SceneError, load_scene
from fem_rod.scene.model import Scene
from fem_rod.solvers import SOLVERS
from fem_rod.studies.parameters import override_texts, resolve_parameter
from fem_rod.studies.sensitivity import OBSERVABLES as DIFFERENTIABLE
from fem_rod.studies.sweep_spec import override_text

METHODS = ("cma", "nelder-mead", "powell", "l-bfgs-b")
GRADIENT_METHODS = ("l-bfgs-b",)
PROTOCOLS = ("steady", "finite")
SENSES = ("maximize", "minimize")
SCALES = ("linear", "log")
TOP_LEVEL_KEYS = ("scene", "output", "solver", "protocol", "method", "budget", "seed", "description", "objective",
                  "set", "parameters", "constraints", "options")
PARAMETER_KEYS = ("lower", "upper", "scale", "start")
CONSTRAINT_KEYS = ("max", "min")
OPTION_KEYS = ("sigma0", "popsize", "penalty", "landscape")


def gait_observables() -> tuple[str, ...]:
    """The real-valued gait observables of ``fem-rod run --json``: every ``float`` (or optional ``float``)
    field of :class:`fem_rod.observables.gait.GaitMetrics` (MODEL.md §9), which ``report.summary`` copies
    into the JSON by name. Derived, not listed, so an observable added there is an objective at once."""
    hints = typing.get_type_hints(GaitMetrics)
    return tuple(name for name, hint in hints.items() if name != "period" and hint in (float, Optional[float]))


OBJECTIVES = gait_observables()
MAX_BUDGET = 100_000
MAX_LANDSCAPE = 41


class OptimizeSpecError(SceneError):
    """An invalid optimisation spec; ``problems`` holds one readable line per fault."""


@dataclass(frozen=True)
class Parameter:
    name: str
    lower: float
    upper: float
    scale: str
    start: float

    def value(self, u: float) -> float:
        """The parameter at ``u`` of the unit interval (clipped to it)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.scale == "log":
            return float(self.lower * (self.upper / self.lower) ** u)
        return float(self.lower + u * (self.upper - self.lower))

    def unit(self, value: float) -> float:
        if self.scale == "log":
            return math.log(value / self.lower) / math.log(self.upper / self.lower)
        return (value - self.lower) / (self.upper - self.lower)

    def slope(self, u: float) -> float:
        """dp/du at ``u``."""
        if self.scale == "log":
            return self.value(u) * math.log(self.upper / self.lower)
        return self.upper - self.lower


@dataclass(frozen=True)
class Constraint:
    observable: str
    max: float | None = None
    min: float | None = None

    def violation(self, value: float) -> float:
        """Relative violation (0 when satisfied; inf for a NaN value)."""
        if value is None or not math.isfinite(value):
            return math.inf
        out = 0.0
        if self.max is not None and value > self.max:
            out += (value - self.max) / max(abs(self.max), 1e-12)
        if self.min is not None and value < self.min:
            out += (self.min - value) / max(abs(self.min), 1e-12)
        return out

    def violation_slope(self, value: float) -> float:
        """d(violation)/d(value)."""
        if self.max is not None and value > self.max:
            return 1.0 / max(abs(self.max), 1e-12)
        if self.min is not None and value < self.min:
            return -1.0 / max(abs(self.min), 1e-12)
        return 0.0


@dataclass(frozen=True)
class OptimizeSpec:
    name: str
    description: str
    source: str
    scene_path: Path
    output: Path
    solver: str
    protocol: str
    method: str
    budget: int
    seed: int
    objective: str
    sense: str
    fixed: dict[str, Any]
    parameters: tuple[Parameter, ...]
    constraints: tuple[Constraint, ...]
    sigma0: float = 0.25
    popsize: int | None = None
    penalty: float = 1e3
    landscape: int = 0
    base_scene: Scene | None = field(default=None, compare=False, repr=False)

    @property
    def gradient(self) -> bool:
        return self.method in GRADIENT_METHODS

    @property
    def observables(self) -> tuple[str, ...]:
        names = [self.objective] + [c.observable for c in self.constraints]
        return tuple(dict.fromkeys(names))

    def scene_at(self, values: Mapping[str, float]) -> Scene:
        """The validated scene with the parameters at ``values`` (raises SceneError when invalid)."""
        return load_scene(self.scene_path, scene_texts(self.fixed, self.protocol, values, self.base_scene))

    def identity(self) -> dict:
        """What a history file must match to be resumed (everything that shapes the evaluations)."""
        return {"scene": str(self.scene_path), "solver": self.solver, "protocol": self.protocol,
                "method": self.method, "seed": self.seed, "objective": self.objective, "sense": self.sense,
                "fixed": {k: repr(v) for k, v in self.fixed.items()},
                "parameters": [[p.name, p.lower, p.upper, p.scale, p.start] for p in self.parameters],
                "constraints": [[c.observable, c.max, c.min] for c in self.constraints],
                "sigma0": self.sigma0, "popsize": self.popsize, "penalty": self.penalty}


def scene_texts(fixed: Mapping[str, Any], protocol: str, values: Mapping[str, float], base: Scene) -> list[str]:
    """The ``--set`` texts of a point: the fixed overrides, the protocol and the parameters' values (an
    envelope knot rewrites the whole envelope, so a fixed envelope gives way to it)."""
    texts = override_texts(dict(values), base)
    knots = any(text.startswith("actuation.envelope=") for text in texts)
    kept = {k: v for k, v in fixed.items() if not (knots and k in ("actuation.envelope", "envelope"))}
    return [override_text(name, value) for name, value in kept.items()] + [f'protocol="{protocol}"'] + texts


def load_optimize_spec(path: str | Path) -> OptimizeSpec:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise OptimizeSpecError([f"cannot read the spec: {exc.strerror or exc}"], str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptimizeSpecError([f"not valid TOML: {exc}"], str(path)) from None
    return optimize_spec_from_dict(data, path.parent, path.stem, str(path))


def optimize_spec_from_dict(data: Mapping[str, Any], base_dir: str | Path = ".", name: str = "optimize",
                            source: str = "optimize spec") -> OptimizeSpec:
    base_dir = Path(base_dir)
    problems = _structure_problems(data)
    if problems:
        raise OptimizeSpecError(problems, source)
    method = data.get("method", "cma")
    protocol = data.get("protocol", "steady")
    solver = data.get("solver", "box")
    options = data.get("options", {})
    scene_path = (base_dir / data["scene"]).resolve()
    fixed = dict(data.get("set", {}))
    fixed_texts = [override_text(k, v) for k, v in fixed.items()] + [f'protocol="{protocol}"']
    try:
        base = load_scene(scene_path, fixed_texts)
    except SceneError as exc:
        raise OptimizeSpecError([f"scene ({scene_path}): {p}" for p in exc.problems], source) from None

    parameters = []
    for pname, table in data["parameters"].items():
        where = f"parameters.{pname}"
        try:
            if method in GRADIENT_METHODS:
                resolve_parameter(pname, base)
            current = _current_value(pname, base)
        except SceneError as exc:
            problems += [f"{where}: {p}" + (f" ({method} needs continuous parameters of the limit cycle)"
                                             if method in GRADIENT_METHODS else "") for p in exc.problems]
            continue
        lower, upper = float(table["lower"]), float(table["upper"])
        scale = table.get("scale", "linear")
        if "start" in table:
            start = float(table["start"])
        elif current is not None and lower <= current <= upper:
            start = current
        else:
            start = math.sqrt(lower * upper) if scale == "log" else 0.5 * (lower + upper)
        if not lower <= start <= upper:
            problems.append(f"{where}.start = {start!r}: must lie within [lower, upper] = [{lower!r}, {upper!r}]")
            continue
        parameter = Parameter(pname, lower, upper, scale, start)
        for label, value in (("lower", lower), ("upper", upper)):
            try:
                load_scene(scene_path, scene_texts(fixed, protocol, {pname: value}, base))
            except SceneError as exc:
                problems += [f"{where}.{label} = {value!r}: {p}" for p in exc.problems]
        parameters.append(parameter)
    problems += environment_problems(base, method, protocol)
    if protocol != "steady" and method in GRADIENT_METHODS:
        problems.append(f"method = {method!r}: gradients are those of the limit cycle; needs protocol = 'steady'")
    if method in GRADIENT_METHODS:
        for observable in [data["objective"]["observable"], *data.get("constraints", {})]:
            if observable not in DIFFERENTIABLE:
                problems.append(f"{observable!r}: {method} needs its derivative; differentiable observables: "
                                f"{', '.join(DIFFERENTIABLE)}")
    landscape = int(options.get("landscape", 0))
    if landscape and len(parameters) != 2:
        problems.append(f"options.landscape = {landscape}: a landscape needs exactly two parameters "
                        f"(the spec has {len(data['parameters'])})")
    if problems:
        raise OptimizeSpecError(problems, source)
    constraints = tuple(Constraint(cname, table.get("max"), table.get("min"))
                        for cname, table in data.get("constraints", {}).items())
    output = (base_dir / data["output"]).resolve()
    return OptimizeSpec(name, data.get("description", ""), source, scene_path, output, solver, protocol, method,
                        int(data.get("budget", 100)), int(data.get("seed", 1)), data["objective"]["observable"],
                        data["objective"].get("sense", "maximize"), fixed, tuple(parameters), constraints,
                        float(options.get("sigma0", 0.25)), options.get("popsize"), float(options.get("penalty", 1e3)),
                        landscape, base)


def environment_problems(scene: Scene, method: str, protocol: str) -> list[str]:
    """What a scene with an ``[environment]`` table cannot give this method and protocol: the limit-cycle
    gradients (the sensitivities do not linearise the environment terms), and the limit cycle itself
    where the surroundings depend on position or heading (pegs, friction maps, terrain, a slope)."""
    if scene.environment is None:
        return []
    from fem_rod.studies.steady import steady_environment_problems

    problems = []
    if method in GRADIENT_METHODS:
        problems.append(f"method = {method!r}: the scene has an [environment] table, and the limit-cycle "
                        f"sensitivities that give {method} its gradients do not linearise the environment terms "
                        f"(docs/sensitivities.md); use a derivative-free method: cma, nelder-mead or powell")
    if protocol == "steady":
        problems += [p.replace("run.protocol", "protocol") for p in steady_environment_problems(scene)]
    return problems


def _current_value(name: str, scene: Scene) -> float | None:
    """The scene's value of the parameter ``name`` (a number), or a SceneError."""
    try:
        return resolve_parameter(name, scene).value(scene)
    except SceneError:
        pass
    # numerics and run values (N, dt, periods) for derivative-free methods: the field must be a number
    from fem_rod.scene import GROUP_ALIASES

    path = GROUP_ALIASES.get(name, tuple(name.split(".")))
    node: Any = scene
    try:
        for key in path:
            node = getattr(node, key)
    except AttributeError:
        raise SceneError([f"{name!r} is not a value of the scene: use a --set short name "
                          f"({', '.join(GROUP_ALIASES)}), a dotted key or an envelope knot"]) from None
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise SceneError([f"{name!r} = {node!r} is not numeric"])
    return float(node)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _unknown(table: Mapping, allowed: tuple, where: str) -> list[str]:
    out = []
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            out.append(f"unknown key {key!r} in {where}{hint}; allowed keys: {', '.join(allowed)}")
    return out


def _structure_problems(data: Mapping[str, Any]) -> list[str]:
    problems = _unknown(data, TOP_LEVEL_KEYS, "the spec")
    for key in ("scene", "output"):
        if not isinstance(data.get(key), str):
            problems.append(f"{key}: required, a path (relative to the spec)")
    for key, allowed, default in (("solver", SOLVERS, "box"), ("protocol", PROTOCOLS, "steady"),
                                  ("method", METHODS, "cma")):
        if data.get(key, default) not in allowed:
            problems.append(f"{key} = {data[key]!r}: allowed values are {', '.join(map(repr, allowed))}")
    budget = data.get("budget", 100)
    if not isinstance(budget, int) or isinstance(budget, bool) or not 1 <= budget <= MAX_BUDGET:
        problems.append(f"budget = {budget!r}: must be an integer (allowed: 1 <= budget <= {MAX_BUDGET})")
    seed = data.get("seed", 1)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 1 <= seed < 2 ** 31:
        problems.append(f"seed = {seed!r}: must be an integer (allowed: 1 <= seed < 2**31)")
    if not isinstance(data.get("description", ""), str):
        problems.append("description: must be a string")
    objective = data.get("objective")
    if not isinstance(objective, Mapping):
        problems.append("objective: required, a table with observable = NAME and sense = 'maximize' | 'minimize'")
    else:
        problems += _unknown(objective, ("observable", "sense"), "[objective]")
        if objective.get("observable") not in OBJECTIVES:
            problems.append(f"objective.observable = {objective.get('observable')!r}: not an observable; allowed: "
                            f"{', '.join(OBJECTIVES)}")
        if objective.get("sense", "maximize") not in SENSES:
            problems.append(f"objective.sense = {objective['sense']!r}: allowed values are 'maximize', 'minimize'")
    fixed = data.get("set", {})
    if not isinstance(fixed, Mapping):
        problems.append("set: must be a table of override names and values")
    parameters = data.get("parameters")
    if not isinstance(parameters, Mapping) or not parameters:
        problems.append("parameters: required, at least one table such as [parameters.Q] with lower, upper")
        parameters = {}
    for name, table in parameters.items():
        where = f"parameters.{name}"
        if not isinstance(table, Mapping):
            problems.append(f"{where}: must be a table with lower, upper (and scale, start)")
            continue
        problems += _unknown(table, PARAMETER_KEYS, f"[{where}]")
        if isinstance(fixed, Mapping) and name in fixed:
            problems.append(f"{where}: also fixed in [set]; give it in one place")
        lower, upper = table.get("lower"), table.get("upper")
        bad = False
        for label, value in (("lower", lower), ("upper", upper)):
            if not _number(value) or not math.isfinite(value):
                problems.append(f"{where}.{label} = {value!r}: required, a finite number")
                bad = True
        if not bad and not lower < upper:
            problems.append(f"{where}: lower = {lower!r} must be below upper = {upper!r}")
            bad = True
        scale = table.get("scale", "linear")
        if scale not in SCALES:
            problems.append(f"{where}.scale = {scale!r}: allowed values are 'linear', 'log'")
        elif scale == "log" and not bad and lower <= 0:
            problems.append(f"{where}: a log scale needs lower > 0 (got {lower!r})")
        if "start" in table and (not _number(table["start"]) or not math.isfinite(table["start"])):
            problems.append(f"{where}.start = {table['start']!r}: must be a finite number")
    constraints = data.get("constraints", {})
    if not isinstance(constraints, Mapping):
        problems.append("constraints: must hold tables such as [constraints.max_curvature] with max (and/or min)")
        constraints = {}
    for name, table in constraints.items():
        where = f"constraints.{name}"
        if name not in OBJECTIVES:
            problems.append(f"{where}: not an observable; allowed: {', '.join(OBJECTIVES)}")
        if not isinstance(table, Mapping) or not any(k in table for k in CONSTRAINT_KEYS):
            problems.append(f"{where}: must be a table with max and/or min")
            continue
        problems += _unknown(table, CONSTRAINT_KEYS, f"[{where}]")
        for key in CONSTRAINT_KEYS:
            if key in table and (not _number(table[key]) or not math.isfinite(table[key])):
                problems.append(f"{where}.{key} = {table[key]!r}: must be a finite number")
    options = data.get("options", {})
    if not isinstance(options, Mapping):
        problems.append("options: must be a table")
        options = {}
    problems += _unknown(options, OPTION_KEYS, "[options]")
    if "sigma0" in options and (not _number(options["sigma0"]) or not 0 < options["sigma0"] <= 1):
        problems.append(f"options.sigma0 = {options['sigma0']!r}: allowed 0 < sigma0 <= 1 (the unit box)")
    if "popsize" in options and (not isinstance(options["popsize"], int) or not 2 <= options["popsize"] <= 1000):
        problems.append(f"options.popsize = {options['popsize']!r}: an integer, 2 <= popsize <= 1000")
    if "penalty" in options and (not _number(options["penalty"]) or not options["penalty"] >= 0):
        problems.append(f"options.penalty = {options['penalty']!r}: a number >= 0")
    if "landscape" in options and (not isinstance(options["landscape"], int)
                                   or not 0 <= options["landscape"] <= MAX_LANDSCAPE):
        problems.append(f"options.landscape = {options['landscape']!r}: an integer, 0 (none) or 2 <= n <= "
                        f"{MAX_LANDSCAPE}")
    return problems


__all__ = ["OptimizeSpec", "OptimizeSpecError", "Parameter", "Constraint", "load_optimize_spec",
           "optimize_spec_from_dict", "METHODS", "OBJECTIVES"]
