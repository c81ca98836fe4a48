"""The batch error sets and support values of the online step (reach.error_sets, reach.compiled).

* the compiled zonotopes carry the very ``M_c`` and residual box of ``error_set_lists`` (which
  test_error_sets.py checks against 200-bit values);
* both paths (compiled, NumPy) contain 200-bit values of ``T(x+e) − T(x)``;
* the support bounds are upper bounds of the exact (rational) supports, over interval
  directions, at scales 1e-7 .. 10, and tight; a bound without the directions' radius fails.
"""

import itertools
from fractions import Fraction

import mpmath
import numpy as np
import pytest
import sympy

from verifiedrmpc.intervals import kernel
from verifiedrmpc.intervals.rounding import up
from verifiedrmpc.reach import compiled
from verifiedrmpc.reach import error_sets as es

from ..intervals.checks import COUNT

PLANTS = ["manipulator", "example2d", "coupled-oscillators"]


def _boxes(model, rng, count):
    E = np.array(model.E_hi)
    out = []
    for _ in range(count):
        c = rng.normal(size=model.n) * 0.3
        w = E * 10 ** rng.uniform(-2, 1.5, size=model.n)
        out.append((c - w, c + w))
    return out


@pytest.mark.skipif(not kernel.ENABLED, reason="Numba is not available or VERIFIEDRMPC_KERNEL=0")
@pytest.mark.parametrize("name", PLANTS)
def test_compiled_zonotopes_are_those_of_error_set_lists(name, get_model):
    model = get_model(name)
    assert compiled.error_programs(model) is not None
    rng = np.random.default_rng(11)
    boxes = _boxes(model, rng, 25)
    lo = np.array([b[0] for b in boxes])
    hi = np.array([b[1] for b in boxes])
    r_bar = es.r_bar_bound(model, (lo.min(axis=0), hi.max(axis=0)))
    centers, Mc, rE, rho = es.error_sets_batch(model, lo, hi, r_bar)
    for s, (a, b) in enumerate(boxes):
        _, _, mc, rlo, rhi = es.error_set_lists(model, list(a), list(b), r_bar)
        assert np.array_equal(Mc[s].ravel(), np.array(mc))
        mid = [x + 0.5 * (y - x) for x, y in zip(rlo, rhi)]
        assert np.array_equal(centers[s], mid)
        assert np.array_equal(rho[s], [up(max(y - m, m - x)) for x, y, m in zip(rlo, rhi, mid)])


@pytest.mark.parametrize("name", PLANTS)
def test_batch_zonotopes_contain_true_errors(name, code_path, get_model):
    """12 boxes x 24 points (x at corners and inside, e at vertices of E and inside), 200 bits."""
    model = get_model(name)
    rng = np.random.default_rng(12)
    boxes = _boxes(model, rng, 12)
    lo = np.array([b[0] for b in boxes])
    hi = np.array([b[1] for b in boxes])
    centers, Mc, rE, rho = es.error_sets_batch(model, lo, hi)
    T_fn = sympy.lambdify(model.states, list(model.lin.T), "mpmath")
    Elo, Ehi = np.array(model.E_lo_inner), np.array(model.E_hi_inner)
    n = model.n
    corners = list(itertools.product([0, 1], repeat=n))
    with mpmath.workprec(200):
        for s, (a, b) in enumerate(boxes):
            for k in range(24):
                x = a + (b - a) * (np.array(corners[k % len(corners)]) if k < 8 else rng.random(n))
                e = np.where(np.array(corners[(5 * k + 3) % len(corners)]) == 1, Ehi, Elo) if k % 2 else \
                    Elo + (Ehi - Elo) * rng.random(n)
                xm = [mpmath.mpf(float(v)) for v in x]
                em = [mpmath.mpf(float(v)) for v in e]
                zt = [p - q for p, q in zip(T_fn(*[u + v for u, v in zip(xm, em)]), T_fn(*xm))]
                assert all(abs(v) <= r for v, r in zip(e, rE))     # E symmetric (c_E = 0), e = diag(r_E) xi
                for i in range(n):
                    lin = sum(mpmath.mpf(float(Mc[s, i, j])) * em[j] for j in range(n))
                    rest = zt[i] - mpmath.mpf(float(centers[s, i])) - lin
                    COUNT["checks"] += 1
                    assert abs(rest) <= mpmath.mpf(float(rho[s, i])), (name, code_path, s, k, i)


def _exact_support(Dlo, Dhi, c, M, rE, rho):
    """max over the vertices of the direction box of the exact support (convex in d)."""
    n = len(c)
    best = None
    free = [i for i in range(n) if Dlo[i] != Dhi[i]]
    for bits in itertools.product([0, 1], repeat=len(free)):
        d = [Fraction(float(Dlo[i])) for i in range(n)]
        for b, i in zip(bits, free):
            d[i] = Fraction(float(Dhi[i])) if b else Fraction(float(Dlo[i]))
        h = sum(d[i] * Fraction(float(c[i])) for i in range(n))
        h += sum(abs(sum(d[i] * Fraction(float(M[i, l])) for i in range(n))) * Fraction(float(rE[l])) for l in range(n))
        h += sum(abs(d[i]) * Fraction(float(rho[i])) for i in range(n))
        best = h if best is None else max(best, h)
    return best


def _zonotopes(rng, k, n, scale):
    centers = rng.normal(size=(k, n)) * scale
    Mc = rng.normal(size=(k, n, n)) * np.where(rng.random((k, n, n)) < 0.2, 0.0, 1.0)
    rE = scale * 10 ** rng.uniform(-2, 0, size=n)
    rho = scale * 10 ** rng.uniform(-3, 0, size=(k, n)) * (rng.random((k, n)) < 0.8)
    return centers, Mc, rE, rho


def _directions(rng, q, n):
    D = rng.normal(size=(q, n)) * np.where(rng.random((q, n)) < 0.15, 0.0, 1.0)
    width = 10 ** rng.uniform(-16, -6, size=(q, n)) * (rng.random((q, n)) < 0.5)
    return D - width * np.abs(D), D + width * np.abs(D) + width * (D == 0)


@pytest.mark.parametrize("scale", [1e-7, 1e-3, 1.0, 10.0])
def test_support_bounds_are_rigorous_and_tight(code_path, scale):
    """40 directions x 6 zonotopes per scale, against exact rational supports."""
    rng = np.random.default_rng(int(-np.log10(scale) * 7) + 100)
    n = 4
    centers, Mc, rE, rho = _zonotopes(rng, 6, n, scale)
    Dlo, Dhi = _directions(rng, 40, n)
    bounds = es.support_bounds_batch(Dlo, Dhi, centers, Mc, rE, rho)
    for p in range(Dlo.shape[0]):
        for s in range(centers.shape[0]):
            exact = _exact_support(Dlo[p], Dhi[p], centers[s], Mc[s], rE, rho[s])
            COUNT["checks"] += 1
            assert Fraction(float(bounds[p, s])) >= exact, (p, s)
            # tight up to rounding (relative 1e-12 of the data) and twice the directions' radius term
            mag = np.abs(centers[s]) + np.abs(Mc[s]) @ rE + rho[s]
            size = Fraction(float(np.abs(Dhi[p]) @ mag)) + Fraction(1, 10 ** 300)
            radius = Fraction(float((Dhi[p] - Dlo[p]) @ mag))
            assert Fraction(float(bounds[p, s])) - exact <= size * Fraction(1, 10 ** 12) + radius, (p, s)


def test_a_bound_without_the_direction_radius_is_caught():
    """The exact support over an interval direction can exceed the support at its midpoint:
    the check above fails a bound that drops the radius term."""
    rng = np.random.default_rng(5)
    centers, Mc, rE, rho = _zonotopes(rng, 1, 3, 1.0)
    D = np.array([[1.0, -0.5, 0.25]])
    Dlo, Dhi = D - 1e-3, D + 1e-3
    mid_only = es.support_bounds_batch(D, D, centers, Mc, rE, rho)[0, 0]
    assert Fraction(float(mid_only)) < _exact_support(Dlo[0], Dhi[0], centers[0], Mc[0], rE, rho[0])
