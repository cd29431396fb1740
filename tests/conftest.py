"""Shared helpers: scenes built from small dicts, paths to the demo scenes, box Jacobians."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from fem_rod.scene import load_scene

REPO = Path(__file__).resolve().parents[1]
SCENES = REPO / "demos" / "scenes"


HAVE_DOLFINX = importlib.util.find_spec("dolfinx") is not None

needs_dolfinx = pytest.mark.skipif(not HAVE_DOLFINX, reason="DOLFINx is not installed")
# Both planar solvers; the FEM one is marked "fem" (run alone with -m fem) and skipped without DOLFINx.
SOLVERS = ["box", pytest.param("fem", marks=[pytest.mark.fem, needs_dolfinx])]


def make_scene(overrides=(), **sections):
    """A dimensionless scene from section dicts, e.g. make_scene(body={"EI": 1.0})."""
    return load_scene({"units": "dimensionless", **sections}, overrides)


def box_jacobians(assemble, y, args, par, bands, h=1e-6):
    """(analytic, central-difference) dense Jacobians of a box assembly ``assemble(y, *args, par, ab, rhs, jac)``
    whose Jacobian is in LAPACK band storage (``bands`` = (kl, ku))."""
    size, offset = y.size, bands[0] + bands[1]
    ab, rhs = np.zeros((size, 2 * bands[0] + bands[1] + 1)), np.zeros(size)
    assemble(y, *args, par, ab, rhs, True)
    analytic = np.zeros((size, size))
    for col in range(size):
        for row in range(max(0, col - bands[1]), min(size, col + bands[0] + 1)):
            analytic[row, col] = ab[col, offset + row - col]
    differences, plus, minus = np.zeros_like(analytic), np.zeros(size), np.zeros(size)
    for col in range(size):
        yp, ym = y.copy().ravel(), y.copy().ravel()
        yp[col] += h
        ym[col] -= h
        assemble(yp.reshape(y.shape), *args, par, ab, plus, False)
        assemble(ym.reshape(y.shape), *args, par, ab, minus, False)
        differences[:, col] = (plus - minus) / (2 * h)
    return analytic, differences


@pytest.fixture
def nominal_path() -> Path:
    return SCENES / "nominal.toml"
