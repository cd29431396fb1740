"""Compile what a first run would compile: the numba kernels of the box solvers and the FEM forms.

Both just-in-time compilers keep what they build on disk, so a later process starts
fast: numba writes its kernels into ``~/.cache/fem_rod/numba/<fingerprint of the kernel
sources>`` (:mod:`fem_rod.kernel_cache`), FFCx writes the FEM forms into ``$XDG_CACHE_HOME/fenics`` (``~/.cache/fenics``).
:func:`warm` builds every solver a list of scenes needs and takes one step with it, each
scene in a fresh worker process (two at a time: FFCx and the C compiler are single-threaded),
so that ``make demo``/``make test`` set-up leaves the first run of any demo scene compiled.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path


def warm_scene(path: str, solvers: tuple[str, ...]) -> tuple[str, float, str]:
    """Build each solver for the scene at ``path`` and take one step: (name, seconds, problems)."""
    from fem_rod.io.scenes import load_scene
    from fem_rod.solvers import make_solver

    started = time.perf_counter()
    problems = []
    scene = load_scene(path)
    for solver in solvers:
        try:
            rod = make_solver(solver, scene)
            first = scene.numerics.dt if scene.run.mode == "dynamic" else 1.0 / scene.run.load_steps
            rod.try_step(first)
            rod.sample()
        except ImportError as exc:   # no DOLFINx in this environment
            problems.append(f"{solver}: {exc}")
    return Path(path).stem, time.perf_counter() - started, "; ".join(problems)


def warm(paths: list[str], solvers: tuple[str, ...] = ("box", "fem"), workers: int = 2, echo=print) -> float:
    """Warm the caches for every scene in ``paths``; returns the wall time."""
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        for name, seconds, problems in pool.map(warm_scene, paths, [solvers] * len(paths)):
            echo(f"warm: {name:28s} {seconds:6.1f} s" + (f"  ({problems})" if problems else ""))
    return time.perf_counter() - started
