"""The environment's law (docs/environment.md) has one equation and three implementations:
numba (the box rows, complex-step differentiated), the same kernel over arrays (sampling),
and UFL (the FEM residual). Here they meet pointwise; the fields meet scipy and their own
finite differences; and the box rows with an environment keep an exact Jacobian.

The UFL expression is evaluated by UFL itself on literal arguments (as tests/test_laws.py; each
subexpression once: tests/ufl_values.py),
with the fields' Taylor coefficients taken at the point itself (the solver's expansion
point is the current iterate, so there the expansion is exact).
"""
from __future__ import annotations

import numpy as np
import pytest
import ufl
from scipy.interpolate import RectBivariateSpline
from scipy.special import expit

from fem_rod.forms import environment as uenv
from fem_rod.physics import environment as law
from fem_rod.physics import fields as F
from tests.conftest import make_scene
from tests.ufl_values import ufl_value

GROUND = {"kappa2": 2.0, "kappa1_forward": 0.4, "kappa1_backward": 0.9, "eps_v": 0.05}
HEIGHT_COMPONENTS = [{"kind": "sine", "amplitude": 0.05, "wavelength": 0.7, "direction": 30.0, "phase": 0.3},
                     {"kind": "bump", "amplitude": -0.1, "centre": [0.5, 0.2], "width": 0.3},
                     {"kind": "bump", "amplitude": -0.1, "centre": [0.5, 0.0], "width": 1.0},
                     {"kind": "plane", "gradient": [-0.1, 0.05]}]   # below the initial body (0 <= x <= 1)
PATCHES = {"edge": 0.05, "patches": [{"x": [0.2, 0.6], "y": [-0.3, 0.3], "kappa2": 5.0, "kappa1": 0.2},
                                     {"shape": "disc", "centre": [0.8, 0.1], "radius": 0.2,
                                      "kappa1_forward": 1.5, "kappa1_backward": 0.1}]}
STRIPES = {"edge": 0.03, "stripes": {"direction": 20.0, "period": 0.4, "fraction": 0.3,
                                     "values": {"kappa2": 0.5}}}
GRID_X, GRID_Y = np.linspace(-0.5, 1.5, 7), np.linspace(-1.0, 1.0, 5)
GRID_TABLE = (1.0 + 0.5 * np.sin(3 * GRID_X[None, :] + 2 * GRID_Y[:, None]))

ENVIRONMENTS = {
    "flat default (planar)": (2, None),
    "flat default (3D)": (3, None),
    "contact, terrain, patches, static, rolling, medium (3D)": (3, {
        "gravity": 4.0, "slope": 12.0, "uphill": 40.0,
        "contact": {"stiffness": 300.0, "damping": 7.0, "smoothing": 0.02, "at_surface": True},
        "height": {"components": HEIGHT_COMPONENTS}, "friction_map": PATCHES,
        "static_friction": {"ratio": 1.6, "stribeck_speed": 0.3}, "medium": {"C_t": 0.7, "C_n": 2.1}}),
    "carried slope, stripes (3D)": (3, {"gravity": 3.0, "slope": 25.0, "friction_map": STRIPES}),
    "contact on a gridded terrain (3D)": (3, {
        "gravity": 2.0, "contact": {"stiffness": 100.0, "smoothing": 0.05},
        "height": {"grid": {"x": list(GRID_X), "y": list(GRID_Y), "z": (0.05 * GRID_TABLE - 0.1).tolist()}}}),
    "planar slope, gridded map, medium": (2, {
        "gravity": 5.0, "slope": 20.0, "uphill": -30.0, "medium": {"viscosity": 0.3},
        "friction_map": {"grid": {"x": list(GRID_X), "y": list(GRID_Y), "kappa2": GRID_TABLE.tolist()}}}),
    "planar static friction": (2, {"gravity": 5.0, "static_friction": {"ratio": 2.0, "stribeck_speed": 0.2}}),
}


def scene_of(dim, environment):
    """A scene with the test's ground and ``environment`` (None: no table, the flat default)."""
    table = {} if environment is None else {"environment": environment}
    return make_scene([f"dim={dim}"], body={"radius": 0.02, "rotary_inertia": 2e-4}, ground=dict(GROUND), **table)


def literal(value):
    return ufl.as_ufl(float(value))


def ufl_coefficients(par, program, xy, table=True) -> uenv.EnvironmentCoefficients:
    """The FEM's coefficients of one point (literals), its fields expanded about the point itself; ``table``
    False: the flat default's."""
    support = literal(par[law.EP_SUPPORT]) if par[law.EP_DIM] == 3 else None
    if not table:
        return uenv.EnvironmentCoefficients(literal(par[law.EP_KAPPA2]), literal(par[law.EP_KF]),
                                            literal(par[law.EP_KB]), literal(par[law.EP_EPSV]), support)

    def field(slot, fallback):
        offset = par[slot]
        if offset < 0:
            return literal(fallback), ufl.as_vector((0.0, 0.0)), ufl.as_vector((0.0, 0.0, 0.0))
        value, gradient, hessian = F.evaluate_field(program, int(offset), xy[None, :])
        return (literal(value[0]), ufl.as_vector([float(g) for g in gradient[0]]),
                ufl.as_vector([float(h) for h in hessian[0]]))

    height, height_gradient, height_hessian = field(law.EP_FIELD_HEIGHT, 0.0)
    kappa2, kappa2_gradient, _ = field(law.EP_FIELD_KAPPA2, par[law.EP_KAPPA2])
    kf, kf_gradient, _ = field(law.EP_FIELD_KF, par[law.EP_KF])
    kb, kb_gradient, _ = field(law.EP_FIELD_KB, par[law.EP_KB])
    fields = uenv.EnvironmentFields(ufl.as_vector([float(xy[0]), float(xy[1])]), height, height_gradient,
                                    height_hessian, kappa2, kappa2_gradient, kf, kf_gradient, kb, kb_gradient)
    gravity = par[law.EP_GRAVITY]
    environment_table = uenv.EnvironmentTable(
        ground=literal(par[law.EP_GROUND]), contact=literal(par[law.EP_CONTACT]),
        inverse_gravity=literal(1 / gravity if gravity > 0 else 0.0), gravity=literal(gravity),
        slope_sin=literal(par[law.EP_SLOPE_SIN]), slope_cos=literal(par[law.EP_SLOPE_COS]),
        uphill=ufl.as_vector((float(par[law.EP_UP_X]), float(par[law.EP_UP_Y]), 0.0)),
        stiffness=literal(par[law.EP_STIFFNESS]), damping=literal(par[law.EP_DAMPING]),
        smoothing=literal(par[law.EP_SMOOTHING] or 1.0), roll_radius=literal(par[law.EP_ROLL_RADIUS]),
        static_ratio=literal(par[law.EP_STATIC_RATIO]), stribeck_speed=literal(par[law.EP_STRIBECK] or 1.0),
        C_t=literal(par[law.EP_C_T]), C_n=literal(par[law.EP_C_N]), fields=fields,
        roll_arm=literal(par[law.EP_ROLL_ARM]) if par[law.EP_DIM] == 3 else None)
    return uenv.EnvironmentCoefficients(None, None, None, literal(par[law.EP_EPSV]), support, environment_table)


def random_states(dim, par, program, count, seed):
    """Points near the surface (within a few smoothing widths: both branches of the softplus), with
    velocities from creeping (a few ε_v) to sliding."""
    rng = np.random.default_rng(seed)
    r = np.column_stack([rng.uniform(-0.2, 1.2, count), rng.uniform(-0.5, 0.5, count), np.zeros(count)])
    v = rng.normal(size=(count, 3)) * np.where(rng.random(count) < 0.5, 3 * GROUND["eps_v"], 1.0)[:, None]
    omega = rng.normal(size=(count, 3)) * 5
    tau = rng.normal(size=(count, 3))
    if dim == 2:
        r[:, 2] = v[:, 2] = omega[:, :2] = tau[:, 2] = 0.0
    elif par[law.EP_FIELD_HEIGHT] >= 0:
        r[:, 2] = F.evaluate_field(program, int(par[law.EP_FIELD_HEIGHT]), r)[0]
    if dim == 3 and par[law.EP_CONTACT] > 0:
        r[:, 2] += rng.normal(size=count) * 3 * par[law.EP_SMOOTHING]
    tau /= np.linalg.norm(tau, axis=1, keepdims=True)
    stretch = 1.0 + rng.normal(size=count) * 0.02
    return r, v, omega, tau, stretch


@pytest.mark.parametrize("name", ENVIRONMENTS)
def test_ufl_and_numba_laws_agree_pointwise(name):
    dim, environment = ENVIRONMENTS[name]
    scene = scene_of(dim, environment)
    par, program = law.environment_parameters(scene)
    states = random_states(dim, par, program, 12, seed=len(name))
    force, couple = law.environment_loads_at_nodes(*states, par, program)
    assert np.all(np.isfinite(force)) and np.abs(force).max() > 0.1
    for k in range(states[0].shape[0]):
        r, v, omega, tau, e = (np.asarray(a[k]) for a in states)
        coefficients = ufl_coefficients(par, program, r[:2], environment is not None)
        f, q = uenv.environment_loads(ufl.as_vector(list(map(float, r))), ufl.as_vector(list(map(float, v))),
                                      ufl.as_vector(list(map(float, omega))), ufl.as_vector(list(map(float, tau))),
                                      literal(e), coefficients, dim)
        expected = np.concatenate([force[k], couple[k]])
        values = np.array([ufl_value(f[i]) for i in range(3)] + [ufl_value(q[i]) for i in range(3)])
        np.testing.assert_allclose(values, expected, rtol=1e-11, atol=1e-12 * (1 + np.abs(expected).max()),
                                   err_msg=f"{name}, point {k}")


def test_evaluating_each_subexpression_once_gives_ufls_own_values_to_the_bit():
    """tests/ufl_values.py against UFL's plain tree walk, one point of every environment."""
    for name, (dim, environment) in ENVIRONMENTS.items():
        par, program = law.environment_parameters(scene_of(dim, environment))
        r, v, omega, tau, e = (np.asarray(a[0]) for a in random_states(dim, par, program, 1, seed=len(name)))
        f, q = uenv.environment_loads(*(ufl.as_vector(list(map(float, a))) for a in (r, v, omega, tau)),
                                      literal(e), ufl_coefficients(par, program, r[:2], environment is not None), dim)
        components = [f[i] for i in range(3)] + [q[i] for i in range(3)]
        assert [ufl_value(c) for c in components] == [float(c(())) for c in components], name


def test_without_ground_or_environment_the_parameters_switch_everything_off():
    par, program = law.environment_parameters(make_scene(body={"EI": 1.0}))
    assert par[law.EP_ON] == 0 and program.size == 1
    force, couple = law.environment_loads_at_nodes(np.ones((3, 3)), np.ones((3, 3)), np.ones((3, 3)),
                                                   np.eye(3), np.ones(3), par, program)
    assert not force.any() and not couple.any()


@pytest.mark.parametrize("damping", [0.0, None, 2000.0])   # none, the default 2 sqrt(k), ten times more
def test_the_contact_normal_force_never_pulls_and_is_the_spring_without_damping(damping):
    """docs/environment.md §2: N = e N(k p, c w ḋ) ≥ 0 over gaps from deep contact to far above and gap
    rates from fast approach to fast separation; without damping N = e k p to the bit."""
    contact = {} if damping is None else {"damping": damping}
    scene = scene_of(3, {"gravity": 4.0, "contact": contact})
    par, program = law.environment_parameters(scene)
    k, c, delta = par[law.EP_STIFFNESS], par[law.EP_DAMPING], par[law.EP_SMOOTHING]
    gaps, rates = np.meshgrid(np.concatenate([-np.geomspace(1e-1, 1e-6, 11), [0.0], np.geomspace(1e-6, 0.1, 11)]),
                              np.concatenate([-np.geomspace(30.0, 1e-4, 9), [0.0], np.geomspace(1e-4, 30.0, 9)]))
    n = gaps.size
    r = np.column_stack([np.full(n, 0.5), np.zeros(n), gaps.ravel()])
    v = np.column_stack([np.zeros(n), np.zeros(n), rates.ravel()])
    tau = np.tile([1.0, 0.0, 0.0], (n, 1))
    stretch = np.full(n, 1.02)
    force, _ = law.environment_loads_at_nodes(r, v, np.zeros((n, 3)), tau, stretch, par, program)
    normal = force[:, 2] + par[law.EP_GRAVITY]     # flat ground: ν = k, the slip is normal (no friction)
    assert np.all(force[:, :2] == 0.0)
    assert normal.min() >= 0.0
    elastic = stretch * k * delta * np.logaddexp(0.0, -gaps.ravel() / delta)
    if c == 0.0:
        np.testing.assert_allclose(normal, elastic, rtol=1e-12, atol=1e-12 * par[law.EP_GRAVITY])
    else:
        leaving = (rates.ravel() > 0) & (gaps.ravel() < -1e-3)
        kelvin_voigt = elastic - stretch * c * rates.ravel() * expit(-gaps.ravel() / delta)
        assert kelvin_voigt[leaving].min() < -10 * par[law.EP_GRAVITY]   # the old law pulled hard here
        pressing = kelvin_voigt > 0.8 * elastic
        np.testing.assert_allclose(normal[pressing], kelvin_voigt[pressing], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("environment", [None, {}], ids=["no table", "an empty table"])
def test_the_carried_flat_ground_is_the_papers_friction(dim, environment):
    """docs/environment.md §3: without a table, or with an empty one, the law is the paper's friction with
    the normal load e κ2, along τ itself and the in-plane normal n̂ = k × τ/|k × τ| (tangents out of the plane
    too), and in 3D the plane's support -e c V_z k: the formula written out here."""
    par, program = law.environment_parameters(scene_of(dim, environment))
    r, v, omega, tau, e = random_states(dim, par, program, 40, seed=4)
    force, couple = law.environment_loads_at_nodes(r, v, omega, tau, e, par, program)
    normal = np.column_stack([-tau[:, 1], tau[:, 0], np.zeros(len(e))])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    v_t, v_n, eps = np.einsum("ij,ij->i", v, tau), np.einsum("ij,ij->i", v, normal), GROUND["eps_v"]
    ratio = GROUND["kappa1_backward"] + (GROUND["kappa1_forward"] - GROUND["kappa1_backward"]) * (
        1.0 + np.tanh(v_t / eps)) / 2.0
    speed = np.sqrt(v_t ** 2 + v_n ** 2 + eps ** 2)
    load = GROUND["kappa2"] * e
    expected = (-load * ratio * v_t / speed)[:, None] * tau + (-load * v_n / speed)[:, None] * normal
    if dim == 3:
        expected[:, 2] -= e * 1000.0 * v[:, 2]   # the default support_damping
    np.testing.assert_allclose(force, expected, rtol=1e-12, atol=1e-12)
    assert not couple.any()


def test_gridded_fields_are_scipys_bicubic_spline_and_hold_the_edge_outside():
    program = np.asarray(F.spline_program(GRID_X, GRID_Y, GRID_TABLE))
    spline = RectBivariateSpline(GRID_X, GRID_Y, GRID_TABLE.T, kx=3, ky=3, s=0)
    rng = np.random.default_rng(2)
    xy = np.column_stack([rng.uniform(GRID_X[0], GRID_X[-1], 30), rng.uniform(GRID_Y[0], GRID_Y[-1], 30)])
    values, gradients, hessians = F.evaluate_field(program, 0, xy)
    np.testing.assert_allclose(values, spline.ev(xy[:, 0], xy[:, 1]), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(gradients[:, 0], spline.ev(xy[:, 0], xy[:, 1], dx=1), rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(gradients[:, 1], spline.ev(xy[:, 0], xy[:, 1], dy=1), rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(hessians[:, 0], spline.ev(xy[:, 0], xy[:, 1], dx=2), rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(hessians[:, 1], spline.ev(xy[:, 0], xy[:, 1], dx=1, dy=1), rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(values[None, :3], [spline.ev(xy[:3, 0], xy[:3, 1])], rtol=1e-12)
    # the grid's own values (interpolating, s = 0) and the held edge beyond it
    corner = F.evaluate_field(program, 0, np.array([[GRID_X[2], GRID_Y[3]], [GRID_X[-1] + 3, GRID_Y[1]]]))[0]
    np.testing.assert_allclose(corner, [GRID_TABLE[3, 2], GRID_TABLE[1, -1]], rtol=1e-12)


@pytest.mark.parametrize("kind", ["height", "patches", "stripes"])
def test_analytic_fields_have_consistent_gradients_and_hessians(kind):
    scene = scene_of(3, {"gravity": 2.0, "contact": {}, "height": {"components": HEIGHT_COMPONENTS},
                         "friction_map": PATCHES if kind != "stripes" else STRIPES})
    par, program = law.environment_parameters(scene)
    slot = law.EP_FIELD_HEIGHT if kind == "height" else law.EP_FIELD_KAPPA2
    rng = np.random.default_rng(8)
    xy = np.column_stack([rng.uniform(0.0, 1.0, 20), rng.uniform(-0.4, 0.4, 20)])
    h = 1e-6
    values, gradients, hessians = F.evaluate_field(program, int(par[slot]), xy)
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        up = F.evaluate_field(program, int(par[slot]), xy + step)
        down = F.evaluate_field(program, int(par[slot]), xy - step)
        np.testing.assert_allclose(gradients[:, axis], (up[0] - down[0]) / (2 * h), rtol=1e-5, atol=1e-6)
        second = (up[1] - down[1]) / (2 * h)
        np.testing.assert_allclose(hessians[:, 2 * axis], second[:, axis], rtol=1e-5, atol=1e-4)
    assert np.ptp(values) > 0.01


def test_patch_values_are_reached_inside_and_the_ground_outside():
    scene = scene_of(2, {"friction_map": PATCHES})
    par, program = law.environment_parameters(scene)
    kappa2 = F.evaluate_field(program, int(par[law.EP_FIELD_KAPPA2]), np.array([[0.4, 0.0], [0.0, 0.0],
                                                                               [0.4, 0.3]]))[0]
    # 4 edge widths inside or outside: within (1 - tanh 4) ≈ 7e-4 of the value; on the edge: half-way
    np.testing.assert_allclose(kappa2[:2], [5.0, GROUND["kappa2"]], rtol=1.5e-3)
    assert kappa2[2] == pytest.approx(0.5 * (5.0 + GROUND["kappa2"]), rel=1.5e-3)
    forward = F.evaluate_field(program, int(par[law.EP_FIELD_KF]), np.array([[0.4, 0.0], [0.8, 0.1]]))[0]
    np.testing.assert_allclose(forward, [0.2, 1.5], rtol=0, atol=1e-3)


@pytest.mark.parametrize("formula", ["lighthill", "gray_hancock"])
def test_medium_coefficients_from_the_viscosity(formula):
    """Lighthill (1976): C_n = 4πμ/(ln(2q/a) + 1/2), C_t = 2πμ/ln(2q/a), q = 0.09 λ; Gray & Hancock (1955):
    C_n = 4πμ/(ln(2λ/a) + 1/2), C_t = 2πμ/(ln(2λ/a) - 1/2). μ~ = 1, a = 0.01, λ = 1."""
    scene = make_scene(body={"radius": 0.01}, environment={"medium": {"viscosity": 1.0, "formula": formula}})
    c_t, c_n = law.medium_coefficients(scene)
    log = np.log(2 * (0.09 if formula == "lighthill" else 1.0) / 0.01)
    if formula == "lighthill":
        np.testing.assert_allclose([c_t, c_n], [2 * np.pi / log, 4 * np.pi / (log + 0.5)], rtol=1e-14)
    else:
        np.testing.assert_allclose([c_t, c_n], [2 * np.pi / (log - 0.5), 4 * np.pi / (log + 0.5)], rtol=1e-14)
    assert c_n > c_t > 0   # slender bodies: C_n/C_t between 1 and 2
    assert c_n / c_t < 2.0


# -- the box rows with an environment keep an exact Jacobian ---------------------------------------

@pytest.mark.parametrize("name", ["planar slope, gridded map, medium", "planar slope, medium (analytic slopes)"])
def test_planar_box_rows_with_an_environment_have_the_finite_difference_jacobian(name):
    """The complex-step slopes (a gridded map) and the analytic ones of a uniform law (slope, medium)."""
    from fem_rod.solvers.box import planar_equations as eq
    from fem_rod.solvers.box.environment import planar_is_uniform
    from tests.conftest import box_jacobians
    from tests.test_box_planar_equations import parameters

    dim, environment = ENVIRONMENTS.get(name) or (2, {"gravity": 5.0, "slope": 20.0, "uphill": -30.0,
                                                      "medium": {"C_t": 0.7, "C_n": 2.1}})
    env_par, program = law.environment_parameters(scene_of(dim, environment))
    env_par[law.EP_EPSV] = 0.3   # a smooth law, so central differences are accurate
    assert planar_is_uniform(env_par) == ("analytic" in name)
    rng = np.random.default_rng(3)
    n = 7
    y = rng.normal(size=(n, eq.N_FIELDS))
    cells = np.zeros((n - 1, law.CELL_FREE))
    cells[:, :2] = rng.normal(size=(n - 1, 2)) * 0.3
    par = parameters(1.0 / (n - 1), 37.0)
    args = (rng.normal(size=(n, eq.N_FIELDS)), rng.normal(size=n) * 0.01, rng.normal(size=n), rng.normal(size=n - 1))
    jac, fd = box_jacobians(eq.assemble, y, args, par, eq.BANDS, (env_par, program, cells, None))
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    without = box_jacobians(eq.assemble, y, args, par, eq.BANDS)[0]
    assert np.abs(jac - without).max() > 0.1   # the environment is in the rows


def test_spatial_box_rows_with_an_environment_have_the_finite_difference_jacobian():
    from fem_rod.solvers.box import spatial_equations as eq
    from tests.conftest import box_jacobians
    from tests.test_box_spatial import parameters

    dim, environment = ENVIRONMENTS["contact, terrain, patches, static, rolling, medium (3D)"]
    env_par, program = law.environment_parameters(scene_of(dim, environment))
    env_par[law.EP_EPSV], env_par[law.EP_SMOOTHING] = 0.3, 0.3   # smooth, for central differences
    rng = np.random.default_rng(5)
    n = 6
    y = rng.normal(size=(n, eq.N_FIELDS))
    y[:, eq.BETA] += [1.5, 0.0, 0.0, 0.0]
    cells = np.zeros((n - 1, law.CELL_FREE))
    cells[:, :3] = rng.normal(size=(n - 1, 3)) * 0.3
    args = (rng.normal(size=(n, eq.N_FIELDS)), rng.normal(size=n) * 0.01,
            y[None, :, eq.BETA] + 0.1 * rng.normal(size=(2, n, 4)), np.array([-60.0, 15.0]), rng.normal(size=n),
            rng.normal(size=(n, 3)), rng.normal(size=(n - 1, 3)))
    par = parameters(1.0 / (n - 1), 37.0)
    jac, fd = box_jacobians(eq.assemble, y, args, par, eq.BANDS, (env_par, program, cells, None))
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    without = box_jacobians(eq.assemble, y, args, par, eq.BANDS)[0]
    assert np.abs(jac - without).max() > 1e-2 * np.abs(without).max()
