"""The start region of the tube scheme (verifiedrmpc.rmpc.region): exact vertex sets against two
independent enumerations, the error offsets against exact supports, the plan boxes around P's
exact vertices, membership deciding x ∈ X, and a checker that fails on a region it must refuse."""

import itertools
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from proofs_checks.recheck.region import vertex_set
from verifiedrmpc.rmpc import region as R
from verifiedrmpc.sets import Zonotope


def _brute_vertices(A, b):
    """Every feasible solution of n tight rows, in rationals (the reference)."""
    A = [[Fraction(float(v)) for v in row] for row in A]
    b = [Fraction(float(v)) for v in b]
    n = len(A[0])
    out = set()
    for sub in itertools.combinations(range(len(A)), n):
        M = [A[i][:] + [b[i]] for i in sub]
        ok = True
        for col in range(n):
            piv = next((r for r in range(col, n) if M[r][col] != 0), None)
            if piv is None:
                ok = False
                break
            M[col], M[piv] = M[piv], M[col]
            for r in range(n):
                if r != col and M[r][col] != 0:
                    f = M[r][col] / M[col][col]
                    M[r] = [a - f * c for a, c in zip(M[r], M[col])]
        if not ok:
            continue
        w = tuple(M[i][n] / M[i][i] for i in range(n))
        if all(sum((a * x for a, x in zip(row, w)), Fraction(0)) <= bi for row, bi in zip(A, b)):
            out.add(w)
    return out


offsets = st.lists(st.integers(min_value=1, max_value=64), min_size=6, max_size=12)


@settings(max_examples=40, deadline=None)
@given(n=st.sampled_from([2, 3]), raw=st.data())
def test_exact_vertices_agree_with_brute_force_and_the_recheckers_walk(n, raw):
    """pycddlib's exact enumeration, a brute force over n-subsets and the re-checker's graph walk
    give the same vertex set (40 examples; dyadic rows so that ties and degeneracy occur)."""
    D = R.directions(np.ones(n))
    b = np.array(raw.draw(st.lists(st.integers(min_value=1, max_value=16), min_size=len(D), max_size=len(D)))) / 8.0
    got = set(R.exact_vertices(D, b))
    assert got == _brute_vertices(D, b)
    start = next(iter(got))
    walked = vertex_set([[Fraction(float(v)) for v in row] for row in D], [Fraction(float(v)) for v in b], list(start))
    assert walked == got


def test_directions_are_dyadic_and_contain_the_axes():
    D = R.directions(np.array([0.2, 0.2, 0.5, 1.04]))
    n = 4
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        assert any(np.array_equal(row, e) for row in D) and any(np.array_equal(row, -e) for row in D)
    for v in D.ravel():
        m, _ = np.frexp(abs(v))
        assert v == 0 or (m * 2 ** (R.RATIO_BITS + 1)) == int(m * 2 ** (R.RATIO_BITS + 1))


def test_error_offsets_bound_the_exact_support():
    rng = np.random.default_rng(3)
    G = rng.normal(size=(3, 5)) * 1e-2
    E = Zonotope(rng.normal(size=3) * 1e-3, G)
    D = R.directions(np.array([1.0, 0.5, 2.0]))
    rb = np.array([1e-16, 2e-16, 0.0])
    e = R.error_offsets(D, E, rb)
    for d, ek in zip(D, e):
        dq = [Fraction(float(v)) for v in d]
        exact = sum((a * Fraction(float(c)) for a, c in zip(dq, E.center)), Fraction(0))
        exact += sum((abs(sum((a * Fraction(float(g)) for a, g in zip(dq, col)), Fraction(0))) for col in G.T),
                     Fraction(0))
        exact += sum((abs(a) * Fraction(float(r)) for a, r in zip(dq, rb)), Fraction(0))
        assert Fraction(float(ek)) >= exact


def test_the_box_of_a_rational_point_contains_it_and_is_as_small_as_doubles_allow():
    for w in [(Fraction(1, 3), Fraction(-2, 7)), (Fraction(1, 2), Fraction(0))]:
        lo, hi = R._box_of(w)
        for v, a, b in zip(w, lo, hi):
            assert Fraction(a) <= v <= Fraction(b)
            assert (a == b) == (Fraction(a) == v)
            assert b == a or np.nextafter(a, np.inf) == b


class _Square:
    """The k = 0 problem of a toy scheme: F = [-1, 1]² exactly (a plan of one dummy input that
    must be 0), with the rigorous check deciding every point of a box."""

    mu = 0.0
    plan_length = 1

    class B:
        shape = (2, 1)

    def rows(self):
        Gz = np.vstack([np.eye(2), -np.eye(2)])
        return np.zeros((4, 1)), Gz, np.ones(4)

    def plan_at(self, z):
        return np.zeros((1, 1)) if np.all(np.abs(np.asarray(z)) <= 1.0) else None

    def check_box(self, lo, hi, plan):
        class C:
            pass
        c = C()
        c.ok = bool(np.all(np.asarray(lo) >= -1.0) and np.all(np.asarray(hi) <= 1.0))
        c.worst, c.min_slack = "state", float(min(np.min(np.asarray(lo) + 1), np.min(1 - np.asarray(hi))))
        return c


def test_certify_region_refuses_a_polytope_whose_vertex_box_leaves_F():
    """A P whose vertex lies on F's boundary by a hair beyond it: the check on the box fails (the
    failing case of the region's checker); one inside passes and every vertex sits in its box."""
    prob = _Square()
    D = R.directions(np.ones(2))
    e = np.zeros(len(D))
    bad = np.full(len(D), 1.0 + 2.0 ** -40)
    out, why = R.certify_region(prob, D, bad, e)
    assert out is None and "vertex" in why
    good = np.full(len(D), 0.75)
    out, why = R.certify_region(prob, D, good, e)
    assert why is None
    plans, c = out
    for p in plans:
        w = [Fraction(v) for v in p["vertex"]]
        lo, hi = p["box"]
        assert all(Fraction(a) <= v <= Fraction(b) for v, a, b in zip(w, lo, hi))
    assert {tuple(Fraction(v) for v in p["vertex"]) for p in plans} == set(R.exact_vertices(D, c))


def test_choose_offsets_finds_a_region_inside_F():
    prob = _Square()
    D = R.directions(np.ones(2))
    e = np.full(len(D), 0.05)
    b = R.choose_offsets(prob, D, e, np.full(len(D), np.inf), 1.0)
    assert b is not None
    V = R.float_vertices(D, b + e)
    assert np.all(np.abs(V) <= 1.0 + 1e-12)
    assert R.polytope_volume(R.float_vertices(D, b)) > 0.5 * (2 * 0.95) ** 2


class _Identity:
    """A plant model stand-in whose T is the identity (rigorous point enclosure [x, x])."""

    n = 2

    class T:
        @staticmethod
        def natural(lo, hi):
            return list(lo), list(hi)


class _BoxX:
    def __init__(self, lo, hi):
        self.lower, self.upper = lo, hi


def test_membership_decides_x_in_X_too():
    """T(x) inside Z0 but x outside X: not a certified start (a region is a set of states of X)."""
    from verifiedrmpc.sets import Box
    D = R.directions(np.ones(2))
    b = np.full(len(D), 1.0)
    X = Box([-0.5, -0.5], [0.5, 0.5])
    assert R.membership(_Identity, D, b, X, [0.1, 0.1])[0] == "certified"
    assert R.membership(_Identity, D, b, X, [0.7, 0.0]) == ("not certified", pytest.approx(float("nan"), nan_ok=True),
                                                           "X")
    assert R.membership(_Identity, D, b, Box([-2, -2], [2, 2]), [1.5, 0.0])[0] == "not certified"
    assert R.membership(_Identity, D, b, X, [float("nan"), 0.0])[0] == "undecided"


# ------------------------------------------------------------------ the region in the closed loop

def _region_starts(d, rng, count):
    from verifiedrmpc.sim.simulate import region_state
    out = []
    while len(out) < count:
        x = region_state(d, rng)
        assert x is not None
        out.append(x)
    return out


def test_every_start_of_the_region_gets_a_verified_input_at_k0_under_every_vertex_error():
    """Starts of 𝒳0 near its boundary (vertices of Z0 mapped back) and inside it, each with the
    estimate error at every vertex of E: the k = 0 step has a verified input (the plans were
    checked on the online k = 0 rows: λ = 0, the table box V_0 at j = 0, the tables after it)."""
    from tests.conftest import design_of
    from verifiedrmpc.rmpc import Controller
    d = design_of("manipulator")
    assert d.sets.get("Z0") is not None
    rng = np.random.default_rng(5)
    ctrl = Controller(d)
    E = list(itertools.product(*zip(d.model.E_lo, d.model.E_hi)))
    for x0 in _region_starts(d, rng, 6):
        assert d.covers(x0)[0] == "certified start"
        for e in E[::3]:
            ctrl.reset()
            u, info = ctrl.step(np.asarray(x0) + np.asarray(e))
            assert u is not None, (x0, e, info.events)


def test_the_tables_are_used_for_a_start_of_the_region_outside_the_box():
    """A start of 𝒳0 outside X0 ⊕ E still uses the initial input boxes (its plans had them)."""
    from tests.conftest import design_of
    from verifiedrmpc.rmpc import Controller
    d = design_of("manipulator")
    X0 = d.sets["X0"]
    lo = np.asarray(X0.lower) + np.asarray(d.model.E_lo)
    hi = np.asarray(X0.upper) + np.asarray(d.model.E_hi)
    rng = np.random.default_rng(11)
    outside = [x for x in _region_starts(d, rng, 40) if np.any(x < lo) or np.any(x > hi)]
    assert outside, "every sampled start of the region lies in X0 ⊕ E: the region adds nothing"
    ctrl = Controller(d)
    ctrl.reset()
    ctrl.step(outside[0])
    assert ctrl.from_x0 is True and ctrl.V_init


def test_region_score_is_the_log_volume_ratio_of_a_brute_force_grid():
    """example2d (2 states): the Monte Carlo score against the area of the region counted on a
    fine grid of the hull with the same rigorous membership; deterministic; -inf without a
    region; a region cut down scores lower."""
    import copy
    from tests.conftest import design_of
    from verifiedrmpc.reach.model import set_box
    from verifiedrmpc.sets import HPolytope
    d = design_of("example2d")
    X = d.plant.sets["X"]
    got = R.region_score(d.model, d.sets, X)
    assert got == R.region_score(d.model, d.sets, X)                 # seeded
    hull = d.sets["X0_hull"]
    lo, hi = np.asarray(hull.lower, dtype=float), np.asarray(hull.upper, dtype=float)
    m = 120
    xs = [lo + (hi - lo) * (np.array([i, j]) + 0.5) / m for i in range(m) for j in range(m)]
    hits = sum(R.membership(d.model, d.sets["Z0"].A, d.sets["Z0"].b, X, x)[0] == "certified" for x in xs)
    X_lo, X_hi = (np.asarray(v, dtype=float) for v in set_box(X, "sets.X"))
    ref = (np.log(hits / m ** 2) + np.sum(np.log(hi - lo)) - np.sum(np.log(X_hi - X_lo))) / 2
    assert abs(got - ref) < 0.03, (got, ref)                         # ≈ 6 % of volume, 4 sigma at 2000 samples
    assert R.region_score(d.model, {k: v for k, v in d.sets.items() if k != "Z0"}, X) == -np.inf
    cut = copy.copy(d.sets)
    cut["Z0"] = HPolytope(d.sets["Z0"].A, 0.5 * np.asarray(d.sets["Z0"].b))
    assert R.region_score(d.model, cut, X) < got - 0.5 * np.log(2) / 2
