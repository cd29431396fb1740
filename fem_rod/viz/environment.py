"""The environment as a surface for pictures and ParaView (docs/environment.md): the ground under the body.

:func:`ground_surface` samples the scene's ground over a rectangle into a pyvista
``StructuredGrid``: heights ``z = h(x, y)`` of the terrain (flat ``z = 0`` without one) and
the point data ``kappa2``, ``kappa1_forward``, ``kappa1_backward`` of the friction map (the
ground's values where it is uniform), from the same numpy fields the solvers read
(:mod:`fem_rod.physics.fields`). A slope is drawn in the ground frame (the frame of every
result), so it is flat there. ``fem-rod run --vtk`` writes it once as ``ground.vts`` beside
the body series (:func:`write_ground`); ``fem-rod animate`` colours the ground by ``kappa2``
when a friction map varies it (:func:`fem_rod.viz.animate.draw_environment`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fem_rod.physics import environment as law
from fem_rod.physics.fields import evaluate_field

FIELDS = (("kappa2", law.EP_FIELD_KAPPA2, law.EP_KAPPA2), ("kappa1_forward", law.EP_FIELD_KF, law.EP_KF),
          ("kappa1_backward", law.EP_FIELD_KB, law.EP_KB))


def varies(scene) -> bool:
    """Whether the scene's ground has a terrain or a friction map to show."""
    env = scene.environment
    return env is not None and (env.height is not None or env.friction_map is not None)


def ground_surface(scene, bounds, resolution: float):
    """The ground over ``bounds`` ((x0, y0), (x1, y1)) at about ``resolution`` spacing (a StructuredGrid)."""
    import pyvista as pv

    (x0, y0), (x1, y1) = bounds
    nx = int(np.clip(np.ceil((x1 - x0) / resolution), 2, 400)) + 1
    ny = int(np.clip(np.ceil((y1 - y0) / resolution), 2, 400)) + 1
    x, y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny), indexing="ij")
    xy = np.column_stack([x.ravel(order="F"), y.ravel(order="F")])
    par, program = law.environment_parameters(scene)
    z = np.zeros(xy.shape[0])
    if par[law.EP_FIELD_HEIGHT] >= 0:
        z = evaluate_field(program, int(par[law.EP_FIELD_HEIGHT]), xy)[0]
    grid = pv.StructuredGrid(x, y, z.reshape(x.shape, order="F"))
    for name, slot, fallback in FIELDS:
        values = (evaluate_field(program, int(par[slot]), xy)[0] if par[slot] >= 0
                  else np.full(xy.shape[0], par[fallback]))
        grid.point_data[name] = values
    grid.point_data["height"] = z
    return grid


def write_ground(directory: str | Path, scene, trajectory, margin: float = 0.5, resolution: float = 0.02) -> Path:
    """``ground.vts`` over the region the body visited (plus ``margin`` body lengths)."""
    positions = trajectory["r"].reshape(-1, 3)
    bounds = (positions[:, :2].min(axis=0) - margin, positions[:, :2].max(axis=0) + margin)
    path = Path(directory) / "ground.vts"
    ground_surface(scene, bounds, resolution).save(path)
    return path
