"""The re-checker with an exogenous disturbance ``d(t) ∈ D``: its flow enclosure contains
solutions under piecewise-constant disturbances (integrated by DOP853), its mismatch enclosure
(first order in s, the direct term ∫ e^{A(τ−s)} M d ds) contains integrated mismatches, a
certificate of a disturbed plant re-checks claim by claim, and a W below the disturbance's own
contribution is never confirmed (before, the flow ignored D: an intersample tube confirmed
without it)."""

import copy
import json
from fractions import Fraction

import pytest
import sympy
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from proofs_checks.recheck import passed, recheck
from proofs_checks.recheck import bounds
from proofs_checks.recheck.claims import Context
from proofs_checks.recheck.context import flow_of
from proofs_checks.recheck.derive import derive
from verifiedrmpc.plant import plant_from_text

PENDULUM = '''
name = "disturbed-pendulum"
description = "a pendulum with a bounded torque disturbance (tests)"
states = ["x1", "x2"]
inputs = ["u"]

[dynamics]
f = ["x2", "-sin(x1) - x2/10"]
G = [["0"], ["1 + x1**2/4"]]
output = ["x1"]

[sets]
X = { lower = [-1, -1], upper = [1, 1] }
U = { lower = [-2], upper = [2] }
E = { lower = [-0.01, -0.02], upper = [0.01, 0.02] }
D = { lower = [-0.05, -0.2], upper = [0.05, 0.2] }
W = "auto"

[controller]
tau = 0.05
N = 5
Q = "identity"
R = "identity"
'''
# DOP853 at rtol 1e-12 against boxes of width >= 1e-4: its error is far below the checks' margins
SLACK = 1e-12


@pytest.fixture(scope="module")
def pendulum():
    plant = plant_from_text(PENDULUM, source="disturbed pendulum (test)")
    ctx = Context({"sets": {}, "controller": {}}, plant, derive(plant, [2]))
    xs, us = list(plant.states), list(plant.inputs)
    rhs = sympy.lambdify([xs, us], list(plant.f + plant.G * sympy.Matrix(us)), "math")
    return ctx, rhs


def _solve(rhs, x0, u, ds, tau):
    """x(τ) under the held u and the disturbance ds[k] on the k-th of len(ds) equal sub-intervals,
    and the states at 8 points of each."""
    x, seen = list(x0), []
    h = tau / len(ds)
    for d in ds:
        sol = solve_ivp(lambda t, y: [a + b for a, b in zip(rhs(y, u), d)], (0.0, h), x, method="DOP853",
                        rtol=1e-12, atol=1e-15, dense_output=True)
        seen += [sol.sol(h * k / 8) for k in range(9)]
        x = list(sol.y[:, -1])
    return x, seen


unit = st.integers(0, 2 ** 8).map(lambda k: Fraction(k, 2 ** 8))


@settings(max_examples=30, deadline=None)
@given(st.lists(unit, min_size=6, max_size=6), st.lists(st.tuples(unit, unit), min_size=1, max_size=4))
def test_the_flow_enclosure_contains_disturbed_solutions(pendulum, draws, dist):
    ctx, rhs = pendulum
    flow = flow_of(ctx)
    X, U, D = ctx.given("X", False), ctx.given("U", False), ctx.given("D", False)
    lo = [X[0][i] / 2 + (X[1][i] - X[0][i]) / 2 * min(draws[2 * i:2 * i + 2]) for i in range(2)]
    hi = [X[0][i] / 2 + (X[1][i] - X[0][i]) / 2 * max(draws[2 * i:2 * i + 2]) + Fraction(1, 10 ** 4) for i in range(2)]
    u = U[0][0] + (U[1][0] - U[0][0]) * draws[4]
    x0 = [float(a + (b - a) * draws[5]) for a, b in zip(lo, hi)]
    ds = [[float(D[0][i] + (D[1][i] - D[0][i]) * t) for i, t in enumerate(pair)] for pair in dist]
    tube, end = flow.period((lo, hi), ([u], [u]), ctx.tau, 8)
    x1, seen = _solve(rhs, x0, [float(u)], ds, float(ctx.tau))
    for i in range(2):
        assert float(end[0][i]) - SLACK <= x1[i] <= float(end[1][i]) + SLACK
        assert all(float(tube[0][i]) - SLACK <= y[i] <= float(tube[1][i]) + SLACK for y in seen)


@settings(max_examples=30, deadline=None)
@given(st.lists(unit, min_size=6, max_size=6), st.lists(st.integers(0, 1), min_size=2, max_size=2),
       st.lists(st.tuples(unit, unit), min_size=1, max_size=4), st.integers(0, 1))
def test_the_mismatch_enclosure_contains_disturbed_mismatches(pendulum, draws, vertex, dist, tier):
    """w = T(x(τ)) − A T(x) − B ν(x + e) (T = (x1, x2) here, A, B of the chain of length 2) under a
    piecewise-constant d(t): inside the enclosure of a piece around x, with e at a vertex of E."""
    ctx, rhs = pendulum
    mm = bounds.Mismatch(ctx)
    X, U, D, E = (ctx.given(k, False) for k in ("X", "U", "D", "E"))
    lo = [X[0][i] / 2 + (X[1][i] - X[0][i]) / 2 * min(draws[2 * i:2 * i + 2]) for i in range(2)]
    hi = [X[0][i] / 2 + (X[1][i] - X[0][i]) / 2 * max(draws[2 * i:2 * i + 2]) for i in range(2)]
    u = U[0][0] + (U[1][0] - U[0][0]) * draws[4]
    x = [a + (b - a) * draws[5] for a, b in zip(lo, hi)]
    e = [E[k][p] for p, k in enumerate(vertex)]
    rows = mm.rows(lo + [u], hi + [u], E, tier)
    ds = [[float(D[0][i] + (D[1][i] - D[0][i]) * t) for i, t in enumerate(pair)] for pair in dist]
    tau = float(ctx.tau)
    x1, _ = _solve(rhs, [float(v) for v in x], [float(u)], ds, tau)
    nu = sympy.lambdify([list(ctx.plant.states), list(ctx.plant.inputs)], ctx.der.b[0] + ctx.der.R[0, 0] * ctx.plant.inputs[0])
    v = float(nu([float(a + b) for a, b in zip(x, e)], [float(u)]))
    x0 = [float(t) for t in x]
    w = [x1[0] - x0[0] - tau * x0[1] - tau ** 2 / 2 * v, x1[1] - x0[1] - tau * v]
    for (w_lo, w_hi), got in zip(rows, w):
        assert float(w_lo) - SLACK <= got <= float(w_hi) + SLACK, (rows, w)


@pytest.fixture(scope="module")
def disturbed_certificate(tmp_path_factory):
    """A certificate of the disturbed double integrator (tube scheme) and its plant file."""
    import verifiedrmpc as vr
    from proofs_checks import certify
    from tests.rmpc.test_tube import _plant
    d = vr.design(_plant())
    assert d.ok, d.reasons
    cert = json.loads(json.dumps(certify(d.plant, runs=2, steps=6, seed=0, workers=1, design=d, campaign_progress=False)))
    path = tmp_path_factory.mktemp("di") / "double-integrator.toml"
    path.write_text(d.plant.text)
    return cert, str(path)


def test_a_disturbed_plant_re_checks_claim_by_claim(disturbed_certificate):
    cert, plant = disturbed_certificate
    assert cert["sets"]["D"] is not None
    results = recheck(cert, plant)
    got = {r["id"]: r["status"] for r in results}
    assert all(s == "confirmed" for k, s in got.items() if k not in ("tube_invariant",)), got
    assert passed(results, cert)


def test_a_w_below_the_disturbances_own_contribution_is_never_confirmed(disturbed_certificate, monkeypatch):
    """W's second row lowered to 0.9 τ max d₂: the mismatch of z₂ = x₂ under d₂ alone reaches τ d₂."""
    cert, plant = disturbed_certificate
    tampered = copy.deepcopy(cert)
    W = tampered["sets"]["W"]
    limit = 0.9 * 0.1 * tampered["sets"]["D"]["upper"][1]
    W["upper"][1] = limit
    W["b"][1] = limit
    monkeypatch.setattr(bounds, "W_BUDGET", 256)
    results = recheck(tampered, plant, only=["w_sound"])
    assert {r["id"]: r["status"] for r in results}["w_sound"] in ("refuted", "not confirmed"), results
    assert not passed(results, tampered)
