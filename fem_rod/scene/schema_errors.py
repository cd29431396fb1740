"""Pydantic validation errors told as one readable line per fault.

Its one job: a line names the field by its dotted path, the value given, what is wrong and what
is allowed (the field's range or its values), and for an unknown key the allowed keys and the
closest one ("did you mean 'x'?"). The scene loader adds its SI wording on top; the sweep and
optimisation specs use it as it is.
"""
from __future__ import annotations

import math
import types
import typing
from typing import Any, Callable, Iterable, Mapping

import annotated_types
from pydantic import BaseModel, ValidationError

from fem_rod.scene.errors import SceneError, suggest


def validated(model: type[BaseModel], data: Any, source: str, error: type[SceneError] = SceneError):
    """``model`` from ``data``, or ``error`` whose problems explain every fault (:func:`explain`)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise error([explain(model, err) for err in exc.errors()], source) from None


def one_of(allowed: Iterable[str], what: str) -> Callable[[str], str]:
    """A validator of a name that must be one of ``allowed`` (an ``AfterValidator``): the fault
    lists them and suggests the closest, as for an unknown key."""
    allowed = tuple(allowed)

    def check(name: str) -> str:
        if name not in allowed:
            raise ValueError(f"not {what}{suggest(name, allowed)}; allowed: {', '.join(allowed)}")
        return name
    return check


def explain(model: type[BaseModel], err: Mapping[str, Any], unit: str = "") -> str:
    """One line for one error of ``model.model_validate``; ``unit`` is the field's unit, if it has one."""
    loc = tuple(str(p) for p in err["loc"] if p != "[key]")   # "[key]": the fault is a table's key itself
    where = ".".join(loc) or "(top level)"
    kind = err["type"]
    given = err.get("input")
    if kind == "extra_forbidden":
        parent = model_at(model, loc[:-1])
        return unknown_key(loc, list(parent.model_fields) if parent is not None else [])
    if kind == "missing":
        return f"{where}: required value is missing"
    bounds = bounds_text(model, loc)
    if unit and bounds.endswith(")"):
        bounds = f"{bounds[:-1]} {unit})"
    unit_text = f" {unit}" if unit else ""
    if kind == "finite_number" or (isinstance(given, float) and not math.isfinite(given)):
        return f"{where} = {given!r}{unit_text}: must be a finite number{bounds}"
    shown = f" = {given!r}{unit_text}" if loc and (not isinstance(given, (dict, list)) or len(repr(given)) < 60) \
        else ""
    message = err["msg"]
    if message.startswith("Value error, "):
        message = message[len("Value error, "):]
    return f"{where}{shown}: {message}{bounds}"


def unknown_key(loc: tuple[str, ...], allowed: list[str]) -> str:
    """The line for a key ``loc`` that its section does not have, with the ``allowed`` keys."""
    section = ".".join(loc[:-1]) or "the top level"
    return f"unknown key {loc[-1]!r} in [{section}]{suggest(loc[-1], allowed)}; allowed keys: {', '.join(allowed)}"


def model_at(model: type[BaseModel], loc: tuple[str, ...]):
    """The model of the section at ``loc`` (list indices and table keys stepped over), or None."""
    current: Any = model
    keyed = False   # the last field was a table of models by name: this part is a name
    for part in loc:
        if keyed or part.isdigit():   # a key of that table, or an index into a list of models
            keyed = False
            continue
        fields = getattr(current, "model_fields", None)
        if fields is None or part not in fields:
            return None
        annotation = fields[part].annotation
        keyed = _is_table(annotation)
        current = model_type(annotation)
    return current if isinstance(current, type) and issubclass(current, BaseModel) else None


def _is_table(annotation) -> bool:
    """A ``dict[str, ...]``, optional or not."""
    union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    return any(typing.get_origin(a) is dict for a in (typing.get_args(annotation) if union else (annotation,)))


def model_type(annotation):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        inner = model_type(arg)   # Optional[list[Model]]: the model
        if isinstance(inner, type) and issubclass(inner, BaseModel):
            return inner
    return annotation


def bounds(model: type[BaseModel], loc: tuple[str, ...]):
    """((op, low), (op, high)) of a field's range, '>'/'>=' and '<'/'<='; None where unbounded."""
    if not loc:
        return None, None
    parent = model_at(model, loc[:-1]) if len(loc) > 1 else model
    if parent is None or loc[-1] not in parent.model_fields:
        return None, None
    low = high = None
    for item in parent.model_fields[loc[-1]].metadata:
        if isinstance(item, annotated_types.Gt):
            low = (">", item.gt)
        elif isinstance(item, annotated_types.Ge):
            low = (">=", item.ge)
        elif isinstance(item, annotated_types.Lt):
            high = ("<", item.lt)
        elif isinstance(item, annotated_types.Le):
            high = ("<=", item.le)
    return low, high


def bounds_text(model: type[BaseModel], loc: tuple[str, ...]) -> str:
    if not loc:
        return ""
    parent = model_at(model, loc[:-1]) if len(loc) > 1 else model
    if parent is None or loc[-1] not in parent.model_fields:
        return ""
    info = parent.model_fields[loc[-1]]
    choices = getattr(info.annotation, "__args__", None)
    if choices and all(isinstance(a, (str, int)) for a in choices):
        return f" (allowed: {', '.join(repr(a) for a in choices)})"
    low, high = bounds(model, loc)
    if low is None and high is None:
        return ""
    lo = f"{low[1]:g} {'<' if low[0] == '>' else '<='} " if low is not None else ""
    hi = f" {high[0]} {high[1]:g}" if high is not None else ""
    return f" (allowed: {lo}value{hi})"
