"""Verified LP bounds: at least the true optimum, close to it, inconclusive when undecidable."""

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from verifiedrmpc.sets import Box, HPolytope, Zonotope, lp_max, verified_max, verified_radius

from .brute import exact_vertices, random_polytope


@settings(max_examples=40)
@given(seed=st.integers(0, 2 ** 31 - 1), n=st.sampled_from([2, 3]))
def test_verified_bound_is_above_the_exact_optimum_and_close(seed, n):
    """40 random integer-data LPs: the exact optimum (Fraction vertex enumeration) is bracketed."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(n + 2, 2 * n + 5))
    A = rng.integers(-5, 6, size=(m, n))
    A = np.vstack([A, np.eye(n, dtype=int), -np.eye(n, dtype=int)])
    b = np.concatenate([rng.integers(1, 10, size=m), 6 * np.ones(2 * n, dtype=int)])
    c = rng.integers(-4, 5, size=n)
    V = exact_vertices(A.tolist(), b.tolist())
    exact = max(sum(Fraction(int(ci)) * vi for ci, vi in zip(c, v)) for v in V)
    R = verified_radius(A, b)
    assert R >= max(max(abs(x) for x in v) for v in V)
    bound = verified_max(c.astype(float), A.astype(float), b.astype(float), R)
    assert bound.status == "verified"
    assert Fraction(bound.upper) >= exact
    assert Fraction(bound.lower) <= exact
    assert bound.upper - float(exact) <= 1e-9 * (1 + abs(float(exact)))


def test_radius_certificate_is_sound_on_random_polytopes():
    rng = np.random.default_rng(3)
    for _ in range(10):
        P = random_polytope(rng, 3)
        R = P.verified_radius()
        assert np.abs(P.vertices()).max() <= R <= 1.01 * np.abs(P.vertices()).max() + 1e-9


def test_unbounded_set_gives_inconclusive_not_a_bound():
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])     # y unbounded above
    b = np.array([1.0, 1.0, 0.0])
    assert verified_radius(A, b) == np.inf
    bound = verified_max(np.array([1.0, 0.0]), A, b, np.inf)
    # the float dual may be exact here (residual zero), then the bound needs no radius
    assert bound.upper >= 1.0
    unb = verified_max(np.array([0.0, 1.0]), A, b, np.inf)
    assert unb.status == "unbounded" and unb.upper == np.inf


def test_containment_exactly_on_the_boundary_is_inconclusive():
    """P = {0.1 x + 0.1 y <= 0.1, x >= 0, y >= 0} has max x = 1 exactly, attained; with the
    inexact coefficient 0.1 the dual bound cannot show max x <= 1, and no point shows > 1."""
    P = HPolytope([[0.1, 0.1], [-1.0, 0.0], [0.0, -1.0]], [0.1, 0.0, 0.0])
    Q = HPolytope([[1.0, 0.0]], [1.0])
    status, detail = Q.contains_verified(P)
    assert status == "inconclusive", (status, detail)


def test_containment_pass_and_fail_with_evidence():
    P = Box([-1, -1], [1, 1]).to_hpolytope()
    big = Box([-1.5, -1.5], [1.5, 1.5]).to_hpolytope()
    small = Box([-0.5, -0.5], [0.5, 0.5]).to_hpolytope()
    assert big.contains_verified(P)[0] == "pass"
    status, detail = small.contains_verified(P)
    assert status == "fail" and detail["violation_lower_bound"] > 0.4
    Z = Zonotope(np.zeros(2), np.array([[1.0, 0.5], [0.0, 0.5]]))
    assert big.contains_verified(Z)[0] == "pass"          # touches x = 1.5: decided exactly
    assert small.contains_verified(Z)[0] == "fail"


def test_float_optimum_alone_is_not_trusted():
    """A dual with a residual needs the radius: with R = inf the bound refuses to be finite."""
    A = np.array([[1.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [3.0, -1.0]])
    b = np.array([1.0, 0.0, 0.0, 1.0 / 3.0])
    c = np.array([0.1, 0.7])
    res = lp_max(c, A, b)
    assert res.status == "optimal"
    finite = verified_max(c, A, b, verified_radius(A, b))
    assert np.isfinite(finite.upper) and finite.upper >= res.value
    residual = c - A.T @ res.dual
    if np.any(residual != 0):
        assert verified_max(c, A, b, np.inf, lp=res).upper == np.inf
