"""Scenes from files, packaged names or dicts, checked before any solve (docs/scenes.md).

:func:`load_scene` reads a scene file (guarded: :func:`fem_rod.io.files.read_text`), builds the
scene from its table (:func:`fem_rod.scene.loader.scene_from_dict`, overrides applied) and checks
what needs more than the data (:func:`fem_rod.validation.validate`); every fault is reported at
once, each naming its field, as a :class:`~fem_rod.scene.errors.SceneError`.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Iterable, Mapping

from fem_rod.io.files import InputFileError, read_text
from fem_rod.scene.errors import SceneError
from fem_rod.scene.loader import scene_from_dict
from fem_rod.scene.model import Scene
from fem_rod.validation import validate


def load_scene(source: str | Path | Mapping[str, Any], overrides: Iterable[str] = ()) -> Scene:
    """A checked :class:`Scene` from a TOML path or a dict, with ``overrides`` (``NAME=VALUE`` strings,
    :func:`fem_rod.scene.loader.scene_from_dict`) applied."""
    if isinstance(source, Mapping):
        scene = scene_from_dict(source, overrides)
        return validate(scene)
    label = str(source)
    scene = scene_from_dict(read_scene_file(source), overrides, label, Path(source).parent)
    return validate(scene, label)


def read_scene_file(path: str | Path) -> dict:
    """The TOML table of a scene file; :class:`SceneError` naming the path and the fault otherwise."""
    try:
        text = read_text(path, "scene")
    except InputFileError as exc:
        raise SceneError([exc.reason], str(path)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError([f"not valid TOML: {exc}"], str(path)) from None
