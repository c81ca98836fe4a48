"""Row directions of Z0 adapted to F (rmpc.region_shape) on hand-made polytopes F.

F is given as the projection of a lifted polytope (``Gv p + Gz z <= h``, the interface of the
k = 0 problem): a zonotope ``M [−1, 1]^k ⊕ r [−1, 1]^n`` whose facet normals are known and
dyadic.  The adapted rows must recover exactly those normals (and no others), keep the axis rows,
be dyadic with the stated bits, bound a polytope, respect the row and vertex limits, and give a
certified region (:func:`region.choose_offsets`, :func:`region.certify_region`) that fills
``F ⊖ B`` where the fixed directions do not.
"""

import itertools
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.optimize

from verifiedrmpc.rmpc import region
from verifiedrmpc.rmpc.region_shape import (EXTRA_BITS, FShape, WarmFeasibility, adapted_directions, dyadic_bits,
                                            round_direction)


class LiftedProblem:
    """F = {z : ∃ p, |p_i| <= 1, |z − M p|_∞ <= r} (a zonotope) with the k = 0 problem's
    interface: ``rows()``, ``mu``, ``plan_at`` (float LP), ``plan_length`` and an exact
    ``check_box``."""

    def __init__(self, M, r, mu=0.0):
        M = np.asarray(M, dtype=float)
        n, k = M.shape
        I = np.eye(n)
        self.M, self.r = M, float(r)
        self.Gv = np.vstack([-M, M, np.eye(k), -np.eye(k)])
        self.Gz = np.vstack([I, -I, np.zeros((2 * k, n))])
        self.h = np.concatenate([np.full(2 * n, float(r)), np.ones(2 * k)])
        self.mu = mu
        self.plan_length = 1

    def rows(self):
        return self.Gv, self.Gz, self.h

    def plan_at(self, z0):
        rhs = self.h - self.mu * (1.0 + np.abs(self.h)) - self.Gz @ np.asarray(z0, dtype=float)
        res = scipy.optimize.linprog(np.zeros(self.Gv.shape[1]), A_ub=self.Gv, b_ub=rhs,
                                     bounds=[(None, None)] * self.Gv.shape[1], method="highs")
        return None if res.status != 0 else res.x.reshape(1, -1)

    def check_box(self, lo, hi, plan):
        """Every row for every z in the box, in exact rationals."""
        p = [Fraction(float(v)) for v in np.ravel(plan)]
        slack = None
        for gv, gz, h in zip(self.Gv, self.Gz, self.h):
            worst = sum(Fraction(float(a)) * (Fraction(float(b if a > 0 else c))) for a, b, c in zip(gz, hi, lo))
            s = Fraction(float(h)) - worst - sum(Fraction(float(a)) * x for a, x in zip(gv, p))
            slack = s if slack is None else min(slack, s)
        return SimpleNamespace(ok=slack >= 0, min_slack=float(slack), worst=None)

    def vertices(self, shrink=0.0):
        """The vertices (a superset) of ``M [−1, 1]^k ⊕ (r − shrink) [−1, 1]^n``."""
        n, k = self.M.shape
        rr = self.r - shrink
        return np.array([self.M @ np.array(a) + rr * np.array(b)
                         for a in itertools.product([-1, 1], repeat=k) for b in itertools.product([-1, 1], repeat=n)])


def _normalized(rows):
    """Rows scaled to a largest entry of magnitude 1, as a set of tuples."""
    rows = np.asarray(rows, dtype=float)
    return {tuple(float(x) + 0.0 for x in r / np.max(np.abs(r))) for r in rows}


# F in 2-D: generators (1, 0), (0.5, 1) and the box r: facets ±e_1, ±e_2, ±(1, −0.5)
PLANE = LiftedProblem([[1.0, 0.5], [0.0, 1.0]], 0.25)
PLANE_NORMALS = {(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, -0.5), (-1.0, 0.5)}
# F in 3-D: generators e_1 … e_3 (the box) and (1, 0.5, 0.25): facets ±e_i, ±(0, −0.5, 1),
# ±(0.25, 0, −1), ±(−0.5, 1, 0) (the cross products of the generator pairs)
SPACE = LiftedProblem([[1.0], [0.5], [0.25]], 0.5)
SPACE_NORMALS = {(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, -0.5, 1.0), (0.25, 0.0, -1.0),
                 (-0.5, 1.0, 0.0)}
SPACE_NORMALS |= {tuple(-x + 0.0 for x in t) for t in SPACE_NORMALS}


def test_recovers_the_facet_normals_of_a_projected_polygon():
    info = {}
    D = adapted_directions(PLANE, np.ones(2), info=info)
    assert _normalized(D) == PLANE_NORMALS
    assert len(D) == 6 and info["stop"] == "gauge"


def test_recovers_the_facet_normals_of_a_projected_zonotope_in_3d():
    info = {}
    D = adapted_directions(SPACE, np.ones(3), info=info)
    assert _normalized(D) == SPACE_NORMALS
    assert len(D) == 12 and info["stop"] == "gauge"
    # the polytope of the rows at F's supports is F itself: its vertices are F's
    s = FShape(SPACE).supports(D)
    V = region.float_vertices(D, s)
    assert len(V) == len({tuple(np.round(v, 9)) for v in SPACE.vertices()} & {tuple(np.round(v, 9)) for v in V})


def test_axis_rows_first_and_the_result_deterministic():
    z_half = np.array([0.3, 1.7, 0.05])
    D = adapted_directions(SPACE, z_half)
    n = 3
    np.testing.assert_array_equal(D[:2 * n], region.directions(z_half)[:2 * n])
    np.testing.assert_array_equal(D, adapted_directions(SPACE, z_half))


def _random_polytope_problem(n, k, seed):
    rng = np.random.default_rng(seed)
    return LiftedProblem(rng.normal(size=(n, k)) * np.array([0.2, 1.0, 3.0, 0.7][:n])[:, None], 0.05, mu=1e-6)


def test_rows_are_dyadic_with_the_stated_bits_and_bound_a_polytope():
    for bits in (3, 6):
        prob = _random_polytope_problem(4, 5, seed=1)
        z_half = np.array([0.2, 1.0, 3.0, 0.7]) * 3
        info = {}
        D = adapted_directions(prob, z_half, bits=bits, max_rows=24, info=info)
        assert len(D) == 24                                 # it did cut
        cuts = [c for c in info["cuts"] if "vertices" in c]
        assert len(cuts) == len(D) - 8
        for row, cut in zip(D[8:], cuts):
            np.testing.assert_array_equal(row, cut["row"])
            assert cut["bits"] in range(bits, bits + EXTRA_BITS + 1, 2)
            assert max(dyadic_bits(x) for x in row) <= cut["bits"]
        assert all(dyadic_bits(x) <= 1 for x in D[:8].ravel())
        assert np.all((np.max(np.abs(D), axis=1) >= 1) & (np.max(np.abs(D), axis=1) < 2))
        assert len({tuple(r) for r in D}) == len(D)          # no row twice
        s = FShape(prob).supports(D)
        assert np.all(np.isfinite(s))
        V = region.exact_vertices(D, s)                      # raises for an unbounded polytope
        assert len(V) > 0 and region.polytope_volume([[float(v) for v in w] for w in V]) > 0


def test_round_direction_is_dyadic_and_close():
    rng = np.random.default_rng(4)
    scale = np.array([0.25, 1.0, 4.0, 0.5])
    for _ in range(200):
        a = rng.normal(size=4) / scale
        d = round_direction(a, scale, 5)
        assert all(dyadic_bits(x) <= 5 for x in d)
        assert 1 <= np.max(np.abs(d)) < 2
        u, w = a * scale, d * scale                         # the angle in the scaled coordinates
        assert np.dot(u, w) / np.linalg.norm(u) / np.linalg.norm(w) > np.cos(2.0 ** -5 * 2)
    assert round_direction(np.zeros(3), np.ones(3)) is None
    assert dyadic_bits(0.0) == 0 and dyadic_bits(3 * 2.0 ** -40) == 2 and dyadic_bits(1.0) == 1


def test_row_and_vertex_limits():
    prob = _random_polytope_problem(4, 6, seed=2)
    z_half = np.ones(4)
    assert len(adapted_directions(prob, z_half, max_rows=12)) <= 12
    info = {}
    D = adapted_directions(prob, z_half, max_vertices=40, info=info)
    s = FShape(prob).supports(D)
    assert len(region.float_vertices(D, s)) <= 40
    assert info["stop"] in ("max_vertices", "gauge", "max_rows")


def test_gauge_and_support():
    shape = FShape(PLANE)
    # F's supports: 1.75 along e_1, 1.375 along (1, −0.5): the ray through (2.5, 0) leaves F there
    g, a = shape.gauge([2.5, 0.0])
    assert g == pytest.approx(2.5 / 1.375)
    np.testing.assert_allclose(a / np.max(np.abs(a)), [1.0, -0.5], atol=1e-12)
    val, z = shape.support([0.0, 1.0])
    assert val == pytest.approx(1.25) and z[1] == pytest.approx(1.25)
    assert shape.gauge([0.0, 0.0])[0] == 0.0


def test_warm_feasibility_agrees_with_fresh_solves():
    prob = _random_polytope_problem(3, 4, seed=3)
    warm = WarmFeasibility(prob)
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(300, 3)) * np.array([0.2, 1.0, 3.0]) * 1.5
    fresh = [prob.plan_at(p) is not None for p in pts]
    assert 0.2 < np.mean(fresh) < 0.8
    assert [warm.plan_at(p) is not None for p in pts] == fresh
    assert warm.mu == prob.mu and warm.plan_length == 1
    assert all(np.array_equal(a, b) for a, b in zip(warm.rows(), prob.rows()))
    plan = warm.plan_at(np.zeros(3))
    assert plan.shape == (1, 4) and prob.check_box(np.zeros(3), np.zeros(3), plan).ok


def _region_volume(prob, D, e_half):
    e = np.abs(D) @ e_half                                 # support of the box [−e_half, e_half]
    cap = np.full(len(D), np.inf)
    b = region.choose_offsets(WarmFeasibility(prob), D, e, cap, 1.0)
    assert b is not None
    out, why = region.certify_region(prob, D, b, e)
    assert out is not None, why
    return region.polytope_volume([[float(v) for v in w] for w in region.exact_vertices(D, b)])


def test_certified_region_fills_f_minus_b():
    e_half = np.full(2, 0.1)
    target = region.polytope_volume(PLANE.vertices(shrink=0.1))   # F ⊖ B, B = [−0.1, 0.1]^2
    fixed = _region_volume(PLANE, region.directions(np.ones(2)), e_half)
    adapted = _region_volume(PLANE, adapted_directions(PLANE, np.ones(2)), e_half)
    assert adapted >= 0.97 * target
    assert fixed < 0.9 * target
