"""Python hooks and controllers (issue 13 §3-§4, docs/actuation.md §6-§7), both solvers.

Known answers: a controller (or an actuation callable) that returns the open-loop wave
reproduces the open-loop run exactly (box) / to round-off (FEM fields); a uniform explicit
force F on a free rod gives its mean velocity F t (exact) and moves it by F t²/2 (to the first,
backward-Euler step's error F Δt²/2), and a
uniform couple q gives it the angular momentum q t; a callable of the wrong shape is an error
naming the hook at the first step; the names of the hooks are in the run's summary.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from fem_rod.physics.control import OpenLoopController
from fem_rod.observables.gait import centre_of_mass
from fem_rod.report import summary
from fem_rod.simulation import simulate
from fem_rod.solvers import make_solver
from fem_rod.solvers.hooks import ActuationHook, ExplicitLoads, HookError, Hooks
from tests.conftest import SOLVERS, make_scene, single_wave as wave
from tests.test_gaits_actuation import NOMINAL


def run(scene, solver, hooks):
    return simulate(scene, make_solver(solver, scene, hooks=hooks))


@pytest.mark.compat
@pytest.mark.parametrize("solver", SOLVERS)
def test_an_open_loop_controller_reproduces_the_open_loop_run(solver):
    open_loop = make_scene(**NOMINAL, actuation={"amplitude": 66.0})
    act = open_loop.actuation
    bare = make_scene(**NOMINAL)   # no actuation of its own
    want = simulate(open_loop, solver)
    controller = OpenLoopController(lambda s, t: wave(act, s, t), mode="torque")
    got = run(bare, solver, Hooks(controller=controller))
    hooked = run(bare, solver, Hooks(actuation=ActuationHook(lambda s, t: wave(act, s, t), mode="torque")))
    assert controller.observed == want.stats.n_steps   # once per accepted step
    for result in (got, hooked):
        assert result.completed
        if solver == "box":   # the same arrays reach the same rows
            assert np.array_equal(result.trajectory["r"], want.trajectory["r"])
        else:                 # the FEM takes them as fields: another compiled form, round-off
            assert np.allclose(result.trajectory["r"], want.trajectory["r"], rtol=0, atol=1e-9)
    assert summary(got, None)["hooks"] == {"controller": "open loop"}
    assert summary(want, None)["hooks"] is None


FREE = dict(body={"EI": 5.0, "alpha": 0.2}, numerics={"N": 21, "dt": 0.02}, run={"periods": 1.0})


@pytest.mark.parametrize("dim,solver", [(2, "box"), (3, "box"), pytest.param(2, "fem", marks=SOLVERS[1].marks),
                                        # 3D: the free rod's form of test_fem_spatial's saved-state test (shared)
                                        pytest.param(3, "fem", marks=[*SOLVERS[1].marks, pytest.mark.compat])])
def test_a_uniform_explicit_force_accelerates_the_centre_of_mass(dim, solver):
    scene = make_scene(dim=dim, **FREE)
    force = np.array([0.3, -0.2, 0.1 if dim == 3 else 0.0])
    loads = ExplicitLoads(force=lambda s, t, sample: np.tile(force, (s.size, 1)), name="push")
    result = run(scene, solver, Hooks(loads=loads))
    assert result.completed and summary(result, None)["hooks"] == {"loads": "push"}
    traj = result.trajectory
    velocity = trapezoid(traj["V"], traj.s, axis=1)   # the mean velocity: F t, exactly (BDF1 and BDF2 alike)
    assert np.allclose(velocity, traj.t[:, None] * force, rtol=0, atol=1e-9)
    shift = centre_of_mass(traj) - centre_of_mass(traj)[0]   # F t²/2 after the first (backward Euler) step's error
    assert np.allclose(shift, 0.5 * traj.t[:, None] ** 2 * force, rtol=0, atol=np.abs(force).max() * 0.02 ** 2)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_uniform_couple_gives_the_angular_momentum_q_t(solver):
    scene = make_scene(**{**FREE, "numerics": {"N": 31, "dt": 0.005}, "run": {"periods": 0.5}})
    q = 0.4
    loads = ExplicitLoads(couple=lambda s, t, sample: np.tile([0.0, 0.0, q], (s.size, 1)))
    traj = run(scene, solver, Hooks(loads=loads)).trajectory
    centre = centre_of_mass(traj)
    relative = traj["r"] - centre[:, None, :]
    velocity = traj["V"] - np.gradient(centre, traj.t, axis=0)[:, None, :]
    momentum = trapezoid(np.cross(relative, velocity)[:, :, 2], traj.s, axis=1)
    assert momentum[-1] == pytest.approx(q * traj.t[-1], rel=1e-2)


def test_a_hook_of_the_wrong_shape_is_named_at_the_first_step():
    scene = make_scene(**NOMINAL)
    bad = ActuationHook(lambda s, t: np.zeros(3), name="three values")
    with pytest.raises(HookError, match="'three values' returned shape \\(3,\\).*\\(41,\\)"):
        run(scene, "box", Hooks(actuation=bad))
    flat = ExplicitLoads(force=lambda s, t, sample: np.zeros((s.size, 2)), name="flat force")
    with pytest.raises(HookError, match="'flat force' returned shape"):
        run(scene, "box", Hooks(loads=flat))
    nan = ExplicitLoads(couple=lambda s, t, sample: np.full((s.size, 3), np.nan), name="nan couple")
    with pytest.raises(HookError, match="'nan couple' returned NaN"):
        run(scene, "box", Hooks(loads=nan))
    with pytest.raises(HookError, match="unknown mode 'twist'"):
        make_solver("box", scene, hooks=Hooks(actuation=ActuationHook(lambda s, t: s, mode="twist")))
    with pytest.raises(HookError, match="axis 'n'"):
        make_solver("box", scene, hooks=Hooks(actuation=ActuationHook(lambda s, t: s, axis="n")))
