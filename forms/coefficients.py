"""Typed coefficients of the rod residuals: the constants and fields a weak form reads (units of docs/theory/rod.md#theory-units).

Every attribute is a UFL object (a ``Constant``, a ``Function`` or an expression);
the solver (:mod:`fem_rod.solvers.fem`) creates them and updates their values
between steps, the forms only read them. A family that a scene does not name is
``None`` and its terms are not built. Within a family the variants are values,
not separate forms: directional or symmetric friction, the actuation mode, dead or
follower end loads at either end (or none), a natural curvature of zero, damping at
α = 0, Tjavaras' or Kirchhoff's powers of the moment balance: one compiled form serves
them all (issue 10 §5).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional


@dataclass(frozen=True)
class Scheme:
    """The BDF rule ``ẏ = a0 y + h`` (:mod:`fem_rod.time_schemes`): ``a0`` is a0/Δt; in 3D also
    ``omega_coefficients`` ``(a1/Δt, a2/Δt)`` of the rotation-vector rule for ω."""

    a0: Any
    omega_coefficients: tuple = ()


@dataclass(frozen=True)
class Material:
    """Stiffnesses and Kelvin–Voigt damping (docs/theory/rod.md#theory-constitutive); ``natural_curvature`` Ω0 (scalar Ω0_b in
    the plane, the local 3-vector in 3D); ``moment_powers`` the (1+ε) powers (pT, pQ) of the moment
    balance: (3, 2) Tjavaras', (1, 0) Kirchhoff's."""

    EI: Any
    alpha: Any
    compliance: Any
    alpha_axial: Any
    natural_curvature: Any
    moment_powers: tuple = (3, 2)
    GJ: Any = None


@dataclass(frozen=True)
class Inertia:
    """Mass per length and the sections' rotary inertia: polar ``J`` about τ (3D), ``I`` about n and b."""

    mass: Any
    bending: Any
    polar: Any = None


@dataclass(frozen=True)
class Muscles:
    """The actuation (docs/theory/actuation.md#theory-actuation, docs/actuation.md): the active moment ``active`` and the torque density
    ``torque`` per unstretched length as fields of local components (the b component in the plane), set
    every step from the one numpy evaluation of the summed actuation (waves, tables, controllers, Python
    callables; zero without any)."""

    active: Any
    torque: Any


@dataclass(frozen=True)
class EndLoad:
    """Loads applied at one end: dead (global components) and follower (local components) parts."""

    dead_force: Any
    follower_force: Any
    dead_moment: Any
    follower_moment: Any


@dataclass(frozen=True)
class ExternalLoads:
    """Extra distributed loads per unstretched length, global components: a force and a couple
    (a scalar about k in the plane)."""

    force: Any
    couple: Any


@dataclass(frozen=True)
class RodCoefficients:
    scheme: Scheme
    material: Material
    inertia: Inertia
    gravity: Any                                   # body force per unit mass (zero vector: none)
    muscles: Optional[Muscles] = None
    ends: Optional[tuple[EndLoad, EndLoad]] = None  # (tail, head)
    external: Optional[ExternalLoads] = None
    environment: Any = None                        # forms.environment.EnvironmentCoefficients (docs/environment.md)
    user_laws: Any = None                          # forms.user_laws.UserLawCoefficients (force laws from Python)


@dataclass(frozen=True)
class Measures:
    """Integration measures: ``dx`` Gauss, ``dv`` the vertex (trapezoidal) rule, ``ds`` the end
    vertices (ids ``TAIL``, ``HEAD``); ``geometry`` = (X, dx/dX) for the 3D geodesic rotation."""

    dx: Any
    dv: Any
    ds: Any = None
    geometry: Any = None


# Subdomain ids of the end vertices in the ``ds`` measure.
TAIL, HEAD = 1, 2
