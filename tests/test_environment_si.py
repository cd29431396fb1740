"""SI scene files with an ``[environment]`` (fem_rod/scene/units.py): each SI quantity
becomes its dimensionless group, so an SI scene equals its dimensionless twin; errors quote the SI
value and unit the user wrote."""
from __future__ import annotations

import numpy as np
import pytest

from fem_rod.physics import environment as law
from fem_rod.scene import SceneError
from fem_rod.io.scenes import load_scene
from fem_rod.simulation import simulate

L, M, C, G = 0.5, 0.2, 0.25, 9.81          # m, kg/m, m/s, m/s²
FORCE_PER_LENGTH = M * C ** 2 / L          # N/m per unit dimensionless force per length
KAPPA2 = 7.8

BODY_SI = {"length": L, "mass_per_length": M, "EI": 13 * M * L ** 2 * C ** 2, "EA": 1e4 * M * C ** 2,
           "alpha": 0.1 * L / C, "radius": 0.02 * L}
BODY = {"EI": 13.0, "EA": 1e4, "alpha": 0.1, "radius": 0.02}


def dimensionless_environment(dim):
    env = {"gravity": G * L / C ** 2, "slope": 3.0,
           "friction_map": {"edge": 0.05, "patches": [{"x": [-3.0, -1.0], "y": [-1.0, 1.0], "kappa2": 11.0,
                                                       "kappa1": 0.2},
                                                      {"shape": "disc", "centre": [2.0, 0.5], "radius": 0.3,
                                                       "kappa2": 3.0}]},
           "static_friction": {"ratio": 1.2, "stribeck_speed": 0.01},
           "medium": {"C_t": 0.05, "C_n": 0.1, "wavelength": 1.0},
           "obstacles": {"stiffness": 2e4, "damping": 5.0, "smoothing": 2e-4, "contact_eps_v": 2e-3,
                         "friction": 0.1, "pegs": [{"center": [0.5, 0.3], "radius": 0.1}],
                         "lattices": [{"kind": "hex", "spacing": 0.6, "radius": 0.05, "offset": [0.1, 0.0],
                                       "cell_offset": [0.0, 0.5], "region": [[3.0, -1.0], [5.0, 1.0]]}],
                         "walls": [{"point": [-6.0, 0.0], "normal": [1.0, 0.0]}]}}
    if dim == 3:
        del env["slope"]
        env["contact"] = {"stiffness": 3e3, "damping": 40.0, "smoothing": 2e-4, "roll_friction": 0.04}
        env["height"] = {"components": [{"kind": "sine", "amplitude": -0.004, "wavelength": 2.0, "direction": 10.0,
                                         "phase": 0.2},
                                        {"kind": "bump", "amplitude": -0.01, "centre": [0.5, 0.0], "width": 0.4}]}
    return env


def si_environment(dim):
    """The same environment in SI units, written by hand from the scales (not by the converter)."""
    env = {"gravity": G, "slope": 3.0,
           "friction_map": {"edge": 0.05 * L,
                            "patches": [{"x": [-3.0 * L, -1.0 * L], "y": [-L, L], "mu_n": 11.0 * C ** 2 / (G * L),
                                         "kappa1": 0.2},
                                        {"shape": "disc", "centre": [2.0 * L, 0.5 * L], "radius": 0.3 * L,
                                         "mu_n": 3.0 * C ** 2 / (G * L)}]},
           "static_friction": {"ratio": 1.2, "stribeck_speed": 0.01 * C},
           "medium": {"C_t": 0.05 * M * C / L, "C_n": 0.1 * M * C / L, "wavelength": L},
           "obstacles": {"stiffness": 2e4 * FORCE_PER_LENGTH / L, "damping": 5.0 * M * C / L, "smoothing": 2e-4 * L,
                         "contact_eps_v": 2e-3 * C, "friction": 0.1,
                         "pegs": [{"center": [0.5 * L, 0.3 * L], "radius": 0.1 * L}],
                         "lattices": [{"kind": "hex", "spacing": 0.6 * L, "radius": 0.05 * L, "offset": [0.1 * L, 0.0],
                                       "cell_offset": [0.0, 0.5], "region": [[3.0 * L, -L], [5.0 * L, L]]}],
                         "walls": [{"point": [-6.0 * L, 0.0], "normal": [1.0, 0.0]}]}}
    if dim == 3:
        del env["slope"]
        env["contact"] = {"stiffness": 3e3 * FORCE_PER_LENGTH / L, "damping": 40.0 * M * C / L,
                          "smoothing": 2e-4 * L, "roll_friction": 0.04 * L}
        env["height"] = {"components": [{"kind": "sine", "amplitude": -0.004 * L, "wavelength": 2.0 * L,
                                         "direction": 10.0, "phase": 0.2},
                                        {"kind": "bump", "amplitude": -0.01 * L, "centre": [0.5 * L, 0.0],
                                         "width": 0.4 * L}]}
    return env


def twins(dim):
    si = load_scene({"units": "SI", "dim": dim, "body": BODY_SI,
                     "ground": {"mu_n": KAPPA2 * C ** 2 / (G * L), "mu_t": 0.0, "g": G, "eps_v": 1e-3 * C},
                     "actuation": {"amplitude": 66 * M * C ** 2, "wave_speed": C},
                     "numerics": {"N": 20, "dt": 0.02 * L / C}, "run": {"periods": 1, "measure_periods": 1},
                     "environment": si_environment(dim)})
    plain = load_scene({"units": "dimensionless", "dim": dim, "body": BODY,
                        "ground": {"kappa2": KAPPA2, "kappa1": 0.0, "eps_v": 1e-3},
                        "actuation": {"amplitude": 66.0}, "numerics": {"N": 20, "dt": 0.02},
                        "run": {"periods": 1, "measure_periods": 1}, "environment": dimensionless_environment(dim)})
    return si, plain


@pytest.mark.parametrize("dim", [2, 3])
def test_an_si_scene_with_an_environment_equals_its_dimensionless_twin(dim):
    si, plain = twins(dim)
    np.testing.assert_allclose(np.asarray(_flat(si.environment.model_dump())),
                               np.asarray(_flat(plain.environment.model_dump())), rtol=1e-12, atol=1e-15)
    for a, b in zip(law.environment_parameters(si), law.environment_parameters(plain)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    if dim == 2:   # and it runs to the same motion
        results = [simulate(scene, "box") for scene in (si, plain)]
        assert all(result.completed for result in results)
        runs = [result.trajectory for result in results]
        assert np.ptp(runs[1]["r"][:, :, 0]) > 0.01   # it moved
        np.testing.assert_allclose(runs[0]["r"], runs[1]["r"], rtol=1e-10, atol=1e-12)


def _flat(tree):
    """The numbers of a nested dump, in order (strings and None left out)."""
    if isinstance(tree, dict):
        return [x for key in sorted(tree) for x in _flat(tree[key])]
    if isinstance(tree, (list, tuple)):
        return [x for item in tree for x in _flat(item)]
    if isinstance(tree, bool) or tree is None or isinstance(tree, str):
        return []
    return [float(tree)]


def test_si_environment_errors_quote_the_users_value_and_unit():
    def problems(environment, dim=3):
        with pytest.raises(SceneError) as info:
            load_scene({"units": "SI", "dim": dim, "body": BODY_SI, "ground": {"mu_n": 0.3, "g": G},
                        "environment": environment})
        return " | ".join(info.value.problems)

    assert "environment.contact.stiffness = -5.0 N/m^2" in problems({"gravity": G, "contact": {"stiffness": -5.0}})
    assert "environment.medium.C_n = -0.5 N s/m^2" in problems({"medium": {"C_t": 1.0, "C_n": -0.5}}, dim=2)
    text = problems({"gravity": G, "contact": {},
                     "height": {"components": [{"kind": "sine", "amplitude": 0.0, "wavelength": -1.0}]}})
    assert "environment.height.components.0.wavelength = -1.0 m" in text
    assert "environment.friction_map.patches.0.mu_n = -0.2" in problems(
        {"friction_map": {"patches": [{"x": [0.0, 1.0], "y": [0.0, 1.0], "mu_n": -0.2}]}}, dim=2)
    # a region's coefficient is mu_n in an SI file: the dimensionless kappa2 there is an unknown key
    text = problems({"friction_map": {"patches": [{"x": [0.0, 1.0], "y": [0.0, 1.0], "kappa2": 3.0}]}}, dim=2)
    assert "unknown key 'kappa2' in [environment.friction_map.patches.0]" in text and "mu_n" in text
