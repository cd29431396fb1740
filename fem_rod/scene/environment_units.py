"""The ``[environment]`` table of an SI scene file and its dimensionless form (MODEL.md §1, docs/environment.md).

An SI file writes the environment with the keys of the dimensionless table
(:mod:`fem_rod.scene.environment`, :mod:`fem_rod.scene.obstacles`), in SI units; each value is
divided by its scale (``L`` the body length, ``m`` the mass per length, ``c`` the speed scale,
``g`` the ground's gravity):

* lengths (m) by ``L``: the contact's smoothing and roll-friction arm, a terrain's amplitudes,
  wavelengths, bump centres and widths and its grid ``x, y, z``, a friction map's edge, patch
  bounds, centres and radii, stripe periods and grid axes, the medium's wavelength, obstacle
  centres, radii, spacings, offsets, regions, wall points and the obstacles' smoothing;
* ``gravity`` (m/s²) by ``c²/L``; speeds (``stribeck_speed``, ``contact_eps_v``, m/s) by ``c``;
* contact and obstacle stiffness (force per length per penetration, N/m²) by ``m c²/L²``;
  their damping (N s/m²) by ``m c/L``; the medium's ``C_t``, ``C_n`` and ``viscosity`` (N s/m², Pa s)
  by ``m c/L``;
* a friction map's ``mu_n`` (the SI name of the region's normal coefficient) becomes
  ``kappa2 = g L μ_n/c²``, as ``ground.mu_n`` does; ``kappa1``, ``kappa1_forward``,
  ``kappa1_backward`` (ratios μ_τ/μ_n), angles (degrees, ``phase`` in radians), ``normal``,
  ``gradient``, ``fraction``, ``ratio``, ``cell_offset``, ``formula``, ``kind``, ``shape``, ``friction``
  (Coulomb coefficients) and switches are dimensionless already and stay as written.

:func:`environment_si_equivalent` maps a field of the dimensionless table back to the SI key, its
factor and unit, so that a validation error quotes the value the user wrote, in the user's units.
"""
from __future__ import annotations

from typing import Any, Optional

# (section path without list indices, key) -> (scale name, SI unit); a key not listed is dimensionless.
_LENGTH = ("L", "m")
_SCALES: dict[tuple[tuple[str, ...], str], tuple[str, str]] = {
    ((), "gravity"): ("g", "m/s^2"),
    (("contact",), "stiffness"): ("stiffness", "N/m^2"),
    (("contact",), "damping"): ("damping", "N s/m^2"),
    (("contact",), "smoothing"): _LENGTH,
    (("contact",), "roll_friction"): _LENGTH,
    (("static_friction",), "stribeck_speed"): ("c", "m/s"),
    (("medium",), "C_t"): ("damping", "N s/m^2"),
    (("medium",), "C_n"): ("damping", "N s/m^2"),
    (("medium",), "viscosity"): ("damping", "Pa s"),
    (("medium",), "wavelength"): _LENGTH,
    (("obstacles",), "stiffness"): ("stiffness", "N/m^2"),
    (("obstacles",), "damping"): ("damping", "N s/m^2"),
    (("obstacles",), "smoothing"): _LENGTH,
    (("obstacles",), "contact_eps_v"): ("c", "m/s"),
    (("friction_map",), "edge"): _LENGTH,
}
for _key in ("amplitude", "wavelength", "centre", "width"):
    _SCALES[(("height", "components"), _key)] = _LENGTH
for _key in ("x", "y", "z"):
    _SCALES[(("height", "grid"), _key)] = _LENGTH
for _key in ("x", "y", "centre", "radius"):
    _SCALES[(("friction_map", "patches"), _key)] = _LENGTH
_SCALES[(("friction_map", "stripes"), "period")] = _LENGTH
for _key in ("x", "y"):
    _SCALES[(("friction_map", "grid"), _key)] = _LENGTH
for _key in ("center", "radius"):
    _SCALES[(("obstacles", "pegs"), _key)] = _LENGTH
for _key in ("spacing", "radius", "offset", "region"):
    _SCALES[(("obstacles", "lattices"), _key)] = _LENGTH
_SCALES[(("obstacles", "walls"), "point")] = _LENGTH
# the friction values of a map's regions: SI mu_n -> kappa2 (the other values are ratios)
_FRICTION_VALUE_SECTIONS = (("friction_map", "patches"), ("friction_map", "stripes", "values"), ("friction_map", "grid"))


def _scale_values(L: float, m: float, c: float, g: float) -> dict[str, float]:
    return {"L": L, "g": c ** 2 / L, "c": c, "stiffness": m * c ** 2 / L ** 2, "damping": m * c / L,
            "mu_n": c ** 2 / (g * L)}


def _divide(value: Any, scale: float) -> Any:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)):
        return value / scale
    if isinstance(value, list):
        return [_divide(v, scale) for v in value]
    return value   # a wrong type: the dimensionless validation names it


def environment_to_dimensionless(table: dict, L: float, m: float, c: float, g: float) -> dict:
    """The dimensionless ``[environment]`` table of an SI file's ``table`` (module docstring)."""
    scales = _scale_values(L, m, c, g)

    def walk(node: Any, path: tuple[str, ...]) -> Any:
        if isinstance(node, list) and node and all(isinstance(item, dict) for item in node):
            return [walk(item, path) for item in node]
        if not isinstance(node, dict):
            return node
        out = {}
        for key, value in node.items():
            if isinstance(value, dict) or (isinstance(value, list) and value and isinstance(value[0], dict)):
                out[key] = walk(value, path + (key,))
            elif key == "mu_n" and path in _FRICTION_VALUE_SECTIONS:
                out["kappa2"] = _divide(value, scales["mu_n"])
            elif (path, key) in _SCALES:
                out[key] = _divide(value, scales[_SCALES[(path, key)][0]])
            else:
                out[key] = value
        return out

    return walk(table, ())


def environment_si_equivalent(loc: tuple[str, ...], L: float, m: float, c: float,
                              g: float) -> Optional[tuple[tuple[str, ...], float, str]]:
    """(SI key, factor, unit) of a field ``loc`` (starting with "environment") of the dimensionless scene:
    SI value = factor × dimensionless value. None for a dimensionless field."""
    if not loc or loc[0] != "environment":
        return None
    names = tuple(part for part in loc[1:] if not part.isdigit())
    scales = _scale_values(L, m, c, g)
    for cut in range(len(names), 0, -1):   # the field's own key, then its list or table (a grid's row)
        path, key = names[:cut - 1], names[cut - 1]
        if key == "kappa2" and path in _FRICTION_VALUE_SECTIONS:
            return tuple("mu_n" if part == "kappa2" else part for part in loc), scales["mu_n"], ""
        if (path, key) in _SCALES:
            name, unit = _SCALES[(path, key)]
            return tuple(loc), scales[name], unit
    return None
