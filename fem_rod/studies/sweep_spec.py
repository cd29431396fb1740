"""The sweep spec: a scene, a solver, fixed overrides and the axes of a grid (issue 5).

A spec is a TOML file; paths in it are relative to the file::

    scene = "../scenes/nominal.toml"     # required
    output = "../../out/sweeps/x.nc"     # required; the netCDF file the results grow in
    solver = "box"                       # box | fem (default box)
    protocol = "finite"                  # run.protocol, docs/theory/steady_states.md#theory-steady-states (default: the scene's; or an axis)
    continuation = "alpha"               # steady points: follow the limit cycle along this axis
    observables = ["stride", "efficiency"]   # default: every numeric output of report.summary()
    description = "free text"

    [set]                                # fixed overrides: any `--set` name or dotted key
    kappa1 = 0.0
    periods = 20

    [axes.alpha]                         # one table per axis; their order is the array's
    start = 1e-2                         # dimension order
    stop = 1e2
    num = 20
    scale = "log"                        # linear | log (log: geometric spacing, exact ends)

    [axes.kappa1]
    values = [0.0, 0.5, 1.0]             # or an explicit list (numbers, strings or booleans)

Axis names are override names (:data:`fem_rod.scene.GROUP_ALIASES` or dotted
keys such as ``"numerics.N"``, quoted in the table header). Validation runs in
two passes before anything is simulated, and reports the problems it finds as
a :class:`SweepSpecError` (a :class:`~fem_rod.scene.SceneError`), one line per
fault naming the field and what is allowed: first the spec's own structure, the
pydantic model :class:`SweepSpecModel` (an axis whose values repeat, ``values =
[1, 1]`` or ``start = stop`` with ``num > 1``, is refused: it would compute one
point several times), then the scenes. The scene with the fixed overrides is
built, then one scene per axis value (so a misspelt axis name or an out-of-range
value is blamed on its axis), then grid points.

Scale: validation costs about 0.6 ms per scene, so it is bounded. An axis of up
to :data:`CHECK_EVERY_VALUE` values has every value checked, a longer one its two
ends and :data:`CHECK_EVERY_VALUE` values spread between them (a field's allowed
range is an interval, so the ends decide it). A grid of up to
:data:`CHECK_EVERY_POINT` points has every point's scene checked; a larger one
its corners and :data:`CHECK_EVERY_POINT` points spread over it. The scenes of
grid points are never all held: :attr:`SweepSpec.scenes` builds each one when
asked (:class:`PointScenes`), fully validated, so a point that no check reached
and that two axes together make invalid is recorded as an ``error`` with the
reason when its turn comes, never run. ``fem-rod sweep --dry-run`` of a
million-point spec so answers in seconds in bounded memory.
"""
from __future__ import annotations

import math
import os
import tomllib
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Optional, Union

import numpy as np
import tomli_w
from pydantic import AfterValidator, Field, PlainValidator, model_validator

from fem_rod.scene import GROUP_ALIASES, SceneError

from fem_rod.io.scenes import load_scene
from fem_rod.scene.errors import is_number
from fem_rod.scene.model import Run, Scene, StrictModel
from fem_rod.scene.schema_errors import one_of, validated
from fem_rod.solvers import SOLVERS
from fem_rod.studies.point import OBSERVABLES, OUTPUT_OBSERVABLES

PROTOCOLS = typing.get_args(Run.model_fields["protocol"].annotation)
PROTOCOL_TARGET = ("run", "protocol")
PROTOCOL_NAMES = ("protocol", "run.protocol")   # the names an axis may give run.protocol
ALWAYS_KEPT = ("status", "message")   # every sweep file has these; naming them is allowed, not needed
MAX_POINTS = 1_000_000
SHOWN_POINT_ERRORS = 5
CHECK_EVERY_VALUE = 1000   # axes longer than this have their ends and this many values checked
CHECK_EVERY_POINT = 2000   # grids larger than this have their corners and this many points checked


class SweepSpecError(SceneError):
    """An invalid sweep spec; ``problems`` holds one readable line per fault."""


def _finite_number(value: Any) -> Any:
    if not is_number(value) or not math.isfinite(value):
        raise ValueError("must be a finite number")
    return value


def _not_a_table(value: Any) -> Any:
    if isinstance(value, Mapping):
        raise ValueError('must be a value, not a table (use a dotted key such as "body.EA" = 1e8)')
    return value


def _one_kind(values: list) -> list:
    kinds = {"number" if is_number(v) else type(v) for v in values}   # a bool is not a number
    if len(kinds) > 1 or not kinds <= {"number", bool, str}:
        raise ValueError("must all be numbers, all strings or all booleans")
    if kinds == {"number"} and not all(math.isfinite(v) for v in values):
        raise ValueError("must be finite numbers")
    return values


def _once_each(values: list) -> list:
    if len(set(values)) != len(values):
        raise ValueError("contains duplicates; give each once")
    return values


# A finite int or float kept as given (an axis from 11 to 51 stays integer, for N); a bool is no number.
Number = Annotated[Union[int, float], PlainValidator(_finite_number)]
Scale = Literal["linear", "log"]
Solver = Literal[tuple(SOLVERS)]
Protocol = Literal[PROTOCOLS]
Observable = Annotated[str, AfterValidator(one_of(OBSERVABLES + ALWAYS_KEPT, "an observable"))]
Override = Annotated[Any, AfterValidator(_not_a_table)]
GridValues = Annotated[list[Any], Field(min_length=1), AfterValidator(_one_kind), AfterValidator(_once_each)]


class AxisTable(StrictModel):
    """One ``[axes.NAME]`` table: ``values = [...]``, or ``start``, ``stop``, ``num`` spaced by ``scale``."""

    values: Optional[GridValues] = None
    start: Optional[Number] = None
    stop: Optional[Number] = None
    num: Optional[int] = Field(None, ge=1, le=MAX_POINTS)
    scale: Optional[Scale] = None

    @model_validator(mode="after")
    def _values_or_range(self) -> "AxisTable":
        ranged = {"start": self.start, "stop": self.stop, "num": self.num}
        if self.values is not None and any(v is not None for v in ranged.values()):
            raise ValueError("give either values or start, stop, num, not both")
        missing = [key for key, value in ranged.items() if value is None]
        if self.values is None and missing:
            raise ValueError(f"needs values = [...] or all of start, stop, num (missing: {', '.join(missing)})")
        ends = self.values if self.values is not None else (self.start, self.stop)
        if self.scale == "log" and not all(is_number(v) and v > 0 for v in ends):
            raise ValueError("a log axis needs positive numbers")
        repeated = len(self.grid) - len(set(self.grid))
        if repeated:
            raise ValueError(f"start, stop and num give repeated values ({repeated} of {self.num}), so the same "
                             "point would be computed more than once; each grid value must be unique (start = stop "
                             "needs num = 1)")
        return self

    @cached_property
    def grid(self) -> tuple:
        """The values of the axis: the list (all floats if any is), or start to stop spaced by scale."""
        if self.values is not None:
            if any(isinstance(v, float) for v in self.values):
                return tuple(float(v) for v in self.values)   # [0, 0.5, 1] is a float axis
            return tuple(self.values)
        spacing = np.geomspace if self.scale == "log" else np.linspace
        values = [float(v) for v in spacing(self.start, self.stop, self.num)]
        if isinstance(self.start, int) and isinstance(self.stop, int) and all(v.is_integer() for v in values):
            return tuple(int(v) for v in values)   # e.g. N from 11 to 51 in 5 steps
        return tuple(values)


class SweepSpecModel(StrictModel):
    """A sweep spec as written (the module docstring), field by field; :func:`_agreement_problems`
    checks what the fields say together."""

    scene: str = Field(min_length=1)
    output: str = Field(min_length=1)
    solver: Solver = "box"
    protocol: Optional[Protocol] = None
    continuation: Optional[str] = None
    observables: Optional[Annotated[list[Observable], AfterValidator(_once_each)]] = None
    description: str = ""
    set: dict[str, Override] = {}
    axes: dict[str, AxisTable] = Field(min_length=1)


def _agreement_problems(spec: SweepSpecModel) -> list[str]:
    """Two names for one scene value, a continuation or an observable that is not (or is) an axis, the size."""
    problems = []
    owners: dict[tuple[str, ...], str] = {}
    named = [(f"set.{name}", name) for name in spec.set] + [(f"axes.{name}", name) for name in spec.axes]
    for where, name in named + ([("protocol", "protocol")] if spec.protocol is not None else []):
        target = GROUP_ALIASES.get(name, tuple(name.split(".")))
        if target in owners:   # alpha and body.alpha would silently fight
            problems.append(f"{where} sets {'.'.join(target)}, which {owners[target]} already sets; give it once")
        owners.setdefault(target, where)
    if spec.continuation is not None and spec.continuation not in spec.axes:
        problems.append(f"continuation = {spec.continuation!r}: must name one of the axes ({', '.join(spec.axes)})")
    problems += [f"observables: {name!r} is also an axis; its values are the axis coordinate"
                 for name in spec.observables or () if name in spec.axes]
    size = math.prod(len(table.grid) for table in spec.axes.values())
    if size > MAX_POINTS:
        problems.append(f"axes: the grid has {size} points; at most {MAX_POINTS} are allowed")
    return problems


@dataclass(frozen=True)
class Axis:
    """One dimension of the grid: an override name and its values (``scale`` is "linear", "log" or "list")."""

    name: str
    values: tuple
    scale: str

    def describe(self) -> str:
        first, last = _short(self.values[0]), _short(self.values[-1])
        shown = f"{first} … {last}" if len(self.values) > 1 else first
        return f"{self.name}: {len(self.values)} values ({self.scale}), {shown}"


class PointScenes(Sequence):
    """The scene of every grid point in C order, each built (and validated) when it is asked for."""

    def __init__(self, raw: dict, fixed_texts: list[str], axes: tuple[Axis, ...], source: str):
        self._raw, self._fixed, self._axes, self._source = raw, list(fixed_texts), axes, source
        self._shape = tuple(len(axis.values) for axis in axes)

    def __len__(self) -> int:
        return math.prod(self._shape)

    def __getitem__(self, flat: int) -> Scene:
        if not isinstance(flat, (int, np.integer)):
            raise TypeError("grid points are indexed by their flat index")
        if not -len(self) <= flat < len(self):
            raise IndexError(f"grid point {flat} out of range (the grid has {len(self)} points)")
        return load_scene(self._raw, self.overrides(int(flat) % len(self)))

    def overrides(self, flat: int) -> list[str]:
        index = np.unravel_index(flat, self._shape)
        return self._fixed + [override_text(axis.name, axis.values[i]) for axis, i in zip(self._axes, index)]

    def problems(self, flat: int) -> list[str]:
        """Why grid point ``flat`` is invalid (empty when its scene builds)."""
        try:
            self[flat]
        except SceneError as exc:
            return exc.problems
        return []


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base scene, the axes and the scenes of the grid points (C order, built lazily)."""

    name: str
    description: str
    source: str
    scene_path: Path
    solver: str
    protocol: str
    fixed: dict[str, Any]
    axes: tuple[Axis, ...]
    observables: tuple[str, ...]
    output: Path
    base_scene: Scene
    scenes: PointScenes
    continuation: Optional[str] = None   # steady protocol: follow cycles along this axis
    checked: str = ""                    # what validation covered, e.g. "every point" (shown by --dry-run)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(axis.values) for axis in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def index(self, flat: int) -> tuple[int, ...]:
        return tuple(int(i) for i in np.unravel_index(flat, self.shape))

    def coordinates(self, flat: int) -> dict[str, Any]:
        return {axis.name: axis.values[i] for axis, i in zip(self.axes, self.index(flat))}

    def label(self, flat: int) -> str:
        return ", ".join(f"{name}={_short(value)}" for name, value in self.coordinates(flat).items())

    def point_protocol(self, flat: int) -> str:
        """The measurement protocol of grid point ``flat`` (``protocol`` may be an axis)."""
        coordinates = self.coordinates(flat)
        for name in PROTOCOL_NAMES:
            if name in coordinates:
                return coordinates[name]
        return self.base_scene.run.protocol

    def tasks(self, flats: list[int]) -> list[tuple[int, ...]]:
        """Units of work covering ``flats``: single points, or whole continuation chains.

        A chain runs along the continuation axis (ascending index) at fixed other
        coordinates; a chain with any point in ``flats`` is computed whole, so its
        values never depend on where an earlier run stopped. Only steady points
        chain; with ``protocol`` as an axis the finite points run one by one.
        """
        if self.continuation is None:
            return [(flat,) for flat in flats]
        axis = [a.name for a in self.axes].index(self.continuation)
        wanted = set(flats)
        singles = [(flat,) for flat in flats if self.point_protocol(flat) != "steady"]
        chains: dict[tuple, list[int]] = {}
        for flat in range(self.size):
            if self.point_protocol(flat) == "steady":
                index = self.index(flat)
                chains.setdefault(index[:axis] + index[axis + 1:], []).append(flat)
        return singles + [tuple(sorted(chain, key=lambda f: self.index(f)[axis])) for chain in chains.values()
                          if wanted.intersection(chain)]

    def fixed_overrides(self) -> list[str]:
        return [override_text(name, value) for name, value in self.fixed.items()]

    def overrides(self, flat: int) -> list[str]:
        """The ``--set`` strings that turn the scene file into grid point ``flat``."""
        return self.fixed_overrides() + [override_text(n, v) for n, v in self.coordinates(flat).items()]


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file (see the module docstring for the format)."""
    path = Path(path)
    data = read_spec(path, "sweep spec", SweepSpecError)
    return sweep_spec_from_dict(data, path.parent, name=path.stem, source=str(path))


def read_spec(path: Path, what: str, error: type[SceneError]) -> dict:
    """The TOML table of a spec file; ``error`` naming the path and the fault (unreadable, not UTF-8, not TOML)."""
    from fem_rod.io.files import InputFileError, read_text

    try:
        return tomllib.loads(read_text(path, what))
    except InputFileError as exc:
        raise error([exc.reason], str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise error([f"not valid TOML: {exc}"], str(path)) from None


def sweep_spec_from_dict(data: Mapping[str, Any], base_dir: str | Path = ".", name: str = "sweep",
                         source: str = "sweep spec") -> SweepSpec:
    """Validate a spec given as a dict; relative paths are taken from ``base_dir``."""
    base_dir = Path(base_dir)
    spec = validated(SweepSpecModel, data, source, SweepSpecError)
    problems = _agreement_problems(spec)
    if problems:
        raise SweepSpecError(problems, source)
    axes = tuple(Axis(axis_name, table.grid, table.scale or ("linear" if table.values is None else "list"))
                 for axis_name, table in spec.axes.items())
    fixed = dict(spec.set)
    if spec.protocol is not None:
        fixed["protocol"] = spec.protocol
    scene_path = Path(os.path.normpath(base_dir / spec.scene))
    base_scene, scenes, checked = _build_scenes(scene_path, fixed, axes, source)
    protocol_axes = [a for a in axes if PROTOCOL_TARGET == GROUP_ALIASES.get(a.name, tuple(a.name.split(".")))]
    protocol = "varies (axis)" if protocol_axes else base_scene.run.protocol
    observables = spec.observables
    if observables is None:
        observables = [o for o in OUTPUT_OBSERVABLES if o not in spec.axes]
    protocols = set(protocol_axes[0].values) if protocol_axes else {base_scene.run.protocol}
    if spec.continuation is not None and "steady" not in protocols:
        raise SweepSpecError([f"continuation = {spec.continuation!r}: needs protocol = 'steady' (it follows limit "
                              "cycles from one point to the next; with a protocol axis, the steady points)"],
                             source)
    return SweepSpec(
        name=name, description=spec.description, source=source, scene_path=scene_path, solver=spec.solver,
        protocol=protocol, fixed=fixed, axes=axes, observables=tuple(o for o in observables if o not in ALWAYS_KEPT),
        output=Path(os.path.normpath(base_dir / spec.output)), base_scene=base_scene, scenes=scenes,
        continuation=spec.continuation, checked=checked)


def override_text(name: str, value: Any) -> str:
    """``NAME=VALUE`` with VALUE as TOML, so :func:`fem_rod.io.scenes.load_scene` reads back the exact value."""
    return f"{name}={tomli_w.dumps({'v': value})[len('v = '):].strip()}"


def axis_values(table: Mapping[str, Any]) -> tuple:
    """The values of an axis table (a dict as in the spec): its ``values`` list, or ``start``/``stop``/``num``
    spaced by ``scale``."""
    return AxisTable.model_construct(**table).grid


# --- pass 2: the scenes ---------------------------------------------------------------------------

def _build_scenes(scene_path: Path, fixed: dict[str, Any], axes: tuple[Axis, ...],
                  source: str) -> tuple[Scene, PointScenes, str]:
    from fem_rod.io.scenes import read_scene_file

    fixed_texts = [override_text(name, value) for name, value in fixed.items()]
    try:
        base_scene = load_scene(scene_path, fixed_texts)
    except SceneError as exc:
        where = "scene" if not fixed else "scene with [set]"
        raise SweepSpecError([f"{where} ({scene_path}): {p}" for p in exc.problems], source) from None
    raw = read_scene_file(scene_path)
    problems = []
    for axis in axes:
        values_by_problem: dict[str, list] = {}
        checked = _spread(len(axis.values), CHECK_EVERY_VALUE)
        for i in checked:
            value = axis.values[i]
            try:
                load_scene(raw, fixed_texts + [override_text(axis.name, value)])
            except SceneError as exc:
                for problem in exc.problems:
                    values_by_problem.setdefault(problem, []).append(value)
        for problem, values in values_by_problem.items():
            # A misspelt name fails the same way for every value: say it once.
            which = ("(every value)" if len(values) == len(checked) > 1
                     else "= " + ", ".join(_short(v) for v in values[:SHOWN_POINT_ERRORS])
                     + (f" and {len(values) - SHOWN_POINT_ERRORS} more" if len(values) > SHOWN_POINT_ERRORS else ""))
            problems.append(f"axes.{axis.name} {which}: {problem}")
    if problems:
        raise SweepSpecError(problems, source)
    scenes = PointScenes(raw, fixed_texts, axes, source)
    shape = tuple(len(axis.values) for axis in axes)
    size = math.prod(shape)
    if size <= CHECK_EVERY_POINT:
        flats, checked = range(size), "every point"
    else:
        corners = {int(np.ravel_multi_index(tuple(0 if not bit else n - 1 for bit, n in zip(bits, shape)), shape))
                   for bits in np.ndindex(*(2,) * len(shape))}
        flats = sorted(corners | set(_spread(size, CHECK_EVERY_POINT)))
        longest = max(len(axis.values) for axis in axes)
        values = "every axis value" if longest <= CHECK_EVERY_VALUE else \
            f"the ends and {CHECK_EVERY_VALUE} values of each axis"
        checked = (f"{values} and {len(flats)} of the {size} points (the corners and points spread over the grid); "
                   "every other point's scene is checked when it is built, just before it runs")
    failures = []
    for flat in flats:
        point_problems = scenes.problems(flat)
        if point_problems:
            label = ", ".join(f"{axis.name}={_short(axis.values[i])}"
                              for axis, i in zip(axes, np.unravel_index(flat, shape)))
            failures.append(f"point ({label}): {'; '.join(point_problems)}")
    if failures:
        shown = failures[:SHOWN_POINT_ERRORS]
        if len(failures) > len(shown):
            shown.append(f"... and {len(failures) - len(shown)} more invalid grid points")
        raise SweepSpecError(shown, source)
    return base_scene, scenes, checked


def _spread(count: int, most: int) -> list[int]:
    """Every index below ``count``, or the two ends and ``most`` indices spread evenly between them."""
    if count <= most:
        return list(range(count))
    return sorted(set(np.linspace(0, count - 1, most + 2).round().astype(int).tolist()))



def _short(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)
