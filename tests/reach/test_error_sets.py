"""Ẽ(S) against 200-bit values of T(x+e) - T(x), both forms; an unsound variant is caught.

Membership in the zonotope ``M_c E ⊕ box`` is decided in 200-bit arithmetic with the generator
weights that the construction implies (``xi = (e - c_E) / r_E`` for the E part), so a point
outside the box part fails the check; that is a sufficient test of membership, exact here.
"""

import itertools

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.profiles import examples
from verifiedrmpc.reach import error_set, r_bar_bound
from verifiedrmpc.reach import error_sets as es
from verifiedrmpc.sets import Box

from ..intervals.checks import COUNT

PLANTS = ["manipulator", "example2d", "coupled-oscillators"]


def _points(model, lo, hi, rng, count):
    n = model.n
    Elo, Ehi = np.array(model.E_lo_inner), np.array(model.E_hi_inner)
    out = []
    corners = list(itertools.product([0, 1], repeat=n))
    for k in range(count):
        x = lo + (hi - lo) * (np.array(corners[k % len(corners)]) if k < len(corners) else rng.random(n))
        e = np.where(np.array(corners[(3 * k + 1) % len(corners)]) == 1, Ehi, Elo) if k % 2 == 0 else \
            Elo + (Ehi - Elo) * rng.random(n)
        out.append((x, e))
    return out


def _check(model, S, points, form, tag):
    import sympy
    T_fn = sympy.lambdify(model.states, list(model.lin.T), "mpmath")
    box_lo, box_hi, Mc, res_lo, res_hi = es.error_set_lists(model, list(S[0]), list(S[1]))
    Z = es.zonotope_of(model, Mc, res_lo, res_hi)
    n = model.n
    Elo, Ehi = np.array(model.E_lo), np.array(model.E_hi)
    cE, rE = Box(Elo, Ehi).to_zonotope().center, np.diag(Box(Elo, Ehi).to_zonotope().generators)
    G = Z.generators
    misses = 0
    with mpmath.workprec(200):
        for x, e in points:
            xm = [mpmath.mpf(float(v)) for v in x]
            e_exact = [mpmath.mpf(float(v)) for v in e]
            t1 = T_fn(*[a + b for a, b in zip(xm, e_exact)])     # x + e exactly (200 bits)
            t0 = T_fn(*xm)
            zt = [a - b for a, b in zip(t1, t0)]
            if form == "box":
                for i in range(n):
                    COUNT["checks"] += 1
                    if not (mpmath.mpf(box_lo[i]) <= zt[i] <= mpmath.mpf(box_hi[i])):
                        misses += 1
            else:
                xi = [(ej - mpmath.mpf(float(c))) / mpmath.mpf(float(r)) for ej, c, r in zip(e_exact, cE, rE)]
                assert all(abs(v) <= 1 for v in xi)
                for i in range(n):
                    lin = sum(mpmath.mpf(float(G[i, j])) * xi[j] for j in range(n))
                    rest = zt[i] - mpmath.mpf(float(Z.center[i])) - lin
                    COUNT["checks"] += 1
                    if abs(rest) > mpmath.mpf(float(G[i, n + i])):
                        misses += 1
    return misses


@pytest.mark.parametrize("name", PLANTS)
@pytest.mark.parametrize("form", ["box", "zonotope"])
def test_error_set_contains_true_errors(get_model, name, form):
    model = get_model(name)
    rng = np.random.default_rng(7)
    X = model.plant.sets["X"]
    lo0 = np.array([float(v) for v in X.lower])
    hi0 = np.array([float(v) for v in X.upper])
    for scale in (0.0, 1e-3, 0.05, 0.5):
        c = 0.5 * (lo0 + hi0) + 0.3 * (hi0 - lo0) * (2 * rng.random(model.n) - 1)
        lo, hi = np.maximum(c - scale * (hi0 - lo0), lo0), np.minimum(c + scale * (hi0 - lo0), hi0)
        assert _check(model, (lo, hi), _points(model, lo, hi, rng, 40), form, name) == 0


@settings(max_examples=examples(30))
@given(st.lists(st.floats(-0.7, 0.7), min_size=4, max_size=4), st.floats(0.0, 0.2))
def test_error_set_property_manipulator(center, width):
    """Hypothesis: 30 boxes of the manipulator, both forms, 20 points each."""
    from .conftest import compiled
    model = compiled("manipulator")
    c = np.array(center) * np.array([1, 1, 4, 4])
    lo, hi = c - width, c + width
    rng = np.random.default_rng(8)
    pts = _points(model, lo, hi, rng, 20)
    assert _check(model, (lo, hi), pts, "box", "prop") == 0
    assert _check(model, (lo, hi), pts, "zonotope", "prop") == 0


def test_dropping_the_remainder_is_caught(get_model, monkeypatch):
    """The paper's experiments drop the Hessian term (eq. 17); with the mean-value form also
    off, the same checks find true errors outside the set."""
    model = get_model("manipulator")
    monkeypatch.setattr(es, "_quadratic_term", lambda Hlo, Hhi, Elo, Ehi, n: ([0.0] * n, [0.0] * n))
    real_linear = es._linear_term

    def taylor_only(Mlo, Mhi, Elo, Ehi, n, offset=None):
        # make the mean-value form as wide as the whole line so the intersection keeps Taylor's
        return real_linear(Mlo, Mhi, Elo, Ehi, n, offset)
    calls = {"k": 0}

    def linear(Mlo, Mhi, Elo, Ehi, n, offset=None):
        calls["k"] += 1
        lo, hi = taylor_only(Mlo, Mhi, Elo, Ehi, n, offset)
        if calls["k"] % 2 == 0:              # the mean-value form's call
            return [-np.inf] * n, [np.inf] * n
        return lo, hi
    monkeypatch.setattr(es, "_linear_term", linear)
    x = np.array([0.6, 0.3, 1.0, -1.0])
    pts = _points(model, x, x, np.random.default_rng(9), 16)
    assert _check(model, (x, x), pts, "box", "unsound") > 0


def test_r_bar_widens_and_zero_is_inside(get_model):
    model = get_model("manipulator")
    region = ([-0.5, -0.5, -2.5, -2.5], [0.5, 0.5, 2.5, 2.5])
    rb = r_bar_bound(model, region)
    assert all(0 < r < 1e-9 for r in rb)
    S = ([0.1, 0.1, 0.2, 0.3], [0.2, 0.2, 0.3, 0.4])
    Z0 = error_set(model, S)
    Z1 = error_set(model, S, r_bar=rb)
    B0, B1 = error_set(model, S, form="box"), error_set(model, S, form="box", r_bar=rb)
    d = np.vstack([np.eye(4), -np.eye(4), np.random.default_rng(0).normal(size=(8, 4))])
    assert np.all(Z1.support(d) >= Z0.support(d)) and np.all(B1.support(d) >= B0.support(d))
    # 0 in every form: support values are non-negative in every direction
    assert np.all(Z0.support_lower(d) >= 0) and np.all(B0.support_lower(d) >= 0)


def test_zonotope_form_is_tighter_than_the_box_in_the_tightening_directions(get_model):
    """z3 ≈ e3 - 2 e1 for the manipulator near x1 = 0: the zonotope keeps the correlation."""
    model = get_model("manipulator")
    S = ([-0.01] * 4, [0.01] * 4)
    Z = error_set(model, S)
    B = error_set(model, S, form="box")
    d = np.array([2.0, 0.0, 1.0, 0.0])
    assert Z.support(d) < 0.8 * B.support(d)


def test_unknown_form_is_rejected(get_model):
    with pytest.raises(ValueError, match="expected form 'zonotope' or 'box'"):
        error_set(get_model("example2d"), ([0, 0], [0, 0]), form="ellipsoid")
