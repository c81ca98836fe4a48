"""The re-checker's enclosure of the one-period sampled-data mismatch (``w_sound``): it contains
mismatches integrated independently (DOP853 at tight tolerances) on pieces of the two-link arm's
Ω' × U with every error of E; the arm's W check, four states and two held inputs, decides on one
piece (the e-difference by Taylor's formula in e with its remainder, not as a difference); a W
lowered below an integrated mismatch is refuted with the certificate's witness and never
confirmed without it."""

import copy
import json
from fractions import Fraction
from pathlib import Path

import pytest
import sympy
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from proofs_checks.recheck import passed, recheck
from proofs_checks.recheck import bounds
from proofs_checks.recheck.claims import Context
from proofs_checks.recheck.derive import derive
from proofs_checks.recheck.preimage import preimage
from verifiedrmpc.plant import load_plant

ROOT = Path(__file__).resolve().parents[2]
CERT = ROOT / "reports" / "gallery" / "two-link-arm-tuned.json"
PLANT = ROOT / "reports" / "gallery" / "two-link-arm-tuned.toml"
# DOP853 at rtol 1e-13: its error in z is ~1e-14 of the state's scale (~0.1), against W's rows of
# 1.6e-7 .. 2.5e-4; the slack below is that error, not a tolerance of the enclosure
SLACK = 1e-13


@pytest.fixture(scope="module")
def arm():
    cert = json.loads(CERT.read_text())
    plant = load_plant(str(PLANT))
    degrees = cert["derivation"]["relative_degree"]
    degrees = json.loads(degrees) if isinstance(degrees, str) else degrees
    ctx = Context(cert, plant, derive(plant, [int(d) for d in degrees]))
    _, omega, _ = preimage(ctx)
    xs, us = ctx.der.states, list(plant.inputs)
    rhs = sympy.lambdify([xs, us], list(plant.f + plant.G * sympy.Matrix(us)), "numpy")
    T = sympy.lambdify([xs], list(ctx.der.T), "mpmath")
    nu = sympy.lambdify([xs, us], [ctx.der.b[i] + sum(ctx.der.R[i, k] * us[k] for k in range(len(us)))
                                  for i in range(len(ctx.der.degrees))], "mpmath")
    return ctx, omega, bounds.Mismatch(ctx), rhs, T, nu


def _integrated(arm, x, u, e):
    """w = T(x(τ)) − A T(x) − B v, v = ν(x + e) (Brunovsky A, B of chain length 2, period τ)."""
    ctx, _, _, rhs, T, nu = arm
    tau = float(ctx.tau)
    sol = solve_ivp(lambda t, y: rhs(y, u), (0.0, tau), x, method="DOP853", rtol=1e-13, atol=1e-16)
    x1 = sol.y[:, -1]
    z0, z1 = [float(v) for v in T(list(x))], [float(v) for v in T(list(x1))]
    v = [float(val) for val in nu([a + b for a, b in zip(x, e)], u)]
    out = []
    for i in range(len(v)):
        p, d = z0[2 * i], z0[2 * i + 1]
        out += [z1[2 * i] - (p + tau * d) - tau ** 2 / 2 * v[i], z1[2 * i + 1] - d - tau * v[i]]
    return out


fraction = st.integers(0, 2 ** 10).map(lambda k: Fraction(k, 2 ** 10))


@settings(max_examples=40, deadline=None)
@given(st.lists(fraction, min_size=12, max_size=12), st.lists(fraction, min_size=6, max_size=6),
       st.lists(st.integers(0, 1), min_size=4, max_size=4), st.integers(0, 1))
def test_the_enclosure_contains_integrated_mismatches_on_pieces(arm, corners, inner, vertex, tier):
    """A random piece of Ω' × U (edges from two draws per coordinate), a point inside it, e at a
    vertex of E: the integrated mismatch lies in the piece's enclosure, row by row, in both forms."""
    ctx, omega, mm, *_ = arm
    U, E = ctx.given("U", False), ctx.given("E", False)
    full = (list(omega[0]) + list(U[0]), list(omega[1]) + list(U[1]))
    lo, hi = [], []
    for i in range(6):
        a, b = sorted(corners[2 * i:2 * i + 2])
        lo.append(full[0][i] + (full[1][i] - full[0][i]) * a)
        hi.append(full[0][i] + (full[1][i] - full[0][i]) * b)
    point = [a + (b - a) * t for a, b, t in zip(lo, hi, inner)]
    e = [E[k][p] for p, k in enumerate(vertex)]
    rows = mm.rows(lo, hi, E, tier)
    w = _integrated(arm, [float(v) for v in point[:4]], [float(v) for v in point[4:]], [float(v) for v in e])
    for (w_lo, w_hi), got in zip(rows, w):
        assert float(w_lo) - SLACK * 1e-3 <= got <= float(w_hi) + SLACK * 1e-3, (rows, w)


def test_the_enclosure_at_a_point_is_tight(arm):
    """At a corner of Ω' × U and a vertex of E the point enclosure is narrower than 1 % of W's
    row (only the Taylor remainder over the one-period tube widens it)."""
    ctx, omega, mm, *_ = arm
    U, E = ctx.given("U", False), ctx.given("E", False)
    point = list(omega[1]) + list(U[1])
    e = mm.worst_errors(point, E)[1]
    rows = mm.rows(point, point, (e, e), 1)
    w = _integrated(arm, [float(v) for v in point[:4]], [float(v) for v in point[4:]], [float(v) for v in e])
    W_hi = ctx.box("W")[1]
    for (w_lo, w_hi), got, scale in zip(rows, w, W_hi):
        assert float(w_lo) <= got + SLACK * 1e-3 and got - SLACK * 1e-3 <= float(w_hi)
        assert w_hi - w_lo <= scale / 100


def test_the_arms_w_check_decides_on_one_piece():
    cert = json.loads(CERT.read_text())
    got = {r["id"]: r for r in recheck(cert, str(PLANT), only=["w_sound"], replay=False)}
    assert got["w_sound"]["status"] == "confirmed", got["w_sound"]
    assert "(1 piece of Ω' × U" in got["w_sound"]["detail"]


def _lowered(arm, fraction_of_w, with_witness):
    """The arm's certificate with W's largest-ratio row lowered to a fraction of an integrated
    mismatch at a corner, with or without that corner as the claim's witness."""
    ctx, omega, mm, *_ = arm
    U, E = ctx.given("U", False), ctx.given("E", False)
    # a float point just inside the corner (the witness is stored in floats)
    point = [Fraction(float(v * (1 - Fraction(1, 2 ** 20)))) for v in list(omega[1]) + list(U[1])]
    W_hi = ctx.box("W")[1]
    best = None
    for e in mm.worst_errors(point, E):
        w = _integrated(arm, [float(v) for v in point[:4]], [float(v) for v in point[4:]], [float(v) for v in e])
        for row, v in enumerate(w):
            if v > 0 and (best is None or v / float(W_hi[row]) > best[0]):
                best = (v / float(W_hi[row]), row, v, e)
    _, row, value, e = best
    cert = copy.deepcopy(json.loads(CERT.read_text()))
    W = cert["sets"]["W"]
    W["upper"][row] = fraction_of_w * value
    W["b"][row] = fraction_of_w * value
    claim = next(c for c in cert["claims"] if c["id"] == "w_sound")
    if with_witness:
        claim.update(status="fail", witness={"x": [float(v) for v in point[:4]], "e": [float(v) for v in e],
                                             "u": [float(v) for v in point[4:]], "coordinate": row})
    return cert


def test_a_w_below_an_integrated_mismatch_is_refuted_at_the_witness(arm):
    cert = _lowered(arm, 0.9, with_witness=True)
    got = {r["id"]: r for r in recheck(cert, str(PLANT), only=["w_sound"], replay=False)}
    assert got["w_sound"]["status"] == "refuted", got["w_sound"]


def test_a_w_below_an_integrated_mismatch_is_never_confirmed(arm, monkeypatch):
    monkeypatch.setattr(bounds, "W_BUDGET", 64)
    cert = _lowered(arm, 0.97, with_witness=False)
    results = recheck(cert, str(PLANT), only=["w_sound"], replay=False)
    assert {r["id"]: r["status"] for r in results}["w_sound"] in ("refuted", "not confirmed"), results
    assert not passed(results, cert)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-40, 40).map(lambda k: Fraction(k, 16)), min_size=4, max_size=4),
       st.integers(0, 1), st.integers(0, 1), st.randoms(use_true_random=False))
def test_product_ranges_are_exact(bounds_, p, q, rnd):
    E = ([min(bounds_[0], bounds_[1]), min(bounds_[2], bounds_[3])], [max(bounds_[0], bounds_[1]), max(bounds_[2], bounds_[3])])
    lo, hi = bounds.endpoints(bounds._product_range(E, p, q))
    grid = [[E[0][k] + (E[1][k] - E[0][k]) * Fraction(t, 8) for t in range(9)] for k in range(2)]
    values = [a * a for a in grid[p]] if p == q else [a * b for a in grid[p] for b in grid[q]]
    assert lo <= min(values) and max(values) <= hi
    # tight: the extremes of a product are at the corners, a square's also at 0 inside
    ends = [E[0][p] * E[0][p], E[1][p] * E[1][p]] + ([Fraction(0)] if E[0][p] < 0 < E[1][p] else []) if p == q \
        else [a * b for a in (E[0][p], E[1][p]) for b in (E[0][q], E[1][q])]
    slack = Fraction(1, 2 ** 26) * (1 + abs(hi) + abs(lo))        # Arb radii carry 30 bits
    assert min(ends) - lo <= slack and hi - max(ends) <= slack
