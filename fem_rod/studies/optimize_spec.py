"""The optimisation spec of ``fem-rod optimize`` (issue 14 §1, docs/optimisation.md).

A TOML file, paths relative to it, validated before anything runs (one line per fault, naming
the field and what is allowed, as the sweep spec does: first its structure, the pydantic model
:class:`OptimizeSpecModel`, then the scenes at the parameters' bounds)::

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

import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Optional

from pydantic import AfterValidator, Field, model_validator

from fem_rod.observables.gait import GaitMetrics
from fem_rod.scene import SceneError
from fem_rod.io.scenes import load_scene
from fem_rod.scene.model import Scene, StrictModel
from fem_rod.scene.schema_errors import one_of, validated
from fem_rod.studies.parameters import override_texts, resolve_parameter
from fem_rod.studies.sensitivity import OBSERVABLES as DIFFERENTIABLE
from fem_rod.studies.sweep_spec import Number, Protocol, Scale, Solver, override_text, read_spec

METHODS = ("cma", "nelder-mead", "powell", "l-bfgs-b")
GRADIENT_METHODS = ("l-bfgs-b",)


def gait_observables() -> tuple[str, ...]:
    """The real-valued gait observables of ``fem-rod run --json``: every ``float`` (or optional ``float``)
    field of :class:`fem_rod.observables.gait.GaitMetrics` (docs/theory/rod.md#theory-observables), which ``report.summary`` copies
    into the JSON by name. Derived, not listed, so an observable added there is an objective at once."""
    hints = typing.get_type_hints(GaitMetrics)
    return tuple(name for name, hint in hints.items() if name != "period" and hint in (float, Optional[float]))


OBJECTIVES = gait_observables()
MAX_BUDGET = 100_000
MAX_LANDSCAPE = 41


class OptimizeSpecError(SceneError):
    """An invalid optimisation spec; ``problems`` holds one readable line per fault."""


Objective = Annotated[str, AfterValidator(one_of(OBJECTIVES, "an observable"))]


class ObjectiveTable(StrictModel):
    observable: Objective
    sense: Literal["maximize", "minimize"] = "maximize"


class ParameterTable(StrictModel):
    """One ``[parameters.NAME]`` table: the bounds, the scale of the unit box and the start."""

    lower: Number
    upper: Number
    scale: Scale = "linear"
    start: Optional[Number] = None

    @model_validator(mode="after")
    def _ordered(self) -> "ParameterTable":
        if not self.lower < self.upper:
            raise ValueError(f"lower = {self.lower!r} must be below upper = {self.upper!r}")
        if self.scale == "log" and self.lower <= 0:
            raise ValueError(f"a log scale needs lower > 0 (got {self.lower!r})")
        return self


class ConstraintTable(StrictModel):
    max: Optional[Number] = None
    min: Optional[Number] = None

    @model_validator(mode="after")
    def _bounded(self) -> "ConstraintTable":
        if self.max is None and self.min is None:
            raise ValueError("must give max and/or min")
        return self


class OptionsTable(StrictModel):
    sigma0: float = Field(0.25, gt=0, le=1)           # CMA-ES: the initial step in the unit box
    popsize: Optional[int] = Field(None, ge=2, le=1000)
    penalty: float = Field(1e3, ge=0, allow_inf_nan=True)   # inf has always been accepted (nan is not: ge)
    landscape: int = Field(0, ge=0, le=MAX_LANDSCAPE)


class OptimizeSpecModel(StrictModel):
    """An optimisation spec as written (the module docstring), field by field; :func:`_agreement_problems`
    checks what the fields say together."""

    scene: str
    output: str
    solver: Solver = "box"
    protocol: Protocol = "steady"
    method: Literal[METHODS] = "cma"
    budget: int = Field(100, ge=1, le=MAX_BUDGET)
    seed: int = Field(1, ge=1, lt=2 ** 31)
    description: str = ""
    objective: ObjectiveTable
    set: dict[str, Any] = {}
    parameters: dict[str, ParameterTable] = Field(min_length=1)
    constraints: dict[Objective, ConstraintTable] = {}
    options: OptionsTable = OptionsTable()


def _agreement_problems(spec: OptimizeSpecModel) -> list[str]:
    """A parameter also fixed, what a gradient method needs, and the landscape's two parameters."""
    problems = [f"parameters.{name}: also fixed in [set]; give it in one place" for name in spec.parameters
                if name in spec.set]
    if spec.method in GRADIENT_METHODS:
        if spec.protocol != "steady":
            problems.append(f"method = {spec.method!r}: gradients are those of the limit cycle; needs protocol = "
                            "'steady'")
        named = [("objective.observable", spec.objective.observable)]
        named += [(f"constraints.{name}", name) for name in spec.constraints]
        problems += [f"{where} = {name!r}: {spec.method} needs its derivative; differentiable observables: "
                     f"{', '.join(DIFFERENTIABLE)}" for where, name in named if name not in DIFFERENTIABLE]
    if spec.options.landscape and len(spec.parameters) != 2:
        problems.append(f"options.landscape = {spec.options.landscape}: a landscape needs exactly two parameters "
                        f"(the spec has {len(spec.parameters)})")
    return problems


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
    data = read_spec(path, "spec", OptimizeSpecError)
    return optimize_spec_from_dict(data, path.parent, path.stem, str(path))


def optimize_spec_from_dict(data: Mapping[str, Any], base_dir: str | Path = ".", name: str = "optimize",
                            source: str = "optimize spec") -> OptimizeSpec:
    base_dir = Path(base_dir)
    spec = validated(OptimizeSpecModel, data, source, OptimizeSpecError)
    problems = _agreement_problems(spec)
    scene_path = (base_dir / spec.scene).resolve()
    fixed = dict(spec.set)
    fixed_texts = [override_text(k, v) for k, v in fixed.items()] + [f'protocol="{spec.protocol}"']
    try:
        base = load_scene(scene_path, fixed_texts)
    except SceneError as exc:
        raise OptimizeSpecError(problems + [f"scene ({scene_path}): {p}" for p in exc.problems], source) from None

    gradient = spec.method in GRADIENT_METHODS
    parameters = []
    for pname, table in spec.parameters.items():
        where = f"parameters.{pname}"
        if pname in fixed:   # already refused by _agreement_problems; its scenes would only repeat that
            continue
        try:
            if gradient:
                resolve_parameter(pname, base)
            current = _current_value(pname, base)
        except SceneError as exc:
            problems += [f"{where}: {p}" + (f" ({spec.method} needs continuous parameters of the limit cycle)"
                                             if gradient else "") for p in exc.problems]
            continue
        lower, upper = float(table.lower), float(table.upper)
        if table.start is not None:
            start = float(table.start)
        elif current is not None and lower <= current <= upper:
            start = current
        else:
            start = math.sqrt(lower * upper) if table.scale == "log" else 0.5 * (lower + upper)
        if not lower <= start <= upper:
            problems.append(f"{where}.start = {start!r}: must lie within [lower, upper] = [{lower!r}, {upper!r}]")
            continue
        for label, value in (("lower", lower), ("upper", upper)):
            try:
                load_scene(scene_path, scene_texts(fixed, spec.protocol, {pname: value}, base))
            except SceneError as exc:
                problems += [f"{where}.{label} = {value!r}: {p}" for p in exc.problems]
        parameters.append(Parameter(pname, lower, upper, table.scale, start))
    problems += environment_problems(base, spec.method, spec.protocol)
    if problems:
        raise OptimizeSpecError(problems, source)
    constraints = tuple(Constraint(cname, table.max, table.min) for cname, table in spec.constraints.items())
    options = spec.options
    return OptimizeSpec(name, spec.description, source, scene_path, (base_dir / spec.output).resolve(), spec.solver,
                        spec.protocol, spec.method, spec.budget, spec.seed, spec.objective.observable,
                        spec.objective.sense, fixed, tuple(parameters), constraints, float(options.sigma0),
                        options.popsize, float(options.penalty), options.landscape, base)


def environment_problems(scene: Scene, method: str, protocol: str) -> list[str]:
    """What a scene with an ``[environment]`` table cannot give this method and protocol: the limit-cycle
    gradients (the sensitivities do not linearise the environment terms), and the limit cycle itself
    where the surroundings depend on position or heading (pegs, friction maps, terrain, a slope)."""
    if scene.environment is None:
        return []
    from fem_rod.protocols.steady import steady_environment_problems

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


__all__ = ["OptimizeSpec", "OptimizeSpecError", "Parameter", "Constraint", "load_optimize_spec",
           "optimize_spec_from_dict", "METHODS", "OBJECTIVES"]
