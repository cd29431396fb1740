"""The scene: the data every solver reads (models, units, schema), built from a table with overrides.

Reading scene files and checking what needs more than the data is :mod:`fem_rod.io.scenes`
(``load_scene``) and :mod:`fem_rod.validation`.
"""
from fem_rod.scene.errors import SceneError
from fem_rod.scene.loader import GROUP_ALIASES, scene_from_dict, scene_from_toml_text
from fem_rod.scene.model import (Actuation, Body, Ends, Ground, InitialState, Numerics, Run, Scales,
                                 Scene)
from fem_rod.scene.units import dimensionless_groups, physical_values

__all__ = ["Scene", "Body", "Ground", "Actuation", "InitialState", "Ends", "Numerics", "Run", "Scales",
           "SceneError", "scene_from_dict", "scene_from_toml_text", "GROUP_ALIASES",
           "dimensionless_groups", "physical_values"]
