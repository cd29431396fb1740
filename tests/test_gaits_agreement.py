"""New modes and shapes on both solvers (issue 13 §6): strides agree to 1 %, and converge at the
scheme's order in dt and at second order in N (box).

One scene per new feature family, on the nominal crawler, 3 periods at N = 41 (81 with an
envelope): the damped
preferred curvature, a wave plus a turning bias, a spline envelope with a linear ramp, a periodic
kymograph. The FEM runs share one compiled variant (the planar actuation fields).
"""
from __future__ import annotations

import math

import pytest

from tests.conftest import make_scene, needs_dolfinx
from tests.test_gaits_actuation import NOMINAL, stride
from tests.test_gaits_tables import kymograph, table_scene

CASES = {
    "damped_curvature": [{"mode": "damped_curvature", "amplitude": 5.0}],
    "wave_and_bias": [{"amplitude": 66.0}, {"shape": "bias", "mode": "active_moment", "amplitude": 1.5}],
    "spline_envelope_linear_ramp": [{"amplitude": 66.0, "envelope": [[0.0, 1.2], [0.5, 1.1], [1.0, 0.8]],
                                     "envelope_kind": "spline", "ramp": "linear", "ramp_periods": 0.5}],
}
# An envelope makes the FEM's P1-DG0 stride converge slowly in N (so does the single wave's
# envelope, which is older): at N = 41 the two solvers differ by 2-3 %, at N = 81, dt = 0.01 by 0.7 %.
FINER = {"spline_envelope_linear_ramp": {"numerics": {"N": 81, "dt": 0.01}}}


def case_scene(name, tmp_path, **sections):
    if name == "kymograph":
        return table_scene(kymograph(tmp_path, 40, 40), **sections)
    return make_scene(**{**NOMINAL, **sections}, actuation={"components": CASES[name]})


@pytest.mark.fem
@needs_dolfinx
@pytest.mark.parametrize("name", [pytest.param("damped_curvature", marks=pytest.mark.slow), "wave_and_bias",
                                  pytest.param("spline_envelope_linear_ramp", marks=pytest.mark.slow), "kymograph"])
def test_box_and_fem_agree_to_one_percent(name, tmp_path):
    scene = case_scene(name, tmp_path, **FINER.get(name, {}))
    box, fem = stride(scene, "box"), stride(scene, "fem")
    assert abs(box) > 0.05
    assert fem == pytest.approx(box, rel=1e-2)


@pytest.mark.slow
def test_the_damped_curvature_converges_at_second_order_in_dt_and_n(tmp_path):
    def at(N, dt):
        return stride(case_scene("damped_curvature", tmp_path, numerics={"N": N, "dt": dt}))

    in_dt = [at(41, dt) for dt in (0.04, 0.02, 0.01)]
    in_n = [at(N, 0.01) for N in (21, 41, 81)]
    for values in (in_dt, in_n):
        order = math.log2(abs(values[0] - values[1]) / abs(values[1] - values[2]))
        assert order == pytest.approx(2.0, abs=0.4), values
