"""Verified LP bounds: at least the true optimum, close to it, inconclusive when undecidable."""

from fractions import Fraction

import numpy as np
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.profiles import examples
from verifiedrmpc.sets import Box, HPolytope, Zonotope, lp_max, verified_max, verified_radius

from .brute import exact_vertices, random_polytope


@settings(max_examples=examples(40))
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


# A well-posed LP (16 rows, 6 free variables, the normalized rows of a MIMO terminal set in its
# frame) on which HiGHS's presolve ends in an error; the LP must still be solved.
_PRESOLVE_ERROR_M = [[-0.5764418424494894, -5.276596646782474e-16, 0.7935426885509735, -0.07416254977865464, 0.15749391353314704, 0.08775184973020582], [0.336219328622259, 7.476521346340015e-16, -0.8503554070628004, 0.06157944954424284, 0.3658573575588388, 0.16189073492250478], [0.7805828252464485, -5.692962131420193e-16, 0.5501118592243713, 0.06708184605315363, 0.23944396499548845, -0.16196916011487644], [0.5764418424494894, 5.276596646782474e-16, -0.7935426885509735, 0.07416254977865464, -0.15749391353314704, -0.08775184973020582], [-0.336219328622259, -7.476521346340015e-16, 0.8503554070628004, -0.06157944954424284, -0.3658573575588388, -0.16189073492250478], [-0.7805828252464485, 5.692962131420193e-16, -0.5501118592243713, -0.06708184605315363, -0.23944396499548845, 0.16196916011487644], [-3.0065315281064464e-16, -1.0, -3.1099711874101654e-15, -4.2983198966821786e-17, 1.3896550833861765e-17, 9.92117019440026e-17], [-0.20669341412027606, -7.454950261844757e-17, 0.07847173692850622, 0.9751857877444196, -0.009935908861595117, 0.00582890719753001], [3.0065315281064464e-16, 1.0, 3.1099711874101654e-15, 4.2983198966821786e-17, -1.3896550833861765e-17, -9.92117019440026e-17], [0.20669341412027606, 7.454950261844757e-17, -0.07847173692850622, -0.9751857877444196, 0.009935908861595117, -0.00582890719753001], [0.8544388442949871, -3.6252993464339765e-16, 0.4723181890584756, 0.04250808089771957, -0.14259061087199495, 0.15719659790820256], [-0.8544388442949871, 3.6252993464339765e-16, -0.4723181890584756, -0.04250808089771957, 0.14259061087199495, -0.15719659790820256], [0.4853411940789411, -1.7761445402808336e-16, -0.12029645798235793, 0.03653815617121233, -0.7796970734353709, -0.37511348195826366], [0.26563299225051357, 3.315964825178676e-16, -0.07450890248170218, -0.03949603640732559, -0.7342106931948345, 0.6190817861845741], [-0.4853411940789411, 1.7761445402808336e-16, 0.12029645798235793, -0.03653815617121233, 0.7796970734353709, 0.37511348195826366], [-0.26563299225051357, -3.315964825178676e-16, 0.07450890248170218, 0.03949603640732559, 0.7342106931948345, -0.6190817861845741]]
_PRESOLVE_ERROR_R = [0.5916331111614931, 0.8289044244861045, 0.729138510039592, 0.5939593858018262, 0.8326091808112455, 0.720712724154849, 0.9999999999999972, 0.7759463680875218, 0.9999999999999969, 0.7762598727099951, 0.6564755173914416, 0.6639531250833192, 0.42732554291798125, 0.35334822860197485, 0.4262270687340886, 0.3505898492299036]
_PRESOLVE_ERROR_Q = [3.0065315281064464e-16, 1.0, 3.1099711874101654e-15, 4.2983198966821786e-17, -1.3896550833861765e-17, -9.92117019440026e-17]


def test_an_lp_on_which_highs_presolve_fails_is_solved_without_presolve():
    from verifiedrmpc.sets.lp import _linprog
    M, r, q = (np.array(a, dtype=float) for a in (_PRESOLVE_ERROR_M, _PRESOLVE_ERROR_R, _PRESOLVE_ERROR_Q))
    res = _linprog(q, M, r)
    assert res.status == 0
    ref = scipy.optimize.linprog(-q, A_ub=M, b_ub=r, bounds=[(None, None)] * q.size, method="highs")
    assert ref.status == 0
    assert np.isclose(q @ res.x, -ref.fun, rtol=1e-9, atol=1e-12)
