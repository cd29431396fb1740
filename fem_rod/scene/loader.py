"""Reading scenes from TOML, applying ``--set`` overrides, and explaining bad input.

Every problem is reported before any solve starts, as a :class:`SceneError`
whose lines name the field, the value given and the allowed range: the file
itself (read by :func:`fem_rod.io.files.read_text`: missing, a directory,
binary, not UTF-8, a BOM), its sections (a scene file needs at least ``[body]``;
an empty file is refused rather than run with defaults), every value (type,
range, finite), two overrides of one field, and the resolution of the forcing
(:mod:`fem_rod.validation.resolution`). For an SI file the messages quote the value the
user wrote, in its unit, and the allowed range in that unit.

The ``--set`` rule, one name for one quantity in one unit: a short name
(:data:`GROUP_ALIASES`: ``alpha``, ``dt``, ``eps_v``, ...) is always a
dimensionless group or numerics value of docs/theory/rod.md#theory-groups (units of L, m, c, time
L/c), whatever the file's units; a dotted key (``numerics.dt``, ``ground.eps_v``)
is the file's own key in the file's units (seconds, m/s in an SI file). The
value ``none`` removes a key (``--set ground.kappa1=none``: the field takes its
default, or is absent if optional; ``--set ground=none``: no ground).
"""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional

from pydantic import BaseModel, ValidationError

from fem_rod.scene.errors import SceneError, suggest as _suggest
from fem_rod.scene.model import Scene
from fem_rod.scene.schema_errors import bounds, explain, model_at, unknown_key
from fem_rod.scene.units import MISSING, SIFile, SIKeys, scene_path, si_keys, unknown_keys

# ``--set`` names of the dimensionless groups (docs/theory/rod.md#theory-groups) and numerics.
GROUP_ALIASES: dict[str, tuple[str, ...]] = {
    "alpha": ("body", "alpha"),
    "EI": ("body", "EI"),
    "EA": ("body", "EA"),
    "GJ": ("body", "GJ"),
    "Q": ("actuation", "amplitude"),
    "n_w": ("actuation", "n_w"),
    "kappa1": ("ground", "kappa1"),
    "kappa2": ("ground", "kappa2"),
    "eps_v": ("ground", "eps_v"),
    "N": ("numerics", "N"),
    "dt": ("numerics", "dt"),
    "scheme": ("numerics", "scheme"),
    "periods": ("run", "periods"),
    "protocol": ("run", "protocol"),
    "dim": ("dim",),
    # the environment (docs/environment.md): the ground's tilt in degrees; resistive-force coefficients
    # (giving them adds the medium)
    "slope": ("environment", "slope"),
    "C_t": ("environment", "medium", "C_t"),
    "C_n": ("environment", "medium", "C_n"),
    # obstacles (docs/obstacles.md): every peg lattice's spacing and radius ("*": each item of the list)
    "peg_spacing": ("environment", "obstacles", "lattices", "*", "spacing"),
    "peg_radius": ("environment", "obstacles", "lattices", "*", "radius"),
}
# Sections a scene file must have (the rest default: no ground, no muscles, free ends, ...).
REQUIRED_SECTIONS = ("body",)
UNSET_TEXT = "none"


class _Unset:
    """The value of ``--set NAME=none``: remove NAME."""

    def __repr__(self) -> str:
        return UNSET_TEXT


UNSET = _Unset()


def scene_from_dict(raw: Mapping[str, Any], overrides: Iterable[str] = (), label: str = "scene",
                    folder: Optional[Path] = None) -> Scene:
    """The :class:`Scene` of a scene table (a TOML file's dict, or one built in Python), overrides applied.

    ``overrides`` are ``NAME=VALUE`` strings (the rule is in the module docstring): a group
    alias (:data:`GROUP_ALIASES`, applied to the dimensionless scene) or a dotted key of the
    file itself (``body.EA=1e8``, applied before unit conversion). VALUE is parsed as TOML;
    ``none`` removes the key. ``folder``: the folder of the file the table was read from (its
    relative table paths are taken from there; a file also needs :data:`REQUIRED_SECTIONS`).
    Checks the data; what needs more than the data is :func:`fem_rod.validation.validate`'s.
    """
    problems: list[str] = []
    raw = copy.deepcopy(dict(raw))
    units = raw.get("units", "dimensionless")
    dotted, groups = _split_overrides(overrides, units)
    for keys, value in dotted:
        _set_nested(raw, keys, value)
    if folder is not None:
        problems += [f"[{name}]: a scene file needs this section (an empty file is not a scene); "
                     f"see demos/scenes/nominal.toml" for name in REQUIRED_SECTIONS if name not in raw]
    problems += _removal_problems([keys for keys, value in dotted if value is UNSET], units)
    try:
        canonical, si = _canonical_dict(raw, label)
    except SceneError as exc:
        raise SceneError(problems + exc.problems, label) from None
    if folder is not None:
        _resolve_table_files(canonical, folder)
    for keys, value in groups:
        _set_nested(canonical, keys, value, create_sections=True)
    try:
        scene = _validate(Scene, canonical, label, si, {keys for keys, _ in groups})
    except SceneError as exc:
        raise SceneError(problems + exc.problems, label) from None
    if problems:
        raise SceneError(problems, label)
    return scene


def _resolve_table_files(canonical: dict, folder: Path) -> None:
    """Actuation tables named relative to the scene file: make their paths absolute (docs/actuation.md §4)."""
    actuation = canonical.get("actuation")
    components = actuation.get("components") if isinstance(actuation, dict) else None
    for component in components if isinstance(components, list) else ():
        table = component.get("table") if isinstance(component, dict) else None
        if isinstance(table, dict) and isinstance(table.get("file"), str) and not Path(table["file"]).is_absolute():
            table["file"] = str((folder / table["file"]).resolve())


def scene_from_toml_text(text: str) -> Scene:
    """Rebuild a scene stored as TOML text (e.g. inside a result file)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError([f"stored scene is not valid TOML: {exc}"], "stored scene") from None
    return _validate(Scene, raw, "stored scene")


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``NAME=VALUE``; VALUE is read as a TOML value, ``none`` as :data:`UNSET`, else kept as a string."""
    if "=" not in text:
        raise SceneError([f"override {text!r} must look like NAME=VALUE"], "--set")
    name, value_text = (part.strip() for part in text.split("=", 1))
    if not name:
        raise SceneError([f"override {text!r} has no name"], "--set")
    if value_text.lower() == UNSET_TEXT:
        return name, UNSET
    try:
        value = tomllib.loads(f"v = {value_text}")["v"]
    except tomllib.TOMLDecodeError:
        value = value_text
    return name, value


def override_target(name: str, units: str = "dimensionless") -> Optional[tuple[str, ...]]:
    """The field of the dimensionless scene that override ``name`` sets (None for an unknown name)."""
    if name in GROUP_ALIASES:
        return GROUP_ALIASES[name]
    if "." in name or name in TOP_LEVEL_NAMES:
        keys = tuple(name.split("."))
        return scene_path(keys) if units == "SI" else keys   # an SI key may name its field otherwise (mu_n)
    return None


TOP_LEVEL_NAMES = tuple(k for k in Scene.model_fields if k != "scales")


def _split_overrides(overrides: Iterable[str], units: str = "dimensionless"):
    dotted, groups, problems = [], [], []
    owners: dict[tuple[str, ...], str] = {}
    for text in overrides:
        name, value = parse_override(text)
        target = override_target(name, units)
        if target is None:
            hint = _suggest(name, GROUP_ALIASES)
            raise SceneError([f"unknown override name {name!r}{hint}; use one of "
                              f"{', '.join(GROUP_ALIASES)} or a dotted key such as body.EA"], "--set")
        if target in owners:
            problems.append(f"{owners[target]!r} and {text!r} both set {'.'.join(target)}; give it once")
            continue
        owners[target] = text
        if name in GROUP_ALIASES:
            groups.append((target, value))
        else:
            dotted.append((tuple(name.split(".")), value))
    if problems:
        raise SceneError(problems, "--set")
    return dotted, groups


def _set_nested(target: dict, keys: tuple[str, ...], value: Any, create_sections: bool = True) -> None:
    node = target
    for depth, key in enumerate(keys[:-1]):
        if key == "*":   # every item of a list (the group aliases of obstacle lattices)
            if not isinstance(node, list) or not node:
                raise SceneError([f"cannot set {'.'.join(keys)}: the scene has no {'.'.join(keys[:depth])}"], "--set")
            for item in node:
                _set_nested(item, keys[depth + 1:], value, create_sections)
            return
        child = node.get(key)
        if isinstance(child, list) and keys[depth + 1] == "*":
            node = child
            continue
        if child is None and value is UNSET:
            return   # removing a key of a section that is not there: nothing to do
        if child is None and create_sections:
            child = node[key] = {}
        if not isinstance(child, dict):
            raise SceneError([f"cannot set {'.'.join(keys)}: {key!r} is not a section"], "--set")
        node = child
    if value is UNSET:
        node.pop(keys[-1], None)
    else:
        node[keys[-1]] = value


def _removal_problems(removed: list[tuple[str, ...]], units: str) -> list[str]:
    """``--set KEY=none`` of a key that the file's model does not know is a typo, not a no-op."""
    problems = []
    for keys in removed:
        parent = model_at(Scene, scene_path(keys[:-1]) if units == "SI" else keys[:-1]) if len(keys) > 1 else Scene
        allowed = [] if parent is None else si_keys(parent) if units == "SI" else list(parent.model_fields)
        if keys[-1] not in allowed:
            where = ".".join(keys[:-1]) or "the top level"
            problems.append(f"--set {'.'.join(keys)}=none: unknown key {keys[-1]!r} in [{where}]"
                            f"{_suggest(keys[-1], allowed)}" + (f"; allowed keys: {', '.join(allowed)}" if allowed else ""))
    return problems


def _canonical_dict(raw: dict, label: str) -> tuple[dict, Optional[SIFile]]:
    """(the dimensionless scene as a dict, the SI file or None)."""
    units = raw.pop("units", "dimensionless")
    if units == "dimensionless":
        return raw, None
    if units == "SI":
        unknown = [unknown_key(loc, allowed) for loc, allowed in unknown_keys(raw)]
        try:
            keys = _validate(SIKeys, raw, label)   # the keys that give the scales, in SI units
        except SceneError as exc:
            raise SceneError(unknown + exc.problems, label) from None
        if unknown:
            raise SceneError(unknown, label)
        si = SIFile(raw, keys)
        return si.scene, si
    raise SceneError([f"units = {units!r}: allowed values are 'SI' or 'dimensionless'"], label)


def _validate(model: type[BaseModel], data: dict, label: str, si: Optional[SIFile] = None,
              by_group: frozenset | set = frozenset()):
    """``model`` from ``data``; the errors of an SI scene's dimensionless form are told in SI units
    (except for fields that a dimensionless group override set, ``by_group``)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = tuple(str(p) for p in err["loc"])
            if si is None or loc[:2] in by_group or loc[:1] in by_group:
                lines.append(explain(model, err, _si_unit(loc) if model is SIKeys else ""))
            else:   # in the file's units; a field without a unit (or a section) quotes what the file holds there
                written = si.written(loc)
                told = _explain_si(err, si) or explain(model, err if written is MISSING else {**err, "input": written})
                lines.append(told)
        raise SceneError(lines, label) from None


def _explain_si(err: Mapping[str, Any], si: SIFile) -> Optional[str]:
    """The error of a field of the dimensionless scene, told as the SI key, value and unit the user wrote."""
    loc = tuple(str(p) for p in err["loc"])
    mapped = si.equivalent(loc)
    if mapped is None:
        return None
    si_loc, factor, unit = mapped
    suffix = loc[len(si_loc):]   # list items of the field
    user = si.written(si_loc + suffix)
    unit_text = f" {unit}" if unit else ""
    where = ".".join(si_loc + suffix)
    given = err.get("input")
    if user is MISSING:
        shown = f"{_scaled(given, factor)}{unit_text} (the default)"
    else:
        shown = f"{user!r}{unit_text}"
    canonical = ".".join(loc)
    low, high = bounds(Scene, loc[:len(si_loc)])
    if err["type"] in ("greater_than", "greater_than_equal") and low is not None:
        message = f"must be {low[0]} {low[1] * factor:.4g}{unit_text}"
    elif err["type"] in ("less_than", "less_than_equal") and high is not None:
        message = f"must be {high[0]} {high[1] * factor:.4g}{unit_text}"
    elif err["type"] == "finite_number":
        message = "must be a finite number"
    else:
        message = err["msg"][len("Value error, "):] if err["msg"].startswith("Value error, ") else err["msg"]
    allowed = ""
    if low is not None or high is not None:
        lo = f"{low[1] * factor:.4g} {'<' if low[0] == '>' else '<='} " if low is not None else ""
        hi = f" {'<' if high[0] == '<' else '<='} {high[1] * factor:.4g}" if high is not None else ""
        allowed = (f" (allowed: {lo}value{hi}{unit_text} for this scene's scales, where the dimensionless "
                   f"{canonical} = {_scaled(given, 1.0)})")
    return f"{where} = {shown}: {message}{allowed}"


def _scaled(value: Any, factor: float) -> str:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{value * factor:.6g}"
    if isinstance(value, list) and all(isinstance(v, (int, float)) for v in value):
        return "[" + ", ".join(f"{v * factor:.6g}" for v in value) + "]"
    return repr(value)


def _si_unit(loc: tuple[str, ...]) -> str:
    """The unit of a key of :class:`SIKeys` (its field's metadata)."""
    parent = model_at(SIKeys, loc[:-1]) if loc else None
    info = parent.model_fields.get(loc[-1]) if parent is not None else None
    return (info.json_schema_extra or {}).get("unit", "") if info is not None else ""
