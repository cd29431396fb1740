# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Rods in three dimensions: the box method and the FEM side by side
#
# A scene with `dim = 3` runs the full rod of docs/theory/rod.md#theory-kinematics and #theory-balance-laws: position, Euler
# parameters (a quaternion per node), force, moment and strain, with the torsion
# gauge fixed by the polar rotary inertia J (`docs/box_method.md`,
# `docs/fem_solver.md`). This demo runs the three 3D scenes of `demos/scenes/`
# with both solvers:
#
# 1. `bent_cantilever_3d`: the 45° bend of Bathe & Bolourchi (1979) under an
#    out-of-plane tip load (a static solve by load stepping), refined in N;
# 2. `tumbling_rod_3d`: a free rod spinning about a tilted axis while it flexes
#    out of plane; its linear and angular momentum and its energy are constants
#    of the motion, so their drift is the solver's error;
# 3. `crawler_out_of_plane_3d`: the paper's crawler with a part of the torque
#    wave about the material normal, on a plane that carries the body.
#
# Results go to `out/rods_3d/`: the VTK series of every run (open the `.pvd` in
# ParaView) and an animation of the 3D crawler (`FEM_ROD_DEMO_OUT` moves them).
# Run it with `.venv/bin/python demos/rods_3d.py` (about 40 s; `FEM_ROD_DEMO_QUICK=1`
# leaves out the finest tumbling run, 3/4 of that time, as the test of this demo does).

# +
import os
import time
from pathlib import Path

import numpy as np
from scipy.integrate import trapezoid

from fem_rod.io.vtk import write_pvd
from fem_rod.observables import energy_budget, measure_gait
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

SCENES = Path(__file__).parent / "scenes"
OUT = Path(os.environ.get("FEM_ROD_DEMO_OUT", "out/rods_3d"))
SOLVERS = ("box", "fem")
TUMBLING_LEVELS = ((21, 0.01), (41, 0.005), (81, 0.0025))[:2 if os.environ.get("FEM_ROD_DEMO_QUICK") else 3]


def run(name, solver, overrides=()):
    scene = load_scene(SCENES / f"{name}.toml", list(overrides))
    started = time.perf_counter()
    result = simulate(scene, solver)
    if not result.completed:
        raise RuntimeError(f"{name} with {solver}: {result.message}")
    return scene, result.trajectory, time.perf_counter() - started
# -

# ## 1. The 45° bend cantilever
#
# Radius 100 in, EI = GJ = 8.33e5 lb in², 600 lb normal to the bend's plane. Our
# rod is unshearable; the literature's beams are shearable, so agreement within a
# few tenths of an inch is what to expect (`tests/test_ends_and_loads.py`).

# +
BEND_LENGTH = 100.0 * np.pi / 4      # inches
PUBLISHED = {"Bathe–Bolourchi 1979": (-23.5, -13.4, 53.4), "Kynema LSFE (converged)": (-23.646, -13.721, 53.578)}

print(f"{'solver':>6} {'N':>4} {'tip displacement (in)':>32} {'wall (s)':>9}")
for solver in SOLVERS:
    for n_nodes in (11, 21, 41, 81):
        scene, traj, wall = run("bent_cantilever_3d", solver, [f"N={n_nodes}"])
        tip = (traj["r"][-1, -1] - traj["r"][0, -1]) * BEND_LENGTH
        print(f"{solver:>6} {n_nodes:>4} {np.array2string(tip, precision=4):>32} {wall:>9.2f}")
    write_pvd(OUT / f"bent_cantilever_{solver}", traj, scene)
for source, tip in PUBLISHED.items():
    print(f"{source}: {tip}")
# -

# The box method converges at second order in N and the FEM (P1 with the
# geodesic rotation between nodes) at fourth order at the nodes, to the same tip,
# (-23.5601, -13.6049, 53.4731) in. The scene keeps the default moment balance
# (Tjavaras's (1+ε) powers); with `body.moment_balance = "kirchhoff"` both reach
# the tip of an independent shooting of the Kirchhoff rod, (-23.5585, -13.6040,
# 53.4718) in (`tests/test_ends_and_loads.py::test_bathe_bolourchi_bend_tip`).

# ## 2. The tumbling free rod
#
# No ground, no damping, no muscles. With `V`, `r`, the tangent `τ` and the spin
# `ω_τ` about it, the momenta are `P = ∫ V ds` and `L = ∫ (r × V + J ω_τ τ) ds`;
# the energy is the kinetic plus elastic energy of `fem_rod.observables.energy_budget`.

# +
def drifts(traj, scene):
    spin = np.einsum("tni,tni->tn", traj["omega"], traj["tangent"])
    momentum = trapezoid(traj["V"], traj.s, axis=1)
    angular = trapezoid(np.cross(traj["r"], traj["V"])
                        + scene.body.polar_inertia * spin[..., None] * traj["tangent"], traj.s, axis=1)
    budget = energy_budget(traj, scene)
    energy = budget.kinetic + budget.elastic
    relative = lambda x: np.abs(x - x[0]).max() / np.abs(x).max()  # noqa: E731
    return relative(momentum), relative(angular), relative(energy)


print(f"{'solver':>6} {'N':>4} {'dt':>7} {'|ΔP|/|P|':>10} {'|ΔL|/|L|':>10} {'|ΔE|/E':>10} {'wall (s)':>9}")
for solver in SOLVERS:
    for n_nodes, dt in TUMBLING_LEVELS:
        scene, traj, wall = run("tumbling_rod_3d", solver, [f"N={n_nodes}", f"dt={dt}"])
        p, l, e = drifts(traj, scene)
        print(f"{solver:>6} {n_nodes:>4} {dt:>7} {p:>10.2e} {l:>10.2e} {e:>10.2e} {wall:>9.2f}")
    write_pvd(OUT / f"tumbling_rod_{solver}", traj, scene, every=4)
# -

# The FEM's momentum equation is in global components, so it keeps the linear
# momentum to round-off; the box method writes it in the body frame (docs/theory/rod.md#theory-balance-laws),
# so its P drifts with the discretisation error. With BDF2 and N, Δt refined
# together the other drifts fall at about second order in both solvers.

# ## 3. A crawler with an out-of-plane torque
#
# A third of the torque wave acts about the material normal, so the body lifts
# and rolls; the plane's support `-c V_z` carries it (`ground.support_damping`).

# +
print(f"{'solver':>6} {'stride':>9} {'max height':>11} {'efficiency':>11} {'wall (s)':>9}")
for solver in SOLVERS:
    scene, traj, wall = run("crawler_out_of_plane_3d", solver)
    gait = measure_gait(traj, scene.period, scene.run.measure_periods)
    height = np.abs(traj["r"][..., 2]).max()
    print(f"{solver:>6} {gait.stride:>9.4f} {height:>11.2e} {gait.efficiency:>11.2e} {wall:>9.2f}")
    write_pvd(OUT / f"crawler_out_of_plane_{solver}", traj, scene, every=5)
    crawler = (scene, traj)
# -

# Read these strides as a demonstration, not as converged numbers. Nothing resists
# the roll of the body about its own axis (the torque is fixed to the material
# frame; no contact moment), so the roll drifts from period to period and with it
# the gait: the last four periods' strides spread by 10 %, and the measured stride
# moves with the discretisation at the 5 % level. Measured (10 periods, last 4):
# box −0.587, −0.575, −0.549, −0.578 at (N, Δt) = (50, 0.02), (100, 0.01),
# (200, 0.005), (400, 0.005); FEM −0.595, −0.577, −0.577 at the first three. A
# larger polar inertia (`body.rotary_inertia = 0.01`) does not settle it within
# 10 periods (box −0.555, −0.560, −0.528). Converged 3D comparisons of the two
# solvers are in `tests/test_fem_spatial.py` (half a period, J = 0.01, no support:
# second order).

# +
try:
    from fem_rod.viz.animate import animate

    print("animation:", animate(crawler[1], crawler[0], OUT / "crawler_out_of_plane.gif", frames=60))
except ImportError as missing:     # the viz extra is not installed
    print(f"animation skipped ({missing})")
print(f"VTK series in {OUT}/*/body.pvd")
# -
