"""``fem-rod optimize``: the best gait under bounds and constraints (issue 14 §1, docs/optimisation.md).

The optimiser (CMA-ES from ``cma``, scipy's Nelder–Mead, Powell, or L-BFGS-B with the exact
limit-cycle gradients of :mod:`fem_rod.studies.sensitivity`) works in the unit box of the
parameters (:class:`fem_rod.studies.optimize_spec.Parameter`) and minimises

    J(u) = ∓ f(p(u)) + penalty · Σ_c v_c(p(u))²,

``f`` the objective (sign by ``sense``), ``v_c`` the relative violation of constraint ``c``. A
failed or invalid evaluation is recorded with its reason and gives the optimiser
:data:`FAILED_VALUE` (not fatal).

Evaluations run on the sweep executor (:func:`fem_rod.studies.executors.outcomes`: this process,
local processes or a Dask scheduler); CMA-ES evaluates each generation in parallel, the other
methods one point at a time. The **history** (every evaluation: parameters, objective,
constraints, penalised value, status, message, gradient) is one JSON file rewritten atomically
after every evaluation. **Resume**: the optimiser is replayed from its start with the same seed;
a point already in the history is taken from it, not computed, so the replay follows the same
path and continues where the run stopped (after Ctrl-C or kill -9: at most the evaluations in
flight are computed again).
"""
from __future__ import annotations

import json
import math
import sys
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from fem_rod.io.files import atomic_write, check_structure, exclusive, read_json
from fem_rod.scene import SceneError
from fem_rod.scene.model import Scene
from fem_rod.studies.optimize_spec import OptimizeSpec, OptimizeSpecError
from fem_rod.studies.point import PointOutcome, _outcome, measure_point, utc_now

FAILED_VALUE = 1e30
HISTORY_FORMAT = "fem-rod optimize history 1"
GRADIENT_PREFIX = "d:"


class BudgetUsed(Exception):
    """The spec's budget of evaluations is used (ends scipy's minimisers)."""


# -- evaluators (run in workers: module-level, picklable) -------------------------
def gradient_names(observables, parameters) -> tuple[str, ...]:
    """The value names ``d:<observable>:<parameter>`` that :func:`measure_with_gradient` fills."""
    return tuple(f"{GRADIENT_PREFIX}{o}:{p}" for o in observables for p in parameters)


def measure_with_gradient(scene: Scene, solver: str, names: tuple[str, ...]) -> PointOutcome:
    """The steady cycle's observables and their derivatives ``d:<observable>:<parameter>`` (exact, at the
    polished cycle; the differentiable observables' values are taken there too)."""
    from fem_rod.protocols import measure_run
    from fem_rod.studies.sensitivity import cycle_sensitivities

    plain = tuple(n for n in names if not n.startswith(GRADIENT_PREFIX))
    wanted = [n[len(GRADIENT_PREFIX):].split(":", 1) for n in names if n.startswith(GRADIENT_PREFIX)]
    parameters = tuple(dict.fromkeys(p for _, p in wanted))
    measured = measure_run(scene, solver)
    outcome = _outcome(measured, plain)
    if outcome.status != "completed":
        return outcome
    if measured.steady is None or not measured.steady.converged:
        return PointOutcome("failed", f"the limit cycle did not converge: {measured.data.get('message', '')}",
                            outcome.values)
    sensitivities = cycle_sensitivities(scene, parameters, solver, steady=measured.steady)
    for name in plain:
        if name in sensitivities.values:
            value = sensitivities.values[name]
            outcome.values[name] = math.nan if value is None else float(value)
    for observable, parameter in wanted:
        value = sensitivities.derivatives[parameter].get(observable)
        outcome.values[f"{GRADIENT_PREFIX}{observable}:{parameter}"] = math.nan if value is None else float(value)
    return outcome


# -- the history file --------------------------------------------------------------
@dataclass
class Evaluation:
    index: int
    kind: str                      # "path" (asked by the optimiser) or "landscape"
    parameters: dict[str, float]
    unit: list[float]
    status: str
    message: str
    objective: Optional[float]
    constraints: dict[str, Optional[float]]
    penalised: float
    gradient: Optional[list[float]]     # dJ/du (gradient methods)
    finished_at: str = ""

    def to_json(self) -> dict:
        return {k: _json_number(v) for k, v in self.__dict__.items()}


def _json_number(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list):
        return [_json_number(v) for v in value]
    if isinstance(value, dict):
        return {k: _json_number(v) for k, v in value.items()}
    return value


class StoredEvaluation(BaseModel):
    """One evaluation as the history file holds it (its structure is checked on loading)."""

    model_config = ConfigDict(extra="forbid")
    index: int = Field(ge=0)
    kind: Literal["path", "landscape"]
    parameters: dict[str, float]
    unit: list[float]
    status: str
    message: str
    objective: Optional[float]
    constraints: dict[str, Optional[float]]
    penalised: Optional[float]
    gradient: Optional[list[float]]
    finished_at: str = ""


class StoredHistory(BaseModel):
    """The history file: its format, the optimisation's identity and the evaluations."""

    format: str
    identity: dict
    evaluations: list[StoredEvaluation] = []


class History:
    """Every evaluation, keyed by its exact parameter values; one JSON file written atomically."""

    def __init__(self, spec: OptimizeSpec, path: Path, overwrite: bool = False):
        self.spec, self.path = spec, path
        self.evaluations: list[Evaluation] = []
        self._by_key: dict[tuple, Evaluation] = {}
        self.reused = 0
        if path.exists() and not overwrite:
            self._load()

    def _load(self) -> None:
        data = read_json(self.path, "history file")
        if not isinstance(data, dict) or data.get("format") != HISTORY_FORMAT:
            raise OptimizeSpecError([f"{self.path}: not a fem-rod optimize history; use --overwrite or another "
                                     "output"], "output")
        stored = check_structure(self.path, "fem-rod optimize history", data, StoredHistory)
        identity = json.loads(json.dumps(self.spec.identity()))
        differs = sorted(k for k in set(identity) | set(stored.identity)
                         if identity.get(k) != stored.identity.get(k))
        names = sorted(p.name for p in self.spec.parameters)
        if not differs and any(sorted(e.parameters) != names for e in stored.evaluations):
            differs = ["the parameters of its evaluations"]
        if differs:
            raise OptimizeSpecError([f"{self.path} was written by a different optimisation (it differs in "
                                     f"{', '.join(differs)}); use --overwrite to start again, or another output"],
                                    "output")
        for entry in stored.evaluations:
            values = entry.model_dump()
            if values["penalised"] is None:
                values["penalised"] = FAILED_VALUE
            evaluation = Evaluation(**values)
            self.evaluations.append(evaluation)
            self._by_key[self.key(evaluation.parameters)] = evaluation

    def key(self, values: dict[str, float]) -> tuple:
        return tuple(repr(float(values[p.name])) for p in self.spec.parameters)

    def get(self, values: dict[str, float]) -> Optional[Evaluation]:
        return self._by_key.get(self.key(values))

    def add(self, evaluation: Evaluation) -> None:
        self.evaluations.append(evaluation)
        self._by_key[self.key(evaluation.parameters)] = evaluation
        self.save()

    def best(self, kind: str | None = "path") -> Optional[Evaluation]:
        done = [e for e in self.evaluations if e.status == "completed" and (kind is None or e.kind == kind)
                and e.penalised < FAILED_VALUE]
        return min(done, key=lambda e: (e.penalised, e.index)) if done else None

    def save(self) -> None:
        spec = self.spec
        best = self.best()
        data = {"format": HISTORY_FORMAT, "spec": spec.source, "description": spec.description,
                "identity": spec.identity(), "objective": spec.objective, "sense": spec.sense,
                "parameters": [p.name for p in spec.parameters],
                "constraints": [c.observable for c in spec.constraints],
                "best": None if best is None else best.index,
                "evaluations": [e.to_json() for e in self.evaluations]}
        text = json.dumps(data, indent=1, allow_nan=False)
        atomic_write(self.path, lambda tmp: tmp.write_text(text))


# -- the run -----------------------------------------------------------------------
@dataclass
class OptimizeReport:
    history: Optional[History] = None
    computed: int = 0
    reused: int = 0
    asked: int = 0
    stopped: str = ""
    wall_time_s: float = 0.0
    outputs: dict[str, str] = field(default_factory=dict)


class Objective:
    """Evaluates points of the unit box through the history and the executor."""

    def __init__(self, spec: OptimizeSpec, history: History, workers: int, scheduler: Optional[str],
                 progress: bool, report: OptimizeReport):
        self.spec, self.history, self.report = spec, history, report
        self.workers, self.scheduler, self.progress = workers, scheduler, progress
        names = spec.observables
        if spec.gradient:
            names = names + gradient_names(spec.observables, [p.name for p in spec.parameters])
        self.names = names
        self.evaluate = measure_with_gradient if spec.gradient else measure_point

    def values_at(self, u) -> dict[str, float]:
        return {p.name: p.value(x) for p, x in zip(self.spec.parameters, u)}

    def batch(self, points, kind: str = "path") -> list[Evaluation]:
        """The evaluations of the unit-box ``points`` (from the history where it has them)."""
        from fem_rod.studies.executors import outcomes

        spec = self.spec
        found: dict[int, Evaluation] = {}
        tasks, pending = [], {}
        for i, u in enumerate(points):
            values = self.values_at(u)
            if kind == "path":
                self.report.asked += 1
            known = self.history.get(values)
            if known is not None:
                found[i] = known
                self.report.reused += 1
                continue
            duplicate = next((j for j, (v, _) in pending.items() if v == values), None)
            if duplicate is not None:
                pending[i] = (values, duplicate)
                continue
            try:
                scene = spec.scene_at(values)
            except SceneError as exc:
                found[i] = self._record(kind, values, PointOutcome("error", "; ".join(exc.problems),
                                                                   finished_at=utc_now()))
                continue
            pending[i] = (values, None)
            tasks.append(((i,), (scene,)))
        if tasks:
            for flat, outcome in outcomes(tasks, self.evaluate, spec.solver, self.names, workers=self.workers,
                                          scheduler=self.scheduler, count=len(tasks)):
                found[flat] = self._record(kind, pending[flat][0], outcome)
        for i, (values, duplicate) in pending.items():
            if duplicate is not None:
                found[i] = found[duplicate]
        return [found[i] for i in range(len(points))]

    def _record(self, kind: str, values: dict[str, float], outcome: PointOutcome) -> Evaluation:
        spec = self.spec
        status, message = outcome.status, outcome.message
        f = outcome.values.get(spec.objective, math.nan)
        constraints = {c.observable: outcome.values.get(c.observable, math.nan) for c in spec.constraints}
        sign = -1.0 if spec.sense == "maximize" else 1.0
        gradient = None
        if status == "completed" and not math.isfinite(f):
            status, message = "failed", f"objective {spec.objective} undefined (NaN) at this point"
        if status == "completed":
            violations = [c.violation(constraints[c.observable]) for c in spec.constraints]
            penalised = sign * f + spec.penalty * sum(v * v for v in violations)
            if not math.isfinite(penalised):
                penalised = FAILED_VALUE
            if spec.gradient:
                gradient = self._gradient(outcome.values, values, sign, violations)
                if gradient is None:
                    status, message, penalised = "failed", "a derivative is undefined (NaN) at this point", FAILED_VALUE
        else:
            penalised = FAILED_VALUE
        unit = [p.unit(values[p.name]) for p in spec.parameters]
        evaluation = Evaluation(len(self.history.evaluations), kind, values, unit, status, message,
                                f if math.isfinite(f) else None,
                                {k: (v if math.isfinite(v) else None) for k, v in constraints.items()},
                                penalised, gradient, outcome.finished_at or utc_now())
        self.history.add(evaluation)
        self.report.computed += 1
        if self.progress:
            self._show(evaluation)
        return evaluation

    def _gradient(self, got: dict, values: dict, sign: float, violations: list[float]) -> Optional[list[float]]:
        """dJ/du from the exact derivatives."""
        spec = self.spec
        out = []
        for p in spec.parameters:
            d = sign * got.get(f"{GRADIENT_PREFIX}{spec.objective}:{p.name}", math.nan)
            for c, v in zip(spec.constraints, violations):
                if v > 0:
                    slope = c.violation_slope(got[c.observable])
                    d += spec.penalty * 2 * v * slope * got.get(f"{GRADIENT_PREFIX}{c.observable}:{p.name}", math.nan)
            d *= p.slope(p.unit(values[p.name]))
            if not math.isfinite(d):
                return None
            out.append(d)
        return out

    def _show(self, e: Evaluation) -> None:
        best = self.history.best()
        shown = ", ".join(f"{k} = {v:.5g}" for k, v in e.parameters.items())
        value = f"{self.spec.objective} = {e.objective:.6g}" if e.objective is not None else e.status
        tail = f"best {best.objective:.6g} (evaluation {best.index})" if best is not None else "no feasible point yet"
        extra = f" [{e.status}: {e.message[:80]}]" if e.status != "completed" else ""
        print(f"optimize {e.index + 1:4d} ({e.kind}): {shown} -> {value}{extra}; {tail}", file=sys.stderr, flush=True)


def run_optimization(spec: OptimizeSpec, output: Path, *, workers: int = 1, scheduler: Optional[str] = None,
                     overwrite: bool = False, progress: bool = True, report: OptimizeReport | None = None,
                     plots: bool = True) -> OptimizeReport:
    """Run (or resume) the optimisation of ``spec`` into the history file ``output``; then the best scene,
    the convergence plot and (two parameters, ``options.landscape``) the landscape."""
    with exclusive(output, "optimisation"):   # two runs on one history would each overwrite the other's
        return _run_optimization(spec, output, workers, scheduler, overwrite, progress, report, plots)


def _run_optimization(spec, output, workers, scheduler, overwrite, progress, report, plots) -> OptimizeReport:
    report = report or OptimizeReport()
    started = wallclock.perf_counter()
    history = History(spec, output, overwrite=overwrite)
    report.history = history
    objective = Objective(spec, history, workers, scheduler, progress, report)
    u0 = np.array([p.unit(p.start) for p in spec.parameters])
    try:
        report.stopped = METHODS[spec.method](spec, objective, u0)
    except BudgetUsed:
        report.stopped = f"budget of {spec.budget} evaluations used"
    if spec.landscape:
        grid = np.linspace(0.0, 1.0, spec.landscape)
        objective.batch([(a, b) for a in grid for b in grid], kind="landscape")
    report.wall_time_s = wallclock.perf_counter() - started
    report.outputs = write_outputs(spec, history, output, plots)
    return report


def _cma(spec: OptimizeSpec, objective: Objective, u0) -> str:
    import cma

    options = {"bounds": [0.0, 1.0], "seed": spec.seed, "verbose": -9, "maxfevals": spec.budget}
    if spec.popsize:
        options["popsize"] = spec.popsize
    if u0.size == 1:
        raise OptimizeSpecError(["method = 'cma': CMA-ES needs at least two parameters (use nelder-mead or "
                                 "powell for one)"], spec.source)
    strategy = cma.CMAEvolutionStrategy(list(u0), spec.sigma0, options)
    used = 0
    while not strategy.stop():
        points = strategy.ask()
        if used + len(points) > spec.budget:
            return f"budget of {spec.budget} evaluations reached (a whole generation needs {len(points)})"
        evaluations = objective.batch(points)
        used += len(points)
        strategy.tell(points, [e.penalised for e in evaluations])
    return "CMA-ES stopped: " + ", ".join(f"{k} = {v}" for k, v in strategy.stop().items())


def _scipy(method: str):
    def run(spec: OptimizeSpec, objective: Objective, u0) -> str:
        from scipy.optimize import minimize

        used = 0

        def fun(u):
            nonlocal used
            if used >= spec.budget:
                raise BudgetUsed
            used += 1
            evaluation = objective.batch([np.clip(u, 0.0, 1.0)])[0]
            if method == "L-BFGS-B":
                gradient = np.zeros(len(u)) if evaluation.gradient is None else np.asarray(evaluation.gradient)
                return evaluation.penalised, gradient
            return evaluation.penalised

        options = {"maxfun": spec.budget} if method == "L-BFGS-B" else {"maxfev": spec.budget}
        if method == "Nelder-Mead":
            options.update(xatol=1e-4, fatol=0.0)
        if method == "Powell":
            options.update(xtol=1e-4, ftol=1e-10)
        result = minimize(fun, u0, method=method, jac=method == "L-BFGS-B", bounds=[(0.0, 1.0)] * len(u0),
                          options=options)
        return f"{method}: {result.message}"
    return run


METHODS = {"cma": _cma, "nelder-mead": _scipy("Nelder-Mead"), "powell": _scipy("Powell"),
           "l-bfgs-b": _scipy("L-BFGS-B")}


# -- outputs -------------------------------------------------------------------------
def write_outputs(spec: OptimizeSpec, history: History, output: Path, plots: bool = True) -> dict[str, str]:
    """The best scene (TOML), the convergence plot and the landscape plot, beside the history file."""
    from fem_rod.scene.text import scene_to_toml

    written = {"history": str(output)}
    best = history.best()
    if best is not None:
        target = output.with_suffix(".best.toml")
        scene = spec.scene_at(best.parameters)
        header = (f"# best of fem-rod optimize {spec.source}: {spec.objective} = {best.objective!r} "
                  f"(evaluation {best.index}); parameters {best.parameters}\n")
        text = header + scene_to_toml(scene)
        atomic_write(target, lambda tmp: tmp.write_text(text))
        written["best_scene"] = str(target)
    if not plots:
        return written
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return written
    path = [e for e in history.evaluations if e.kind == "path"]
    if path:
        fig, ax = plt.subplots(figsize=(6, 4))
        x = [e.index for e in path]
        y = [np.nan if e.objective is None else e.objective for e in path]
        ax.plot(x, y, "o", ms=3, label=spec.objective)
        running, best_so_far = [], None
        for e in path:
            if e.status == "completed" and e.penalised < FAILED_VALUE and (
                    best_so_far is None or e.penalised < best_so_far.penalised):
                best_so_far = e
            running.append(np.nan if best_so_far is None else best_so_far.objective)
        ax.step(x, running, where="post", color="k", label="best so far")
        failed = [e.index for e in path if e.status != "completed"]
        if failed:
            ax.plot(failed, [np.nanmin(y) if np.isfinite(np.nanmin(y)) else 0] * len(failed), "rx", label="failed")
        ax.set_xlabel("evaluation")
        ax.set_ylabel(f"{spec.objective} ({spec.sense})")
        ax.set_title(f"{spec.name}: {spec.method}")
        ax.legend()
        fig.tight_layout()
        target = output.with_suffix(".convergence.png")
        atomic_write(target, lambda tmp: fig.savefig(tmp, format="png", dpi=120))
        plt.close(fig)
        written["convergence_plot"] = str(target)
    landscape = [e for e in history.evaluations if e.kind == "landscape"]
    if spec.landscape and len(spec.parameters) == 2 and landscape:
        a, b = spec.parameters
        n = spec.landscape
        grid = np.linspace(0.0, 1.0, n)
        Z = np.full((n, n), np.nan)
        for i, ua in enumerate(grid):
            for j, ub in enumerate(grid):
                e = history.get({a.name: a.value(ua), b.name: b.value(ub)})
                if e is not None and e.objective is not None:
                    Z[j, i] = e.objective
        fig, ax = plt.subplots(figsize=(6, 5))
        A = [a.value(u) for u in grid]
        B = [b.value(u) for u in grid]
        mesh = ax.contourf(A, B, Z, levels=20)
        fig.colorbar(mesh, label=spec.objective)
        ax.plot([e.parameters[a.name] for e in path], [e.parameters[b.name] for e in path], "w.", ms=4,
                label="evaluations")
        improving, best_so_far = [], None
        for e in path:
            if e.status == "completed" and e.penalised < FAILED_VALUE and (
                    best_so_far is None or e.penalised < best_so_far.penalised):
                best_so_far = e
                improving.append(e)
        ax.plot([e.parameters[a.name] for e in improving], [e.parameters[b.name] for e in improving], "w-", lw=1.2,
                label="best so far")
        if best is not None:
            ax.plot(best.parameters[a.name], best.parameters[b.name], "r*", ms=12, label="best")
        ax.set_xscale("log" if a.scale == "log" else "linear")
        ax.set_yscale("log" if b.scale == "log" else "linear")
        ax.set_xlabel(a.name)
        ax.set_ylabel(b.name)
        ax.legend(loc="best")
        fig.tight_layout()
        target = output.with_suffix(".landscape.png")
        atomic_write(target, lambda tmp: fig.savefig(tmp, format="png", dpi=120))
        plt.close(fig)
        written["landscape_plot"] = str(target)
    return written


__all__ = ["run_optimization", "OptimizeReport", "History", "Evaluation", "measure_with_gradient", "FAILED_VALUE"]
