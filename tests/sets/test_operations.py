"""Set operations against brute force on random 2-D and 3-D polytopes (hypothesis, seeded).

Each property test draws a seed and a dimension; the polytopes come from a NumPy generator
with that seed, so every run checks the same sets.  Example counts are on each test.
"""

from fractions import Fraction

import numpy as np
import pytest
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.profiles import examples
from verifiedrmpc.errors import DimensionError, SetError
from verifiedrmpc.sets import Box, HPolytope, Zonotope

from .brute import brute_support, brute_vertices, exact_vertices, random_polytope

seeds = st.integers(0, 2 ** 31 - 1)
dims = st.sampled_from([2, 3])


def _directions(rng, n, k=25):
    D = rng.normal(size=(k, n))
    return D / np.linalg.norm(D, axis=1, keepdims=True)


def _random_zonotope(rng, n):
    return Zonotope(rng.uniform(-0.2, 0.2, n), rng.normal(scale=0.3, size=(n, int(rng.integers(1, 5)))))


@settings(max_examples=examples(40))
@given(seed=seeds, n=dims)
def test_support_of_minkowski_sum_is_sum_of_supports(seed, n):
    """40 random pairs (H ⊕ H, H ⊕ zonotope, zonotope ⊕ zonotope), 25 directions each."""
    rng = np.random.default_rng(seed)
    P, Q = random_polytope(rng, n), random_polytope(rng, n)
    Z1, Z2 = _random_zonotope(rng, n), _random_zonotope(rng, n)
    D = _directions(rng, n)
    np.testing.assert_allclose(P.minkowski_sum(Q).support(D), P.support(D) + Q.support(D), rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(P.minkowski_sum(Z1).support(D), P.support(D) + Z1.support(D), rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(Z1.minkowski_sum(Z2).support(D), Z1.support(D) + Z2.support(D), rtol=1e-12, atol=1e-12)
    # brute force: support of P from its brute-force vertices
    np.testing.assert_allclose(P.support(D), brute_support(brute_vertices(P.A, P.b), D), rtol=1e-7, atol=1e-7)


@settings(max_examples=examples(40))
@given(seed=seeds, n=dims, square=st.booleans())
def test_support_of_linear_map(seed, n, square):
    """40 random maps (invertible square or singular/non-square): h_{MP}(d) = h_P(M^T d)."""
    rng = np.random.default_rng(seed)
    P = random_polytope(rng, n)
    Z = _random_zonotope(rng, n)
    if square:
        M = rng.normal(size=(n, n)) + 2 * np.eye(n)
    else:
        k = int(rng.integers(1, n + 2))
        M = rng.normal(size=(k, n))
        if k >= n:
            M[-1] = M[0]                       # rank-deficient
    D = _directions(rng, M.shape[0])
    np.testing.assert_allclose(P.linear_map(M).support(D), P.support(D @ M), rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(Z.linear_map(M).support(D), Z.support(D @ M), rtol=1e-12, atol=1e-12)


@settings(max_examples=examples(40))
@given(seed=seeds, n=dims)
def test_pontryagin_difference_is_exact_and_inverts_the_sum(seed, n):
    """40 random pairs: offsets equal b_i - h_Q(A_i) (brute force), and (P ⊖ Q) ⊕ Q ⊆ P."""
    rng = np.random.default_rng(seed)
    P = random_polytope(rng, n)
    Q = _random_zonotope(rng, n).linear_map(0.2 * np.eye(n))
    Vq = Q.vertices()
    diff = P.pontryagin_difference(Q)
    np.testing.assert_allclose(diff.b, P.b - brute_support(Vq, P.A), rtol=0, atol=1e-12)
    assert np.all(diff.b <= P.b - brute_support(Vq, P.A) + 1e-15)    # rounded inward
    back = diff.minkowski_sum(Q)
    assert P.contains(back)
    # brute-force membership on samples: x in P ⊖ Q iff x + q in P for every vertex q of Q
    X = rng.uniform(-2.5, 2.5, size=(300, n))
    inside = np.all((X[:, None, :] + Vq[None, :, :]) @ P.A.T <= P.b + 1e-12, axis=(1, 2))
    ours = diff.contains(X, tol=0.0)
    margin = np.min(diff.b - X @ diff.A.T, axis=1)
    clear = np.abs(margin) > 1e-9
    assert np.array_equal(inside[clear], ours[clear])


@settings(max_examples=examples(40))
@given(seed=seeds, n=dims)
def test_membership_containment_volume_against_hull(seed, n):
    """40 random polytopes: membership vs Delaunay of brute-force vertices, volume vs their hull."""
    rng = np.random.default_rng(seed)
    P = random_polytope(rng, n)
    V = brute_vertices(P.A, P.b)
    np.testing.assert_allclose(P.volume(), scipy.spatial.ConvexHull(V).volume, rtol=1e-9)
    assert len(P.vertices()) == len(V)
    X = rng.uniform(-2.5, 2.5, size=(400, n))
    tri = scipy.spatial.Delaunay(V)
    brute_in = tri.find_simplex(X) >= 0
    margin = np.min(P.b - X @ P.A.T, axis=1)
    clear = np.abs(margin) > 1e-9
    assert np.array_equal(P.contains(X, tol=0.0)[clear], brute_in[clear])
    inner = P.pontryagin_difference(Box(-0.05 * np.ones(n), 0.05 * np.ones(n)))
    assert P.contains(inner) and not inner.contains(P)
    assert P.bounding_box().contains(P)
    np.testing.assert_allclose(P.bounding_box().upper, V.max(axis=0), atol=1e-8)


@settings(max_examples=examples(30))
@given(seed=seeds, n=dims)
def test_disjoint_intersections_are_empty(seed, n):
    """30 random pairs of polytopes: separated by a hyperplane (a rigorous separation: the
    verified support bounds leave a gap), the intersection is empty; translated so that both
    contain one point (checked exactly), or touching in a single face (Q shifted to meet P), it
    is not empty."""
    rng = np.random.default_rng(seed)
    P = random_polytope(rng, n)
    c = rng.normal(size=n)
    c /= np.linalg.norm(c)
    Q = random_polytope(rng, n)
    gap = P.support(c) - (-Q.support(-c)) + 0.1       # shift Q beyond P along c
    Q_far = HPolytope(Q.A, Q.b + Q.A @ (c * gap))
    assert P.support_upper(c) < -Q_far.support_upper(-c)  # rigorous: P and Q_far are disjoint
    assert P.intersect(Q_far).is_empty()
    # Q moved so that its Chebyshev centre is P's: the two share that point exactly
    zP, _ = P.chebyshev_ball()
    zQ, _ = Q.chebyshev_ball()
    Q_near = HPolytope(Q.A, Q.b + Q.A @ (zP - zQ))
    assert P.contains_verified(zP)[0] == "pass" and Q_near.contains_verified(zP)[0] == "pass"
    assert not P.intersect(Q_near).is_empty()
    # touching: the intersection is a face of lower dimension, not empty
    B = Box(-np.ones(n), np.ones(n))
    touching = B.to_hpolytope().intersect(Box(np.r_[1.0, -np.ones(n - 1)], np.r_[3.0, np.ones(n - 1)]))
    assert not touching.is_empty() and touching.volume() == 0.0


def test_zonotope_order_reduction_is_an_outer_approximation():
    rng = np.random.default_rng(5)
    Z = Zonotope(np.zeros(3), rng.normal(size=(3, 15)))
    R = Z.reduce_order(2)
    assert R.order_count <= 6
    D = _directions(rng, 3, 200)
    assert np.all(R.support(D) >= Z.support(D) - 1e-12)
    with pytest.raises(SetError, match="order of at least 1"):
        Z.reduce_order(0.5)


def test_zonotope_h_representation_matches_support():
    rng = np.random.default_rng(11)
    for n in (1, 2, 3):
        Z = Zonotope(rng.normal(size=n), rng.normal(size=(n, 4)))
        H = Z.to_hpolytope()
        D = _directions(rng, n, 50)
        np.testing.assert_allclose(H.support(D), Z.support(D), rtol=1e-9, atol=1e-9)
    flat = Zonotope(np.zeros(3), np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]))   # degenerate
    D = _directions(rng, 3, 20)
    np.testing.assert_allclose(flat.to_hpolytope().support(D), flat.support(D), atol=1e-9)


def test_box_operations_are_exact():
    B = Box([-1, -2], [1, 2])
    assert B.volume() == 8.0
    np.testing.assert_array_equal(B.support(np.array([[1.0, 1.0], [-1.0, 0.0]])), [3.0, 1.0])
    # the difference uses rigorous support upper bounds: never outside the exact [0.5, 1.5], and
    # within a few ulps of it
    upper = B.pontryagin_difference(Box([-0.5, -0.5], [0.5, 0.5])).upper
    assert np.all(upper <= [0.5, 1.5]) and np.allclose(upper, [0.5, 1.5], rtol=0, atol=1e-14)
    assert B.contains([1.0, 2.0]) and not B.contains([1.0, 2.0000001])
    with pytest.raises(SetError, match="lower\\[1\\] = 3.0 exceeds"):
        Box([0, 3], [1, 2])
    with pytest.raises(DimensionError, match="expected 2 entries, got 3"):
        Box([0, 0], [1, 1, 1])


def test_conversions_round_trip():
    B = Box([-1, -0.5, 0], [1, 0.5, 2])
    D = _directions(np.random.default_rng(2), 3, 30)
    for S in (B.to_hpolytope(), B.to_zonotope(), B.to_zonotope().to_hpolytope()):
        np.testing.assert_allclose(S.support(D), B.support(D), atol=1e-12)


def test_operations_never_mutate_inputs():
    P = random_polytope(np.random.default_rng(1), 2)
    A0, b0 = P.A.copy(), P.b.copy()
    Q = P.pontryagin_difference(Box([-0.1, -0.1], [0.1, 0.1])).minkowski_sum(P).linear_map(np.eye(2) * 2)
    assert Q is not P
    np.testing.assert_array_equal(P.A, A0)
    np.testing.assert_array_equal(P.b, b0)
    with pytest.raises(ValueError):
        P.A[0, 0] = 5.0


def test_exact_rational_vertices_and_volume():
    """Integer data: vertices in Fraction arithmetic are the truth; ours match to 1e-12."""
    A = [[1, 1], [-1, 2], [0, -1], [-3, -1], [2, -1]]
    b = [4, 5, 2, 6, 6]
    exact = exact_vertices(A, b)
    ours = HPolytope(A, b).vertices()
    assert len(ours) == len(exact)
    for v in exact:
        assert np.min(np.linalg.norm(ours - np.array([float(c) for c in v]), axis=1)) < 1e-12
    # shoelace formula in exact arithmetic for the volume
    pts = sorted(exact, key=lambda p: np.arctan2(float(p[1]) - 0.5, float(p[0]) - 0.5))
    area = abs(sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
                   for i in range(len(pts)))) / 2
    assert isinstance(area, Fraction)
    assert HPolytope(A, b).volume() == pytest.approx(float(area), rel=1e-12)


def test_redundancy_removal_keeps_the_set():
    rng = np.random.default_rng(4)
    P = random_polytope(rng, 3)
    extra = HPolytope(np.vstack([P.A, P.A[:3]]), np.concatenate([P.b, P.b[:3] + 1.0]))
    R = extra.remove_redundancy()
    assert R.n_constraints <= P.n_constraints
    D = _directions(rng, 3, 40)
    np.testing.assert_allclose(R.support(D), P.support(D), rtol=1e-9, atol=1e-9)


def test_chebyshev_ball_and_emptiness():
    B = Box([0, 0], [2, 4]).to_hpolytope()
    c, r = B.chebyshev_ball()
    assert r == pytest.approx(1.0)
    assert B.verified_inner_radius(c) > 0.999
    empty = HPolytope([[1.0, 0.0], [-1.0, 0.0]], [0.0, -1.0])
    assert empty.is_empty()
    assert empty.chebyshev_ball()[1] == -np.inf


def test_unbounded_and_empty_sets_are_reported():
    half = HPolytope([[1.0, 0.0]], [1.0])
    assert half.support(np.array([-1.0, 0.0])) == np.inf
    assert not half.is_bounded()
    with pytest.raises(SetError, match="found it unbounded"):
        half.vertices()


def test_duplicate_removal_never_changes_the_set():
    P = HPolytope([[1.0, 0.0], [1.0, 0.0], [1.0, 1e-13], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]],
                  [2.0, 1.0, 1.0000001, 1.0, 1.0, 1.0])
    R = P.remove_duplicates()
    assert R.n_constraints == 5                       # the looser exact copy goes, x <= 1 stays
    assert 1.0 in R.b[R.A[:, 0] == 1.0] and 2.0 not in R.b
    assert np.any(np.all(R.A == [1.0, 1e-13], axis=1))  # nearly parallel rows are kept
    inter = P.intersect(Box([-5, -5], [5, 5]))
    assert inter.support(np.array([1.0, 0.0])) == pytest.approx(1.0)


def test_affine_map_translates_the_image():
    P = Box([-1, -1], [1, 1]).to_hpolytope()
    M = np.array([[2.0, 0.0], [1.0, 1.0]])
    t = np.array([0.5, -1.0])
    Q = P.affine_map(M, t)
    D = np.random.default_rng(8).normal(size=(20, 2))
    np.testing.assert_allclose(Q.support(D), P.support(D @ M) + D @ t, rtol=1e-9, atol=1e-9)
