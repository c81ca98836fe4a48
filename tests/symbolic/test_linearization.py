"""Feedback linearization checked two independent ways, plus the paper's printed formulas."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy

import verifiedrmpc as vr
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.symbolic import discretize_brunovsky

from ..conftest import VALID_PLANT

PLANTS = ["manipulator", "manipulator-paper", "example2d", "coupled-oscillators"]


@pytest.fixture(scope="module", params=PLANTS)
def derived(request):
    plant = vr.load_plant(request.param)
    return plant, vr.linearize(plant)


def test_closed_loop_is_brunovsky_symbolically(derived):
    """M (f + G u(x, v)) - (A_c T + B_c v) simplifies to the zero vector."""
    plant, lin = derived
    residual = lin.M * (plant.f + plant.G * lin.u) - (lin.A_c * lin.T + lin.B_c * sympy.Matrix(lin.v))
    assert all(sympy.simplify(e) == 0 for e in residual)


def test_closed_loop_is_brunovsky_numerically(derived):
    """Simulating the plant under u(x, v), z = T(x) follows the integrator chains to 1e-8."""
    plant, lin = derived
    x, v = lin.states, lin.v
    f = sympy.lambdify([x, v], list(plant.f + plant.G * lin.u), "numpy")
    T = sympy.lambdify([x], list(lin.T), "numpy")
    rng = np.random.default_rng(7)
    lo = np.array([float(b) for b in plant.sets["X"].lower])
    hi = np.array([float(b) for b in plant.sets["X"].upper])
    horizon = 0.3
    A_t, B_t = discretize_brunovsky(lin.A_c, lin.B_c, sympy.Rational(3, 10))
    A_t = np.array(A_t.tolist(), dtype=float)
    B_t = np.array(B_t.tolist(), dtype=float)
    for _ in range(3):
        x0 = lo + (hi - lo) * rng.uniform(0.3, 0.7, size=lo.size)
        v0 = rng.uniform(-0.5, 0.5, size=len(v))
        sol = scipy.integrate.solve_ivp(lambda t, s: f(s, v0), (0.0, horizon), x0, method="DOP853",
                                        rtol=1e-13, atol=1e-13)
        assert sol.success
        z_true = np.array(T(sol.y[:, -1]), dtype=float)
        z_chain = A_t @ np.array(T(x0), dtype=float) + B_t @ v0
        np.testing.assert_allclose(z_true, z_chain, rtol=0, atol=1e-8)


def test_exact_discretization_matches_matrix_exponential(derived):
    plant, lin = derived
    n, m = lin.n, lin.m
    tau = float(lin.tau)
    big = np.zeros((n + m, n + m))
    big[:n, :n] = np.array(lin.A_c.tolist(), dtype=float)
    big[:n, n:] = np.array(lin.B_c.tolist(), dtype=float)
    E = scipy.linalg.expm(big * tau)
    np.testing.assert_allclose(np.array(lin.A.tolist(), dtype=float), E[:n, :n], rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.array(lin.B.tolist(), dtype=float), E[:n, n:], rtol=0, atol=1e-14)
    assert all(e.is_Rational for e in lin.A) and all(e.is_Rational for e in lin.B)


def test_closed_form_inverse_round_trips(derived):
    plant, lin = derived
    assert lin.T_inv is not None
    back = lin.T_inv.subs(dict(zip(lin.z, lin.T)))
    rng = np.random.default_rng(3)
    lo = np.array([float(b) for b in plant.sets["X"].lower])
    hi = np.array([float(b) for b in plant.sets["X"].upper])
    for _ in range(5):
        point = lo + (hi - lo) * rng.uniform(0.05, 0.95, size=lo.size)
        got = np.array([float(e.subs(dict(zip(lin.states, point)))) for e in back])
        np.testing.assert_allclose(got, point, rtol=0, atol=1e-12)


def test_relative_degrees_and_decoupling_matrices():
    assert vr.linearize(vr.load_plant("manipulator")).relative_degree == (4,)
    assert vr.linearize(vr.load_plant("example2d")).relative_degree == (2,)
    lin = vr.linearize(vr.load_plant("coupled-oscillators"))
    assert lin.relative_degree == (2, 2)
    x1, x2, x3, _ = lin.states
    expected = sympy.Matrix([[sympy.cos(x2), sympy.Rational(3, 10) * sympy.cos(x2) * sympy.cos(x3)],
                             [sympy.sin(x1) / 2, 1]])
    assert sympy.simplify(lin.R - expected) == sympy.zeros(2, 2)
    assert lin.T[3] == x1 ** 2 / 5 + lin.states[3]           # non-identity T


def test_paper_printed_manipulator_T4_has_the_wrong_sign_of_the_cosine_term():
    """Paper V-A prints T_4 = (mgl/I) x2 cos x1 - (sigma/I)(x2 - x4); the derivation gives -x2 cos x1."""
    lin = vr.linearize(vr.load_plant("manipulator-paper"))
    x1, x2, x3, x4 = lin.states
    printed = x2 * sympy.cos(x1) - (x2 - x4)
    derived = -x2 * sympy.cos(x1) - (x2 - x4)
    assert sympy.simplify(lin.T[3] - derived) == 0
    assert sympy.simplify(lin.T[3] - printed) != 0


def test_paper_printed_example1_law_disagrees_with_derivation():
    """Paper Example 1 prints u = -tan(x2) + cos(x2) v; the derivation gives u = x1^2 + v / cos(x2)."""
    lin = vr.linearize(vr.load_plant("example2d"))
    x1, x2 = lin.states
    v = lin.v[0]
    assert sympy.simplify(lin.u[0] - (x1 ** 2 + v / sympy.cos(x2))) == 0
    assert sympy.simplify(lin.u[0] - (-sympy.tan(x2) + sympy.cos(x2) * v)) != 0


def _plant(**subs):
    text = VALID_PLANT
    for old, new in subs.values():
        text = text.replace(old, new, 1)
    return plant_from_text(text)


def test_zero_dynamics_is_a_clear_error():
    # y = x2 has relative degree 1 < n = 2
    plant = _plant(out=('output = ["x1"]', 'output = ["x2"]'))
    with pytest.raises(vr.LinearizationError, match=r"sum to 1 < n = 2: the plant has zero dynamics"):
        vr.linearize(plant)


def test_output_without_state_dependence_is_a_clear_error():
    plant = _plant(out=('output = ["x1"]', 'output = ["a"]'))
    with pytest.raises(vr.LinearizationError, match="does not depend on the state"):
        vr.linearize(plant)


def test_identically_singular_decoupling_matrix_is_a_clear_error():
    text = (VALID_PLANT.replace('states = ["x1", "x2"]', 'states = ["x1", "x2", "x3", "x4"]')
            .replace('inputs = ["u"]', 'inputs = ["u1", "u2"]')
            .replace('f = ["sin(x2)", "-a*x1**2"]', 'f = ["x2", "0", "x4", "0"]')
            .replace('G = [["0"], ["b2"]]', 'G = [["0", "0"], ["1", "1"], ["0", "0"], ["cos(x1)", "cos(x1)"]]')
            .replace('output = ["x1"]', 'output = ["x1", "x3"]')
            .replace('X = { lower = ["-pi/2", "-pi/3"], upper = ["pi/2", "pi/3"] }',
                     'X = { lower = [-1, -1, -1, -1], upper = [1, 1, 1, 1] }')
            .replace('U = { lower = [-2], upper = [2] }', 'U = { lower = [-2, -2], upper = [2, 2] }')
            .replace('E = { lower = [-0.01, -0.01], upper = [0.01, 0.01] }',
                     'E = { lower = [-0.01, -0.01, -0.01, -0.01], upper = [0.01, 0.01, 0.01, 0.01] }'))
    with pytest.raises(vr.LinearizationError, match="identically singular"):
        vr.linearize(plant_from_text(text))


def test_no_closed_form_inverse_gives_none():
    """y = x1 + sin(x1)/2 has no closed-form inverse: T_inv is None (enclosed numerically later)."""
    text = (VALID_PLANT.replace('f = ["sin(x2)", "-a*x1**2"]', 'f = ["x2", "0"]')
            .replace('output = ["x1"]', 'output = ["x1 + sin(x1)/2"]'))
    lin = vr.linearize(plant_from_text(text))
    assert lin.relative_degree == (2,)
    assert lin.T_inv is None


def test_deeply_nested_dynamics_derive_without_blowing_up():
    """Derivatives of nested functions share subtrees exponentially often as trees: the
    derivation must treat them as DAGs (bounded simplification, memoized evaluation, no
    sympy.solve on them).  Regression: this plant used to take minutes."""
    nest = "x2"
    for _ in range(25):
        nest = f"sin({nest}*x1 + x2)"
    text = VALID_PLANT.replace('f = ["sin(x2)", "-a*x1**2"]', f'f = ["{nest}", "-a*x1**2"]')
    lin = vr.linearize(plant_from_text(text))
    assert lin.relative_degree == (2,)
    assert lin.T_inv is None


def test_quadratic_component_gets_the_quadratic_formula_and_its_branch_condition():
    """y = x1 + x1**2 on X = [-0.4, 0.4]: the root (-1 + sqrt(1 + 4 z1)) / 2 round-trips where
    2 x1 + 1 >= 0, which is recorded; the regularity check passes on X and fails beyond -1/2."""
    from verifiedrmpc.reach.regularity import inverse_branch_check
    text = (VALID_PLANT.replace('f = ["sin(x2)", "-a*x1**2"]', 'f = ["x2", "0"]')
            .replace('output = ["x1"]', 'output = ["x1 + x1**2"]')
            .replace('X = { lower = ["-pi/2", "-pi/3"], upper = ["pi/2", "pi/3"] }',
                     'X = { lower = [-0.4, -1], upper = [0.4, 1] }'))
    lin = vr.linearize(plant_from_text(text))
    x1 = lin.states[0]
    assert sympy.simplify(lin.T_inv[0] - (sympy.sqrt(4 * lin.z[0] + 1) - 1) / 2) == 0
    assert [(sympy.expand(c.expression), c.kind, c.lower, c.upper) for c in lin.T_inv_conditions
            if c.kind == "closed"] == [(2 * x1 + 1, "closed", 0, sympy.oo)]
    assert inverse_branch_check(lin, ([-0.4, -1.0], [0.4, 1.0]))["status"] == "pass"
    result = inverse_branch_check(lin, ([-0.8, -1.0], [0.4, 1.0]))
    assert result["status"] == "fail" and result["witness"]["points"][0]["x1"] < -0.5


def test_region_samples_lie_in_x():
    from verifiedrmpc.symbolic import region_samples
    plant = vr.load_plant("manipulator")
    points = region_samples(plant, count=20, seed=3)
    assert len(points) == 21 and points[0] == (0, 0, 0, 0)
    X = plant.sets["X"]
    assert all(lo <= c <= hi for p in points for c, lo, hi in zip(p, X.lower, X.upper))
    text = VALID_PLANT.replace('X = { lower = ["-pi/2", "-pi/3"], upper = ["pi/2", "pi/3"] }',
                               'X = { A = [[1, 1], [-1, 0], [0, -1]], b = [0.005, 1, 1] }')
    H = plant_from_text(text).sets["X"]
    points = region_samples(plant_from_text(text), count=40, seed=0)
    assert 1 < len(points) < 41 and points[0] == (0, 0)
    assert all(sum(a * c for a, c in zip(row, p)) <= b for p in points for row, b in zip(H.A, H.b))
