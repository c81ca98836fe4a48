"""Zonotopes ``{c + G xi : xi in [-1, 1]^p}`` (centre + generators, one generator per column).

The combinatorial structure of a zonotope (its exact rank, affine hull and facet normals) is
computed in exact integer arithmetic (:class:`.exact.ZonotopeStructure`), so no rank or
cofactor threshold decides which facets exist: a thin zonotope keeps its thin facets, a flat one
is described exactly by its affine hull.  From it come

* :meth:`Zonotope.contains_verified`: exact facets and exact support values (a certificate);
* :meth:`Zonotope.to_hpolytope`: an H-polytope that contains the zonotope (float normals, each
  offset the exact support value in that normal rounded up);
* :meth:`Zonotope.to_hpolytope_inner`: an H-polytope contained in it (for constructions that
  need an inner description, e.g. the constraint set of :func:`~.invariant.max_rpi`).
"""

import itertools
import math
from fractions import Fraction

import numpy as np
import scipy.spatial

from ..errors import SetError
from . import exact, rigor
from .base import ConvexSet, as_directions, as_matrix, as_vector, frozen, register_set_type
from .box import Box
from .hpolytope import HPolytope
from .lp import Frame, lp_max
from .tolerances import FLAT, MAX_EXACT_GENERATORS, MAX_VOLUME_SUBSETS, ZONOTOPE_MEMBERSHIP
from .verify import contains_rows

__all__ = ["Zonotope"]

_DET_BATCH = 100_000          # n-subsets per batch of determinants in volume() (memory, not a tolerance)


@register_set_type
class Zonotope(ConvexSet):
    """A zonotope with centre ``c`` (n,) and generators ``G`` (n, p); immutable.

    Support function (closed form): ``h(d) = d^T c + sum_k |d^T g_k|``.
    """

    def __init__(self, center, generators=None):
        c = as_vector(center, "Zonotope center")
        n = c.size
        G = np.zeros((n, 0)) if generators is None else as_matrix(generators, "Zonotope generators", rows=n)
        self.center = frozen(c)
        self.generators = frozen(G)
        self.dim = n
        self._structure = None
        self._rows = None
        self._ints = None

    @classmethod
    def from_box(cls, box):
        """A zonotope containing the box (centre and ``diag(radius)``; exact when the float
        midpoint is exact, else the radius is widened to cover its rounding)."""
        if not isinstance(box, Box):
            raise SetError(f"Zonotope.from_box: expected a Box, got {type(box).__name__}")
        c, r = box.center_radius_outer()
        return cls(c, np.diag(r))

    def __repr__(self):
        return f"Zonotope(dim={self.dim}, generators={self.order_count})"

    @property
    def order_count(self):
        return self.generators.shape[1]

    @property
    def order(self):
        return self.order_count / self.dim

    # ------------------------------------------------------------------ exact structure
    def structure(self):
        """The exact :class:`.exact.ZonotopeStructure` (rank, affine hull, facet normals), cached."""
        if self._structure is None:
            self._structure = exact.zonotope_structure(self.generators)
        return self._structure

    @property
    def rank(self):
        """Exact rank of the generator matrix (the zonotope's dimension)."""
        return self.structure().rank

    def _integer_data(self):
        if self._ints is None:
            cols = [exact.dyadic(self.generators[:, k]) for k in range(self.order_count)]
            self._ints = (exact.dyadic(self.center), [c for c in cols if any(c[0])])
        return self._ints

    def support_bounds_exact(self, a):
        """``(h, h)``: the exact support value ``a . c + sum_k |a . g_k|`` for a rational
        direction ``a`` (Fractions), in integer arithmetic."""
        a = [Fraction(v) for v in a]
        den = 1
        for v in a:
            den = den * v.denominator // math.gcd(den, v.denominator)
        ai = [int(v * den) for v in a]
        (ci, cs), cols = self._integer_data()
        total = Fraction(sum(x * y for x, y in zip(ai, ci) if x), 1 << cs)
        if cols:
            S = max(s for _, s in cols)
            acc = 0
            for g, s in cols:
                acc += abs(sum(x * y for x, y in zip(ai, g) if x)) << (S - s)
            total += Fraction(acc, 1 << S)
        h = total / den
        return h, h

    def support_exact(self, d):
        """The exact support value for one float direction, as a Fraction."""
        return self.support_bounds_exact(exact.fractions_of(as_vector(d, "direction", self.dim)))[1]

    def support_point(self, a):
        """A float point near the maximizer ``c + sum_k sign(a . g_k) g_k`` of ``a^T x``."""
        af = np.array([float(v) for v in a])
        return self.center + self.generators @ np.sign(af @ self.generators)

    def exact_rows(self):
        """Float normals ``A`` and the exact rows ``[(a_i, h(a_i))]`` with ``Z = {a_i . x <= h(a_i)}``
        (facets, and both signs of each affine-hull equation), cached."""
        if self._rows is None:
            S = self.structure()
            A, rows = [], []
            for a in S.normals:
                af, aq = exact.float_direction(a)
                A.append(af)
                rows.append((aq, self.support_bounds_exact(aq)[1]))
            for nu in S.null:
                for sgn in (1, -1):
                    af, aq = exact.float_direction(tuple(sgn * x for x in nu))
                    A.append(af)
                    rows.append((aq, exact.exact_dot(aq, self.center)))
            self._rows = (np.array(A).reshape(-1, self.dim), rows)
        return self._rows

    # ------------------------------------------------------------------ support function
    def support(self, d):
        D, single = as_directions(d, self.dim)
        h = D @ self.center + np.abs(D @ self.generators).sum(axis=1)
        return float(h[0]) if single else h

    def support_upper(self, d):
        """Rigorous upper bound of ``h(d)`` (outward-rounded dot products and sums)."""
        return self._support_bound(d, upper=True)

    def support_lower(self, d):
        """Rigorous lower bound of ``h(d)``."""
        return self._support_bound(d, upper=False)

    def _support_bound(self, d, upper):
        """One side of an enclosure of ``d^T c + sum_k |d^T g_k|``."""
        D, single = as_directions(d, self.dim)
        c_lo, c_hi = rigor.matvec_enclosure(D, self.center)
        if self.order_count:
            g_lo, g_hi = rigor.matvec_enclosure(D, self.generators)
            if upper:
                h = rigor.add_up(c_hi, rigor.nonneg_sum_upper(rigor.abs_upper(g_lo, g_hi), axis=1))
            else:
                h = rigor.add_down(c_lo, rigor.sum_enclosure(rigor.abs_lower(g_lo, g_hi), axis=1)[0])
        else:
            h = c_hi if upper else c_lo
        return float(h[0]) if single else h

    def support_upper_interval(self, d_lo, d_hi):
        """Rigorous upper bound of ``max h(d)`` over the directions ``d_lo <= d <= d_hi`` (rows)."""
        d_lo = np.atleast_2d(np.asarray(d_lo, dtype=float))
        d_hi = np.atleast_2d(np.asarray(d_hi, dtype=float))
        c = self.center[:, None]
        h = rigor.interval_matmul(d_lo, d_hi, c, c)[1][:, 0]
        if self.order_count:
            G = self.generators
            g_lo, g_hi = rigor.interval_matmul(d_lo, d_hi, G, G)
            h = rigor.up(h + rigor.nonneg_sum_upper(rigor.abs_upper(g_lo, g_hi), axis=1))
        return h

    def radius_about(self, x0):
        """Rigorous ``r`` with ``|x_j - x0_j| <= r_j`` for every x in the zonotope."""
        x0 = as_vector(x0, "x0", self.dim)
        d = np.maximum(rigor.up(self.center - x0), rigor.up(x0 - self.center))
        g = rigor.nonneg_sum_upper(np.abs(self.generators), axis=1) if self.order_count else 0.0
        return rigor.up(np.maximum(d, 0.0) + g)

    def frame(self):
        """A frame of the zonotope (:class:`.lp.Frame`): its centre, and its principal directions
        (SVD of G) with the zonotope's half-width along each."""
        n = self.dim
        if not self.order_count or not np.any(self.generators):
            return Frame.of_box(self.center, np.zeros(n))
        U, _, _ = np.linalg.svd(self.generators)
        w = np.abs(U.T @ self.generators).sum(axis=1)
        wmax = float(w.max())
        flat = w <= FLAT * wmax
        return Frame("bounded", self.center.copy(), U @ np.diag(np.where(flat, wmax, w)), wmax, flat)

    # ------------------------------------------------------------------ operations
    def linear_map(self, M):
        """``M Z = {M c + M G xi}``: a float construction (products rounded to nearest); see
        :meth:`linear_map_outer` for an enclosure of the exact image."""
        M = as_matrix(M, "linear_map matrix", cols=self.dim)
        return Zonotope(M @ self.center, M @ self.generators)

    def linear_map_outer(self, M):
        """A zonotope that contains ``M Z`` in exact arithmetic: the rounding of ``M c`` and
        ``M G`` is covered by an extra box of generators."""
        M = as_matrix(M, "linear_map matrix", cols=self.dim)
        return self._map_outer(M, None)

    def linear_map_interval(self, M_lo, M_hi):
        """A zonotope that contains ``{M x : M_lo <= M <= M_hi, x in Z}`` (an interval matrix,
        e.g. an enclosure of a matrix power): ``M_mid Z`` enclosed as in :meth:`linear_map_outer`,
        plus the box ``M_rad |x|`` (``|x| <= |c| + sum_k |g_k|``)."""
        M_lo = as_matrix(M_lo, "linear_map_interval lower", cols=self.dim)
        M_hi = as_matrix(M_hi, "linear_map_interval upper", rows=M_lo.shape[0], cols=self.dim)
        Mm, Mr = rigor.midpoint_radius(M_lo, M_hi)
        xabs = self.radius_about(np.zeros(self.dim))
        return self._map_outer(Mm, rigor.matvec_enclosure(Mr, xabs)[1])

    def _map_outer(self, M, extra):
        c_lo, c_hi = rigor.matvec_enclosure(M, self.center)
        c, err = rigor.midpoint_radius(c_lo, c_hi)
        G = M @ self.generators
        if self.order_count:
            g_lo, g_hi = rigor.matvec_enclosure(M, self.generators)
            # each column's rounding error, summed into the box term
            err = rigor.up(err + rigor.nonneg_sum_upper(np.maximum(rigor.up(g_hi - G), rigor.up(G - g_lo)), axis=1))
        if extra is not None:
            err = rigor.up(err + extra)
        err = np.maximum(err, 0.0)
        box = np.diag(err)[:, err > 0]
        return Zonotope(c, np.hstack([G, box]))

    def translate(self, t):
        """``Z + t`` with the centre rounded to nearest (a float construction)."""
        return Zonotope(self.center + as_vector(t, "translation", self.dim), self.generators)

    def minkowski_sum(self, other):
        """Exact for zonotopes and boxes (the box as :meth:`from_box`, which contains it); an
        :class:`HPolytope` (containing the sum) for H-polytopes."""
        self._check_dim(other, "Zonotope.minkowski_sum")
        if isinstance(other, Box):
            other = Zonotope.from_box(other)
        if isinstance(other, Zonotope):
            # the centre's rounding error (TwoSum: exact) becomes a box of generators, if any
            c, e = rigor.two_sum(self.center, other.center)
            err = np.where(np.isfinite(e), np.abs(e), np.inf)
            box = np.diag(err)[:, err > 0]
            return Zonotope(c, np.hstack([self.generators, other.generators, box]))
        if isinstance(other, HPolytope):
            return other.minkowski_sum(self)
        raise SetError(f"Zonotope.minkowski_sum: unsupported operand {type(other).__name__}")

    def pontryagin_difference(self, other):
        """An H-polytope inside ``Z ⊖ S``: the exact difference of the inner H-representation
        (:meth:`to_hpolytope_inner`) by ``S``."""
        return self.to_hpolytope_inner().pontryagin_difference(other)

    def intersect(self, other):
        """``Z ∩ S`` as an H-polytope containing it (the outer H-representation of Z)."""
        return self.to_hpolytope().intersect(other)

    def reduce_order(self, order):
        """Girard's reduction to at most ``order * n`` generators (an outer approximation).

        The generators with the smallest ``||g||_1 - ||g||_inf`` are replaced by the box that
        contains their sum (A. Girard, "Reachability of uncertain linear systems using
        zonotopes", HSCC 2005, LNCS 3414, §3.4).  Requires ``order >= 1``.
        """
        n, p = self.dim, self.order_count
        if order < 1:
            raise SetError(f"reduce_order: expected an order of at least 1, got {order}")
        target = int(np.floor(order * n))
        if p <= target:
            return self
        G = self.generators
        score = np.abs(G).sum(axis=0) - np.abs(G).max(axis=0)
        order_idx = np.argsort(score)
        n_box = p - (target - n)              # replaced by n box generators
        boxed = G[:, order_idx[:n_box]]
        kept = G[:, order_idx[n_box:]]
        box = rigor.nonneg_sum_upper(np.abs(boxed), axis=1)
        return Zonotope(self.center, np.hstack([kept, np.diag(box)]))

    def bounding_box(self):
        """The interval hull, rounded outward (it contains the zonotope)."""
        r = rigor.nonneg_sum_upper(np.abs(self.generators), axis=1) if self.order_count else np.zeros(self.dim)
        lo = np.where(r == 0, self.center, rigor.dn(self.center - r))
        hi = np.where(r == 0, self.center, rigor.up(self.center + r))
        return Box(lo, hi)

    def bounding_box_outer(self):
        return self.bounding_box()

    def _extent(self):
        return float(np.abs(self.generators).sum(axis=1).max()) if self.order_count else 0.0

    def contains(self, other, tol=ZONOTOPE_MEMBERSHIP):
        """Float membership of points (an LP over the generator weights) or of sets (support
        values in the facet normals), with a slack of ``tol`` times the zonotope's extent.
        Not a certificate: see :meth:`contains_verified`."""
        slack = tol * self._extent()
        if isinstance(other, ConvexSet):
            self._check_dim(other, "Zonotope.contains")
            try:
                A = self.exact_rows()[0]
            except SetError:                                   # too many facets: through the vertices
                return bool(np.all(self.contains(other.vertices(), tol)))
            return bool(np.all(np.asarray(other.support(A)) <= self.support(A) + slack * np.abs(A).sum(axis=1)))
        p = np.asarray(other, dtype=float)
        if p.ndim == 2:
            return np.array([self.contains(q, tol) for q in p])
        p = as_vector(p, "point", self.dim)
        if self.order_count == 0:
            return bool(np.all(np.abs(p - self.center) <= slack))
        # exists xi in [-1, 1]^p with G xi = p - c  <=>  LP feasibility
        G = self.generators
        A = np.vstack([G, -G])
        rhs = np.concatenate([p - self.center + slack, -(p - self.center) + slack])
        res = lp_max(np.zeros(self.order_count), A, rhs, bounds=[(-1.0, 1.0)] * self.order_count)
        return res.status == "optimal"

    def contains_verified(self, other):
        """Rigorous containment ``other ⊆ Z`` (a set or a point): ``(status, detail)``.

        Algorithm: the exact facets of Z (:meth:`structure`, with exact support values as
        offsets) and :func:`.verify.contains_rows`: a float-rigorous bound per facet first,
        exact rational arithmetic for the facets it leaves open.  ``inconclusive`` also when Z
        has more candidate facets than :data:`.tolerances.MAX_ZONOTOPE_FACETS`.
        """
        try:
            A, rows = self.exact_rows()
        except SetError as exc:
            return "inconclusive", {"reason": str(exc)}
        return contains_rows(A, None, rows, other, self.dim, "Zonotope.contains_verified", center=self.center)

    def vertices(self):
        """The vertices of the zonotope (of its affine hull's polytope when it is flat): the
        hull of the 2^p sign combinations of its distinct generator directions, in its principal
        frame (float points)."""
        S = self.structure()
        if S.rank == 0:
            return self.center[None, :].copy()
        V = self._sign_vertices()
        U = np.linalg.svd(self.generators)[0][:, : S.rank]
        Y = (V - self.center) @ U
        Y = Y / np.abs(Y).max(axis=0)
        if S.rank == 1:
            return V[[int(np.argmin(Y[:, 0])), int(np.argmax(Y[:, 0]))]]
        try:
            hull = scipy.spatial.ConvexHull(Y)
        except scipy.spatial.QhullError as exc:
            raise SetError(f"vertices: qhull failed on the zonotope's sign combinations: {str(exc).splitlines()[0]}") from None
        return V[hull.vertices]

    def _sign_vertices(self):
        """The points ``c + G s`` for every sign vector s, over the distinct generator directions
        (parallel generators summed with aligned signs)."""
        G = self.generators[:, np.any(self.generators != 0, axis=0)] if self.order_count else self.generators
        if G.shape[1]:
            merged = {}
            for k in range(G.shape[1]):
                d = exact.primitive(exact.dyadic(G[:, k])[0])
                first = next(x for x in d if x != 0)
                key = d if first > 0 else tuple(-x for x in d)
                sgn = 1.0 if first > 0 else -1.0
                merged[key] = merged.get(key, 0.0) + sgn * G[:, k]
            G = np.array(list(merged.values())).T
        p = G.shape[1]
        if p > MAX_EXACT_GENERATORS:
            raise SetError(f"Zonotope with {p} generator directions: expected at most {MAX_EXACT_GENERATORS} "
                           "for vertex enumeration (reduce its order first)")
        if p == 0:
            return self.center[None, :].copy()
        signs = np.array(list(itertools.product([-1.0, 1.0], repeat=p)))
        return self.center + signs @ G.T

    def to_hpolytope(self):
        """An H-polytope that contains the zonotope: the exact facet normals (and affine-hull
        equations) rounded to floats, each offset the exact support value in that float normal
        rounded up, so the result is the zonotope up to the rounding of its normals."""
        A, _ = self.exact_rows()
        b = np.array([exact.fraction_up(self.support_bounds_exact(exact.fractions_of(a))[1]) for a in A])
        return HPolytope.with_known_frame(A, b, self.frame())

    def to_hpolytope_inner(self, margin=0.0):
        """An H-polytope contained in the zonotope.

        Rows: the float facet normals ``A_i`` (approximating the exact ``a_i``) with offsets
        ``h(a_i) - delta_i . c0 - sum_j |delta_ij| r_j`` rounded down (``delta_i = a_i - A_i``),
        plus the rows of the bounding box ``c0 ± r``: for x in that box, ``a_i . x <= A_i . x +
        delta_i . c0 + sum_j |delta_ij| r_j``, so every point of the result satisfies every
        exact facet.  ``margin`` lowers each facet offset by a further
        ``margin * ||A_i||_1 * R`` (``R = max_j |c0_j| + r_j``, the scale of the offsets), so that
        a set built inside the result is inside the zonotope with slack (a certificate then
        need not decide a zero-slack row).  A flat zonotope has an inner H-representation only
        if its affine hull is exactly representable (its equations have float normals and
        offsets); the margin does not apply to those equations.

        Raises
        ------
        SetError
            A flat zonotope whose affine hull no float H-representation describes exactly.
        """
        A, rows = self.exact_rows()
        B = self.bounding_box()
        c0, r = B.center_radius_outer()
        c0q = exact.fractions_of(c0)
        rq = exact.fractions_of(r)
        R = float(np.max(rigor.up(np.abs(c0) + r))) if self.dim else 0.0
        n_facets = len(self.structure().normals)
        offsets = []
        for i, (af, (aq, beta)) in enumerate(zip(A, rows)):
            delta = [q - Fraction(float(v)) for q, v in zip(aq, af)]
            corr = sum((d * x + abs(d) * rr for d, x, rr in zip(delta, c0q, rq)), Fraction(0))
            if margin and i < n_facets:
                corr += Fraction(float(rigor.mul_upper(margin, rigor.mul_upper(np.abs(af).sum(), R))))
            offsets.append(exact.fraction_down(beta - corr))
        offsets = np.array(offsets).reshape(-1)
        S = self.structure()
        eq = offsets[len(S.normals):]
        if np.any(eq[0::2] + eq[1::2] < 0):
            raise SetError("to_hpolytope_inner: expected a zonotope whose affine hull has a float "
                           f"H-representation, found a flat zonotope (rank {S.rank} in dimension {self.dim}) "
                           "whose hyperplanes have no float normal and offset")
        Bh, bb = B.halfspaces()
        return HPolytope.with_known_frame(np.vstack([A, Bh]), np.concatenate([offsets, bb]), self.frame())

    def volume(self):
        """``2^n sum_S |det G_S|`` over the n-subsets S of generators (exact formula for the
        volume of a zonotope, G. C. Shephard, "Combinatorial properties of associated
        zonotopes", Canad. J. Math. 26, 1974), in floats; 0 when the zonotope is flat."""
        n, p = self.dim, self.order_count
        if self.rank < n:
            return 0.0
        count = math.comb(p, n)
        if count > MAX_VOLUME_SUBSETS:
            raise SetError(f"volume: zonotope with {p} generators in dimension {n} has {count} n-subsets, "
                           f"expected at most {MAX_VOLUME_SUBSETS} (reduce its order first)")
        G = self.generators
        total = 0.0
        subsets = itertools.combinations(range(p), n)
        while True:
            chunk = list(itertools.islice(subsets, _DET_BATCH))
            if not chunk:
                break
            mats = G[:, np.array(chunk)].transpose(1, 0, 2)
            total += float(np.abs(np.linalg.det(mats)).sum())
        return float(2.0 ** n * total)

    def is_empty(self):
        return False

    def is_bounded(self):
        return True

    def scale(self, factor):
        """``factor * Z`` (about the origin, as for every set type; a negative factor reflects),
        containing the exact scaled zonotope (exact when the factor is a power of two)."""
        f = float(factor)
        if f == 0.0:
            return Zonotope(np.zeros(self.dim))
        values = np.concatenate([self.center, self.generators.ravel()])
        scaled = f * values
        nonzero = values != 0
        if abs(math.frexp(f)[0]) == 0.5 and np.all(np.isfinite(scaled)) and \
                np.all(np.abs(scaled[nonzero]) >= np.finfo(float).tiny):
            return Zonotope(f * self.center, f * self.generators)     # a power of two: exact
        return self.linear_map_outer(f * np.eye(self.dim))
