"""Scale sweeps: the same random problems at scales 1e-9 ... 1e9 (and at an offset of 1e4 times
their size), checked against exact rational oracles (tests/sets/brute.py: Fractions, brute force,
no LP, no qhull) and compared across scales after rescaling.

Every property test draws a seed (and a dimension); the problem comes from a NumPy generator with
that seed, so every run checks the same problems (hypothesis profile: derandomized).  Example
counts are on each test, with a long count for ``VERIFIEDRMPC_HYPOTHESIS=long``
(:mod:`tests.profiles`); each example runs all ``len(SCALES) * len(OFFSETS)`` variants.
``EXACT_CHECKS`` counts the exact-oracle comparisons made (reported at the end of the run).
"""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.profiles import examples
from verifiedrmpc.sets import (Box, HPolytope, Zonotope, certify_rpi, max_rpi, min_rpi_outer,
                               to_hpolytope)

from .brute import (exact_box_support, exact_dot, exact_in_hpolytope, exact_in_zonotope, exact_polytope_support,
                    exact_shoelace, exact_vertices, exact_zonotope_facets, exact_zonotope_support, fr,
                    hausdorff_to_exact, random_polytope)

SCALES = [1e-9, 1e-6, 1e-3, 1.0, 1e3, 1e6, 1e9]
OFFSETS = [0.0, 1e4]
EXACT_CHECKS = {"count": 0}

seeds = st.integers(0, 2 ** 31 - 1)
dims = st.sampled_from([2, 3])


def _check(condition, message):
    """One exact-oracle comparison (counted)."""
    EXACT_CHECKS["count"] += 1
    assert condition, message


def _variants(rng, n):
    """(scale, offset vector) pairs: the offset is OFFSETS[k] times the scale along a random unit
    direction, so an offset problem has features 1e-4 of its position."""
    u = rng.normal(size=n)
    u /= np.linalg.norm(u)
    return [(s, o * s * u) for s in SCALES for o in OFFSETS]


def _scaled_polytope(P, s, t):
    """{s x + t : x in P} as rows (A, s b + A t) (float data; the oracle takes these floats as exact)."""
    return HPolytope(P.A, s * P.b + P.A @ t)


def _directions(rng, n, k=8):
    D = rng.normal(size=(k, n))
    return D / np.linalg.norm(D, axis=1, keepdims=True)


def _thin_zonotope(rng, n, s, t):
    """A zonotope with n unit-size generators and two of relative size 1e-6 (thin facets)."""
    G = np.hstack([np.eye(n) + 0.2 * rng.normal(size=(n, n)), 1e-6 * rng.normal(size=(n, 2))])
    return Zonotope(t, s * G)


# ---------------------------------------------------------------------------- H-polytopes
@settings(max_examples=examples(4, long=40))
@given(seed=seeds, n=dims)
def test_vertices_volume_and_support_bounds_against_exact_vertices(seed, n):
    """4 random polytopes x 14 variants: vertices (count and position relative to the extent),
    area (2-D, exact shoelace), and verified support bounds bracket the exact support values."""
    _vertices_volume_and_support_bounds_against_exact_vertices(seed, n)


def _vertices_volume_and_support_bounds_against_exact_vertices(seed, n):
    rng = np.random.default_rng(seed)
    P0 = random_polytope(rng, n)
    D = _directions(rng, n)
    reference = None
    for s, t in _variants(rng, n):
        P = _scaled_polytope(P0, s, t)
        exact = exact_vertices(P.A.tolist(), P.b.tolist())
        V = P.vertices()
        ext = float(np.max(np.abs(V - V.mean(axis=0))))
        _check(len(V) == len(exact), f"scale {s}: {len(V)} vertices, exact {len(exact)}")
        _check(hausdorff_to_exact(V, exact, ext) <= 1e-9, f"scale {s}: vertices off by more than 1e-9 of the extent")
        _check(not P.is_empty(), f"scale {s}: a full-dimensional polytope called empty")
        vol = P.volume()
        if n == 2:
            area = exact_shoelace(exact)
            _check(abs(Fraction(vol) - area) <= Fraction(1e-9) * area, f"scale {s}: area {vol} vs exact {float(area)}")
        if reference is None:
            reference = vol / s ** n
        np.testing.assert_allclose(vol / s ** n, reference, rtol=1e-9)
        up, lo = P.support_upper(D), P.support_lower(D)
        for d, u, l in zip(D, up, lo):
            h = exact_polytope_support(exact, fr(d))
            _check(Fraction(float(l)) <= h <= Fraction(float(u)), f"scale {s}: verified bounds miss the exact support")
            _check(u - l <= 1e-9 * ext, f"scale {s}: verified bounds wider than 1e-9 of the extent")


@settings(max_examples=examples(3, long=30))
@given(seed=seeds, n=dims)
def test_redundancy_removal_keeps_the_exact_set(seed, n):
    """3 polytopes x 14 variants, with redundant rows added (looser copies, scaled copies, far
    rows): the exact vertex set of the reduced polytope equals the original's, and the added rows
    are gone."""
    _redundancy_removal_keeps_the_exact_set(seed, n)


def _redundancy_removal_keeps_the_exact_set(seed, n):
    rng = np.random.default_rng(seed)
    P0 = random_polytope(rng, n)
    k = P0.n_constraints
    A = np.vstack([P0.A, P0.A[:3], 2.0 * P0.A[3:5], rng.normal(size=(2, n))])
    b0 = np.concatenate([P0.b, P0.b[:3] + 0.5, 2.0 * P0.b[3:5] + 0.1, [50.0, 50.0]])
    for s, t in _variants(rng, n):
        P = HPolytope(A, s * b0 + A @ t)
        R = P.remove_redundancy()
        _check(R.n_constraints <= k, f"scale {s}: {R.n_constraints} rows kept, expected at most {k}")
        _check(sorted(exact_vertices(R.A.tolist(), R.b.tolist())) == sorted(exact_vertices(P.A.tolist(), P.b.tolist())),
               f"scale {s}: redundancy removal changed the exact set")


@settings(max_examples=examples(4, long=30))
@given(seed=seeds, n=dims)
def test_from_vertices_contains_every_point_exactly_and_keeps_thin_hulls(seed, n):
    """4 point clouds x 14 variants x 3 thicknesses (1, 1e-7, 0): every point satisfies every
    row exactly, the hull's support equals the points' maximum, and a squeezed hull is not a
    strip.

    A float H-representation far from the origin resolves a thin set only so far: a row whose
    normal is tilted by the thickness ``w`` from the thin direction has an offset known to one
    ulp of ``|t|``, which moves its corner by ``u |t| / w``.  The support tolerance adds that
    term (16 u |t| / w of the extent; 0 at the origin and for flat clouds, whose rows are exact)."""
    _from_vertices_contains_every_point_exactly_and_keeps_thin_hulls(seed, n)


def _from_vertices_contains_every_point_exactly_and_keeps_thin_hulls(seed, n):
    rng = np.random.default_rng(seed)
    X0 = rng.normal(size=(30, n))
    for squeeze in (1.0, 1e-7, 0.0):
        X1 = X0.copy()
        X1[:, -1] *= squeeze
        for s, t in _variants(rng, n):
            V = s * X1 + t
            H = HPolytope.from_vertices(V)
            _check(all(exact_in_hpolytope(H.A, H.b, fr(v)) for v in V), f"scale {s}: a point outside the hull")
            D = _directions(rng, n)
            ext = s * float(np.abs(X0).max())
            tilt = 16 * 2.0 ** -53 * float(np.abs(t).max()) / (ext * squeeze) if squeeze else 0.0
            np.testing.assert_allclose(H.support(D), (V @ D.T).max(axis=0), rtol=0, atol=(1e-9 + tilt) * ext)
            thickness = H.support(np.eye(n)[-1]) + H.support(-np.eye(n)[-1])
            width = float(V[:, -1].max() - V[:, -1].min())
            _check(thickness <= width + 1e-9 * ext, f"scale {s}, squeeze {squeeze}: the hull is a strip")


def test_merge_near_duplicates_merges_at_its_stated_tolerance_only():
    """Rows agreeing to 1e-14 (relative) merge; rows 1e-7 apart (a thin facet) stay: at 14 scales."""
    rng = np.random.default_rng(3)
    P0 = random_polytope(rng, 2)
    for s, t in _variants(rng, 2):
        P = _scaled_polytope(P0, s, t)
        a = P.A[0] * (1 + 1e-14)
        tilt = P.A[0] + 1e-7 * np.array([-P.A[0][1], P.A[0][0]])
        Q = HPolytope(np.vstack([P.A, a, tilt]), np.concatenate([P.b, [P.b[0] * (1 + 1e-14), P.b[0]]]))
        M = Q.merge_near_duplicates()
        _check(M.n_constraints == P.n_constraints + 1, f"scale {s}: {M.n_constraints} rows after merging")
        # merging keeps the loosest row of a group, so the result contains the set
        _check(all(exact_in_hpolytope(M.A, M.b, v) for v in exact_vertices(Q.A.tolist(), Q.b.tolist())),
               f"scale {s}: merging cut the set")


# ---------------------------------------------------------------------------- zonotopes
def _zonotope_h_representations(seed, n):
    rng = np.random.default_rng(seed)
    reference = None
    for k, (s, t) in enumerate(_variants(rng, n)):
        Z = _thin_zonotope(np.random.default_rng(seed), n, s, t)
        c, G = Z.center, Z.generators
        H = Z.to_hpolytope()
        R = float(np.abs(c).max() + np.abs(G).sum(axis=1).max())
        ext = float(np.abs(G).sum(axis=1).max())
        for a, b in zip(H.A, H.b):
            h = exact_zonotope_support(c, G, fr(a))
            _check(h <= Fraction(float(b)), f"scale {s}: an outer row cuts Z")
            _check(Fraction(float(b)) - h <= Fraction(4 * np.spacing(R) * np.abs(a).sum()), f"scale {s}: an outer row is loose")
        vol = Z.volume()
        if reference is None:
            reference = vol / s ** n
        np.testing.assert_allclose(vol / s ** n, reference, rtol=1e-9)
        if k not in EXPENSIVE_VARIANTS:
            continue
        facets = exact_zonotope_facets(G)
        # the float normals are the exact ones rounded (relative error u); where two facets meet
        # at an angle of about 1e-6 (the thin generators) a vertex moves by about u / 1e-6 ~ 1e-10
        # of the extent: the bound below allows that, not more
        for v in exact_vertices(H.A.tolist(), H.b.tolist()):
            excess = max((exact_dot(a, v) - exact_zonotope_support(c, G, a)) / max(abs(x) for x in a) for a in facets)
            _check(excess <= Fraction(1e-9) * Fraction(ext), f"scale {s}: the outer H-polytope exceeds Z by {float(excess)}")
        inner = Z.to_hpolytope_inner()
        for v in exact_vertices(inner.A.tolist(), inner.b.tolist()):
            _check(exact_in_zonotope(c, G, v), f"scale {s}: the inner H-polytope leaves Z")


#: Variants (indices into _variants) that also get the brute-force exact vertex enumeration:
#: scale 1e-9 at the origin, scale 1 at the offset, scale 1e9 at the origin.
EXPENSIVE_VARIANTS = (0, 7, 12)


@settings(max_examples=examples(3, long=30))
@given(seed=seeds, n=dims)
def test_zonotope_h_representations_against_exact_facets(seed, n):
    """3 thin zonotopes x 14 variants: the outer H-representation contains Z exactly (every
    offset at least the exact support, at most 4 ulps of the offset scale above it) and volumes
    agree across scales; at 3 of the variants also: the outer polytope's exact vertices are
    within 1e-9 of the extent of Z (normal rounding at thin facets), and the inner
    H-representation's exact vertices lie in Z (brute-force exact membership)."""
    _zonotope_h_representations(seed, n)


@settings(max_examples=examples(5, long=40))
@given(seed=seeds, n=dims)
def test_zonotope_membership_agrees_with_the_exact_oracle(seed, n):
    """5 thin zonotopes x 14 variants x 12 points near the boundary (inside and outside by
    1e-12 to 1e-3 of the extent, along facet normals): contains_verified agrees with the exact
    brute-force membership on every point (never inconclusive: the exact stage decides)."""
    _zonotope_membership_agrees_with_the_exact_oracle(seed, n)


def _zonotope_membership_agrees_with_the_exact_oracle(seed, n):
    rng = np.random.default_rng(seed)
    for s, t in _variants(rng, n):
        Z = _thin_zonotope(np.random.default_rng(seed), n, s, t)
        facets = exact_zonotope_facets(Z.generators)
        ext = float(np.abs(Z.generators).sum(axis=1).max())
        for k in range(12):
            a = facets[int(rng.integers(len(facets)))]
            af = np.array([float(x) for x in a])
            af /= np.linalg.norm(af)
            h = float(exact_zonotope_support(Z.center, Z.generators, fr(af)))
            step = ext * 10.0 ** rng.uniform(-12, -3) * (1 if k % 2 else -1)
            p = Z.center + af * (h - float(exact_dot(fr(af), fr(Z.center)))) + af * step
            truth = exact_in_zonotope(Z.center, Z.generators, fr(p))
            status, _ = Z.contains_verified(p)
            _check(status == ("pass" if truth else "fail"), f"scale {s}: {status} for a point with exact membership {truth}")


@settings(max_examples=examples(3, long=30))
@given(seed=seeds, n=dims)
def test_pontryagin_difference_and_minkowski_sum_against_exact_supports(seed, n):
    """3 (polytope, zonotope, box) triples x 14 variants: P ⊖ Z and P ⊖ B have offsets at most
    the exact ``b_i - h(A_i)`` and within 1e-12 of the scale below it; P ⊕ B and P ⊕ Z contain
    the exact sum (every row bounds every exact vertex sum); B ⊖ B is the point 0 (flat, not
    empty)."""
    _pontryagin_difference_and_minkowski_sum_against_exact_supports(seed, n)


def _pontryagin_difference_and_minkowski_sum_against_exact_supports(seed, n):
    rng = np.random.default_rng(seed)
    P0 = random_polytope(rng, n)
    G0 = 0.05 * rng.normal(size=(n, 3))
    r0 = rng.uniform(0.01, 0.1, size=n)
    for s, t in _variants(rng, n):
        P = _scaled_polytope(P0, s, t)
        Z = Zonotope(np.zeros(n), s * G0)
        B = Box(-s * r0, s * r0)
        R = float(np.abs(P.b).max())
        for S, support in ((Z, lambda a: exact_zonotope_support(Z.center, Z.generators, a)),
                           (B, lambda a: exact_box_support(B.lower, B.upper, a))):
            diff = P.pontryagin_difference(S)
            for a, b_new, b_old in zip(P.A, diff.b, P.b):
                exact = Fraction(float(b_old)) - support(fr(a))
                _check(Fraction(float(b_new)) <= exact, f"scale {s}: the difference is larger than exact")
                _check(exact - Fraction(float(b_new)) <= Fraction(1e-12 * R), f"scale {s}: the difference is loose")
        Vp = exact_vertices(P.A.tolist(), P.b.tolist())
        for S, Vs in ((B, [fr(v) for v in B.vertices()]), (Z, None)):
            total = P.minkowski_sum(S)
            if Vs is None:
                import itertools
                Vs = [[Fraction(float(Z.center[j])) + sum(sg * Fraction(float(Z.generators[j, k])) for k, sg in enumerate(signs))
                       for j in range(n)] for signs in itertools.product([-1, 1], repeat=Z.order_count)]
            for a, b in zip(total.A, total.b):
                h = exact_polytope_support(Vp, fr(a)) + max(exact_dot(fr(a), w) for w in Vs)
                _check(h <= Fraction(float(b)), f"scale {s}: P ⊕ S misses part of the exact sum")
        inner = B.pontryagin_difference(Box(-s * r0, s * r0))
        _check(np.all(inner.lower == 0) and np.all(inner.upper == 0), f"scale {s}: B ⊖ B is not the point 0")


def test_scale_means_the_same_for_every_set_type():
    """factor * S about the origin for Box, HPolytope and Zonotope, negative factors included, at
    7 scales: each contains the exact scaled box and exceeds it by at most 1 ulp per bound (the
    H-polytope's offsets against the exact ``|factor| b``), and the three agree."""
    for s in SCALES:
        B = Box(s * np.array([1.0, -2.0]), s * np.array([3.0, 0.5]))
        H = HPolytope.from_box(B)
        for f in (-2.5, -1.0, 0.5, 3.0):
            lo = [min(Fraction(f) * Fraction(float(v)) for v in (B.lower[j], B.upper[j])) for j in range(2)]
            hi = [max(Fraction(f) * Fraction(float(v)) for v in (B.lower[j], B.upper[j])) for j in range(2)]
            # the box is tight to 1 ulp; the zonotope's bounding box adds the a-priori rounding
            # bounds of rigor (a few ulps: c_n = 2 (n + 2) u per sum), hence its rtol
            for S, rtol in ((B.scale(f), 2.3e-16), (Zonotope.from_box(B).scale(f).bounding_box(), 1e-14)):
                _check(all(Fraction(float(S.lower[j])) <= lo[j] and hi[j] <= Fraction(float(S.upper[j])) for j in range(2)),
                       f"scale {s}, factor {f}: {S} does not contain the exact scaled box")
                np.testing.assert_allclose(S.lower, [float(v) for v in lo], rtol=rtol, atol=0)
                np.testing.assert_allclose(S.upper, [float(v) for v in hi], rtol=rtol, atol=0)
            Hs = H.scale(f)
            for a, b_new, b_old in zip(Hs.A, Hs.b, H.b):
                exact = abs(Fraction(f)) * Fraction(float(b_old))
                _check(exact <= Fraction(float(b_new)) <= exact + Fraction(float(np.spacing(abs(b_new)))),
                       f"scale {s}, factor {f}: the H-polytope's offset is not the exact one rounded up")
            _check(not Hs.is_empty(), f"scale {s}: factor {f} emptied the set")
            np.testing.assert_allclose(Hs.bounding_box().lower, B.scale(f).lower, rtol=1e-12)
            np.testing.assert_allclose(Hs.bounding_box().upper, B.scale(f).upper, rtol=1e-12)


# ---------------------------------------------------------------------------- invariant sets
def _exact_rpi_check(C, Phi, D_vertices, Y_contains):
    """Exact oracle for a polytope C: every exact vertex v lies in Y, and Phi v + w lies in C for
    every vertex w of D (convexity: that is Phi C ⊕ D ⊆ C)."""
    V = exact_vertices(C.A.tolist(), C.b.tolist())
    assert V, "C has no exact vertex"
    Phiq = [[Fraction(float(x)) for x in row] for row in Phi]
    for v in V:
        _check(Y_contains(v), "an exact vertex of C is outside Y")
        image = [sum(Phiq[i][j] * v[j] for j in range(len(v))) for i in range(len(v))]
        for w in D_vertices:
            _check(exact_in_hpolytope(C.A, C.b, [x + y for x, y in zip(image, w)]), "Phi v + w leaves C")


@pytest.mark.parametrize("case", range(6))
def test_scalar_max_rpi_emptiness_matches_the_exact_condition(case):
    """x+ = a x + w, |w| <= d, Y = [-y, y] at 7 scales (6 cases, the boundary d = y (1 - |a|)
    included): the maximal RPI set is Y iff d <= y (1 - |a|) exactly, else empty."""
    a, y, d = [(0.5, 1.0, 0.4), (-0.75, 2.0, 0.5), (0.5, 1.0, 0.5), (0.875, 1.0, 0.125),
               (0.5, 1.0, 0.5000001), (0.9, 1.0, 0.15)][case]
    nonempty = Fraction(d) <= Fraction(y) * (1 - abs(Fraction(a)))
    for s in SCALES:
        C, info = max_rpi([[a]], Box([-y * s], [y * s]), Box([-d * s], [d * s]))
        _check(info.empty == (not nonempty), f"scale {s}: empty = {info.empty}, exact nonempty = {nonempty}")
        if nonempty:
            lo, hi = -C.support(np.array([-1.0])), C.support(np.array([1.0]))
            np.testing.assert_allclose([lo / s, hi / s], [-y, y], rtol=1e-8)
            _check(info.certificate["status"] in ("pass", "inconclusive"), f"scale {s}: certificate {info.certificate}")
            if Fraction(d) < Fraction(y) * (1 - abs(Fraction(a))):
                _check(info.certificate["status"] == "pass", f"scale {s}: certificate {info.certificate}")


@settings(max_examples=examples(3, long=20))
@given(seed=seeds, kind=st.sampled_from(["box", "zonotope", "polytope"]))
def test_max_rpi_scale_sweep_with_exact_invariance(seed, kind):
    """3 random 2-D problems (Y a box, a thin zonotope or a polytope) x 7 scales: the same
    emptiness decision at every scale, the same set after rescaling (support values, relative
    1e-6), certificate pass, and the exact oracle: every exact vertex of C in Y, Phi v + w in C
    for every vertex w of D."""
    _max_rpi_scale_sweep_with_exact_invariance(seed, kind)


def _max_rpi_scale_sweep_with_exact_invariance(seed, kind):
    rng = np.random.default_rng(seed)
    th = rng.uniform(0, np.pi)
    Phi = rng.uniform(0.3, 0.8) * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    Phi[0, 1] += rng.uniform(-0.3, 0.3)
    r = rng.uniform(0.02, 0.08, size=2)
    D_ref = rng.normal(size=(8, 2))
    reference = None
    for s, t in _variants(rng, 2):
        if np.any(t):
            continue                                      # an RPI set is not translation invariant
        if kind == "box":
            Y = Box([-s, -1.5 * s], [s, 1.5 * s])
            inY = lambda v, Y=Y: all(Fraction(float(l)) <= x <= Fraction(float(u)) for x, l, u in zip(v, Y.lower, Y.upper))
        elif kind == "zonotope":
            Y = Zonotope([0.0, 0.0], s * np.array([[1.0, 0.3, 1e-6], [0.0, 1.0, 2e-6]]))
            inY = lambda v, Y=Y: exact_in_zonotope(Y.center, Y.generators, v)
        else:
            Y = HPolytope([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, 1]], s * np.array([1, 1, 1.5, 1.5, 2, 2]))
            inY = lambda v, Y=Y: exact_in_hpolytope(Y.A, Y.b, v)
        D = Box(-s * r, s * r)
        C, info = max_rpi(Phi, Y, D)
        assert not info.empty, f"scale {s}: called empty"
        _check(info.certificate["status"] == "pass", f"scale {s}: certificate {info.certificate}")
        Dv = [fr(v) for v in D.vertices()]
        _exact_rpi_check(C, Phi, Dv, inY)
        h = C.support(D_ref) / s
        if reference is None:
            reference = h
        np.testing.assert_allclose(h, reference, rtol=1e-6, atol=1e-6 * np.abs(reference).max())


@pytest.mark.parametrize("kind", ["box", "zonotope", "thin"])
def test_min_rpi_outer_scale_sweep_against_exact_series(kind):
    """x+ = A x + w, A = diag(0.75, 0.5) (dyadic: exact powers), W a box, a zonotope or the thin
    zonotope of issue 6, at 7 scales: alpha and s are the same at every scale, F contains the
    minimal RPI set (its verified support in +-e_j is at least the exact series
    ``sum_i h_W(A^i e_j)`` summed to 200 terms) and is within eps + 1e-6 of it, and F is
    certified RPI."""
    A = np.diag([0.75, 0.5])
    eps = 1e-3
    first = None
    for s in SCALES:
        if kind == "box":
            W = Box([-s, -0.5 * s], [s, 0.5 * s])
            hW = lambda d, W=W: exact_box_support(W.lower, W.upper, d)
        else:
            G = np.array([[1.0, 1.0], [0.0, 1e-7]]) if kind == "thin" else np.array([[1.0, 0.5], [0.25, 1.0]])
            W = Zonotope([0.0, 0.0], s * G)
            hW = lambda d, W=W: exact_zonotope_support(W.center, W.generators, d)
        F, alpha, steps = min_rpi_outer(A, W, eps * s)
        if first is None:
            first = (alpha, steps)
        _check(steps == first[1], f"scale {s}: s = {steps}, at scale 1e-9 {first[1]}")
        np.testing.assert_allclose(alpha, first[0], rtol=1e-12)
        for j in range(2):
            for sign in (1, -1):
                d = [Fraction(0), Fraction(0)]
                series = Fraction(0)
                for i in range(200):
                    d[j] = Fraction(sign) * (Fraction(3, 4) if j == 0 else Fraction(1, 2)) ** i
                    series += hW(d)
                e = np.zeros(2)
                e[j] = sign
                upper = F.support_upper(e)
                _check(Fraction(float(upper)) >= series, f"scale {s}: F misses the minimal RPI set along {e}")
                _check(upper <= float(series) + 1.000001 * eps * s + 1e-6 * float(series), f"scale {s}: F too large along {e}")
        status, detail = certify_rpi(F, A, W)
        _check(status == "pass", f"scale {s}: min_rpi_outer result not certified: {detail}")


def test_certify_rpi_fails_or_is_inconclusive_for_wrong_sets_at_every_scale():
    """Sets that are not invariant (a box under a rotation, an RPI set shrunk by 1e-9, a zonotope
    with the disturbance just outside) never pass, at 7 scales; the shrunk one fails exactly."""
    rot = 0.9 * np.array([[0.0, -1.0], [1.0, 0.0]])
    for s in SCALES:
        Bx = Box([-s, -2 * s], [s, 2 * s])
        status, _ = certify_rpi(Bx, rot, Box([-0.01 * s] * 2, [0.01 * s] * 2))
        _check(status == "fail", f"scale {s}: a non-invariant box gave {status}")
        C = HPolytope.from_box(Box([-s], [s]))
        status, _ = certify_rpi(C, [[0.5]], Box([-0.5 * s * (1 + 1e-9)], [0.5 * s * (1 + 1e-9)]))
        _check(status == "fail", f"scale {s}: D just too large gave {status}")
        Z = Zonotope([0.0, 0.0], s * np.array([[1.0, 1.0], [0.0, 1e-7]]))
        q = Z.center + np.array([0.0, 2.0000001e-7 * s])
        status, _ = certify_rpi(Z, np.zeros((2, 2)), Zonotope(q))
        _check(status == "fail", f"scale {s}: a point outside the thin zonotope gave {status}")
        status, _ = certify_rpi(to_hpolytope(Z), np.zeros((2, 2)), Zonotope(q), Y=Z)
        _check(status != "pass", f"scale {s}: containment in the thin zonotope passed for a point outside")
