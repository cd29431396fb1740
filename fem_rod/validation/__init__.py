"""One check of a scene before any solve, on every path: :func:`validate` (docs/scenes.md, "Validation").

The scene models (:mod:`fem_rod.scene`) check each value and what one section says on its own; what
needs more than the data (the initial geometry, the surroundings' fields, the obstacles' layout, a
table's file, the resolution of the forcing) is checked here, below the solvers: the loader, a scene
built in Python and handed to ``simulate`` or ``make_solver``, sweeps and optimisation all pass
through :func:`validate`, which names every field at fault before anything is solved.
"""
from __future__ import annotations

from fem_rod.scene.errors import SceneError
from fem_rod.scene.model import Scene
from fem_rod.validation.actuation import actuation_problems
from fem_rod.validation.combinations import combination_problems
from fem_rod.validation.environment import environment_problems
from fem_rod.validation.resolution import resolution_problems
from fem_rod.validation.resources import memory_limit_gb, resource_problems

_VALID: dict[tuple[int, str, float], Scene] = {}   # scenes found valid, by identity and content (a run checks twice)


def scene_problems(scene: Scene) -> list[str]:
    """Every fault of ``scene`` that no solver can get past: one line each, naming the field.

    The resource estimate comes first (:mod:`fem_rod.validation.resources`): a scene over the budget
    is refused on its numbers alone, before the checks that expand its obstacles."""
    over_budget = resource_problems(scene)
    if over_budget:
        return over_budget
    return (resolution_problems(scene) + actuation_problems(scene) + combination_problems(scene)
            + environment_problems(scene))


def validate(scene: Scene, source: str = "scene") -> Scene:
    """``scene`` itself if it is valid, else :class:`~fem_rod.scene.errors.SceneError` listing every fault."""
    key = (id(scene), scene.model_dump_json(), memory_limit_gb())
    if _VALID.get(key) is scene:
        return scene
    problems = scene_problems(scene)
    if problems:
        raise SceneError(problems, source)
    if len(_VALID) > 64:
        _VALID.clear()
    _VALID[key] = scene
    return scene


__all__ = ["validate", "scene_problems", "resource_problems"]
