# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Convergence of the two crawler solvers: error against run time
#
# The crawler of Van Stratum, Clark & Shoele is a planar Kirchhoff rod with
# Kelvin–Voigt bending damping, driven by a travelling torque wave
# $Q = Q_\mathrm{amp}\cos 2\pi n_w (s - ct)$ over regularised anisotropic
# Coulomb friction (docs/theory/rod.md, docs/theory/environment.md#theory-friction, docs/theory/actuation.md#theory-torque-wave). In dimensionless form ($L = m = c = 1$)
#
# $$ \ddot{\mathbf r} = \mathbf N' + (1+\varepsilon)\,\mathbf f(\dot{\mathbf r}, \theta), \qquad
#    M' + (1+\varepsilon)^{p_T}\,(\boldsymbol\tau \times \mathbf N)\cdot\mathbf k + (1+\varepsilon)^{p_Q} Q = 0,$$
# $$ \mathbf r' = (1+\varepsilon)\boldsymbol\tau(\theta), \qquad
#    M = EI\,(\theta' + \alpha\,\dot\theta'), \qquad \varepsilon = \mathbf N\cdot\boldsymbol\tau / EA .$$
#
# Two discretisations solve it:
#
# * the **box method** (the paper's): six unknowns per node, cell-centred
#   boxes, second order in $\Delta s$ (docs/theory/box_method.md#theory-box);
# * the **mixed finite-element method** (FEniCSx): the weak form of
#   `forms/planar_rod.py` with P1 position, angle and moment and a DG0 force
#   (docs/theory/fem.md#theory-fem), also second order in $h$ for these quantities.
#
# Both are stepped implicitly with backward Euler (first order, the paper's
# choice) or BDF2 (second order): $\dot y_n \approx (a_0 y_n + a_1 y_{n-1} +
# a_2 y_{n-2})/\Delta t$.
#
# This demo refines $N$ and $\Delta t$ separately and together, prints the
# errors against a Richardson estimate with the observed orders, and draws the
# work–precision plot (stride error against wall time). Set `FEM_ROD_DEMO_PERIODS`
# to run longer (the nominal study uses 20 periods).

# +
import os
from pathlib import Path

from fem_rod.io.scenes import load_scene
from fem_rod.studies.convergence import format_table, run_study, table, work_precision

periods = float(os.environ.get("FEM_ROD_DEMO_PERIODS", "3"))
out = Path(os.environ.get("FEM_ROD_DEMO_OUT", "out/convergence_demo"))
scene = load_scene(Path(__file__).resolve().parent / "scenes" / "nominal.toml",
                   [f"periods={periods}", "run.measure_periods=1"])
# -

# ## Refinement levels
#
# Nodes double their cells at each level; the step halves. Every run is cached
# under `out/runs`, so running the demo again only recomputes what is missing.

# +
nodes = [13, 25, 49]
steps = [scene.period / k for k in (25, 50, 100)]
solvers = ["box", "fem"]
try:
    import dolfinx  # noqa: F401
except ImportError:
    solvers = ["box"]
sequences, levels = run_study(scene, solvers, ["backward_euler", "bdf2"], nodes, steps, out, progress=False)
rows = table(sequences, levels)
# -

# ## Errors and observed orders
#
# `space` rows refine $N$ at the smallest step: the observed order should be
# near 2 for both solvers. `time` rows refine $\Delta t$ at the largest $N$:
# near 1 for backward Euler and 2 for BDF2 on smooth quantities (a run started
# impulsively from rest can show less over the first periods).

print(format_table([row for row in rows if row.quantity in ("stride", "head_y")]))

# ## Work–precision
#
# For the same wall time BDF2 is far more accurate than backward Euler; the
# plot is written next to the cached runs.

plot = work_precision(sequences, levels, out / "work_precision.png")
print(f"work-precision plot: {plot}")
