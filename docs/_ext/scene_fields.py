"""Generate the scene-field reference of the user guide from the pydantic schema.

Every section of a scene (:class:`fem_rod.scene.model.Scene` and the models it nests, among them
:mod:`fem_rod.scene.environment` and :mod:`fem_rod.scene.obstacles`) becomes a table of its fields:
the TOML key, the type, the SI unit an SI file gives it (``json_schema_extra={"unit": ...}``, read by
:mod:`fem_rod.scene.units`), the default and the allowed range (the field's ``gt``/``ge``/``lt``/``le``
and ``Literal`` choices), and the field's description. Nothing here is written by hand, so the page
cannot drift from the schema. Run as a script to print the Markdown, or call :func:`write` (the docs'
``conf.py`` does, at every build).
"""
from __future__ import annotations

import re
import sys
import types
import typing
from pathlib import Path

import annotated_types
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from fem_rod.scene.model import Scene


def _strip_optional(annotation):
    """The annotation without ``None`` in a union, and whether ``None`` was allowed."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        optional = len(args) < len(typing.get_args(annotation))
        if len(args) == 1:
            return args[0], optional
        return typing.Union[tuple(args)], optional
    return annotation, False


def _models(annotation) -> list[type[BaseModel]]:
    """The pydantic models an annotation holds (directly, in a list, or in a union)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    found = []
    for arg in typing.get_args(annotation):
        found += _models(arg)
    return found


def type_name(annotation) -> str:
    """A short, readable name of a field's type (``float``, ``list[float]``, ``"a" | "b"``, a section)."""
    annotation, optional = _strip_optional(annotation)
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        text = " | ".join(f'`{v!r}`'.replace("'", '"') for v in typing.get_args(annotation))
    elif origin is list:
        (inner,) = typing.get_args(annotation) or (typing.Any,)
        text = f"list[{type_name(inner)}]"
    elif origin in (typing.Union, types.UnionType):
        text = " | ".join(type_name(a) for a in typing.get_args(annotation))
    elif origin is typing.Annotated:
        text = type_name(typing.get_args(annotation)[0])
    elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
        text = f"table ({annotation.__name__})"
    elif isinstance(annotation, type):
        text = annotation.__name__
    else:
        text = str(annotation).replace("typing.", "")
    return text + (" or none" if optional else "")


def allowed_range(field) -> str:
    """The bounds of a numeric field, written as an interval-like rule (``> 0, ≤ 1e+09``)."""
    parts = []
    for rule in field.metadata:
        for attr, symbol in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            value = getattr(rule, attr, None)
            if value is not None and isinstance(rule, (annotated_types.Gt, annotated_types.Ge, annotated_types.Lt,
                                                       annotated_types.Le, annotated_types.Interval)):
                parts.append(f"{symbol} {value:g}" if isinstance(value, (int, float)) else f"{symbol} {value}")
        min_len = getattr(rule, "min_length", None)
        if min_len is not None:
            parts.append(f"length ≥ {min_len}")
        max_len = getattr(rule, "max_length", None)
        if max_len is not None:
            parts.append(f"length ≤ {max_len}")
    return ", ".join(parts)


def default_text(field) -> str:
    if field.is_required():
        return "required"
    if field.default_factory is not None:
        try:
            value = field.default_factory()
        except TypeError:
            return "(computed)"
    else:
        value = field.default
    if value is PydanticUndefined:
        return "required"
    if value is None:
        return "none"
    if isinstance(value, BaseModel):
        return "(its defaults)"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, float):
        return f"`{value:g}`"
    return f"`{value!r}`"


THEORY_CITATION = re.compile(r"docs/theory/[a-z_]+\.md#([a-z0-9-]+)")
PAGE_CITATION = re.compile(r"docs/([a-z_]+)\.md")


def _cell(text: str) -> str:
    """One table cell: on one line, pipes escaped, citations of the manual made into links."""
    text = " ".join(str(text).split()).replace("|", "\\|")
    text = THEORY_CITATION.sub(lambda m: "{ref}`" + m.group(1) + "`", text)
    return PAGE_CITATION.sub(lambda m: "{doc}`/" + m.group(1) + "`", text)


def unit_text(field) -> str:
    extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
    unit = extra.get("unit")
    if not unit:
        return ""
    text = str(unit)
    si_key = extra.get("si_key")
    return f"{text} (SI key `{si_key}`)" if si_key else text


def _walk(model: type[BaseModel], key: str, seen: dict[str, type[BaseModel]], order: list[tuple[str, type[BaseModel]]]):
    if key in seen:
        return
    seen[key] = model
    order.append((key, model))
    for name, field in model.model_fields.items():
        base, _ = _strip_optional(field.annotation)
        is_list = typing.get_origin(base) is list
        for sub in _models(field.annotation):
            parent = key.split(" (")[0].strip("[]")
            sub_key = f"{parent}.{name}" if parent else name
            if is_list:
                sub_key = f"[[{sub_key}]]"
            if len(_models(field.annotation)) > 1:
                sub_key = f"{sub_key} ({sub.__name__})"
            _walk(sub, sub_key, seen, order)


def _first_line(doc: str | None) -> str:
    if not doc:
        return ""
    return " ".join(doc.strip().split("\n\n")[0].split())


def markdown() -> str:
    """The reference of every scene section and field, as MyST Markdown."""
    order: list[tuple[str, type[BaseModel]]] = []
    _walk(Scene, "", {}, order)
    lines = []
    for key, model in order:
        title = "The top level of a scene" if not key else f"`[{key.strip('[]')}]`" if not key.startswith("[[") \
            else f"`{key}`"
        anchor = "scene-field-" + (key.strip("[]").replace(".", "-").replace(" ", "-").replace("(", "").replace(")", "")
                                   .lower() or "top")
        lines += [f"({anchor})=", f"### {title}", ""]
        doc = _first_line(model.__doc__)
        if doc:
            lines += [_cell(doc), ""]
        lines += ["| key | type | SI unit | default | allowed | description |", "|---|---|---|---|---|---|"]
        for name, field in model.model_fields.items():
            lines.append("| " + " | ".join([
                f"`{field.alias or name}`", _cell(type_name(field.annotation)), _cell(unit_text(field)),
                _cell(default_text(field)), _cell(allowed_range(field)), _cell(field.description or "")]) + " |")
        lines.append("")
    return "\n".join(lines)


HEADER = "<!-- Generated by docs/_ext/scene_fields.py from the pydantic schema: do not edit. -->\n\n"


def _write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def write(folder: Path) -> None:
    """Write ``scene_fields.md`` and ``overrides.md`` into ``folder`` (only when their text changed, so
    Sphinx rebuilds only then)."""
    _write_if_changed(folder / "scene_fields.md", HEADER + markdown())
    _write_if_changed(folder / "overrides.md", HEADER + overrides_markdown())


if __name__ == "__main__":
    sys.stdout.write(markdown())


def overrides_markdown() -> str:
    """The short ``--set`` names (:data:`fem_rod.scene.loader.GROUP_ALIASES`) and the field each sets."""
    from fem_rod.scene.loader import GROUP_ALIASES

    lines = ["| `--set` name | sets |", "|---|---|"]
    for name, path in GROUP_ALIASES.items():
        key = ".".join("[each]" if part == "*" else part for part in path).replace(".[each]", "[each]")
        lines.append(f"| `{name}` | `{key}` |")
    return "\n".join(lines) + "\n"
