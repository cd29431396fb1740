"""A scene as TOML text (stored inside result, checkpoint and sweep files so a run can be rebuilt),
and what differs between two stored scenes."""
from __future__ import annotations

import tomllib

import tomli_w

from fem_rod.scene.model import SINGLE_WAVE_FIELDS, Scene


def scene_to_toml(scene: Scene) -> str:
    """Canonical (dimensionless) TOML of ``scene``; ``load_scene`` reads it back unchanged."""
    data = scene.model_dump(exclude_none=True)
    actuation = data.get("actuation")
    if actuation is not None and ("components" in actuation or "controller" in actuation):
        for name in SINGLE_WAVE_FIELDS:   # not part of a composed actuation (given, they are refused)
            actuation.pop(name, None)
    return tomli_w.dumps(data)


def scene_difference(stored: str, wanted: str) -> str:
    """The changed scene values ('' for none), compared after both are read by the current model,
    so a field added to the model since the file was written counts only if its value differs."""
    from fem_rod.scene.loader import SceneError, scene_from_toml_text

    try:
        stored = scene_to_toml(scene_from_toml_text(stored))
    except SceneError:
        pass   # a stored scene the current model cannot read: compare the texts as they are
    try:
        flat_stored, flat_wanted = _flatten(tomllib.loads(stored)), _flatten(tomllib.loads(wanted))
    except tomllib.TOMLDecodeError:
        return "the stored scene is not readable TOML"
    keys = sorted(k for k in flat_stored.keys() | flat_wanted.keys() if flat_stored.get(k) != flat_wanted.get(k))
    shown = ", ".join(f"{k} {flat_stored.get(k)!r} -> {flat_wanted.get(k)!r}" for k in keys[:5])
    return shown + (f" and {len(keys) - 5} more" if len(keys) > 5 else "")


def _flatten(table: dict, prefix: str = "") -> dict:
    flat = {}
    for key, value in table.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat
