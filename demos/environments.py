# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Environments: slopes, friction patches, swimming and pegs
#
# The `[environment]` table of a scene (docs/environment.md) puts the body somewhere other than
# the paper's flat, uniform ground: on a slope, across a patch of other friction, in a viscous
# medium (resistive-force theory), or among rigid obstacles — pegs, peg lattices and walls
# (docs/obstacles.md). One law serves both solvers: the box rows take it at the cell means, the
# FEM's weak form at the nodes.
#
# This demo runs the environment scenes of `demos/scenes/` against the flat nominal crawler,
# with both solvers, and prints stride, speed, efficiency and wall time; then it runs the
# crawler among pegs at three lattice spacings, and reads the contact observables of the run
# (which pegs it touched, how hard, for how long). Results go to `out/environments/`: the VTK
# series of every box run (with `obstacles.vtp` for the peg scene) and GIFs of the flat and the
# peg runs (`FEM_ROD_DEMO_OUT` moves them). Run it with `.venv/bin/python demos/environments.py`
# (about a minute: `FEM_ROD_DEMO_PERIODS` sets the periods of each run, 6 by default;
# `FEM_ROD_DEMO_SOLVERS=box` leaves out the FEM, `FEM_ROD_DEMO_NO_GIF=1` the GIFs).

# +
import os
import time
from pathlib import Path

from fem_rod.io.vtk import write_pvd
from fem_rod.observables import measure_gait
from fem_rod.observables.obstacles import obstacle_contacts
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

SCENES = Path(__file__).parent / "scenes"
OUT = Path(os.environ.get("FEM_ROD_DEMO_OUT", "out/environments"))
PERIODS = float(os.environ.get("FEM_ROD_DEMO_PERIODS", "6"))
SOLVERS = tuple(os.environ.get("FEM_ROD_DEMO_SOLVERS", "box,fem").split(","))


def run(name, solver, overrides=()):
    scene = load_scene(SCENES / f"{name}.toml", [f"periods={PERIODS:g}", *overrides])
    started = time.perf_counter()
    result = simulate(scene, solver)
    wall = time.perf_counter() - started
    if not result.completed:
        raise RuntimeError(f"{name} ({solver}) failed: {result.message}")
    gait = measure_gait(result.trajectory, scene.period, min(scene.run.measure_periods, int(PERIODS) - 1))
    return scene, result, gait, wall
# -

# ## The scenes against the flat ground
#
# `slope`: the crawler facing uphill on an incline; `friction_patch`: a patch of other friction
# coefficients across its path; `swimming_rft`: no ground, a resistive medium with C_n/C_t = 2
# (the body swims against the wave); `peg_array`: the nominal crawler among hexagonal pegs;
# `sidewinding_3d`: two orthogonal curvature waves a quarter period apart on a ground that can be
# left (3D): the body lifts parts of itself and moves across its own axis (its speed, not its
# stride along the wave, is the number to read).

# +
runs = {}
print(f"{'scene':16s} {'solver':>6s} {'stride':>9s} {'speed':>8s} {'efficiency':>11s} {'wall (s)':>9s}")
for name in ("nominal", "slope", "friction_patch", "swimming_rft", "peg_array", "sidewinding_3d"):
    for solver in SOLVERS:
        scene, result, gait, wall = run(name, solver)
        runs[name, solver] = (scene, result)
        print(f"{name:16s} {solver:>6s} {gait.stride:+9.4f} {gait.speed:8.4f} {gait.efficiency:11.3e} {wall:9.2f}")
        if solver == "box":
            write_pvd(OUT / name, result.trajectory, scene, every=5)
# -

# ## Among pegs: the spacing matters
#
# The same crawler among lattices of spacing 0.2, 0.25 and 0.4 L (`--set peg_spacing=…`; the
# study `demos/sweeps/peg_spacing.toml` sweeps it finely with `fem-rod sweep`). The contact
# observables say how many pegs the body touched, for what share of the run, and which was
# loaded most.

# +
print(f"{'spacing':>8s} {'stride':>9s} {'touched':>8s} {'in contact':>11s}  most loaded")
for spacing in (0.2, 0.25, 0.4):
    scene, result, gait, wall = run("peg_array", "box", [f"peg_spacing={spacing}"])
    contacts = obstacle_contacts(scene, result.trajectory, at_cells=True)
    most = contacts["contacts"][0] if contacts["contacts"] else None
    loaded = f"{most['obstacle']}: peak {most['peak_force']:.3g}, {most['time_in_contact']:.3g} in contact" \
        if most else "none"
    print(f"{spacing:8.2f} {gait.stride:+9.4f} {contacts['touched']:8d} {contacts['fraction_in_contact']:11.1%}  {loaded}")
# -

# ## Pictures
#
# GIFs of the flat and the peg runs (box solver); the pegs near the body's path are drawn.

# +
if os.environ.get("FEM_ROD_DEMO_NO_GIF") is None:
    from fem_rod.viz.animate import animate

    for name in ("nominal", "peg_array", "sidewinding_3d"):
        scene, result = runs[name, "box"]
        print("animation:", animate(result.trajectory, scene, OUT / f"{name}.gif", frames=60))
print("VTK series:", ", ".join(str(OUT / name / "body.pvd") for name in
                               ("nominal", "slope", "friction_patch", "swimming_rft", "peg_array",
                                "sidewinding_3d")))
# -
