"""Manufactured solutions of the FEM weak forms (docs/theory/fem.md#theory-fem, docs/theory/rod.md#theory-reference-solutions), planar and 3D.

A chosen smooth motion — position ``r(s, t)``, rotation field (the angle ``θ`` in the plane,
a quaternion ``q`` in 3D), strain ``ε``, internal force ``N`` — is made exact by the
distributed force and couple that balance it. The forcing comes from the strong form of
docs/theory/rod.md#theory-balance-laws (Kirchhoff's balance with Tjavaras' powers, Kelvin–Voigt bending, torsion and
axial damping, rotary inertia), derived here with sympy, independently of the UFL terms:

    f = m ∂²r/∂t² - ∂N/∂s,
    q = R (I ω̇ + ω × I ω) - ∂(R m)/∂s - (1+ε)³ τ × N,      m = K (Ω + α ∂Ω/∂t),

and the exact fields satisfy the constraint ``r' = (1+ε) τ``, the axial law
``N·τ = EA (ε + α_a ε̇)`` and the free-end conditions (``Ω``, ``ε`` and the normal force
vanish at both ends) by construction. ``r`` is ``r(0, t) + ∫ (1+ε) τ ds`` by Gauss–Legendre
quadrature. The solvers start from the exact state and are driven by ``f`` and ``q``
(:class:`fem_rod.solvers.hooks.DistributedLoads`); the nodal errors of the position and the
frames at the final time give the observed orders (fitted with ``polyfit``): second in N
for P1-DG0 (planar and 3D), higher for P2-DG1; second in Δt for BDF2, first for backward Euler.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp

from fem_rod.solvers import make_solver
from fem_rod.solvers.hooks import DistributedLoads
from tests.conftest import make_scene, needs_dolfinx

pytestmark = [pytest.mark.fem, needs_dolfinx]

S, T = sp.symbols("s t", real=True)
BODY = {"EI": 1.3, "GJ": 0.9, "EA": 50.0, "alpha": 0.2, "alpha_axial": 0.1, "bending_inertia": 0.01,
        "rotary_inertia": 0.02}
GAUSS = np.polynomial.legendre.leggauss(16)
SHAPE = S ** 2 - 2 * S ** 3 / 3              # its slope 2 s (1 - s) vanishes at both ends


def axis_angle(axis, angle):
    half = angle / 2
    return sp.Matrix([sp.cos(half), *(sp.sin(half) * sp.Integer(a) for a in axis)])


def product(p, q):
    return sp.Matrix([p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
                      p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
                      p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
                      p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]])


def compiled(expression):
    """A numpy function (s array, t) → (n,) for a scalar expression, (n, k) for a k-vector."""
    matrix = sp.Matrix([expression]) if isinstance(expression, sp.Expr) else sp.Matrix(expression)
    entries = [sp.lambdify((S, T), entry, "numpy", cse=True) for entry in matrix]

    def evaluate(s, t):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        values = np.stack([np.broadcast_to(np.asarray(f(s, t), dtype=float), s.shape) for f in entries], axis=-1)
        return values[:, 0] if isinstance(expression, sp.Expr) else values
    return evaluate


def rotations(q):
    """R(q) for unit quaternions (n, 4): (n, 3, 3), columns τ, n, b (docs/theory/rod.md#theory-euler-parameters)."""
    q0, q1, q2, q3 = q.T
    return np.stack([np.stack([q0 ** 2 + q1 ** 2 - q2 ** 2 - q3 ** 2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)], -1),
                     np.stack([2 * (q1 * q2 + q0 * q3), q0 ** 2 - q1 ** 2 + q2 ** 2 - q3 ** 2, 2 * (q2 * q3 - q0 * q1)], -1),
                     np.stack([2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0 ** 2 - q1 ** 2 - q2 ** 2 + q3 ** 2], -1)],
                    axis=1)


def G_times(q, v):
    """G(q) v for quaternion arrays (n, 4): docs/theory/rod.md#theory-euler-parameters, shape (n, 3)."""
    q0, q1, q2, q3 = q.T
    v0, v1, v2, v3 = v.T
    return np.stack([-q1 * v0 + q0 * v1 + q3 * v2 - q2 * v3, -q2 * v0 - q3 * v1 + q0 * v2 + q1 * v3,
                     -q3 * v0 + q2 * v1 - q1 * v2 + q0 * v3], axis=-1)


def local_to_global(R, v):
    return np.einsum("nij,nj->ni", R, v)


class Exact:
    """The manufactured motion of one dimension (module docstring), as numpy functions of (s, t).

    sympy gives the quaternion field and its partial derivatives, and the strain's; the rest
    follows by the kinematics of docs/theory/rod.md#theory-kinematics: ``Ω = 2 G(q) q'``, ``ω = 2 G(q) q̇``, ``R' = R [Ω]×``,
    ``Ṙ = R [ω]×`` (local vectors), with ``G(a) a = 0`` for the second derivatives.
    """

    PARTIALS = {"q": (0, 0), "q_s": (1, 0), "q_t": (0, 1), "q_ss": (2, 0), "q_st": (1, 1), "q_tt": (0, 2),
                "q_sst": (2, 1)}

    def __init__(self, dim: int):
        self.dim = dim
        strain = sp.Rational(1, 20) * S ** 2 * (1 - S) ** 2 * sp.sin(T + 1)
        if dim == 2:
            q = axis_angle((0, 0, 1), sp.Rational(3, 10) * sp.sin(2 * T) + sp.Rational(3, 2) * sp.cos(3 * T) * SHAPE)
            start = sp.Matrix([sp.Rational(1, 5) * sp.sin(T), sp.Rational(1, 10) * T ** 2, 0])
        else:
            q0 = product(axis_angle((0, 0, 1), sp.Rational(3, 10) * sp.sin(2 * T)),
                         axis_angle((1, 0, 0), sp.Rational(1, 5) * sp.sin(T)))
            q = product(product(q0, axis_angle((0, 1, 0), sp.Rational(4, 5) * sp.sin(2 * T + 1) * SHAPE)),
                        axis_angle((0, 0, 1), sp.Rational(3, 2) * sp.cos(3 * T) * SHAPE))
            start = sp.Matrix([sp.Rational(1, 5) * sp.sin(T), sp.Rational(1, 10) * T ** 2,
                               sp.Rational(1, 20) * sp.sin(2 * T)])
        self._q = {name: compiled(q.diff(S, ns).diff(T, nt)) for name, (ns, nt) in self.PARTIALS.items()}
        self._eps = {(ns, nt): compiled(strain.diff(S, ns).diff(T, nt)) for ns, nt in
                     ((0, 0), (1, 0), (0, 1), (1, 1), (0, 2))}
        self._start = [compiled(start.diff(T, k)) for k in range(3)]
        self._lateral = [compiled(sp.Matrix([2 * sp.cos(T), sp.sin(T) if dim == 3 else 0]))]

    def kinematics(self, s, t) -> dict:
        """Every field the forcing needs at the points s (global vectors unless named local)."""
        q = {name: f(s, t) for name, f in self._q.items()}
        R = rotations(q["q"])
        omega_s = 2 * G_times(q["q"], q["q_s"])                          # Ω (local)
        omega_s_t = 2 * (G_times(q["q_t"], q["q_s"]) + G_times(q["q"], q["q_st"]))
        omega_s_s = 2 * G_times(q["q"], q["q_ss"])
        omega_s_st = 2 * (G_times(q["q_s"], q["q_st"]) + G_times(q["q_t"], q["q_ss"]) + G_times(q["q"], q["q_sst"])
                          + G_times(q["q_st"], q["q_s"]))
        spin = 2 * G_times(q["q"], q["q_t"])                               # ω (local)
        spin_t = 2 * G_times(q["q"], q["q_tt"])
        e = {key: f(s, t) for key, f in self._eps.items()}
        return dict(q=q["q"], R=R, curvature=omega_s, curvature_t=omega_s_t, curvature_s=omega_s_s,
                    curvature_st=omega_s_st, spin=spin, spin_t=spin_t, eps=e)

    def fields(self, s, t) -> dict:
        """Strain, internal force N (global), moment m (local), and the forcing f, q (global)."""
        body, k = BODY, self.kinematics(s, t)
        R, eps = k["R"], k["eps"]
        unit = np.eye(3)
        basis = [R[:, :, i] for i in range(3)]                                # τ, n, b
        basis_s = [local_to_global(R, np.cross(k["curvature"], unit[i])) for i in range(3)]
        s = np.atleast_1d(s)
        g = self._lateral[0](s, t)
        axial = body["EA"] * (eps[(0, 0)] + body["alpha_axial"] * eps[(0, 1)])
        axial_s = body["EA"] * (eps[(1, 0)] + body["alpha_axial"] * eps[(1, 1)])
        bump, bump_s = s * (1 - s), 1 - 2 * s
        force = axial[:, None] * basis[0] + bump[:, None] * (g[:, :1] * basis[1] + g[:, 1:] * basis[2])
        force_s = (axial_s[:, None] * basis[0] + axial[:, None] * basis_s[0]
                   + bump_s[:, None] * (g[:, :1] * basis[1] + g[:, 1:] * basis[2])
                   + bump[:, None] * (g[:, :1] * basis_s[1] + g[:, 1:] * basis_s[2]))
        stiffness = np.array([body["GJ"], body["EI"], body["EI"]])
        moment = stiffness * (k["curvature"] + body["alpha"] * k["curvature_t"])                 # local
        moment_s = stiffness * (k["curvature_s"] + body["alpha"] * k["curvature_st"])
        global_moment_s = local_to_global(R, np.cross(k["curvature"], moment) + moment_s)        # (R m)'
        if self.dim == 2:   # the plane has no spin about τ: only I θ̈ about b
            inertial = body["bending_inertia"] * k["spin_t"]
        else:
            inertia = np.array([body["rotary_inertia"], body["bending_inertia"], body["bending_inertia"]])
            inertial = inertia * k["spin_t"] + np.cross(k["spin"], inertia * k["spin"])
        stretch = 1.0 + eps[(0, 0)]
        couple = (local_to_global(R, inertial) - global_moment_s
                  - stretch[:, None] ** 3 * np.cross(basis[0], force))
        return dict(strain=eps[(0, 0)], force=force, moment=moment, couple=couple,
                    minus_force_slope=-force_s, spin=k["spin"], q=k["q"], R=R)

    def chord(self, s, t, derivative):
        """∂^k/∂t^k of (1+ε) τ, k = 0, 1, 2."""
        k = self.kinematics(s, t)
        R, eps, spin, spin_t = k["R"], k["eps"], k["spin"], k["spin_t"]
        e1 = np.array([1.0, 0.0, 0.0])
        tangent = R[:, :, 0]
        tangent_t = local_to_global(R, np.cross(spin, e1))
        if derivative == 0:
            return (1 + eps[(0, 0)])[:, None] * tangent
        if derivative == 1:
            return eps[(0, 1)][:, None] * tangent + (1 + eps[(0, 0)])[:, None] * tangent_t
        tangent_tt = local_to_global(R, np.cross(spin, np.cross(spin, e1)) + np.cross(spin_t, e1))
        return (eps[(0, 2)][:, None] * tangent + 2 * eps[(0, 1)][:, None] * tangent_t
                + (1 + eps[(0, 0)])[:, None] * tangent_tt)

    def position(self, s, t, derivative=0):
        """r, ∂r/∂t or ∂²r/∂t² at the points s: r(0, t) + ∫ (1+ε) τ (Gauss–Legendre on [0, s])."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        points, weights = GAUSS
        nodes = 0.5 * np.outer(s, points + 1.0)                       # (n, 16)
        values = self.chord(nodes.ravel(), t, derivative).reshape(nodes.shape + (3,))
        return self._start[derivative](np.zeros(1), t)[0] + 0.5 * s[:, None] * np.einsum("g,ngk->nk", weights, values)

    def loads(self) -> DistributedLoads:
        return DistributedLoads(lambda s, t: self.position(s, t, 2) + self.fields(s, t)["minus_force_slope"],
                                lambda s, t: self.fields(s, t)["couple"], "manufactured solution")

    def tangents(self, s, t):
        return rotations(self._q["q"](s, t))[:, :, 0]


def set_exact_state(solver, exact: Exact, dim: int) -> None:
    """The solver's newest level (and the rates its first step reads) at the exact state of t = 0."""
    from fem_rod.solvers.fem import compat

    def coordinates(index):
        space, dofs = compat.collapse(solver.W.sub(index))
        return space.tabulate_dof_coordinates()[:, 0], dofs

    def angle(x, t):
        tangent = exact.tangents(x, t)
        return np.unwrap(np.arctan2(tangent[:, 1], tangent[:, 0]))

    field = lambda name, part=slice(None): (lambda x, t: exact.fields(x, t)[name][..., part])  # noqa: E731
    if dim == 2:
        fields = {0: lambda x, t: exact.position(x, t)[:, :2], 1: angle, 2: field("force", slice(0, 2)),
                  3: field("moment", 2), 4: field("strain")}
        rates = {0: lambda x, t: exact.position(x, t, 1)[:, :2], 1: lambda x, t: exact.fields(x, t)["spin"][:, 2]}
    else:
        fields = {0: exact.position, 1: field("q"), 3: field("force"), 4: field("moment"), 5: field("strain")}
        rates = {0: lambda x, t: exact.position(x, t, 1)}
    for target in (solver.u_now, solver.u_old, solver.u):
        for index, function in fields.items():
            points, dofs = coordinates(index)
            target.x.array[dofs] = np.ravel(function(points, 0.0))
    for index, function in rates.items():
        points, dofs = coordinates(index)
        solver.rate_now.x.array[dofs] = np.ravel(function(points, 0.0))
    if dim == 3:
        solver.spin_now.x.array[:] = field("spin")(solver.spin_space.tabulate_dof_coordinates()[:, 0], 0.0).ravel()
        solver.curvature_now.interpolate(solver._curvature_expression)   # of u: the exact nodal frames
        solver.curvature_old.x.array[:] = solver.curvature_now.x.array


def nodal_errors(dim, n_nodes, dt, duration, scheme="bdf2", elements="P1-DG0"):
    """(max nodal position error, max nodal tangent error) at t = duration."""
    exact_motion = exact(dim)
    scene = make_scene([f"dim={dim}"], body=BODY, numerics={"N": n_nodes, "dt": dt, "scheme": scheme,
                                                            "fem_elements": elements},
                       run={"periods": duration})
    solver = make_solver("fem", scene, external_loads=exact_motion.loads())
    set_exact_state(solver, exact_motion, dim)
    for n in range(1, int(round(duration / dt)) + 1):
        report = solver.try_step(n * dt)
        assert report.converged, report.reason
    sample = solver.sample()
    return (np.abs(sample["r"] - exact_motion.position(solver.s, duration)).max(),
            np.abs(sample["tangent"] - exact_motion.tangents(solver.s, duration)).max())


def fitted_order(sizes, errors):
    return np.polyfit(np.log(sizes), np.log(errors), 1)[0]


@functools.lru_cache(maxsize=None)
def exact(dim: int) -> Exact:
    return Exact(dim)


@pytest.mark.slow
@pytest.mark.parametrize("dim", [pytest.param(2, marks=pytest.mark.compat), 3])   # compat: the forcing path once
def test_p1_dg0_converges_at_second_order_in_space(dim):
    """Measured (Δt = 2.5e-3, BDF2, t = 0.4): positions 2.02 in the plane and 2.02 in 3D, tangents 1.84."""
    nodes = [9, 17, 33]
    errors = np.array([nodal_errors(dim, n, 2.5e-3, 0.4) for n in nodes])
    spacing = [1.0 / (n - 1) for n in nodes]
    assert 1.85 < fitted_order(spacing, errors[:, 0]) < 2.3, errors
    assert 1.7 < fitted_order(spacing, errors[:, 1]) < 2.3, errors


@pytest.mark.slow
def test_p2_dg1_converges_faster_in_space():
    """Planar P2-DG1 (Δt = 2.5e-4, t = 0.2): nodal positions converge faster than P1's second order
    (measured 2.8e-5, 2.3e-6, 3.9e-7 at N = 5, 9, 17: fitted 3.1); the tangents do not (fitted 2.2)."""
    nodes = [5, 9, 17]
    errors = np.array([nodal_errors(2, n, 2.5e-4, 0.2, elements="P2-DG1") for n in nodes])
    spacing = [1.0 / (n - 1) for n in nodes]
    assert fitted_order(spacing, errors[:, 0]) > 2.8, errors
    assert fitted_order(spacing, errors[:, 1]) > 1.9, errors


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("scheme,order", [("bdf2", 2.0), ("backward_euler", 1.0)])
def test_time_schemes_converge_at_their_order(dim, scheme, order):
    """N = 129, t = 0.8, Δt = 0.04 … 0.01; measured positions: BDF2 2.04 (plane) and 1.99 (3D),
    backward Euler 0.86 and 0.89 (still approaching 1 from below)."""
    steps = [0.04, 0.02, 0.01]
    errors = [nodal_errors(dim, 129, dt, 0.8, scheme=scheme)[0] for dt in steps]
    assert abs(fitted_order(steps, errors) - order) < 0.2, errors
