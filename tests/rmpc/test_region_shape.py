"""Row directions of Z0 adapted to F (rmpc.region_shape) on hand-made polytopes F.

F is given as the projection of a lifted polytope (``Gv p + Gz z <= h``, the interface of the
k = 0 problem): a zonotope ``M [−1, 1]^k ⊕ diag(r) [−1, 1]^n`` whose facet normals are known
and dyadic.  The adapted rows must recover exactly those normals (and no others; a hypothesis
property over drawn dyadic zonotopes in scaled coordinates, 30 examples), keep the axis rows, be
dyadic with the stated bits, bound a polytope, respect the row and vertex limits, and give a
certified region (:func:`region.choose_offsets`, :func:`region.certify_region`) that fills
``F ⊖ B`` where the fixed directions do not.  The LPs run on one kept ``highspy`` model; the
fresh ``linprog`` they fall back to (``highspy`` missing, or the kept model without an answer)
is exercised and must agree.  :func:`region.region_and_plans` runs end to end on such an F with
both row sets, and with a lying float oracle: the region must still pass the claim's own check
(:func:`region.region_initial_feasibility`) with the fixed rows the round falls back to.
"""

import itertools
from fractions import Fraction
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from proofs_checks.recheck.region import vertex_set
from tests.profiles import examples
from verifiedrmpc.rmpc import region
from verifiedrmpc.rmpc import region_shape
from verifiedrmpc.rmpc.region_shape import (EXTRA_BITS, FShape, WarmFeasibility, adapted_directions, dyadic_bits,
                                            round_direction)
from verifiedrmpc.sets import Box, HPolytope, Zonotope


class LiftedProblem:
    """F = {z : ∃ p, |p_i| <= 1, |z_i − (M p)_i| <= r_i} (a zonotope) with the k = 0 problem's
    interface: ``rows()``, ``mu``, ``plan_at`` (float LP), ``plan_length``, ``B`` (the plan's
    width) and an exact ``check_box``."""

    def __init__(self, M, r, mu=0.0):
        M = np.asarray(M, dtype=float)
        n, k = M.shape
        I = np.eye(n)
        self.M, self.r = M, np.broadcast_to(np.asarray(r, dtype=float), (n,)).copy()
        self.Gv = np.vstack([-M, M, np.eye(k), -np.eye(k)])
        self.Gz = np.vstack([I, -I, np.zeros((2 * k, n))])
        self.h = np.concatenate([self.r, self.r, np.ones(2 * k)])
        self.mu = mu
        self.plan_length = 1
        self.B = np.zeros((n, k))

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
        """The vertices (a superset) of ``M [−1, 1]^k ⊕ diag(r − shrink) [−1, 1]^n``."""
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
    assert warm._lp.fresh_solves == 0                      # the kept highspy model answered every call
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


# ------------------------------------------------------------------ the fallback of the LPs

def test_without_highspy_every_lp_is_a_fresh_linprog_with_the_same_answers(monkeypatch):
    """``highspy`` missing: WarmFeasibility, FShape and the adapted rows run on fresh linprog
    calls (counted) and give what the kept model gives."""
    prob = _random_polytope_problem(3, 4, seed=3)
    rng = np.random.default_rng(6)
    pts = rng.normal(size=(120, 3)) * np.array([0.2, 1.0, 3.0]) * 1.5
    kept = WarmFeasibility(prob)
    kept_verdicts = [kept.plan_at(p) is not None for p in pts]
    kept_shape = FShape(SPACE)
    kept_rows = adapted_directions(SPACE, np.ones(3))
    monkeypatch.setattr(region_shape, "highspy", None)
    warm = WarmFeasibility(prob)
    assert warm._lp._h is None
    assert [warm.plan_at(p) is not None for p in pts] == kept_verdicts
    assert warm._lp.fresh_solves == len(pts)
    shape = FShape(SPACE)
    for v in rng.normal(size=(20, 3)):
        (g0, a0), (g1, a1) = kept_shape.gauge(v), shape.gauge(v)
        assert g1 == pytest.approx(g0, rel=1e-9, abs=1e-12)
        assert shape.support(v)[0] == pytest.approx(kept_shape.support(v)[0], rel=1e-9, abs=1e-12)
    assert shape._gauge.fresh_solves == 20 and shape._support.fresh_solves == 20
    np.testing.assert_array_equal(adapted_directions(SPACE, np.ones(3)), kept_rows)


def test_a_kept_model_without_an_answer_is_decided_by_a_fresh_solve():
    """The kept model stopped by an iteration limit (no optimal, infeasible or unbounded status):
    each call is decided afresh, with the fresh solve's verdicts."""
    prob = _random_polytope_problem(3, 4, seed=3)
    warm = WarmFeasibility(prob)
    warm._lp._h.setOptionValue("simplex_iteration_limit", 0)
    warm._lp._h.setOptionValue("presolve", "off")
    pts = np.random.default_rng(5).normal(size=(60, 3)) * np.array([0.2, 1.0, 3.0]) * 1.5
    verdicts = [warm.plan_at(p) is not None for p in pts]
    assert verdicts == [prob.plan_at(p) is not None for p in pts]
    assert warm._lp.fresh_solves == len(pts) and 0 < sum(verdicts) < len(pts)


# ------------------------------------------------------------------ drawn zonotopes

@st.composite
def _dyadic_zonotopes(draw):
    """``(M, r, scale)``: 1 to 3 generators ``(1, q)`` or ``(q, 1)``, ``q ∈ {−7/8, …, 7/8}``, a box
    of radius r, all scaled by powers of two per coordinate."""
    k = draw(st.integers(min_value=1, max_value=3))
    gens = []
    for _ in range(k):
        q = draw(st.integers(min_value=-7, max_value=7)) / 8.0
        gens.append((1.0, q) if draw(st.booleans()) else (q, 1.0))
    r = draw(st.sampled_from([0.125, 0.25, 0.5]))
    scale = np.array([2.0 ** draw(st.integers(min_value=-3, max_value=3)) for _ in range(2)])
    return np.array(gens).T, r, scale


@settings(max_examples=examples(30))
@given(_dyadic_zonotopes())
def test_adapted_rows_are_exactly_the_facet_normals_of_a_drawn_zonotope(zono):
    """A 2-D zonotope F with dyadic facet normals, in coordinates scaled by powers of two (z_half
    the scales): the adapted rows are exactly F's facet normals (±e_i and ± each generator's
    perpendicular, divided by the scales), and the rows at F's supports give back F (30
    examples)."""
    M, r, scale = zono
    prob = LiftedProblem(scale[:, None] * M, r * scale)
    normals = {(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)}
    for g in M.T:
        a = np.array([-g[1], g[0]]) / scale
        for sign in (1.0, -1.0):
            normals |= {tuple(float(x) + 0.0 for x in sign * a / np.max(np.abs(a)))}
    info = {}
    D = adapted_directions(prob, scale, tol=1e-6, info=info)
    assert _normalized(D) == normals and len(D) == len(normals), info
    assert all(dyadic_bits(x) <= region_shape.DIRECTION_BITS for x in D.ravel())
    s = FShape(prob).supports(D)
    V = region.float_vertices(D, s)
    shape = FShape(prob)
    assert max(shape.gauge(v)[0] for v in V) <= 1 + 1e-9


# ------------------------------------------------------------------ region_and_plans end to end

def _plane_region(monkeypatch, prob, adapted, E_half=0.05, liar=False):
    """region_and_plans on the hand-made F (no initial input boxes, T the identity)."""
    n = prob.Gz.shape[1]
    monkeypatch.setattr(region, "ADAPTED_DIRECTIONS", adapted)
    monkeypatch.setattr(region, "initial_input_boxes", lambda *args: [])
    if liar:
        class Liar:
            """A float oracle that finds F wider than it is and every point feasible."""
            def __init__(self, problem):
                self.mu, self.plan_length = problem.mu, problem.plan_length
                Gv, Gz, h = problem.rows()
                self._rows = (Gv, Gz, h + 1.0)

            def rows(self):
                return self._rows

            def plan_at(self, z0):
                return np.zeros((1, prob.Gv.shape[1]))

            def check_box(self, lo, hi, plan):
                return SimpleNamespace(ok=True, min_slack=0.0, worst=None)
        monkeypatch.setattr(region_shape, "WarmFeasibility", Liar)
    zhalf = [4.0] * n
    Z = ([-v for v in zhalf], zhalf)
    E = Zonotope(np.zeros(n), E_half * np.eye(n))
    r_bar = np.zeros(n)
    best, info = region.region_and_plans(None, lambda V: prob, Box(*Z), Z, E, r_bar, None, 1, lambda box: box)
    assert best is not None, info
    status, detail, _ = region.region_initial_feasibility(prob, HPolytope(best.D, best.b), best.plans, best.c, E, r_bar)
    assert status == "pass", detail
    walked = vertex_set([[Fraction(float(v)) for v in row] for row in best.D],
                        [Fraction(float(v)) for v in best.c], [Fraction(v) for v in best.plans[0]["vertex"]])
    assert walked == {tuple(Fraction(v) for v in p["vertex"]) for p in best.plans}
    return best, info


def test_region_and_plans_with_adapted_rows_certifies_a_larger_region(monkeypatch):
    """On the projected polygon F: the adapted rows give a region of about the volume of F ⊖ B
    (B the error box), the fixed rows less; both pass the claim's own check and the re-checker's
    vertex walk of P."""
    target = region.polytope_volume(PLANE.vertices(shrink=0.05))
    fixed, finfo = _plane_region(monkeypatch, PLANE, adapted=False)
    adapted, ainfo = _plane_region(monkeypatch, PLANE, adapted=True)
    assert ainfo["adapted_directions"] and not finfo["adapted_directions"]
    assert len(adapted.D) == 6 and ainfo["directions"] == 6
    assert finfo["directions"] == len(region.directions(np.ones(2)))
    assert all(e["adapted"]["stop"] == "gauge" and "fell_back" not in e["adapted"] for e in ainfo["rounds"])
    assert adapted.volume >= 0.97 * target
    assert fixed.volume < 0.9 * target


def test_a_lying_float_oracle_never_certifies_a_region(monkeypatch):
    """The offset search of the adapted rows run with an oracle that widens F and calls every point
    feasible: the rigorous check with the original problem refuses every attempt, the round falls
    back to the fixed rows, and the region found passes the claim's check."""
    best, info = _plane_region(monkeypatch, PLANE, adapted=True, liar=True)
    for entry in info["rounds"]:
        why = entry["adapted"]["fell_back"]
        assert "fails the rigorous check" in why or "no plan" in why, why
    np.testing.assert_array_equal(best.D, region.directions(np.full(2, 4.0)))


def test_the_default_plant_certifies_its_region_with_adapted_rows():
    """The default plant (the manipulator, E = 1 deg): Z0's rows are the adapted ones (the axis
    rows first, then dyadic rows of at most DIRECTION_BITS + EXTRA_BITS bits, more than the axes),
    no round fell back, and the design's claims on the region pass."""
    from tests.conftest import design_of
    d = design_of("manipulator")
    rs = d.info["region_search"]
    assert rs["adapted_directions"]
    A = np.asarray(d.sets["Z0"].A, dtype=float)
    n = A.shape[1]
    np.testing.assert_array_equal(A[:2 * n], region.directions(np.ones(n))[:2 * n])
    assert len(A) > 2 * n and rs["directions"] == len(A)
    assert all(dyadic_bits(x) <= region_shape.DIRECTION_BITS + EXTRA_BITS for x in A.ravel())
    assert not any("fell_back" in e.get("adapted", {}) for e in rs["rounds"])
    assert d.checks["x0_sound"]["status"] == "pass" and d.checks["initial_feasibility"]["status"] == "pass"
