"""Solver registry: every solver implements :class:`fem_rod.solvers.base.RodSolver`.

``box`` is the paper's box method (docs/theory/box_method.md#theory-box); ``fem`` the FEniCSx mixed
finite-element solver (docs/theory/fem.md#theory-fem), imported only when asked for because
DOLFINx is heavy.
"""
from __future__ import annotations

from fem_rod.scene.model import Scene
from fem_rod.solvers.base import RodSolver, StepFailure, StepReport, UnsupportedScene

SOLVERS = ("box", "fem")


def make_solver(name: str, scene: Scene, external_loads=None, hooks=None, laws=None) -> RodSolver:
    """The solver ``name`` for ``scene``; ``external_loads``: extra distributed loads
    (:class:`fem_rod.solvers.hooks.DistributedLoads`, FEM solvers only); ``hooks``: Python
    actuation, explicit loads and a controller (:class:`fem_rod.solvers.hooks.Hooks`, both solvers);
    ``laws``: force laws written in Python and applied implicitly (:class:`fem_rod.physics.user_laws.ForceLaw`,
    or plain functions ``f(r, v, s, t, m[, tau])``; both solvers), checked before the solver is built."""
    from fem_rod.physics.user_laws import as_laws

    laws = as_laws(laws)
    if name == "box":
        if external_loads is not None:
            raise UnsupportedScene(["external_loads: the box solver takes no extra distributed loads of (s, t) "
                                    "(the fem solver does); pass hooks=Hooks(loads=ExplicitLoads(...))"],
                                   "solver options")
        if scene.dim == 2:
            from fem_rod.solvers.box.planar import PlanarBoxSolver as BoxSolver
        else:
            from fem_rod.solvers.box.spatial import SpatialBoxSolver as BoxSolver
        rod = BoxSolver(scene)
        rod.use_laws(laws)
        if hooks is not None:
            from fem_rod.solvers.hooks import make_driver

            rod.hooks = make_driver(scene, hooks, rod.s)
        return rod
    if name == "fem":
        from fem_rod.solvers.fem import make_fem_solver

        return make_fem_solver(scene, external_loads, hooks, laws)
    raise ValueError(f"unknown solver {name!r}; allowed: {', '.join(SOLVERS)}")


__all__ = ["make_solver", "SOLVERS", "RodSolver", "StepFailure", "StepReport"]
