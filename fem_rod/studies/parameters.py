"""Continuous parameters of a scene, by name: what ``fem-rod optimize`` varies and ``--sensitivities``
differentiates (docs/sensitivities.md, docs/optimisation.md).

A parameter is named as ``--set`` names a value (:mod:`fem_rod.scene.loader`):

* a short name, a dimensionless group of docs/theory/rod.md#theory-groups: ``alpha``, ``EI``, ``EA``, ``GJ``, ``Q``,
  ``n_w``, ``kappa1``, ``kappa2``, ``eps_v`` (the numerics names ``N``, ``dt``, ``scheme``,
  ``periods``, ``protocol``, ``dim`` are not continuous parameters of a limit cycle);
* a dotted key of a numeric field, ``body.alpha_axial``, ``actuation.phase``, with ``[i]`` for
  an item of a list, ``loads.gravity[1]``, ``ends.head.force[0]``;
* an envelope knot, ``actuation.envelope[k]`` (or ``envelope[k]``): the amplitude factor of
  knot ``k`` (its position along the body stays; ``actuation.envelope[k][0]`` names the position).

Sensitivities are taken with respect to the dimensionless scene (docs/theory/rod.md#theory-units): a dotted key
is a field of the dimensionless scene, so in an SI scene file only the short names (and the
envelope, which is a factor) are accepted there. ``fem-rod optimize`` applies values through
``--set`` (so a dotted key of an SI file is in the file's units, :func:`override_texts`).

:meth:`SceneParameter.set` builds the scene with a new value by ``model_copy``, without
validation, so that a central difference may step just outside a bound (``κ1 = 0 - σ``:
the laws are smooth there); every other use goes through :func:`fem_rod.io.scenes.load_scene`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Iterable

from pydantic import BaseModel

from fem_rod.scene.loader import GROUP_ALIASES, SceneError
from fem_rod.scene.model import Scene

# Sections whose numeric fields shape the limit cycle; numerics, run, initial state and scales do not.
CONTINUOUS_SECTIONS = ("body", "ground", "actuation", "ends", "loads")
DISCRETE_NAMES = ("N", "dt", "scheme", "periods", "protocol", "dim")
CONTINUOUS_NAMES = tuple(name for name in GROUP_ALIASES if name not in DISCRETE_NAMES)
_ITEM = re.compile(r"\[(\d+)\]")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*(\[\d+\])*$")


@dataclass(frozen=True)
class SceneParameter:
    """A numeric value of the dimensionless scene: ``path`` of field names and list indices."""

    name: str
    path: tuple

    @property
    def is_knot(self) -> bool:
        return len(self.path) >= 3 and self.path[:2] == ("actuation", "envelope")

    def value(self, scene: Scene) -> float:
        node: Any = scene
        for key in self.path:
            node = node[key] if isinstance(key, int) else getattr(node, key)
        if key == "kappa1" and node is None:   # the default friction ratio
            return 0.0
        return float(node)

    def set(self, scene: Scene, value: float) -> Scene:
        """``scene`` with this parameter at ``value``, copied without validation (module docstring)."""
        return _replaced(scene, self.path, float(value))


def resolve_parameter(name: str, scene: Scene) -> SceneParameter:
    """The parameter ``name`` of ``scene``, or a :class:`SceneError` saying what is wrong and what is allowed."""
    where = f"parameter {name!r}"
    if not isinstance(name, str) or not _NAME.match(name):
        raise SceneError([f"{where}: not a name; use a short name ({', '.join(CONTINUOUS_NAMES)}), a dotted key "
                          "such as body.alpha_axial, or an envelope knot actuation.envelope[k]"], "parameters")
    if name in DISCRETE_NAMES:
        raise SceneError([f"{where}: not a continuous parameter of the limit cycle (a numerics or run setting); "
                          f"allowed short names: {', '.join(CONTINUOUS_NAMES)}"], "parameters")
    if "." not in name and name not in GROUP_ALIASES and _knot_of(name) is None:
        raise SceneError([f"{where}: unknown short name; allowed: {', '.join(CONTINUOUS_NAMES)}, or a dotted key "
                          "(body.alpha_axial), or an envelope knot actuation.envelope[k]"], "parameters")
    path = _path_of(name, scene)
    if path[0] not in CONTINUOUS_SECTIONS:
        raise SceneError([f"{where}: [{path[0]}] holds no physical parameter of the cycle; use a field of "
                          f"{', '.join(CONTINUOUS_SECTIONS)}"], "parameters")
    if scene.scales.units == "SI" and name not in GROUP_ALIASES and path[:2] != ("actuation", "envelope"):
        raise SceneError([f"{where}: a dotted key of an SI scene is in the file's units, and derivatives are "
                          f"taken in the dimensionless groups; use a short name ({', '.join(CONTINUOUS_NAMES)})"],
                         "parameters")
    parameter = SceneParameter(name, path)
    try:
        value = parameter.value(scene)
    except (AttributeError, IndexError, TypeError, ValueError):
        value = None
    if value is None or not math.isfinite(value) or isinstance(_raw(scene, path), bool):
        raise SceneError([f"{where}: {'.'.join(map(str, path))} is not a number of this scene "
                          f"({_describe(scene, path)})"], "parameters")
    if name == "kappa1" and scene.ground.kappa1_forward is not None:
        raise SceneError([f"{where}: this scene's ground has directional friction; name kappa1_forward or "
                          "kappa1_backward (ground.kappa1_forward)"], "parameters")
    return parameter


def resolve_parameters(names: Iterable[str], scene: Scene) -> list[SceneParameter]:
    """Every name resolved; all problems reported at once, and a name given twice is one of them."""
    names = list(names)
    problems, parameters = [], []
    for name in names:
        try:
            parameters.append(resolve_parameter(name, scene))
        except SceneError as exc:
            problems += exc.problems
    paths = [p.path for p in parameters]
    for index, parameter in enumerate(parameters):
        if parameter.path in paths[:index]:
            problems.append(f"parameter {parameter.name!r}: names {'.'.join(map(str, parameter.path))} again")
    if not names:
        problems.append("no parameters given")
    if problems:
        raise SceneError(problems, "parameters")
    return parameters


def override_texts(assignments: dict[str, float], base: Scene) -> list[str]:
    """``--set`` texts that give each named parameter its value (envelope knots merged into one list)."""
    from fem_rod.studies.sweep_spec import override_text

    texts, envelope = [], None
    for name, value in assignments.items():
        knot = _knot_of(name)
        if knot is None:
            texts.append(override_text(name, float(value)))
            continue
        if envelope is None:
            if base.actuation is None or base.actuation.envelope is None:
                raise SceneError([f"parameter {name!r}: the scene has no actuation.envelope"], "parameters")
            envelope = [list(map(float, k)) for k in base.actuation.envelope]
        index, component = knot
        envelope[index][component] = float(value)
    if envelope is not None:
        texts.append(override_text("actuation.envelope", envelope))
    return texts


def _knot_of(name: str):
    """(knot index, component) of an envelope-knot name, else None."""
    match = re.fullmatch(r"(?:actuation\.)?envelope\[(\d+)\](?:\[([01])\])?", name)
    if match is None:
        return None
    return int(match.group(1)), int(match.group(2)) if match.group(2) is not None else 1


def _path_of(name: str, scene: Scene) -> tuple:
    if name in GROUP_ALIASES:
        return GROUP_ALIASES[name]
    knot = _knot_of(name)
    if knot is not None:
        return ("actuation", "envelope", *knot)
    head = _ITEM.split(name, maxsplit=1)[0]
    indices = tuple(int(i) for i in _ITEM.findall(name))
    return tuple(head.split(".")) + indices


def _raw(scene: Scene, path: tuple):
    node: Any = scene
    for key in path:
        node = node[key] if isinstance(key, int) else getattr(node, key)
    return node


def _describe(scene: Scene, path: tuple) -> str:
    node: Any = scene
    for depth, key in enumerate(path):
        label = ".".join(map(str, path[:depth + 1]))
        if node is None:
            return f"the scene has no [{'.'.join(map(str, path[:depth]))}]"
        if isinstance(key, int):
            if not isinstance(node, list) or not -len(node) <= key < len(node):
                return f"{'.'.join(map(str, path[:depth]))} has no item {key}"
            node = node[key]
        else:
            if not isinstance(node, BaseModel) or key not in type(node).model_fields:
                allowed = list(type(node).model_fields) if isinstance(node, BaseModel) else []
                return f"no field {label}" + (f"; fields there: {', '.join(allowed)}" if allowed else "")
            node = getattr(node, key)
    return f"{'.'.join(map(str, path))} = {node!r}"


def _replaced(node: Any, path: tuple, value: float):
    key, rest = path[0], path[1:]
    if isinstance(node, list):
        items = list(node)
        items[key] = value if not rest else _replaced(items[key], rest, value)
        return items
    child = getattr(node, key)
    return node.model_copy(update={key: value if not rest else _replaced(child, rest, value)})


__all__ = ["SceneParameter", "resolve_parameter", "resolve_parameters", "override_texts", "CONTINUOUS_NAMES",
           "DISCRETE_NAMES"]
