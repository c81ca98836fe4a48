"""Thin, flat, tiny, huge and offset sets, unbounded and empty ones: each test pins a wrong
result, a crash or an unclear error the set layer once had (named after the bug); truth by exact
rational arithmetic where the bug was a wrong number."""

import itertools
import time
import tracemalloc
from fractions import Fraction

import numpy as np
import pytest

from verifiedrmpc.errors import DimensionError, SetError
from verifiedrmpc.sets import Box, HPolytope, Zonotope, certify_rpi, max_rpi, min_rpi_outer, rpi_alpha
from verifiedrmpc.sets import rigor

from .brute import (exact_box_support, exact_in_hpolytope, exact_in_zonotope, exact_vertices,
                    exact_zonotope_facets, exact_zonotope_support, fr)

# the zonotope of issue 6, item 1: a unit cube with two generators of size 1e-6
G_THIN = np.hstack([np.eye(3), 1e-6 * np.array([[1.0, 2.0, 0.5]]).T, 1e-6 * np.array([[-0.7, 0.3, 1.1]]).T])
Y_THIN = Zonotope(np.zeros(3), G_THIN)


def _thin_normal():
    """Unit normal of the thin facet spanned by the two small generators, and the exact support."""
    a = np.cross(G_THIN[:, 3], G_THIN[:, 4])
    a /= np.linalg.norm(a)
    return a, exact_zonotope_support(Y_THIN.center, G_THIN, fr(a))


# ---------------------------------------------------------------------------- wrong results
def test_thin_zonotope_to_hpolytope_keeps_the_thin_facets():
    """The outer H-representation has the normal g4 x g5 (it was dropped by an absolute cofactor
    threshold); every row is exactly a supporting half-space, none cuts Y."""
    H = Y_THIN.to_hpolytope()
    a, h = _thin_normal()
    assert np.max(H.A / np.linalg.norm(H.A, axis=1, keepdims=True) @ a) > 1 - 1e-12
    assert H.support(a) <= float(h) * (1 + 1e-12)
    for row, b in zip(H.A, H.b):
        assert exact_zonotope_support(Y_THIN.center, G_THIN, fr(row)) <= Fraction(float(b))


def test_max_rpi_with_thin_zonotope_y_stays_inside_y():
    """Issue 6 item 1: max_rpi(0, Y, {0}) returned C with a point 1.15e-6 outside Y and said pass.
    Now C lies in Y exactly (every exact vertex of C passes the exact membership) and the
    certificate checks containment against Y itself."""
    C, info = max_rpi(np.zeros((3, 3)), Y_THIN, Zonotope(np.zeros(3)))
    assert info.certificate["status"] == "pass"
    assert info.certificate["contained_in_Y"] == "pass"
    for v in exact_vertices(C.A.tolist(), C.b.tolist()):
        assert exact_in_zonotope(Y_THIN.center, G_THIN, v)
    a, h = _thin_normal()
    assert C.support(a) <= float(h)


def test_certify_rpi_rejects_a_point_outside_a_thin_zonotope():
    """Issue 6 item 1: certify_rpi(Y, 0, {q}) said pass for q outside Y (1e-7 beyond the thin
    facet).  It fails now, with the exact membership as truth, and passes for q just inside."""
    a, h = _thin_normal()
    corner = Y_THIN.center + G_THIN @ np.sign(a @ G_THIN)          # attains h (up to rounding)
    q_out = corner + 1e-7 * a
    q_in = (1 - 1e-7) * corner
    assert not exact_in_zonotope(Y_THIN.center, G_THIN, fr(q_out))
    assert exact_in_zonotope(Y_THIN.center, G_THIN, fr(q_in))
    status, detail = certify_rpi(Y_THIN, np.zeros((3, 3)), Zonotope(q_out))
    assert status == "fail" and detail["witness"]["violation_lower_bound"] > 0
    assert certify_rpi(Y_THIN, np.zeros((3, 3)), Zonotope(q_in))[0] == "pass"
    assert Y_THIN.contains_verified(q_out)[0] == "fail"
    assert Y_THIN.contains_verified(q_in)[0] == "pass"
    # containment of a set in Y through Y's own facets, not through a float conversion
    assert Y_THIN.contains_verified(Box(q_out, q_out))[0] == "fail"


def test_min_rpi_outer_thin_w_covers_the_reachable_point():
    """Issue 6 item 2: W = Zonotope(0, [[1, 1], [0, 1e-7]]), A = diag(.9, .5): alpha was 6.1e-5 and
    h_F(e1) = 15.43 though w = (2, 1e-7) repeated reaches x1 -> 20.  Now h_F(e1) >= the exact
    reachable value after 300 steps, and alpha bounds the exact alpha°(s) from above."""
    A = np.diag([0.9, 0.5])
    W = Zonotope(np.zeros(2), [[1.0, 1.0], [0.0, 1e-7]])
    F, alpha, s = min_rpi_outer(A, W, 1e-3)
    x1 = sum(Fraction(float(np.float64(0.9))) ** i * 2 for i in range(300))
    assert Fraction(float(F.support_upper(np.array([1.0, 0.0])))) >= x1
    assert F.support(np.array([1.0, 0.0])) <= 20.0 + 2e-3
    # alpha°(s) exactly: max over the exact facets f of h_W((A^s)^T f) / h_W(f); A^s is diagonal
    a9, a5 = Fraction(float(np.float64(0.9))) ** s, Fraction(1, 2) ** s
    exact_alpha = max(exact_zonotope_support(W.center, W.generators, [f[0] * a9, f[1] * a5])
                      / exact_zonotope_support(W.center, W.generators, f) for f in exact_zonotope_facets(W.generators))
    assert Fraction(alpha) >= exact_alpha
    assert alpha <= float(exact_alpha) * (1 + 1e-9)
    assert certify_rpi(F, A, W)[0] == "pass"


def test_min_rpi_outer_alpha_uses_interval_matrix_powers():
    """The powers of A_cl are enclosed (interval products): rpi_alpha bounds the exact alpha°(s)
    for a non-diagonal A whose powers are not floats (exact powers in Fractions)."""
    A = np.array([[0.3, 0.7], [-0.2, 0.6]])
    W = Box([-1.0, -0.5], [1.0, 0.5])
    Aq = [[Fraction(float(x)) for x in row] for row in A]
    P = [[Fraction(int(i == j)) for j in range(2)] for i in range(2)]
    for s in range(1, 12):
        P = [[sum(Aq[i][k] * P[k][j] for k in range(2)) for j in range(2)] for i in range(2)]
        rows = [([Fraction(1), Fraction(0)], Fraction(1)), ([Fraction(-1), Fraction(0)], Fraction(1)),
                ([Fraction(0), Fraction(1)], Fraction(1, 2)), ([Fraction(0), Fraction(-1)], Fraction(1, 2))]
        exact = max(exact_box_support(W.lower, W.upper, [sum(f[i] * P[i][j] for i in range(2)) for j in range(2)]) / g
                    for f, g in rows)
        alpha = rpi_alpha(A, W, s)
        assert Fraction(alpha) >= exact and alpha <= float(exact) * (1 + 1e-12) + 1e-300


def test_max_rpi_small_scale_sets_are_not_empty():
    """Issue 6 item 3: max_rpi([[0.5]], Box(±1e-10), Box(±1e-11)) said empty though Y itself is RPI
    (exactly: 0.5 * 1e-10 + 1e-11 <= 1e-10).  Now C = Y, certified, at every small scale."""
    for s in (1e-12, 1e-10, 1e-8, 1e-7):
        C, info = max_rpi([[0.5]], Box([-s], [s]), Box([-s / 10], [s / 10]))
        assert not info.empty
        assert info.certificate["status"] == "pass"
        np.testing.assert_allclose([-C.support(np.array([-1.0])), C.support(np.array([1.0]))], [-s, s], rtol=1e-12)


def test_max_rpi_flat_sets_are_not_empty():
    """Issue 6 item 3: Phi = [[0, 1], [0, 0]], Y = [-1, 1]^2, D = [-1, 1] x {0}: the true maximal RPI
    set [-1, 1] x {0} is flat; it was called empty.  Now it is returned and certified."""
    C, info = max_rpi([[0.0, 1.0], [0.0, 0.0]], Box([-1, -1], [1, 1]), Box([-1, 0], [1, 0]))
    assert not info.empty and info.margin == 0.0
    assert info.certificate["status"] == "pass"
    V = exact_vertices(C.A.tolist(), C.b.tolist())
    assert sorted(V) == [(Fraction(-1), Fraction(0)), (Fraction(1), Fraction(0))]
    assert C.volume() == 0.0 and not C.is_empty()
    np.testing.assert_array_equal(sorted(C.vertices()[:, 0]), [-1.0, 1.0])


def test_remove_redundancy_keeps_the_rows_of_a_large_box():
    """Issue 6 item 4: Box(±1e9) lost all its rows (absolute +1 relaxation against a relative
    tolerance), so max_rpi(0.5 I, Box(±1e9), Box(±1e8)) returned R^2."""
    H = HPolytope.from_box(Box([-1e9, -1e9], [1e9, 1e9])).remove_redundancy()
    assert H.n_constraints == 4 and H.is_bounded()
    C, info = max_rpi(0.5 * np.eye(2), Box([-1e9, -1e9], [1e9, 1e9]), Box([-1e8, -1e8], [1e8, 1e8]))
    assert C.n_constraints == 4 and C.is_bounded()
    assert info.certificate["status"] == "pass"
    np.testing.assert_allclose(C.support(np.array([1.0, 0.0])), 1e9, rtol=1e-12)


def test_vertices_at_an_offset_keep_a_small_corner_cut():
    """Issue 6 item 5: a unit square at offset 1e6 with a 1e-4 corner cut lost a vertex (merge
    within 1e-9 |x|), and P ⊕ Box then missed points by 7e-5.  Now the 5 exact vertices are found
    and the sum contains every exact vertex sum."""
    A = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 1.0]]
    b = [1e6 + 1.0, -1e6, 1.0, 0.0, 1e6 + 2.0 - 1e-4]
    P = HPolytope(A, b)
    exact = exact_vertices(A, b)
    V = P.vertices()
    assert len(exact) == 5 and len(V) == 5
    for v in exact:
        assert np.min(np.abs(V - np.array([float(x) for x in v])).max(axis=1)) <= 1e-9
    B = Box([-0.01, -0.01], [0.01, 0.01])
    S = P.minkowski_sum(B)
    for v, w in itertools.product(exact, [fr(c) for c in B.vertices()]):
        assert exact_in_hpolytope(S.A, S.b, [x + y for x, y in zip(v, w)])


def test_from_vertices_of_a_thin_zonotope_is_not_a_strip():
    """Issue 6 item 6: the thin zonotope of item 2 came back from from_vertices as the strip
    |x2| <= 1e-7 (rows merged on a 1e-6 grid).  Now the hull is the parallelogram: bounded, with
    the support of the zonotope in every direction."""
    Z = Zonotope(np.zeros(2), [[1.0, 1.0], [0.0, 1e-7]])
    H = HPolytope.from_vertices(Z.vertices())
    assert H.is_bounded() and H.n_constraints == 4
    D = np.random.default_rng(0).normal(size=(20, 2))
    np.testing.assert_allclose(H.support(D), Z.support(D), rtol=1e-9, atol=1e-15)


def test_merge_near_duplicates_uses_the_tolerance_its_docstring_states():
    """Issue 6 item 6: rows were rounded on a 1e-6 grid while the docstring said 1e-12."""
    from verifiedrmpc.sets.tolerances import DUPLICATE_ROW
    assert "DUPLICATE_ROW" in HPolytope.merge_near_duplicates.__doc__
    P = HPolytope.from_box(Box([-1, -1], [1, 1]))
    for delta, merged in ((0.1 * DUPLICATE_ROW, True), (1e3 * DUPLICATE_ROW, False)):
        Q = HPolytope(np.vstack([P.A, [1.0, delta]]), np.concatenate([P.b, [1.0]]))
        assert (Q.merge_near_duplicates().n_constraints == 4) == merged


def test_scale_by_a_negative_factor_is_not_empty_and_box_agrees():
    """Issue 6 item 7: HPolytope.scale(-1) of a nonempty set was empty, and Box.scale scaled about
    the centre while HPolytope.scale scaled about the origin.  Both now mean factor * S."""
    B = Box([1.0, 2.0], [3.0, 5.0])
    H = HPolytope.from_box(B)
    for f in (-1.0, -0.5, 2.0):
        Hs = H.scale(f)
        assert not Hs.is_empty()
        np.testing.assert_allclose(Hs.bounding_box().lower, B.scale(f).lower, rtol=1e-12)
        np.testing.assert_allclose(Hs.bounding_box().upper, B.scale(f).upper, rtol=1e-12)
    np.testing.assert_array_equal(B.scale(-1.0).lower, [-3.0, -5.0])
    np.testing.assert_array_equal(Zonotope.from_box(B).scale(-1.0).center, [-2.0, -3.5])


# ---------------------------------------------------------------------------- crashes and errors
def test_tiny_3d_zonotope_converts_and_has_a_volume():
    """Issue 6: to_hpolytope() / volume() of a tiny 3-D zonotope raised DimensionError (2, 0)."""
    G = 1e-8 * np.random.default_rng(0).normal(size=(3, 4))
    Z = Zonotope(np.zeros(3), G)
    H = Z.to_hpolytope()
    for row, b in zip(H.A, H.b):
        assert exact_zonotope_support(Z.center, G, fr(row)) <= Fraction(float(b))
    # 2^n sum |det G_S| over the 3-subsets, exactly
    exact = 8 * sum(abs(Fraction(float(np.linalg.det(G[:, list(S)])))) for S in itertools.combinations(range(4), 3))
    assert Z.volume() == pytest.approx(float(exact), rel=1e-9)
    assert H.volume() == pytest.approx(float(exact), rel=1e-6)


def test_vertices_of_unbounded_polytopes_say_unbounded():
    """Issue 6: a 2-D strip raised a raw QhullError, a 3-D half-slab gave a vertex [inf, nan, nan]."""
    with pytest.raises(SetError, match="found it unbounded"):
        HPolytope([[1.0, 0.0], [-1.0, 0.0]], [1.0, 1.0]).vertices()
    slab = HPolytope([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], [1, 1, 1, 1, 1])
    with pytest.raises(SetError, match="found it unbounded"):
        slab.vertices()
    with pytest.raises(SetError, match="found it unbounded"):
        slab.volume()


def test_max_rpi_says_what_is_wrong_with_its_sets():
    """Issue 6: "Y must be bounded" for an empty Y and for Box(±1e300), a raw HiGHS error for an
    unbounded D, "empty" for an empty D."""
    with pytest.raises(SetError, match="expected a nonempty set, found Y empty"):
        max_rpi([[0.5]], HPolytope([[1.0], [-1.0]], [0.0, -1.0]), Box([-0.1], [0.1]))
    with pytest.raises(SetError, match="expected a bounded set, found D unbounded"):
        max_rpi([[0.5]], Box([-1], [1]), HPolytope([[1.0]], [1.0]))
    with pytest.raises(SetError, match="expected a nonempty set, found D empty"):
        max_rpi([[0.5]], Box([-1], [1]), HPolytope([[1.0], [-1.0]], [0.0, -1.0]))
    with pytest.raises(SetError, match="expected a bounded set, found Y unbounded"):
        max_rpi([[0.5]], HPolytope([[1.0]], [1.0]), Box([-0.1], [0.1]))
    # a huge box is bounded: the maximal RPI set is Y itself, certified
    C, info = max_rpi([[0.5]], Box([-1e300], [1e300]), Box([-0.1], [0.1]))
    assert info.certificate["status"] == "pass"
    assert C.support(np.array([1.0])) == pytest.approx(1e300, rel=1e-12)
    with pytest.raises(DimensionError, match="expected a square matrix, got shape"):
        max_rpi([[0.5, 0.1]], Box([-1], [1]), Box([-0.1], [0.1]))
    with pytest.raises(SetError, match="expected a Box, Zonotope or HPolytope, got list"):
        max_rpi([[0.5]], [[-1, 1]], Box([-0.1], [0.1]))


def test_min_rpi_outer_refuses_a_non_square_matrix_clearly():
    """Issue 6: a non-square Acl raised a raw LinAlgError."""
    with pytest.raises(DimensionError, match="min_rpi_outer Acl: expected a square matrix, got shape \\(2, 3\\)"):
        min_rpi_outer(np.zeros((2, 3)), Box([-1, -1], [1, 1]), 1e-3)
    with pytest.raises(SetError, match="expected W with the origin in its interior"):
        min_rpi_outer(0.5 * np.eye(2), Zonotope(np.zeros(2), [[1.0], [1.0]]), 1e-3)
    with pytest.raises(SetError, match="expected a finite eps > 0"):
        min_rpi_outer(0.5 * np.eye(2), Box([-1, -1], [1, 1]), 0.0)


def test_certify_rpi_accepts_phi_as_a_list():
    """Issue 6: certify_rpi with Phi as a list raised AttributeError."""
    assert certify_rpi(HPolytope.from_box(Box([-1], [1])), [[0.5]], Box([-0.1], [0.1]))[0] == "pass"
    with pytest.raises(DimensionError, match="expected a square matrix"):
        certify_rpi(Box([-1], [1]), [[0.5, 0.5]], Box([-0.1], [0.1]))


def test_from_vertices_memory_is_linear_in_the_number_of_points():
    """Issue 6: 16,000 points in 3-D took 12 s and 4 GB (a 16000 x 16000 SVD).  Now the peak
    traced memory stays below 100 MB and the hull contains every point exactly."""
    P = np.random.default_rng(0).normal(size=(16000, 3))
    tracemalloc.start()
    t0 = time.perf_counter()
    H = HPolytope.from_vertices(P)
    elapsed = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 100e6, f"peak {peak / 1e6:.0f} MB"
    assert elapsed < 10.0
    upper = rigor.matvec_enclosure(P, H.A.T)[1]
    assert np.all(upper.max(axis=0) <= H.b)          # rigorous: every point satisfies every row


def test_min_rpi_outer_with_an_h_polytope_w_runs_in_bounded_memory():
    """Issue 6: min_rpi_outer with an H-polytope W was killed at 15 GB.  Now it finishes within
    200 MB (traced), and the result contains the exact partial sums of the minimal RPI set."""
    A = np.array([[0.5, 0.2], [-0.1, 0.4]])
    W = HPolytope([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1]], [1, 1, 1, 1, 1.5, 1.5])
    tracemalloc.start()
    F, alpha, s = min_rpi_outer(A, W, 1e-3)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 200e6, f"peak {peak / 1e6:.0f} MB"
    assert isinstance(F, HPolytope) and alpha < 1
    Wv = exact_vertices(W.A.tolist(), W.b.tolist())
    Aq = [[Fraction(float(x)) for x in row] for row in A]
    rng = np.random.default_rng(1)
    for _ in range(20):                                # x = sum_i A^i w_i for random vertices w_i
        x = [Fraction(0), Fraction(0)]
        for _ in range(40):
            w = Wv[int(rng.integers(len(Wv)))]
            x = [sum(Aq[i][j] * x[j] for j in range(2)) + w[i] for i in range(2)]
        assert exact_in_hpolytope(F.A, F.b, x)
    assert certify_rpi(F, A, W)[0] == "pass"


def test_every_containment_checker_passes_fails_and_is_inconclusive():
    """Box, HPolytope and Zonotope containers: pass with margin, fail with a witness, and
    inconclusive (never pass) for a set that touches the boundary exactly through an inexact
    coefficient (max x = 1 exactly over {0.1 x + 0.1 y <= 0.1, x, y >= 0}: the dual bound cannot
    show <= 1, and no point shows > 1)."""
    P = HPolytope([[0.1, 0.1], [-1.0, 0.0], [0.0, -1.0]], [0.1, 0.0, 0.0])
    assert exact_vertices(P.A.tolist(), P.b.tolist())[-1] == (Fraction(1), Fraction(0))
    containers = {"box": Box([-2.0, -2.0], [1.0, 1.0]),
                  "hpolytope": HPolytope.from_box(Box([-2.0, -2.0], [1.0, 1.0])),
                  "zonotope": Zonotope([-0.5, -0.5], [[1.5, 0.0], [0.0, 1.5]])}
    for name, S in containers.items():
        assert S.contains_verified(P)[0] == "inconclusive", name
        assert S.contains_verified(P.scale(0.5))[0] == "pass", name
        status, detail = S.contains_verified(P.scale(1.5))
        assert status == "fail" and detail["violation_lower_bound"] > 0.4, name
        assert S.contains_verified(np.array([1.0, 1.0]))[0] == "pass", name
        assert S.contains_verified(np.array([1.0, 1.0000000000000002]))[0] == "fail", name
