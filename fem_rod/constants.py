"""Numbers that the numba kernels and the UFL forms share: regularisation cut-offs and array layouts.

A plain module (no imports), so that the pure-UFL ``forms`` and the numba ``physics`` read the
same values without depending on each other (docs/environment.md, docs/obstacles.md).
"""

# The smooth switch S(x) = (1 + tanh x)/2 is clamped beyond ±SWITCH_CLAMP, where tanh is ±1 to the last bit
# of a double; the clamp keeps the derivative finite (UFL differentiates tanh through cosh(2x)).
SWITCH_CLAMP = 20.0
# The softplus φ(x) = ln(1 + eˣ) and the logistic σ = φ' are clamped at ±X_CUT: φ = x, σ = 1 above and
# φ = σ = 0 below (e^-40 = 4e-18), so a contact law is exactly zero beyond the gap X_CUT δ.
X_CUT = 40.0
# The contact pressure that cannot pull, N(E, D) = η E φ((E - D)/(η E)): its width η, and no contact at all
# for an elastic part E below E_FLOOR.
NO_PULL_WIDTH = 0.02
E_FLOOR = 1e-100
# Step of the complex-step derivatives (exact to round-off for any step this small).
COMPLEX_STEP = 1e-30
# The rotation exponential and logarithm need tan(x)/x and atan(x)/x; below SERIES_LIMIT their closed forms
# lose digits (0/0 at x = 0), so every implementation sums these truncated series in x² instead (the
# truncation error is below 1e-16 there): tan(x)/x = Σ c_k x^(2k), atan(x)/x = Σ d_k x^(2k), k = 0 … 6.
SERIES_LIMIT = 1e-2
TAN_OVER_X = (1.0, 1.0 / 3.0, 2.0 / 15.0, 17.0 / 315.0, 62.0 / 2835.0, 1382.0 / 155925.0, 21844.0 / 6081075.0)
ATAN_OVER_X = (1.0, -1.0 / 3.0, 1.0 / 5.0, -1.0 / 7.0, 1.0 / 9.0, -1.0 / 11.0, 1.0 / 13.0)

# One obstacle as a record (a row of the obstacle table): kind, a point, a normal, radius, Coulomb μ.
R_KIND, R_X, R_Y, R_Z, R_NX, R_NY, R_NZ, R_RADIUS, R_FRICTION = range(9)
N_RECORD = 9
PEG, WALL = 0.0, 1.0
# The obstacles' law as a vector: stiffness k, damping c_o, smoothing δ, friction speed ε_o, rod radius a.
L_STIFFNESS, L_DAMPING, L_SMOOTHING, L_EPS, L_RADIUS = range(5)
N_LAW = 5
# The FEM keeps the obstacles near each node in this many slots of one record each; an unused slot holds a
# peg this far away (beyond every contact range: exactly no force).
OBSTACLE_SLOTS = 4
FAR_AWAY = 1e6
