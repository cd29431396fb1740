"""One estimate of what a run will hold, before anything is built or solved: memory and output files.

A scene within every per-item limit can still be too large in total: 25 lattices of 10⁶ pegs each,
10⁵ periods recorded at every step, a ParaView series of 10⁶ files. :func:`resource_problems`
adds up, from the scene's numbers alone (nothing is expanded or allocated), the bytes the run will
hold at its peak and the bytes its output will write:

* **obstacles**: every peg of every lattice and the single pegs, counted as the lattices generate
  them; each costs its record, the solver's packed copy, the k-d tree and the checks before the
  solve (:data:`BYTES_PER_PEG`, measured);
* **samples**: the recorded time series, ``(n_steps / output_every + 2)`` samples of
  :data:`fem_rod.trajectory.SAMPLE_FIELDS` at every node, held by the recorder, the result and the
  observables (:data:`SAMPLE_COPIES`);
* **reports**: the observables' tables over the samples (gait windows, kymographs, the obstacles'
  contact tables over the pegs touched), :data:`REPORT_COPIES` more sample-sized arrays;
* **VTK output** (``--vtk``): one ``.vtp`` file a written sample (:data:`VTK_BYTES_PER_NODE` a node
  plus a header), at most :data:`MAX_VTK_FILES` files.

Over the budget, the run is refused (exit code 2) with one line naming the item, its estimate and
the limit, and the option that raises it: ``--max-memory GB`` (default half the machine's physical memory, at most
16 GB: 12.6 GB on the development machine; the rule the samples alone had before)
and ``--max-output GB`` (default :data:`DEFAULT_OUTPUT_GB`), or the environment variables
``FEM_ROD_MAX_MEMORY_GB`` and ``FEM_ROD_MAX_OUTPUT_GB`` (which the command line sets, so that the
workers of a sweep inherit them). The estimate is an upper bound within a factor of about 2
(``benchmarks/bench_environments.py`` measures the peak of a 10⁶-peg run against it).
"""
from __future__ import annotations

import math
import os
from contextlib import contextmanager
from typing import Iterator, Optional

from fem_rod.trajectory import SAMPLE_FIELDS

MAX_DEFAULT_MEMORY_GB = 16.0


def _default_memory_gb() -> float:
    """Half the machine's physical memory, at most 16 GB (2 GB when the machine does not say)."""
    try:
        physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2.0
    return min(MAX_DEFAULT_MEMORY_GB, round(physical / 2 / GB, 1))


DEFAULT_OUTPUT_GB = 10.0
MEMORY_VARIABLE = "FEM_ROD_MAX_MEMORY_GB"
OUTPUT_VARIABLE = "FEM_ROD_MAX_OUTPUT_GB"
GB = 1e9

# bytes a peg costs at the peak of a run: the record (10 floats) in the obstacle set, the box's packed
# copy of the records, the cKDTree (its copy of the centres, the index permutation, the nodes), the
# lattice's centres while expanding, the overlap check's pairs. Measured 0.26 kB a peg (the peak of a
# 946 128-peg run of 20 periods, 462 MB, minus a flat run's 212 MB: benchmarks/bench_environments.py
# --peg-table); 600 B leaves room for a first run's compilation and the checks' temporaries
BYTES_PER_PEG = 600
FLOATS_PER_NODE = sum(SAMPLE_FIELDS.values())   # of one sample
# the samples: the recorder and the result's copy of it (the recorder is freed after the run); the
# observables' windows and kymographs and the result file's buffers about half a copy more. Measured:
# nominal, N = 200, 200 periods (10⁴ samples, 0.53 GB of samples), --out: peak 1.28 GB, 2.05 copies
# over a flat run's 0.2 GB; the estimate says 1.62 GB
SAMPLE_COPIES = 2
REPORT_COPIES = 0.5
BASE_BYTES = 300e6       # the interpreter, numpy, scipy, numba and the compiled kernels (a flat run: 212 MB)
VTK_BYTES_PER_NODE = 8 * 30   # one .vtp: positions and the point data of fem_rod.io.vtk (measured 13.7 kB at N = 50)
VTK_FILE_BYTES = 4000         # its header and the .pvd entry
MAX_VTK_FILES = 100_000       # body_00000.vtp … body_99999.vtp


DEFAULT_MEMORY_GB = _default_memory_gb()


def _limit(variable: str, default: float) -> float:
    text = os.environ.get(variable)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        return default
    return value if math.isfinite(value) and value > 0 else default


def memory_limit_gb() -> float:
    """The memory budget in force (``--max-memory``, or ``$FEM_ROD_MAX_MEMORY_GB``, else half the machine's
    memory, at most 16 GB)."""
    return _limit(MEMORY_VARIABLE, DEFAULT_MEMORY_GB)


def output_limit_gb() -> float:
    """The output budget in force (``--max-output``, or ``$FEM_ROD_MAX_OUTPUT_GB``, else 10 GB)."""
    return _limit(OUTPUT_VARIABLE, DEFAULT_OUTPUT_GB)


@contextmanager
def limits(memory_gb: Optional[float] = None, output_gb: Optional[float] = None) -> Iterator[None]:
    """The budgets for this process and the processes it starts, within the block (the command line's
    options; None leaves a budget as it is); restored afterwards."""
    saved = {name: os.environ.get(name) for name in (MEMORY_VARIABLE, OUTPUT_VARIABLE)}
    for name, value in ((MEMORY_VARIABLE, memory_gb), (OUTPUT_VARIABLE, output_gb)):
        if value is not None:
            os.environ[name] = repr(float(value))
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def lattice_peg_count(lattice) -> int:
    """The pegs :func:`fem_rod.physics.obstacle_set.lattice_centres` generates for ``lattice``, counted
    without generating them (rows times the pegs of each row inside the region; exact up to the pegs
    on the region's edges)."""
    (x0, y0), (x1, y1) = lattice.region
    a = lattice.spacing
    row_height = a * (math.sqrt(3) / 2 if lattice.kind == "hex" else 1.0)
    rows = math.floor((y1 - y0) / row_height) + 1
    per_row = math.floor((x1 - x0) / a) + 1
    return int(rows * per_row)


def peg_count(obstacles) -> int:
    """Every peg of ``[environment.obstacles]``: the single pegs and those of every lattice."""
    if obstacles is None:
        return 0
    return len(obstacles.pegs) + sum(lattice_peg_count(lattice) for lattice in obstacles.lattices)


MAX_STEPS = 1e15   # beyond, a step count is no run (and no integer to loop over): refused as it stands


def step_count(scene) -> float:
    """The run's time steps as a float (``numerics.dt = 1e-308`` gives 1e308, not an overflow)."""
    if scene.run.mode == "static":
        return float(scene.run.load_steps)
    return scene.duration / scene.numerics.dt


def sample_count(scene) -> float:
    """Samples a run records (a static solve: one a load step; adaptive: those of the nominal step)."""
    if scene.run.mode == "static":
        return scene.run.load_steps + 2.0
    steps = step_count(scene)
    if steps > MAX_STEPS:
        return steps / scene.numerics.output_every
    return scene.n_steps // scene.numerics.output_every + 2.0


def memory_estimate(scene) -> dict[str, float]:
    """Bytes a run of ``scene`` holds at its peak, by item (``obstacles``, ``samples``, ``reports``)."""
    nodes = scene.numerics.N
    samples = sample_count(scene)
    sample_bytes = 8.0 * FLOATS_PER_NODE * nodes * samples
    return {"obstacles": BYTES_PER_PEG * float(peg_count(scene.obstacles)),
            "samples": SAMPLE_COPIES * sample_bytes,
            "reports": REPORT_COPIES * sample_bytes}


def vtk_estimate(scene, every: int) -> tuple[int, float]:
    """(files, bytes) of the ParaView series of ``scene`` written every ``every``-th sample."""
    files = -(-sample_count(scene) // every)
    return files, files * (VTK_BYTES_PER_NODE * scene.numerics.N + VTK_FILE_BYTES)


def _fitting_output_every(scene, limit: float) -> int:
    """The smallest ``numerics.output_every`` whose samples and reports fit in ``limit`` with the rest."""
    items = memory_estimate(scene)
    room = limit - BASE_BYTES - items["obstacles"]
    sample_part = items["samples"] + items["reports"]
    if room <= 0 or not math.isfinite(sample_part):
        return max(1, int(min(step_count(scene), MAX_STEPS)))
    return max(1, math.ceil(scene.numerics.output_every * sample_part / room))


def _size(value: float) -> str:
    return f"{value / GB:.3g} GB" if value >= 0.1 * GB else f"{value / 1e6:.3g} MB"


def resource_problems(scene, vtk_every: Optional[int] = None) -> list[str]:
    """One line per budget the run of ``scene`` would exceed (empty: within budget); ``vtk_every``: the
    ParaView series is written too, every ``vtk_every``-th sample (:func:`output_problems`)."""
    return memory_problems(scene) + ([] if vtk_every is None else output_problems(scene, vtk_every))


def memory_problems(scene) -> list[str]:
    """The memory budget: the largest item named when the whole run's estimate exceeds it."""
    steps = step_count(scene)
    if not steps <= MAX_STEPS:
        return [f"numerics.dt = {scene.numerics.dt:g} with run.periods = {scene.run.periods:g}: {steps:.3g} time steps "
                f"(allowed: at most {MAX_STEPS:.0e}; a larger numerics.dt or fewer run.periods)"]
    problems = []
    limit = memory_limit_gb() * GB
    items = memory_estimate(scene)
    total = BASE_BYTES + sum(items.values())
    if total > limit:
        item, largest = max(items.items(), key=lambda kv: kv[1])
        what = {
            "obstacles": lambda: (f"environment.obstacles: {peg_count(scene.obstacles):.4g} pegs "
                                  f"({len(scene.obstacles.pegs)} single, {len(scene.obstacles.lattices)} lattices) "
                                  f"need about {_size(largest)} (a spacing larger or a region smaller)"),
            "samples": lambda: (f"run.periods = {scene.run.periods:g} at numerics.dt = {scene.numerics.dt:g} and "
                                f"numerics.output_every = {scene.numerics.output_every}: {sample_count(scene):.4g} "
                                f"recorded samples of {scene.numerics.N} nodes need about {_size(largest)} (raise "
                                f"numerics.output_every to {_fitting_output_every(scene, limit)} or more, or shorten "
                                f"the run)"),
            "reports": lambda: (f"numerics.output_every = {scene.numerics.output_every}: the reports over "
                                f"{sample_count(scene):.4g} samples need about {_size(largest)}"),
        }[item]()
        problems.append(f"{what}; the whole run about {_size(total)}, over the memory budget of {_size(limit)} "
                        f"(allowed: at most {memory_limit_gb():g} GB; --max-memory GB raises it)")
    return problems


def output_problems(scene, vtk_every: int) -> list[str]:
    """The output budget of the ParaView series written every ``vtk_every``-th sample."""
    files, written = vtk_estimate(scene, vtk_every)
    out_limit = output_limit_gb() * GB
    if files > MAX_VTK_FILES:
        return [f"--vtk-every {vtk_every}: the ParaView series would have {files:.4g} files (allowed: at most "
                f"{MAX_VTK_FILES}; a larger --vtk-every)"]
    if written > out_limit:
        return [f"--vtk-every {vtk_every}: the ParaView series would write about {_size(written)}, over the output "
                f"budget of {_size(out_limit)} (allowed: at most {output_limit_gb():g} GB; a larger --vtk-every, "
                f"or --max-output GB raises it)"]
    return []


__all__ = ["resource_problems", "memory_problems", "output_problems", "memory_estimate", "vtk_estimate", "peg_count", "limits", "memory_limit_gb",
           "output_limit_gb", "DEFAULT_MEMORY_GB", "DEFAULT_OUTPUT_GB"]
