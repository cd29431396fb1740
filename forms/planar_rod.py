"""Mixed weak form of the planar visco-elastic Kirchhoff rod (MODEL.md §8), pure UFL.

Fields on the material line ``s ∈ [0, 1]`` (global components, standard
Kirchhoff form): position ``r`` (2), tangent angle ``θ``, internal force ``N``
(2; the multiplier of ``r' = (1+ε) τ``), bending moment ``M`` and, for an
extensible rod, the axial strain ``ε``. With test functions ``δ·``::

    ∫ m a·δr + N·δr' - e f·δr                                    = 0   position
    ∫ (r' - e τ(θ))·δN                                           = 0   force
    ∫ (ε + α_a ε̇ - N·τ / EA) δε                                  = 0   strain
    ∫ (M - EI (θ' + α θ̇') + M_act) δM                            = 0   moment
    ∫ M δθ' - (e^pT (τ × N)·k + e^pQ Q) δθ + I θ̈ δθ               = 0   angle

``e = 1 + ε``; ``f`` the regularised friction per stretched length (§4);
``(pT, pQ) = (1, 0)`` (Kirchhoff) or ``(3, 2)`` (Tjavaras, the box method's
default). Free ends are natural (``N = M = 0``). The actuation wave ``w(s, t)``
is a coefficient: ``Q = w`` (torque density), ``M_act = w`` (active moment) or
``M_act = EI w`` (preferred curvature). ``I`` is the sections' rotary inertia
(``body.bending_inertia``; 0, the paper's rod, drops the term). Natural curvature ``κ0`` (MODEL.md §3 with
a stress-free shape) replaces ``θ'`` by ``θ' - κ0`` in the moment law.

Loads (§6): gravity ``g`` (per unit mass) adds ``- ∫ m g·δr``; an end load, force ``F``
and moment ``M_e`` at ``s = 0`` or ``1``, adds the point terms ``- F·δr - M_e δθ`` there
(``ds`` over the end vertices), which make ``N(1) = F_head``, ``N(0) = -F_tail`` and
likewise for ``M`` the natural conditions. A dead force has constant global
components, a follower force ``F_τ τ(θ) + F_n n(θ)`` turns with the end.
Held ends (Dirichlet conditions on ``r`` and ``θ``) are imposed by the solver.

Time enters through the BDF rule ``ẏ = a0 y + h_y`` with ``h_y`` the history
part (previous levels, a coefficient), for the position, the velocity
``v = ṙ`` (acceleration ``a = a0 v + h_v``), the angle and the strain. Only the
terms a scene needs are built: no friction without ground, no viscous term at
``α = 0``, no strain field for an inextensible rod.

No mesh and no PETSc are imported; the caller supplies UFL coefficients and
constants. The Jacobian is ``ufl.derivative`` of the residual.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import ufl


@dataclass(frozen=True)
class PlanarRodTerms:
    """Which terms the residual contains (a scene builds only what it needs)."""

    extensible: bool = True
    axial_damping: bool = False
    bending_damping: bool = True
    ground: bool = True
    directional_friction: bool = False
    actuation: Optional[str] = "torque"   # "torque", "active_moment", "curvature" or None
    moment_powers: tuple[int, int] = (3, 2)
    natural_curvature: bool = False
    gravity: bool = False
    end_loads: tuple[Optional[str], Optional[str]] = (None, None)   # tail, head: "dead", "follower" or None
    bending_inertia: bool = False   # the sections' rotary inertia I θ̈ (a Rayleigh rod)


# Subdomain ids of the end vertices in the ``ds`` measure.
TAIL, HEAD = 1, 2


def tangent(theta):
    return ufl.as_vector((ufl.cos(theta), ufl.sin(theta)))


def normal(theta):
    return ufl.as_vector((-ufl.sin(theta), ufl.cos(theta)))


def cross_z(a, b):
    """k-component of a × b for in-plane vectors."""
    return a[0] * b[1] - a[1] * b[0]


def friction(velocity, theta, c: dict[str, Any], directional: bool):
    """Regularised anisotropic Coulomb force per stretched length, global components (MODEL.md §4)."""
    tau, nrm = tangent(theta), normal(theta)
    v_t, v_n = ufl.dot(velocity, tau), ufl.dot(velocity, nrm)
    speed = ufl.sqrt(v_t ** 2 + v_n ** 2 + c["eps_v"] ** 2)
    ratio = c["kappa1_forward"]
    if directional:
        ratio = c["kappa1_backward"] + (c["kappa1_forward"] - c["kappa1_backward"]) * 0.5 * (
            1.0 + ufl.tanh(v_t / c["eps_v"]))
    return -c["kappa2"] * (ratio * v_t * tau + v_n * nrm) / speed


def end_load_terms(theta, dr, dtheta, c: dict[str, Any], terms: PlanarRodTerms, ds):
    """``- Σ_ends (F·δr + M_e δθ)`` at the end vertices; ``c["force_tail"]`` etc. are the applied loads."""
    form = 0
    for (name, tag), kind in zip((("tail", TAIL), ("head", HEAD)), terms.end_loads):
        if kind is None:
            continue
        force = c[f"force_{name}"]
        if kind == "follower":
            force = force[0] * tangent(theta) + force[1] * normal(theta)
        form -= (ufl.dot(force, dr) + c[f"moment_{name}"] * dtheta) * ds(tag)
    return form


def planar_rod_residual(fields, tests, history, rate_history, wave, c: dict[str, Any],
                        terms: PlanarRodTerms, dx, ds=None, dv=None):
    """Residual form ``F(u; δu)``.

    ``fields``/``tests``/``history``: sequences (r, θ, N, M[, ε]) from ``ufl.split``
    of the unknown, the test function and the history part ``h`` of the BDF rule;
    ``rate_history``: the same for the rates (its first entry is ``h_v``);
    ``wave``: the actuation coefficient (ignored without actuation); ``c``: UFL
    constants ``a0 m EI alpha compliance alpha_axial kappa2 kappa1_forward
    kappa1_backward eps_v`` (and ``kappa0``, ``gravity``, ``force_tail``, ``moment_tail``,
    ``force_head``, ``moment_head`` when the terms need them); ``dx``: the integration
    measure; ``ds``: the measure of the end vertices (ids ``TAIL``, ``HEAD``) for end loads;
    ``dv``: the measure of the rotary inertia (the vertex rule for P1, as the 3D form).
    """
    r, theta, force, moment = fields[:4]
    dr, dtheta, dforce, dmoment = tests[:4]
    a0 = c["a0"]
    velocity = a0 * r + history[0]
    acceleration = a0 * velocity + rate_history[0]
    tau = tangent(theta)
    stretch = 1.0
    if terms.extensible:
        strain, dstrain = fields[4], tests[4]
        stretch = 1.0 + strain
    p_tension, p_torque = terms.moment_powers

    form = c["m"] * ufl.dot(acceleration, dr) * dx + ufl.dot(force, dr.dx(0)) * dx
    if terms.ground:
        form -= stretch * ufl.dot(friction(velocity, theta, c, terms.directional_friction), dr) * dx
    if terms.gravity:
        form -= c["m"] * ufl.dot(c["gravity"], dr) * dx
    form += ufl.dot(r.dx(0) - stretch * tau, dforce) * dx
    if terms.extensible:
        strain_law = strain - c["compliance"] * ufl.dot(force, tau)
        if terms.axial_damping:
            strain_law += c["alpha_axial"] * (a0 * strain + history[4])
        form += strain_law * dstrain * dx

    curvature_term = theta.dx(0)
    if terms.natural_curvature:
        curvature_term -= c["kappa0"]
    if terms.bending_damping:
        curvature_term += c["alpha"] * (a0 * theta + history[1]).dx(0)
    moment_law = moment - c["EI"] * curvature_term
    if terms.actuation == "active_moment":
        moment_law += wave
    elif terms.actuation == "curvature":
        moment_law += c["EI"] * wave
    form += moment_law * dmoment * dx

    couple = stretch ** p_tension * cross_z(tau, force)
    if terms.actuation == "torque":
        couple += stretch ** p_torque * wave
    form += (moment * dtheta.dx(0) - couple * dtheta) * dx
    if terms.bending_inertia:
        angular_acceleration = a0 * (a0 * theta + history[1]) + rate_history[1]
        form += c["I"] * angular_acceleration * dtheta * dv
    if any(kind is not None for kind in terms.end_loads):
        form += end_load_terms(theta, dr, dtheta, c, terms, ds)
    return form
