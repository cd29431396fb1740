"""Force laws written once in Python, applied implicitly by both solvers (docs/theory/environment.md#theory-user-laws).

A user law is a function

    f(r, v, s, t, m)            or            f(r, v, s, t, m, tau)

returning the force per **unstretched** length (a 3-vector, global components) at the material
point ``s`` at time ``t``, from the point's position ``r`` and velocity ``v`` (3-vectors) and, when the
function names a sixth parameter ``tau``, the unit tangent of the centreline. ``m`` is a math
namespace with the same names in every backend (:data:`NAMES`): the finite-element solver passes UFL
(``r``, ``v`` are UFL vectors of the unknowns; the law joins the residual, and its Jacobian comes from
``ufl.derivative``), the box solver numba (the law is compiled, and its derivatives taken by complex
step), sampling and validation numpy. So a law must be written with ``m`` alone: arithmetic, indexing
``r[0]``, and ``m.exp``, ``m.dot``, ``m.vector`` …; a Python ``if`` on a value does not trace into UFL
(use ``m.where(m.gt(a, b), x, y)``). A planar solver uses the x, y components of the force.

:class:`ForceLaw` wraps the function and checks it once, before any solve (:func:`check_law`): a law
that raises, returns another shape than (3,) or non-finite values is refused with a
:class:`ForceLawError` that names it. :func:`nodal_force` evaluates the laws at the sampled nodes
(numpy), so the sampled force of the surroundings and the energy budget include them.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Callable, Optional, Sequence

import numpy as np

# The names every backend's namespace has (fem_rod.solvers.box.user_law_math, forms/user_laws.py, here).
NAMES = ("exp", "log", "sqrt", "sin", "cos", "tan", "sinh", "cosh", "tanh", "atan", "atan2", "abs",
         "maximum", "minimum", "gt", "lt", "where", "dot", "cross", "norm", "vector", "pi")


class ForceLawError(ValueError):
    """A force law that cannot be used; the message names it and says what is wrong."""


def _vector(x, y, z):
    """A 3-vector (3,) or, for arrays of points, (3, n) component-first."""
    return np.stack(np.broadcast_arrays(np.asarray(x), np.asarray(y), np.asarray(z)))


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return _vector(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


NUMPY = SimpleNamespace(
    exp=np.exp, log=np.log, sqrt=np.sqrt, sin=np.sin, cos=np.cos, tan=np.tan, sinh=np.sinh, cosh=np.cosh,
    tanh=np.tanh, atan=np.arctan, atan2=np.arctan2, abs=np.abs, maximum=np.maximum, minimum=np.minimum,
    gt=np.greater, lt=np.less, where=np.where, dot=_dot, cross=_cross, norm=lambda a: np.sqrt(_dot(a, a)),
    vector=_vector, pi=np.pi)
"""The numpy namespace: vectors are arrays of shape (3,), or (3, n) for n points at once."""

# The test point of :func:`check_law`: generic values (no component zero but z, a unit tangent).
_TEST_POINT = dict(r=np.array([0.3, -0.2, 0.0]), v=np.array([0.12, 0.05, 0.0]), s=0.4, t=0.25,
                   tau=np.array([0.6, 0.8, 0.0]))


@dataclass(frozen=True)
class ForceLaw:
    """A distributed force per unstretched length written once in Python, applied implicitly.

    Parameters
    ----------
    force : callable
        ``force(r, v, s, t, m)`` or ``force(r, v, s, t, m, tau)``: position and velocity (3-vectors,
        global), material point ``s``, time ``t``, math namespace ``m`` and, if named, the unit tangent
        ``tau``. Returns the force per unstretched length, a 3-vector (``m.vector(fx, fy, fz)``, an
        expression of the vector arguments such as ``-c * v``, or a 3-tuple).
    name : str, optional
        How messages and the run's record name the law (default ``force.__name__``).

    Checked when made (:func:`check_law`): refused with :class:`ForceLawError` if it raises, returns
    another shape than (3,) or non-finite values at a test point.
    """

    force: Callable
    name: Optional[str] = None
    takes_tangent: bool = field(init=False, default=False)

    def __post_init__(self):
        if not callable(self.force):
            raise ForceLawError(f"a force law must be a function f(r, v, s, t, m[, tau]); got {self.force!r}")
        if self.name is None:
            object.__setattr__(self, "name", getattr(self.force, "__name__", type(self.force).__name__))
        object.__setattr__(self, "takes_tangent", _takes_tangent(self.force, self.name))
        check_law(self)

    def __call__(self, r, v, s, t, m, tau=None):
        """The law's force with the namespace ``m`` (``tau`` passed only if the law takes it)."""
        if self.takes_tangent:
            return self.force(r, v, s, t, m, tau)
        return self.force(r, v, s, t, m)


def _takes_tangent(force: Callable, name: str) -> bool:
    """True for ``f(r, v, s, t, m, tau)``, False for ``f(r, v, s, t, m)``; refuse any other signature."""
    try:
        parameters = list(inspect.signature(force).parameters.values())
    except (TypeError, ValueError):
        return False
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if len(positional) == 6 and positional[5].name == "tau":
        return True
    if len(positional) == 5:
        return False
    names = ", ".join(p.name for p in parameters)
    raise ForceLawError(f"the force law {name!r} takes ({names}); it must take (r, v, s, t, m) or "
                        "(r, v, s, t, m, tau)")


def check_law(law: ForceLaw) -> np.ndarray:
    """The law's force at a test point (numpy namespace); :class:`ForceLawError` naming the law when it
    raises, returns another shape than (3,) or a value that is not finite."""
    p = _TEST_POINT
    try:
        value = law(p["r"].copy(), p["v"].copy(), p["s"], p["t"], NUMPY, p["tau"].copy())
    except Exception as exc:   # a user's function may raise anything: say which law and what
        raise ForceLawError(f"the force law {law.name!r} raised {type(exc).__name__}: {exc} (called with "
                            f"r = {p['r'].tolist()}, v = {p['v'].tolist()}, s = {p['s']}, t = {p['t']} and the "
                            "numpy namespace)") from None
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ForceLawError(f"the force law {law.name!r} returned {value!r}, not a vector of numbers; it must "
                            "return a force per unit length of shape (3,)") from None
    if array.shape != (3,):
        raise ForceLawError(f"the force law {law.name!r} returned shape {array.shape}; it must return a force per "
                            "unit length of shape (3,) (global x, y, z components)")
    if not np.all(np.isfinite(array)):
        raise ForceLawError(f"the force law {law.name!r} returned {array.tolist()} (NaN or infinite) at "
                            f"r = {p['r'].tolist()}, v = {p['v'].tolist()}, s = {p['s']}, t = {p['t']}")
    return array


def as_laws(laws: Optional[Sequence]) -> tuple[ForceLaw, ...]:
    """``laws`` (ForceLaw objects or plain functions, or None) as a tuple of checked :class:`ForceLaw`."""
    if laws is None:
        return ()
    if isinstance(laws, ForceLaw) or callable(laws):
        laws = [laws]
    return tuple(law if isinstance(law, ForceLaw) else ForceLaw(law) for law in laws)


def nodal_force(laws: Sequence[ForceLaw], r: np.ndarray, v: np.ndarray, s: np.ndarray, t: float,
                tau: np.ndarray) -> np.ndarray:
    """The summed force (n, 3) of ``laws`` at n points: ``r``, ``v``, ``tau`` (n, 3), ``s`` (n,).

    Each law is called once with component-first arrays (3, n); a law that cannot take arrays (or
    returns another shape) is called point by point."""
    total = np.zeros((s.size, 3))
    for law in laws:
        try:
            value = np.asarray(law(r.T, v.T, s, t, NUMPY, tau.T), dtype=float)
            if value.shape == (3,):
                value = np.broadcast_to(value[:, None], (3, s.size))
            if value.shape != (3, s.size):
                raise ValueError
            total += value.T
        except Exception:   # not vectorisable: one point at a time
            for k in range(s.size):
                total[k] += np.asarray(law(r[k], v[k], float(s[k]), t, NUMPY, tau[k]), dtype=float)
    return total
