"""The one time loop: steps a scene with a solver, retries failed steps, records.

Nominal times are ``t_n = n Δt`` (integer-indexed, no float accumulation). A
step whose Newton solve fails is split in two, recursively, up to
``numerics.max_halvings`` times; the next nominal step starts at the full
``Δt`` again (variable-step BDF2 handles the ratio). A final failure, or a
recorded sample that is no state of a rod (a non-finite field, or a section
compressed through zero length, ``1 + ε <= 0``: :func:`check_sample`), stops the
run with :class:`StepFailure`; the result then holds everything recorded up to
that point and says where and why (status ``failed``, never ``completed``).

A static solve (``run.mode = "static"``) is the same loop over the load factor:
``λ_k = k / run.load_steps``, ``k = 1 … load_steps``, handed to ``try_step`` in
place of the time (the solver then drops inertia and damping and scales the
loads by λ, :mod:`fem_rod.physics.ends`); a failed load step is halved in the
same way, and every λ_k is recorded (the trajectory's ``t`` is λ).

Adaptive stepping (``numerics.adaptive``), the policy: the solver reports each
converged step's scaled change from its predictor (the linear extrapolation of
the last two levels), a proxy for the local error. A step with change ``e``
above ``numerics.step_tol`` is undone and retried with ``dt · max(0.3,
0.9 sqrt(tol/e))``; an accepted step proposes the next ``dt`` by the same rule,
capped at twice the step, ``numerics.dt_max`` (default 4 ``numerics.dt``) and
the time left. A Newton failure quarters the step. Below ``numerics.dt_min``
the run fails. Every accepted step is a sample (or every ``output_every``-th),
and the run ends exactly at its duration. A fixed step stays the default, for
convergence studies.

Checkpoints: with ``checkpoint`` a path, the solver state, the samples so far
and the loop position are written there atomically every
``checkpoint_interval_s`` seconds; a later call with the same scene, solver and
path continues from it (``kill -9`` loses at most the last interval), and the
file is removed when the run ends. A checkpoint of another scene or solver is
moved aside (``checkpoint.other-<time>.npz``, with a message), never deleted; a
checkpoint that cannot be written (disk full) is reported once and the run goes on.

Ctrl-C takes effect at the end of the step under way (a second Ctrl-C at once):
the state is saved to the checkpoint, if there is one, and :class:`RunInterrupted`
says where the run stopped; calling again with the same checkpoint resumes.
:func:`stop_at_step_end` does the same for the command line's SIGTERM, also when
SIGINT is ignored (a job started with ``&`` from a script, as batch jobs are).
"""
from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time as wallclock
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from fem_rod.progress import Progress
from fem_rod.scene.model import Scene
from fem_rod.solvers import make_solver
from fem_rod.solvers.base import RodSolver, StepFailure, StepReport
from fem_rod.trajectory import Recorder, Trajectory


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a run between two steps, at ``time`` after ``done`` of ``total`` steps;
    ``checkpoint`` is the file that holds it (None: nothing was saved)."""

    def __init__(self, time: float, done: int, total: int, checkpoint: Optional[Path]):
        super().__init__(f"interrupted at t = {time:.6g}")
        self.time, self.done, self.total, self.checkpoint = time, done, total, checkpoint


_LOOPS_UNDER_WAY: list["_InterruptAtStepEnd"] = []


def stop_at_step_end() -> bool:
    """Ask the time loop under way to stop after its step, as Ctrl-C does; False when no loop runs."""
    if not _LOOPS_UNDER_WAY:
        return False
    _LOOPS_UNDER_WAY[-1]._note(signal.SIGINT, None)
    return True


class _InterruptAtStepEnd:
    """Within the time loop, Ctrl-C is noted and acted on after the step under way (a second one at once)."""

    def __enter__(self) -> "_InterruptAtStepEnd":
        self.requested, self._previous, self._listed = False, None, False
        if threading.current_thread() is threading.main_thread():
            _LOOPS_UNDER_WAY.append(self)
            self._listed = True
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:   # an ignored SIGINT stays ignored
                self._previous = signal.signal(signal.SIGINT, self._note)
        return self

    def _note(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc) -> bool:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self._listed:
            _LOOPS_UNDER_WAY.remove(self)
        return False


@dataclass
class SolveOutcome:
    """How many nonlinear solves ended one way, and the worst scaled residual and full Newton step among them."""

    count: int = 0
    max_residual: float = 0.0
    max_newton_step: float = 0.0

    def add(self, report: StepReport) -> None:
        self.count += 1
        self.max_residual = _worst(self.max_residual, report.residual)
        self.max_newton_step = _worst(self.max_newton_step, report.newton_step)


def _worst(current: float, value: float) -> float:
    """The larger of two magnitudes; NaN (not measured) leaves ``current``, inf wins."""
    return current if math.isnan(value) else max(current, value)


@dataclass
class RunStats:
    setup_time_s: float = 0.0     # building the solver (form compilation, first JIT)
    n_steps: int = 0
    substeps: int = 0
    rejected_steps: int = 0
    newton_iterations: int = 0
    wall_time_s: float = 0.0
    outcomes: dict = field(default_factory=dict)   # reason -> SolveOutcome: how the nonlinear solves ended

    def record(self, report: StepReport) -> None:
        self.substeps += 1
        self.outcomes.setdefault(report.reason, SolveOutcome()).add(report)

    def as_dict(self) -> dict:
        return {**asdict(self), "outcomes": {reason: asdict(o) for reason, o in self.outcomes.items()}}

    @classmethod
    def from_dict(cls, data: dict) -> "RunStats":
        outcomes = {reason: SolveOutcome(**o) for reason, o in data.get("outcomes", {}).items()}
        return cls(**{**{k: v for k, v in data.items() if k not in ("outcomes", "reasons")}, "outcomes": outcomes})


@dataclass
class Result:
    scene: Scene
    solver: str
    trajectory: Trajectory
    stats: RunStats
    status: str = "completed"          # or "failed"
    message: str = ""
    extras: dict = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        return self.status == "completed"


def simulate(scene: Scene, solver: str | RodSolver = "box", progress: bool = False,
             on_step: Optional[Callable[[RodSolver, int], None]] = None, log_steps: bool = False,
             checkpoint: Optional[Path] = None, checkpoint_interval_s: float = 30.0, laws=None) -> Result:
    """Run ``scene`` to its duration; never raises on a solver failure (see ``Result.status``).

    ``log_steps`` prints one line per nonlinear solve (time, step, iterations, reason) to stderr;
    ``checkpoint``: a file to save to and resume from (see the module docstring); ``laws``: force laws
    written in Python, applied implicitly (:class:`fem_rod.physics.user_laws.ForceLaw` or functions
    ``f(r, v, s, t, m[, tau])``; refused before any solve when one is not usable), with ``solver`` a name.
    """
    started = wallclock.perf_counter()
    if laws is not None and not isinstance(solver, str):
        raise ValueError("simulate(laws=...) needs the solver by name; give a built solver its laws with "
                         "make_solver(name, scene, laws=...)")
    rod = make_solver(solver, scene, laws=laws) if isinstance(solver, str) else solver
    setup_time = wallclock.perf_counter() - started
    numerics = scene.numerics
    static = scene.run.mode == "static"
    adaptive = numerics.adaptive and not static
    if static:   # λ_k = k / load_steps exactly (λ = 1 at the end)
        n_steps, output_every, variable = scene.run.load_steps, 1, "λ"
        level = lambda n: n / n_steps  # noqa: E731
    else:
        n_steps, output_every, variable = scene.n_steps, numerics.output_every, "t"
        dt = scene.duration / n_steps
        level = lambda n: n * dt  # noqa: E731
    stats = RunStats(setup_time_s=setup_time)
    saver = _Checkpointer(checkpoint, checkpoint_interval_s, scene, rod.name)
    resumed = saver.load(rod)
    if resumed is None:
        recorder = Recorder(rod.s, n_steps // output_every + 2)
        recorder.record(_sampled(rod))
        position = {"n": 0, "dt": numerics.dt}
    else:
        recorder, position, saved_stats = resumed
        stats = RunStats.from_dict({**saved_stats, "setup_time_s": setup_time})
    status, message = "completed", ""
    bar = Progress(n_steps, f"{scene.name} [{rod.name}]", enabled=progress)
    bar.update(min(position["n"], n_steps))
    interrupt = _InterruptAtStepEnd().__enter__()
    try:
        if adaptive:
            _run_adaptive(rod, scene, recorder, stats, position, saver, bar, log_steps, interrupt)
        else:
            for n in range(position["n"] + 1, n_steps + 1):
                advance(rod, level(n - 1), level(n), numerics.max_halvings, stats, log_steps, variable)
                stats.n_steps = n
                if n % output_every == 0 or n == n_steps:
                    recorder.record(_sampled(rod))
                    check_sample(recorder, variable, rod.time)
                if on_step is not None:
                    on_step(rod, n)
                bar.update(1)
                position["n"] = n
                saver.maybe_save(rod, recorder, position, stats)
                if interrupt.requested:
                    saver.stop(rod, recorder, position, stats, n_steps)
    except StepFailure as failure:
        status = "failed"
        message = str(failure)
    finally:
        interrupt.__exit__()
        bar.close()
    saver.remove()
    stats.newton_iterations = getattr(rod, "newton_iterations", 0)
    stats.wall_time_s = wallclock.perf_counter() - started
    hooks = getattr(rod, "hooks", None)   # Python hooks and controllers are recorded by name
    extras = {"hooks": hooks.hooks.names()} if hooks is not None else {}
    if getattr(rod, "laws", ()):   # user force laws, by name
        extras["laws"] = [law.name for law in rod.laws]
    return Result(scene, rod.name, recorder.trajectory(), stats, status, message, extras)


def check_sample(recorder: Recorder, variable: str, time: float) -> None:
    """Stop the run (:class:`StepFailure`) at a recorded sample that is not a state of a rod
    (:meth:`fem_rod.trajectory.Recorder.last_problem`): what comes after it would be no answer."""
    problem = recorder.last_problem()
    if problem is not None:
        if problem.startswith("non-finite"):   # the result keeps the samples before it, all finite
            recorder.discard_last()
        raise StepFailure(f"{problem} (at {variable} = {time:.6g})", time)


def _sampled(rod: RodSolver):
    """``rod.sample()``, handed to the run's hooks too (they would sample the same level again)."""
    sample = rod.sample()
    hooks = getattr(rod, "hooks", None)
    if hooks is not None:
        hooks.offer(sample, rod.time)
    return sample


ADAPTIVE_SAFETY, ADAPTIVE_SHRINK, ADAPTIVE_GROW = 0.9, 0.3, 2.0


def _run_adaptive(rod: RodSolver, scene: Scene, recorder: Recorder, stats: RunStats, position: dict,
                  saver: "_Checkpointer", bar: Progress, log_steps: bool, interrupt: _InterruptAtStepEnd) -> None:
    """Steps of varying size from ``rod.time`` to the scene's duration (policy: module docstring)."""
    from fem_rod.validation.resolution import largest_step

    numerics = scene.numerics
    t_end = scene.duration
    dt_max = largest_step(scene)   # dt_max, else 4 dt, at most T/8 (fem_rod.validation.resolution)
    dt = min(position["dt"], dt_max)
    accepted = position["n"]
    nominal_steps = bar.total
    while t_end - rod.time > 1e-12 * t_end:
        dt = min(dt, t_end - rod.time)
        if dt < numerics.dt_min:
            raise StepFailure(f"{rod.name} solver: adaptive step {dt:.3g} below dt_min = {numerics.dt_min:g} "
                              f"at t = {rod.time:.6g}", rod.time)
        before = rod.get_state()
        t_new = t_end if t_end - rod.time - dt <= 1e-12 * t_end else rod.time + dt
        report = _try_step(rod, t_new, "t", rod.time)
        stats.record(report)
        if log_steps:
            print(_log_line("t", t_new, dt, report) + f"  change {report.error:.2e}", file=sys.stderr)
        if not report.converged:
            stats.rejected_steps += 1
            dt *= 0.25
            continue
        error = report.error if math.isfinite(report.error) else 0.0
        factor = ADAPTIVE_GROW if error == 0.0 else ADAPTIVE_SAFETY * math.sqrt(numerics.step_tol / error)
        if error > numerics.step_tol:
            rod.set_state(before)
            stats.rejected_steps += 1
            dt *= max(ADAPTIVE_SHRINK, factor)
            continue
        accepted += 1
        stats.n_steps = accepted
        if accepted % numerics.output_every == 0 or t_new >= t_end:
            recorder.record(_sampled(rod))
            check_sample(recorder, "t", rod.time)
        bar.update(max(0, min(nominal_steps, int(rod.time / t_end * nominal_steps)) - bar.done))
        dt = min(dt * min(ADAPTIVE_GROW, max(ADAPTIVE_SHRINK, factor)), dt_max)
        position.update(n=accepted, dt=dt)
        saver.maybe_save(rod, recorder, position, stats)
        if interrupt.requested:
            saver.stop(rod, recorder, position, stats, nominal_steps)


class _Checkpointer:
    """Periodic atomic saves of a run, and their reloading (no file: does nothing)."""

    def __init__(self, path: Optional[Path], interval_s: float, scene: Scene, solver: str):
        from fem_rod.scene.text import scene_to_toml

        self.path = None if path is None else Path(path)
        self.interval_s = interval_s
        self.identity = json.dumps({"scene": scene_to_toml(scene), "solver": solver})
        self._last = wallclock.perf_counter()
        self._warned = False

    def load(self, rod: RodSolver):
        """(recorder, loop position, stats dict) from a matching checkpoint, else None."""
        if self.path is None or not self.path.is_file():
            return None
        try:
            with np.load(self.path, allow_pickle=False) as archive:
                if str(archive["identity"]) != self.identity:
                    aside = self.path.with_name(f"{self.path.stem}.other-{wallclock.strftime('%Y%m%d-%H%M%S')}"
                                                f"{self.path.suffix}")
                    self.path.rename(aside)
                    print(f"fem-rod: checkpoint {self.path} was made by another scene or solver; moved it aside "
                          f"to {aside} (not used, not deleted)", file=sys.stderr)
                    return None
                meta = json.loads(str(archive["meta"]))
                state = {k[len("solver/"):]: archive[k] for k in archive.files if k.startswith("solver/")}
                t = archive["traj/t"]
                fields = {k[len("traj/"):]: archive[k] for k in archive.files
                          if k.startswith("traj/") and k != "traj/t" and k != "traj/s"}
                s = archive["traj/s"]
        except (OSError, KeyError, ValueError, EOFError) as exc:
            print(f"fem-rod: ignoring unreadable checkpoint {self.path} ({exc})", file=sys.stderr)
            return None
        rod.set_state(state)
        recorder = Recorder.resume(Trajectory(s, t, fields), meta["capacity"])
        return recorder, meta["position"], meta["stats"]

    def maybe_save(self, rod: RodSolver, recorder: Recorder, position: dict, stats: RunStats) -> None:
        if self.path is None or wallclock.perf_counter() - self._last < self.interval_s:
            return
        self.save(rod, recorder, position, stats)

    def save(self, rod: RodSolver, recorder: Recorder, position: dict, stats: RunStats) -> None:
        from fem_rod.io.files import atomic_write, write_npz

        traj = recorder.trajectory()
        stats_dict = stats.as_dict()
        arrays = {"identity": np.array(self.identity),
                  "meta": np.array(json.dumps({"position": position, "stats": stats_dict,
                                               "capacity": recorder.capacity})),
                  "traj/t": traj.t, "traj/s": traj.s}
        arrays.update({f"traj/{name}": values for name, values in traj.fields.items()})
        arrays.update({f"solver/{name}": np.asarray(value) for name, value in rod.get_state().items()})

        try:
            atomic_write(self.path, lambda tmp: write_npz(tmp, arrays))
        except OSError as exc:   # a full disk must not end a run that can still finish
            if not self._warned:
                print(f"fem-rod: could not write the checkpoint {self.path} ({exc.strerror or exc}); the run goes "
                      "on, but a stop now would resume from the last checkpoint saved, if any", file=sys.stderr)
                self._warned = True
            self._last = wallclock.perf_counter()
            return False
        self._last = wallclock.perf_counter()
        return True

    def stop(self, rod: RodSolver, recorder: Recorder, position: dict, stats: RunStats, total: int) -> None:
        """Ctrl-C between steps: save where the run is (with a checkpoint file) and raise RunInterrupted."""
        saved = self.path is not None and self.save(rod, recorder, position, stats)
        raise RunInterrupted(rod.time, position["n"], total, self.path if saved else None)

    def remove(self) -> None:
        if self.path is not None and self.path.is_file():
            self.path.unlink()


def advance(rod: RodSolver, t_start: float, t_end: float, halvings_left: int, stats: RunStats,
            log_steps: bool = False, variable: str = "t") -> None:
    """One step from ``t_start`` to ``t_end`` (time, or load factor λ), halved on failure (module docstring).

    Raises :class:`StepFailure` when the step still fails after ``halvings_left`` halvings.
    """
    report = _try_step(rod, t_end, variable, t_start)
    stats.record(report)
    if log_steps:
        print(_log_line(variable, t_end, t_end - t_start, report), file=sys.stderr)
    if report.converged:
        return
    stats.rejected_steps += 1
    if halvings_left == 0:
        raise StepFailure(
            f"{rod.name} solver failed at {variable} = {t_start:.6g} with step {t_end - t_start:.3g} after the "
            f"allowed step halvings: {report.reason} (scaled residual {report.residual:.3g}, Newton step "
            f"{report.newton_step:.3g})", t_start, report)
    t_mid = 0.5 * (t_start + t_end)
    advance(rod, t_start, t_mid, halvings_left - 1, stats, log_steps, variable)
    advance(rod, t_mid, t_end, halvings_left - 1, stats, log_steps, variable)


def _try_step(rod: RodSolver, t_new: float, variable: str, t_start: float) -> StepReport:
    """``rod.try_step(t_new)``; a division by zero or an overflow inside the solve is the scene's (values
    beyond what the discrete equations hold), not a bug: a :class:`StepFailure` (exit code 3)."""
    try:
        return rod.try_step(t_new)
    except ArithmeticError as exc:
        raise StepFailure(f"{rod.name} solver failed at {variable} = {t_start:.6g}: {type(exc).__name__} in the "
                          f"solve ({exc}); the scene's values are beyond what the discrete equations can hold",
                          t_start) from None


def _log_line(variable: str, value: float, step: float, report: StepReport) -> str:
    """One ``--log-steps`` line: where, how big, how many iterations, how it ended and its two numbers."""
    return (f"{variable} = {value:.6f}  d{variable} = {step:.3e}  {report.iterations:2d} iterations  {report.reason}  "
            f"residual {report.residual:.2e}  Newton step {report.newton_step:.2e}")
