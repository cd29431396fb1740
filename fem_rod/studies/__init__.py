"""Studies over many runs: sweeps, refinement studies, sensitivities and optimisation.

* :mod:`fem_rod.studies.sweep_spec`: the sweep spec (TOML), its validation and its grid;
* :mod:`fem_rod.studies.point`: one grid point, simulated and measured (the worker's job);
* :mod:`fem_rod.studies.sweep_store`: the labelled array file the results grow in;
* :mod:`fem_rod.studies.executors`: where points run (in-process, local processes, Dask);
* :mod:`fem_rod.studies.sweep`: the loop that ties them together, with resume;
* :mod:`fem_rod.studies.convergence`: mesh and step refinement, work–precision;
* :mod:`fem_rod.studies.sensitivity`: exact derivatives of the observables;
* :mod:`fem_rod.studies.optimize`: gaits optimised over scene parameters.

The paper's studies are :mod:`fem_rod.paper`; the periodic steady state is
:mod:`fem_rod.protocols.steady`. The sweep names below are loaded on first use, so
the convergence module works without the ``sweep`` extra (xarray, dask).
See ``docs/sweeps.md``.
"""
import importlib

_LAZY = {"run_sweep": "sweep", "SweepReport": "sweep", "SweepSpec": "sweep_spec", "SweepSpecError": "sweep_spec",
         "load_sweep_spec": "sweep_spec", "sweep_spec_from_dict": "sweep_spec"}

__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f"fem_rod.studies.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'fem_rod.studies' has no attribute {name!r}")
