"""Shared helpers: scenes built from small dicts, paths to the demo scenes, box Jacobians."""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from fem_rod.io.scenes import load_scene

REPO = Path(__file__).resolve().parents[1]
SCENES = REPO / "demos" / "scenes"


HAVE_DOLFINX = importlib.util.find_spec("dolfinx") is not None

needs_dolfinx = pytest.mark.skipif(not HAVE_DOLFINX, reason="DOLFINx is not installed")
# Both planar solvers; the FEM one is marked "fem" (run alone with -m fem) and skipped without DOLFINx.
SOLVERS = ["box", pytest.param("fem", marks=[pytest.mark.fem, needs_dolfinx])]


def assert_names(message: str, *names) -> None:
    """Each of ``names`` (a field such as ``numerics.dt``, an option such as ``--out``, a path, the user's
    value) stands in ``message`` as a token of its own, not as part of a longer name (``body.EI`` is not
    named by ``body.EIx``, ``--vtk`` not by ``--vtk-every``): what an error message must say, however it
    is worded."""
    missing = [name for name in map(str, names)
               if not re.search(r"(?<![\w.-])" + re.escape(name) + r"(?![\w-]|\.\w)", message)]
    assert not missing, f"{missing} not named in: {message}"


def make_scene(overrides=(), **sections):
    """A dimensionless scene from section dicts, e.g. make_scene(body={"EI": 1.0})."""
    return load_scene({"units": "dimensionless", **sections}, overrides)


def box_jacobians(assemble, y, args, par, bands, surroundings=(None,) * 5, h=1e-6):
    """(analytic, central-difference) dense Jacobians of a box assembly ``assemble(y, inputs, ab, rhs, jac)``,
    ``inputs = (*args, par, *surroundings)``, whose Jacobian is in LAPACK band storage (``bands`` = (kl, ku));
    ``surroundings`` (env_par, fields, cells, explicit loads, user laws), missing trailing ones None."""
    inputs = (*args, par, *surroundings, *(None,) * (5 - len(surroundings)))
    size, offset = y.size, bands[0] + bands[1]
    ab, rhs = np.zeros((size, 2 * bands[0] + bands[1] + 1)), np.zeros(size)
    assemble(y, inputs, ab, rhs, True)
    analytic = np.zeros((size, size))
    for col in range(size):
        for row in range(max(0, col - bands[1]), min(size, col + bands[0] + 1)):
            analytic[row, col] = ab[col, offset + row - col]
    differences, plus, minus = np.zeros_like(analytic), np.zeros(size), np.zeros(size)
    for col in range(size):
        yp, ym = y.copy().ravel(), y.copy().ravel()
        yp[col] += h
        ym[col] -= h
        assemble(yp.reshape(y.shape), inputs, ab, plus, False)
        assemble(ym.reshape(y.shape), inputs, ab, minus, False)
        differences[:, col] = (plus - minus) / (2 * h)
    return analytic, differences


def single_wave(actuation, s, t):
    """a(s, t) of an ``[actuation]`` table's wave about b: its components' values summed."""
    from fem_rod.physics.actuation import as_components, component_value

    return sum(component_value(c, np.asarray(s, float), t, actuation.period, False)[0]
               for c in as_components(actuation) if c.axis == "b")


def flat_ground(n_cells, dim=2, **ground):
    """The box rows' surroundings of a flat, uniform ground ``[ground]`` (keys of the scene's table):
    ``(env_par, fields, cells, None, None)`` (no explicit loads, no user laws)."""
    from fem_rod.physics.environment import CELL_FREE, environment_parameters

    scene = make_scene(dim=dim, body={"EI": 1.0}, ground=ground)
    env_par, fields = environment_parameters(scene)
    return env_par, fields, np.zeros((n_cells, CELL_FREE)), None, None


@pytest.fixture
def nominal_path() -> Path:
    return SCENES / "nominal.toml"


def kill_run_after_first_checkpoint(args: list[str], checkpoint: Path) -> None:
    """Start ``fem-rod`` with ``args`` in its own session, and kill -9 it half a second after it wrote
    ``checkpoint`` (the run must still be going then)."""
    import os
    import signal
    import subprocess
    import time

    process = subprocess.Popen(args, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while not checkpoint.exists() and time.time() < deadline and process.poll() is None:
        time.sleep(0.05)
    time.sleep(0.5)
    assert process.poll() is None, "the run ended before it could be killed"
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def assert_resume_equals_uninterrupted(args: list[str], tmp_path: Path) -> None:
    """Rerun ``args`` (whose last item is the killed run's --out folder) to resume it, run the same into
    ``tmp_path/whole`` without interruption, and assert that the two results are identical."""
    import subprocess

    from fem_rod.io.results import read_result

    done = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    uninterrupted = subprocess.run(args[:-1] + [str(tmp_path / "whole")], capture_output=True, text=True, timeout=300)
    assert uninterrupted.returncode == 0
    _, resumed, _ = read_result(Path(args[-1]) / "result.npz")
    _, whole, _ = read_result(tmp_path / "whole" / "result.npz")
    assert np.array_equal(resumed.t, whole.t)
    for name in whole.fields:
        assert np.array_equal(resumed[name], whole[name]), name


def fem_rod_in_this_process(*args, env=None, cwd=None):
    """``fem-rod ARGS`` through :func:`fem_rod.cli.main` in this interpreter, as a CompletedProcess
    (returncode, stdout, stderr). For commands refused before any solve, where a fresh interpreter
    would cost a second of start-up per case; the installed command's own path (``python -m fem_rod``,
    exit code, no traceback) keeps its subprocess tests."""
    import contextlib
    import io
    import os
    import subprocess

    from fem_rod.cli import main

    out, err = io.StringIO(), io.StringIO()
    saved_cwd, saved_env = os.getcwd(), dict(os.environ)
    try:
        os.chdir(cwd or REPO)
        os.environ.update(env or {})
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([str(a) for a in args])
    finally:
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
    done = subprocess.CompletedProcess(["fem-rod", *map(str, args)], code, out.getvalue(), err.getvalue())
    assert "Traceback" not in done.stderr, done.stderr
    return done


@pytest.fixture
def saved_figures(monkeypatch) -> list:
    """Every matplotlib Figure saved while the test runs, in order (the code's own figure objects, still
    holding their axes after ``plt.close``), for tests that check what a figure draws."""
    from matplotlib.figure import Figure

    saved, real = [], Figure.savefig

    def savefig(self, *args, **kwargs):
        saved.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return saved
