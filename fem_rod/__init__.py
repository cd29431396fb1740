"""fem_rod: visco-elastic Kirchhoff rods crawling on frictional ground.

The model is stated in docs/theory/ (Van Stratum, Clark & Shoele; Tjavaras et al. 1998). A
:class:`~fem_rod.scene.Scene` describes a run; :func:`~fem_rod.simulation.simulate`
steps it with a solver from :mod:`fem_rod.solvers`; :mod:`fem_rod.observables`
measures the paper's quantities.
"""
__version__ = "0.1.0"

from fem_rod import kernel_cache as _kernel_cache

_kernel_cache.configure()   # before any numba kernel is imported (see the module)
