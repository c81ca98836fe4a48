"""The rigorous plan check (rmpc.plan.check_plan, compiled and NumPy) against exact rationals.

A plan passes only when every exact row holds: the reported slack is a lower bound of the exact
smallest slack (checked on random plans at scales 1e-7 .. 10), tight to rounding, and a plan that
violates one row by a hair is refused.
"""

from fractions import Fraction

import numpy as np
import pytest
import sympy

from verifiedrmpc.rmpc.exact import fmatmul, to_fractions
from verifiedrmpc.rmpc.plan import check_plan
from verifiedrmpc.rmpc.tightening import tightening_data

N = 4
TAU = sympy.Rational(1, 10)
A = sympy.Matrix([[1, TAU, TAU ** 2 / 2], [0, 1, TAU], [0, 0, 1]])
B = sympy.Matrix([[TAU ** 3 / 6], [TAU ** 2 / 2], [TAU]])
K = np.array([[-30.0, -25.0, -7.0]])
DATA = tightening_data(A, B, K, N)


def _exact_prediction(z, v):
    """z̄_0 … z̄_{N+1} exactly (Fractions) for float ẑ and plan v."""
    Af, Bf = to_fractions(A), to_fractions(B)
    zs = [np.array([Fraction(float(x)) for x in z], dtype=object)]
    for j in range(N + 1):
        zs.append(fmatmul(Af, zs[-1]) + fmatmul(Bf, np.array([Fraction(float(x)) for x in v[j]], dtype=object)))
    return zs


def _exact_min_slack(z, v, g, v_lo, v_hi, A_P, b_P):
    zs = _exact_prediction(z, v)
    slacks = []
    for j in range(N + 1):
        for i in range(3):
            slacks.append(Fraction(float(g[j, i])) - zs[j][i])
            slacks.append(Fraction(float(g[j, 3 + i])) + zs[j][i])
    for j in range(N):
        slacks.append(Fraction(float(v_hi[j, 0])) - Fraction(float(v[j, 0])))
        slacks.append(Fraction(float(v[j, 0])) - Fraction(float(v_lo[j, 0])))
    p = list(zs[N + 1]) + [Fraction(float(v[N, 0]))]
    for r in range(A_P.shape[0]):
        slacks.append(Fraction(float(b_P[r])) - sum(Fraction(float(a)) * x for a, x in zip(A_P[r], p)))
    return min(slacks)


def _case(rng, scale):
    z = rng.normal(size=3) * scale
    v = rng.normal(size=(N + 1, 1)) * scale
    zs = [np.array([float(x) for x in row]) for row in _exact_prediction(z, v)]
    margin = scale * 10 ** rng.uniform(-14, -1)
    g = np.array([np.concatenate([np.abs(zj) + margin, np.abs(zj) + margin]) for zj in zs[:N + 1]])
    violate = rng.random() < 0.5
    if violate:                                          # one state row violated, or nearly so
        g[rng.integers(0, N + 1), rng.integers(0, 6)] -= 2 * margin * rng.random()
    v_lo, v_hi = v[:N] - margin, v[:N] + margin
    A_P = rng.normal(size=(12, 4))
    b_P = A_P @ np.concatenate([zs[N + 1], v[N]]) + margin * rng.uniform(-0.5 if violate else 0.5, 1, size=12)
    return z, v, g, v_lo, v_hi, A_P, b_P


@pytest.mark.parametrize("scale", [1e-7, 1e-3, 1.0, 10.0])
def test_plan_check_is_a_rigorous_and_tight_lower_bound(code_path, scale):
    """60 random plans per scale: reported slack <= exact slack <= reported + 1e-12 scale."""
    rng = np.random.default_rng(int(1000 * scale) + 7)
    outcomes = set()
    for _ in range(60):
        z, v, g, v_lo, v_hi, A_P, b_P = _case(rng, scale)
        chk = check_plan(DATA, z, z, v, g, v_lo, v_hi, A_P, b_P)
        exact = _exact_min_slack(z, v, g, v_lo, v_hi, A_P, b_P)
        assert Fraction(chk.min_slack) <= exact
        assert exact - Fraction(chk.min_slack) <= Fraction(scale) * Fraction(1, 10 ** 12)
        if chk.ok:
            assert exact >= 0
        outcomes.add(chk.ok)
    assert outcomes == {True, False}


def test_a_hair_of_violation_is_refused(code_path):
    rng = np.random.default_rng(3)
    z, v, g, v_lo, v_hi, A_P, b_P = _case(rng, 1.0)
    g = np.full_like(g, 1e3)
    v_lo, v_hi = v[:N] - 1.0, v[:N] + 1.0
    b_P = np.full(12, 1e3)
    assert check_plan(DATA, z, z, v, g, v_lo, v_hi, A_P, b_P).ok
    z_true = _exact_prediction(z, v)[2][1]
    g[2, 1] = float(z_true)
    if Fraction(g[2, 1]) >= z_true:                      # the nearest double below the exact value
        g[2, 1] = np.nextafter(g[2, 1], -np.inf)
    chk = check_plan(DATA, z, z, v, g, v_lo, v_hi, A_P, b_P)
    assert not chk.ok and chk.worst == ("state", 2, 1)


def test_a_plan_or_data_that_is_not_real_is_refused(code_path):
    """NaN or inf where a zero coefficient would skip it (an input with a zero column of B, not in
    the terminal rows), and a NaN bound: never ok (found by review)."""
    n2 = 2
    A2 = sympy.Matrix([[1, sympy.Rational(1, 10)], [0, 1]])
    B2 = sympy.Matrix([[sympy.Rational(1, 200), 0], [sympy.Rational(1, 10), 0]])
    data = tightening_data(A2, B2, np.array([[-3.0, -2.0], [0.0, 0.0]]), n2)
    z = np.array([0.1, -0.2])
    g = np.full((n2 + 1, 4), 10.0)
    v_lo, v_hi = np.full((n2, 2), -1.0), np.full((n2, 2), 1.0)
    A_P = np.hstack([np.vstack([np.eye(2), -np.eye(2)]), np.zeros((4, 2))])
    b_P = np.full(4, 10.0)
    assert check_plan(data, z, z, np.zeros((n2 + 1, 2)), g, v_lo, v_hi, A_P, b_P).ok
    for bad in (np.nan, np.inf, -np.inf):
        v = np.zeros((n2 + 1, 2))
        v[n2, 1] = bad
        assert not check_plan(data, z, z, v, g, v_lo, v_hi, A_P, b_P).ok
    for name in ("v_lo", "v_hi", "g", "b_P"):
        args = {"v_lo": v_lo.copy(), "v_hi": v_hi.copy(), "g": g.copy(), "b_P": b_P.copy()}
        args[name].flat[0] = np.nan
        assert not check_plan(data, z, z, np.zeros((n2 + 1, 2)), args["g"], args["v_lo"], args["v_hi"], A_P,
                              args["b_P"]).ok, name
