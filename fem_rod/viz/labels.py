"""Units of pictures: lengths in body lengths ``L`` and times in forcing periods ``T``
(docs/theory/rod.md#theory-units), or in metres and seconds for a scene written in SI units."""
from __future__ import annotations

from fem_rod.scene.model import Scene


def length_unit(scene: Scene) -> tuple[float, str]:
    """(metres per scene length unit, unit name): ``(L, "m")`` for SI scenes, else ``(1, "L")``."""
    return (scene.scales.length, "m") if scene.scales.units == "SI" else (1.0, "L")


def length_label(length: float, scene: Scene) -> str:
    factor, unit = length_unit(scene)
    return f"{length * factor:.3g} {unit}"


def time_label(t: float, scene: Scene) -> str:
    """``t = 3.20 T`` (and ``= 1.6 s`` for SI scenes); ``t = 1.23 L/c`` when nothing forces
    the rod; the load factor of a static solve (its "time")."""
    if scene.run.mode == "static":
        return f"load factor {t:.2f}"
    text = f"t = {t / scene.period:.2f} T" if scene.actuation is not None else f"t = {t:.2f} L/c"
    if scene.scales.units == "SI":
        text += f" = {t * scene.scales.time:.3g} s"
    return text
