"""The FEniCSx mixed finite-element solver (docs/theory/fem.md#theory-fem); DOLFINx is imported here only."""
from __future__ import annotations

from fem_rod.scene.model import Scene


def make_fem_solver(scene: Scene, external_loads=None, hooks=None, laws=()):
    if scene.dim == 2:
        from fem_rod.solvers.fem.planar import FemPlanarSolver

        return FemPlanarSolver(scene, external_loads, hooks, laws)
    from fem_rod.solvers.fem.spatial import FemSpatialSolver

    return FemSpatialSolver(scene, external_loads, hooks, laws)
