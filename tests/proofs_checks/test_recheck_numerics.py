"""The re-checker's arithmetic where a tight claim depends on it: integer powers from the
endpoints, the interval determinant behind T's injectivity, exact LP multipliers when HiGHS's
optimum breaks a row, the simplified derivation; and (slow) every committed certificate in
reports/ re-checks with exit 0."""

import itertools
import json
import math
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest
import sympy
from flint import arb
from hypothesis import given, settings, strategies as st

from proofs_checks.recheck.balls import endpoints, interval, ipow
from proofs_checks.recheck.derive import derive
from proofs_checks.recheck.linear import Polytope
from proofs_checks.recheck.preimage import interval_det, regular_on

ROOT = Path(__file__).resolve().parents[2]

dyadic = st.integers(-2 ** 20, 2 ** 20).map(lambda k: Fraction(k, 2 ** 16))


@settings(max_examples=300)
@given(dyadic, dyadic, st.integers(0, 7))
def test_integer_powers_enclose_the_exact_range_and_stay_tight(a, b, k):
    lo, hi = min(a, b), max(a, b)
    # the exact range of x^k on [lo, hi]: the endpoints, and 0 for an even power across 0
    cands = [lo ** k, hi ** k] + ([Fraction(0)] if k % 2 == 0 and k > 0 and lo < 0 < hi else [])
    t_lo, t_hi = min(cands), max(cands)
    e_lo, e_hi = endpoints(ipow(interval(lo, hi), k))
    assert e_lo <= t_lo and t_hi <= e_hi
    # tight up to the ball's radius rounding (Arb radii carry 30 bits)
    slack = (abs(t_hi) + abs(t_lo) + 1) * Fraction(1, 2 ** 26)
    assert t_lo - e_lo <= slack and e_hi - t_hi <= slack


def test_an_even_power_of_a_ball_about_zero_does_not_reach_below_zero():
    # midpoint-radius x*x of [-0.3, 0.3] is [-0.09, 0.09]; the endpoint rule gives [0, 0.09]
    lo, hi = endpoints(ipow(arb(0, 0.3), 2))
    assert lo > -1e-10 and hi < 0.0901
    assert endpoints(arb(0, 0.3) * arb(0, 0.3))[0] < -0.08          # what the old rule did


@settings(max_examples=200)
@given(st.lists(st.tuples(dyadic, dyadic), min_size=9, max_size=9), st.randoms(use_true_random=False))
def test_the_interval_determinant_encloses_every_matrix_of_the_hull(entries, rnd):
    M = [[(min(a, b), max(a, b)) for a, b in entries[3 * i:3 * i + 3]] for i in range(3)]
    d_lo, d_hi = interval_det(M)
    for _ in range(8):
        P = [[lo + (hi - lo) * Fraction(rnd.randint(0, 16), 16) for lo, hi in row] for row in M]
        assert d_lo <= _det3(P) <= d_hi


def test_injectivity_of_the_dc_motor_map_is_decided_on_one_piece():
    """Its M has (1 − 2 ξ2)(−ξ3 − 1) times 1 − 2 ξ2 in the determinant: two wide balls whose
    midpoint-radius product spans 0, while the interval product does not."""
    x1, x2, x3 = sympy.symbols("xi1 xi2 xi3", real=True)
    M = sympy.Matrix([[0, x2, x3 + 1], [0, 1 - 2 * x2, 0],
                      [(1 - 2 * x2) * (-x3 - 1), 4 * x2 + 2 * (x1 + 1) * (x3 + 1) - 3, (1 - 2 * x2) * (-x1 - 1)]])
    box = ([Fraction(-1, 2), Fraction(-1, 5), Fraction(-3, 10)], [Fraction(1, 2), Fraction(1, 5), Fraction(3, 10)])
    assert regular_on(M, [x1, x2, x3], box, False)[0] == "proven"
    # and a box where M is singular somewhere (ξ2 = 1/2 inside) is never proven
    bad = ([Fraction(-1, 2), Fraction(0), Fraction(-3, 10)], [Fraction(1, 2), Fraction(3, 5), Fraction(3, 10)])
    assert regular_on(M, [x1, x2, x3], bad, False)[0] != "proven"


def _det3(A):
    return (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0])
            + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]))


def _vertices(H, h):
    """The vertices of the bounded 3-D polytope {H x <= h}, exactly: Cramer's rule on every
    triple of rows (each row scaled to integers, which leaves its half-space as it is), a point
    kept when it meets every row."""
    rows = []
    for a, b in zip(H, h):
        den = 1
        for v in list(a) + [b]:
            den = den * v.denominator // math.gcd(den, v.denominator)
        rows.append(([int(v * den) for v in a], int(b * den)))
    out = []
    for tri in itertools.combinations(range(len(rows)), 3):
        A = [rows[i][0] for i in tri]
        d = _det3(A)
        if d == 0:
            continue
        num = [_det3([[rows[i][1] if k == j else A[r][k] for k in range(3)] for r, i in enumerate(tri)]) for j in range(3)]
        sign = 1 if d > 0 else -1
        if all(sign * sum(a * x for a, x in zip(ai, num)) <= sign * bi * d for ai, bi in rows):
            out.append([Fraction(x, d) for x in num])
    return out


def test_a_row_broken_by_the_lp_tolerance_does_not_spoil_the_exact_bound():
    """The DC motor's P_f: HiGHS's optimum for the image of row 58 breaks row 59 by 1.2e-9, so
    its basis bounds the support 1e-9 above the row's offset; another basis of the candidate
    rows gives the exact optimum (the tool's margin there is 1.7e-10)."""
    cert = json.loads((ROOT / "reports" / "gallery" / "dcmotor-tuned.json").read_text())
    P_set, K = cert["sets"]["P_f"], cert["controller"]["K"]
    tau = Fraction(1, 50)
    A = [[Fraction(1), tau, tau ** 2 / 2], [Fraction(0), Fraction(1), tau], [Fraction(0), Fraction(0), Fraction(1)]]
    B = [tau ** 3 / 6, tau ** 2 / 2, tau]
    Kq = [Fraction(v) for v in K[0]]
    ABK = [[A[i][j] + B[i] * Kq[j] for j in range(3)] for i in range(3)]
    P = Polytope(P_set["A"], P_set["b"])
    vertices = _vertices(P.H, P.h)
    worst = None
    for row, rhs in zip(P.H, P.h):
        c = [sum(row[i] * ABK[i][j] for i in range(3)) for j in range(3)]
        bound = P.support(c)
        exact = max(sum(ci * xi for ci, xi in zip(c, x)) for x in vertices)
        assert bound is not None and bound >= exact                       # sound
        assert bound - exact <= Fraction(1, 10 ** 12) * (1 + abs(exact))   # and tight
        worst = rhs - bound if worst is None else min(worst, rhs - bound)
    assert worst >= 0                                                     # (A+BK)P_f ⊆ P_f, exactly


def test_the_derivation_is_simplified_before_it_is_differentiated():
    """The DC motor's L_f h cancels to ξ2 (1 − ξ2); unsimplified, its Jacobian row depends on
    ξ1 and ξ3 and the ball enclosure of M cannot decide injectivity."""
    from verifiedrmpc.plant.loader import load_plant
    plant = load_plant(str(ROOT / "docs" / "gallery" / "dcmotor.toml"))
    der = derive(plant, [3])
    x1, x2, x3 = plant.states
    assert sympy.expand(der.T[1] - x2 * (1 - x2)) == 0
    assert list(der.M.row(1)) == [0, 1 - 2 * x2, 0]


def _committed_certificates():
    out = []
    for path in sorted((ROOT / "reports").rglob("*.json")):
        if path.name == "summary.json":
            continue
        plant = []
        if path.parent.name == "gallery":
            toml = path.with_suffix(".toml") if path.stem.endswith("-tuned") else ROOT / "docs" / "gallery" / f"{path.stem}.toml"
            if toml.exists():
                plant = ["--plant", str(toml)]
        out.append(pytest.param(path, plant, id=str(path.relative_to(ROOT / "reports"))))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("path, plant", _committed_certificates())
def test_every_committed_certificate_rechecks_with_exit_0(path, plant):
    proc = subprocess.run([sys.executable, "-m", "proofs_checks.recheck", str(path), *plant],
                          capture_output=True, text=True, cwd=ROOT, timeout=1800)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]


def test_a_degenerate_optimum_of_a_small_polytope_gets_its_exact_basis():
    """The arm's P_f couples its coordinates by 1e-13, below HiGHS's tolerance: the float optimum
    of max x2 leaves the rows of the exact optimal basis slack. Every row of a small polytope is
    a candidate, so the support is exact, not undecided."""
    cert = json.loads((ROOT / "reports" / "gallery" / "two-link-arm-tuned.json").read_text())
    P = Polytope(cert["sets"]["P_f"]["A"], cert["sets"]["P_f"]["b"])
    H, h = [[sympy.Rational(v) for v in row] for row in P.H], [sympy.Rational(v) for v in P.h]
    vertices = []
    for rows in itertools.combinations(range(len(H)), 4):
        A = sympy.Matrix([H[i] for i in rows])
        if A.det() != 0:
            x = A.LUsolve(sympy.Matrix([h[i] for i in rows]))
            if all(sum(H[i][j] * x[j] for j in range(4)) <= h[i] for i in range(len(H))):
                vertices.append(x)
    for j in range(4):
        for sign in (1, -1):
            c = [Fraction(sign * int(i == j)) for i in range(4)]
            bound = P.support(c)
            exact = max(sign * v[j] for v in vertices)
            assert bound is not None and bound >= exact and bound - exact <= sympy.Rational(1, 10 ** 12)
