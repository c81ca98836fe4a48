"""H-polytopes ``{x : A x <= b}``: support function by LP, sums, differences, maps, vertices.

Algorithm choices
-----------------
* Every float LP is solved in the polytope's frame (:func:`.lp.polyhedron_frame`: centre and
  principal semi-axes, so that the set has extent about 1), and every float threshold is in
  frame units (:mod:`.tolerances`): the same decisions at any scale or offset, for thin sets
  too.  A flat set (lower-dimensional) is not empty; emptiness is LP infeasibility.
* Support function: an LP (HiGHS) per direction; :meth:`HPolytope.support_upper` bounds it
  rigorously from a dual vector (:func:`.lp.dual_bounds`, about the frame's centre): the LP's,
  or in low dimension the multipliers of the rows active at the maximizing vertex (no LP).
* Minkowski sum ``P ⊕ Q``: the facet normals come from the hull of the pairwise sums of vertices
  (a float construction; for the low dimensions of this project vertex counts stay small and
  qhull gives the facets directly), the offsets are rigorous upper bounds
  ``h_P(a) + h_Q(a)``, so the result contains the exact sum.
* Pontryagin difference ``P ⊖ S = {A x <= b - h_S(A_i)}`` for any ``S`` with a support
  function; exact, and computed with ``h_S`` bounded from above and rounded down, so the result
  is never larger than the exact difference.
* Linear maps: ``M P = {A M^-1 y <= b}`` for a well-conditioned square ``M`` (float inverse);
  otherwise the vertices are mapped and their hull taken inside its affine hull (equalities as
  ± rows), which covers singular and non-square maps.
* Vertices: SciPy's ``HalfspaceIntersection`` (qhull) in the frame, from the Chebyshev centre;
  a flat polytope's vertices are enumerated inside its affine hull.
"""

from fractions import Fraction

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.spatial

from ..errors import DimensionError, SetError
from . import exact, rigor
from .base import ConvexSet, as_directions, as_matrix, as_vector, frozen, register_set_type
from .box import Box
from .lp import (Frame, chebyshev_lp, dual_bound_exact, dual_bounds, lp_max, polyhedron_frame, verified_max,
                 verified_radius)
from .tolerances import (CONTAINMENT, DUPLICATE_ROW, FLAT, LINEAR_MAP_CONDITION, MEMBERSHIP, RANK, REDUNDANCY,
                         REDUNDANCY_RELAXATION, VERTEX_DUAL_MAX_DIM, VERTEX_DUAL_SLACK, VERTEX_MERGE)
from .verify import contains_rows

__all__ = ["HPolytope", "convex_hull_vertices"]


@register_set_type
class HPolytope(ConvexSet):
    """The polytope ``{x : A x <= b}``; immutable (attributes ``A``, ``b``)."""

    def __init__(self, A, b):
        A = as_matrix(A, "HPolytope A")
        b = as_vector(b, "HPolytope b", A.shape[0])
        self.A = frozen(A)
        self.b = frozen(b)
        self.dim = A.shape[1]
        self._frame = None
        self._radius = None
        self._center_radius = None
        self._vertices = None
        self._cheb = None
        self._bbox = None
        self._active = None

    @classmethod
    def with_known_frame(cls, A, b, frame):
        """The H-polytope ``{x : A x <= b}`` (validated as by the constructor) with its frame
        (:func:`.lp.polyhedron_frame`) taken as given, not measured by LPs: for sets whose frame
        their maker knows (exact conversions of boxes and zonotopes, hulls of points).  The frame is
        trusted: it says whether the set is empty or unbounded and sets the scale of the float
        tolerances, so only a frame made for exactly these rows may be given."""
        P = cls(A, b)
        P._frame = frame
        return P

    def __repr__(self):
        return f"HPolytope(dim={self.dim}, rows={self.A.shape[0]})"

    @property
    def n_constraints(self):
        return self.A.shape[0]

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_box(cls, box):
        """The exact H-representation of a :class:`Box` (its rows ``±e_j``, its bounds as offsets)."""
        if not isinstance(box, Box):
            raise SetError(f"HPolytope.from_box: expected a Box, got {type(box).__name__}")
        A, b = box.halfspaces()
        return cls.with_known_frame(A, b, box.frame())

    @classmethod
    def from_vertices(cls, V):
        """A polytope containing the points (rows of V): their convex hull, full-dimensional or not.

        The hull is computed by qhull in the principal frame of the points (centred, scaled by
        the singular values of the thin SVD, so memory is linear in the number of points), inside
        their affine hull (singular values below :data:`.tolerances.RANK` times the largest
        count as zero; those directions become pairs of equality rows).  Each offset is a
        rigorous upper bound of ``max_v a . v`` over the given points, so every point lies in
        the result exactly; near-duplicate facets of the triangulated hull are merged.
        """
        V = as_matrix(V, "vertices")
        N, n = V.shape
        if N == 0:
            raise SetError("from_vertices: expected at least one point, got none")
        if np.all(V == V[0]):
            return cls.with_known_frame(np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([V[0], -V[0]]),
                                   Frame.of_box(V[0], np.zeros(n)))
        mid, basis, null, ymid, half, Ys = _principal_frame(V)
        r = basis.shape[1]
        if r == 1:
            normals_y = np.array([[1.0], [-1.0]])
        else:
            try:
                hull = scipy.spatial.ConvexHull(Ys)
            except scipy.spatial.QhullError as exc:
                raise SetError(f"from_vertices: qhull could not form the hull of {N} points in dimension {r}: "
                               f"{str(exc).splitlines()[0]}") from None
            normals_y = _merge_rows(hull.equations[:, :-1], -hull.equations[:, -1])
        # x = mid + basis (ymid + half * ys), so a_y . ys = (basis (a_y / half)) . x + const
        normals = (normals_y / half) @ basis.T
        if null.shape[1]:
            normals = np.vstack([normals, null.T, -null.T])
        normals /= rigor.row_norms(normals)[:, None]
        offsets = np.max(rigor.matvec_enclosure(V, normals.T)[1], axis=0)
        axes = basis * half
        flat_axes = null * float(half.max())
        frame = Frame("bounded", mid + basis @ ymid, np.hstack([axes, flat_axes]), float(half.max()),
                      np.concatenate([np.zeros(r, dtype=bool), np.ones(n - r, dtype=bool)]))
        return cls.with_known_frame(normals, offsets, frame)

    # ------------------------------------------------------------------ frame and scale
    def frame(self):
        """The :class:`.lp.Frame` of the polytope (centre, principal semi-axes, status), cached."""
        if self._frame is None:
            self._frame = polyhedron_frame(self.A, self.b)
        return self._frame

    def _bounded_frame(self, what):
        F = self.frame()
        if F.status == "empty":
            raise SetError(f"{what}: expected a nonempty polytope, found it empty (its LP is infeasible)")
        if F.status == "unbounded":
            d = np.asarray(F.direction, dtype=float)
            raise SetError(f"{what}: expected a bounded polytope, found it unbounded "
                           f"(unbounded in direction {np.round(d / np.abs(d).max(), 6).tolist()})")
        return F

    def _frame_rows(self, F):
        """Rows in frame coordinates: ``M y <= r`` with unit rows (zero rows dropped)."""
        M = self.A @ F.axes
        r = self.b - self.A @ F.center
        norms = rigor.row_norms(M)
        keep = norms > 0
        return M[keep] / norms[keep, None], r[keep] / norms[keep], keep

    def _row_scale(self):
        """Per row, ``||A_i|| * extent``: the scale of ``A_i x - b_i`` on the set."""
        F = self.frame()
        return rigor.row_norms(self.A) * F.extent

    # ------------------------------------------------------------------ support function
    def support(self, d):
        """Float support values (LP in the frame); ``inf`` where unbounded, ``-inf`` if empty."""
        D, single = as_directions(d, self.dim)
        F = self.frame()
        out = np.empty(D.shape[0])
        for i, direction in enumerate(D):
            if F.status == "empty":
                out[i] = -np.inf
                continue
            res = lp_max(direction, self.A, self.b, frame=F)
            if res.status == "unbounded":
                out[i] = np.inf
            elif res.status == "infeasible":
                out[i] = -np.inf
            elif res.status != "optimal":
                raise SetError(f"support function LP failed: {res.message}")
            else:
                out[i] = res.value
        return float(out[0]) if single else out

    def verified_radius(self):
        """Rigorous ``R`` with ``||x||_inf <= R`` on the polytope (``inf`` if none found)."""
        if self._radius is None:
            F = self.frame()
            self._radius = verified_radius(self.A, self.b, frame=F) if F.status == "bounded" else np.inf
        return self._radius

    def verified_center_radius(self):
        """``(x0, R0)``: the frame's centre and a rigorous ``||x - x0||_inf <= R0``."""
        if self._center_radius is None:
            F = self.frame()
            if F.status != "bounded":
                self._center_radius = (np.zeros(self.dim), np.inf)
            else:
                self._center_radius = (F.center, verified_radius(self.A, self.b, center=F.center, frame=F))
        return self._center_radius

    def _interior(self):
        c, r = self.chebyshev_ball()
        return c if c is not None and np.isfinite(r) and r > 0 else None

    def _verified(self, direction, want_lower=True):
        F = self.frame()
        x0, R0 = self.verified_center_radius()
        return verified_max(direction, self.A, self.b, R0, center=x0, frame=F if F.status == "bounded" else None,
                            interior=self._interior() if want_lower else None, want_lower=want_lower)

    def support_upper(self, d):
        """Rigorous upper bounds of the support function (``inf`` where none is found).

        Each bound is an LP dual bound (:func:`.lp.dual_bounds`), valid for any non-negative dual
        vector.  Where the vertices are at hand (dimension at most
        :data:`.tolerances.VERTEX_DUAL_MAX_DIM`, or already enumerated) the dual comes without
        an LP: the non-negative least-squares multipliers of the rows active at the maximizing
        vertex; it is used when the bound it gives is within
        :data:`.tolerances.VERTEX_DUAL_SLACK` (frame units) of the vertex maximum, and an LP
        gives the dual otherwise.  Either way the bound rests only on the dual arithmetic.
        """
        D, single = as_directions(d, self.dim)
        out = np.full(D.shape[0], np.nan)
        if D.shape[0] and (self._vertices is not None or self.dim <= VERTEX_DUAL_MAX_DIM) and self.is_bounded():
            out = self._vertex_dual_bounds(D)
        for i in np.flatnonzero(np.isnan(out)):
            out[i] = self._verified(D[i], want_lower=False).upper
        out = np.minimum(out, [self._row_bound(direction) for direction in D])
        return float(out[0]) if single else out

    def _vertex_dual_bounds(self, D):
        """Dual bounds from the rows active at the maximizing vertex; NaN where not tight enough."""
        V, active = self._vertex_activity()
        x0, R0 = self.verified_center_radius()
        scores = D @ V.T
        best = np.argmax(scores, axis=1)
        bounds = np.full(D.shape[0], np.nan)
        for j in np.unique(best):                          # one batch per maximizing vertex
            S = active[j]
            if not S.size:
                continue
            I = np.flatnonzero(best == j)
            Y = np.array([scipy.optimize.nnls(self.A[S].T, D[i])[0] for i in I])
            bounds[I] = dual_bounds(D[I], self.A[S], self.b[S], Y, R0, x0)
        slack = VERTEX_DUAL_SLACK * rigor.row_norms(D) * self.frame().extent
        return np.where(bounds <= scores.max(axis=1) + slack, bounds, np.nan)

    def _vertex_activity(self):
        """The vertices and, per vertex, the rows active there (slack below ``VERTEX_MERGE`` in
        frame units), cached."""
        if self._active is None:
            V = self.vertices()
            F = self.frame()
            norms = rigor.row_norms(self.A @ F.axes)
            with np.errstate(divide="ignore", invalid="ignore"):
                slack = (self.b[None, :] - V @ self.A.T) / norms[None, :]
            self._active = (V, [np.flatnonzero((norms > 0) & (row <= VERTEX_MERGE)) for row in slack])
        return self._active

    def _row_bound(self, direction):
        """``b_k`` when ``direction`` is exactly the row ``A_k`` (then ``h(d) <= b_k`` exactly)."""
        same = np.all(self.A == direction, axis=1)
        return float(self.b[same].min()) if np.any(same) else np.inf

    def support_lower(self, d):
        """Rigorous lower bounds of the support function, from exactly feasible LP points."""
        D, single = as_directions(d, self.dim)
        out = np.array([self._verified(direction).lower for direction in D])
        return float(out[0]) if single else out

    def support_bounds_exact(self, a):
        """Rigorous ``(lo, hi)`` (Fractions, or None) of ``h(a)`` for a rational direction ``a``:
        the LP in the float direction nearest ``a``, its dual bound evaluated exactly for ``a``
        itself, and ``a . p`` exactly at an exactly feasible point ``p``."""
        af = np.array([float(v) for v in a])
        bound = self._verified(af)
        if bound.dual is None:
            return None, None
        x0, R0 = self.verified_center_radius()
        hi = dual_bound_exact(a, self.A, self.b, bound.dual, R0, x0)
        same = np.all(self.A == af, axis=1)
        if np.any(same) and all(Fraction(float(v)) == q for v, q in zip(af, a)):
            row = Fraction(float(self.b[same].min()))
            hi = row if hi is None else min(hi, row)
        lo = None if bound.point is None else exact.exact_dot(a, bound.point)
        return lo, hi

    def support_point(self, a):
        """An exactly feasible point nearly attaining ``max a^T x`` (None if none is found)."""
        return self._verified(np.array([float(v) for v in a])).point

    def support_upper_interval(self, d_lo, d_hi):
        """Rigorous upper bound of ``max h(d)`` over ``d_lo <= d <= d_hi`` (rows of directions):
        ``h(d) <= h(d_mid) + sum_j |d_j - d_mid_j| max_x |x_j|``."""
        d_lo = np.atleast_2d(np.asarray(d_lo, dtype=float))
        d_hi = np.atleast_2d(np.asarray(d_hi, dtype=float))
        mid, rad = rigor.midpoint_radius(d_lo, d_hi)
        h = np.asarray(self.support_upper(mid), dtype=float).reshape(-1)
        if np.any(rad > 0):
            B = self.bounding_box_outer()
            xabs = np.maximum(np.abs(B.lower), np.abs(B.upper))
            h = rigor.up(h + rigor.matvec_enclosure(rad, xabs)[1])
        return h

    def radius_about(self, x0):
        """Rigorous ``r`` with ``|x_j - x0_j| <= r_j`` on the polytope (``inf`` if unbounded)."""
        try:
            B = self.bounding_box_outer()
        except SetError:
            return np.full(self.dim, np.inf)
        return B.radius_about(x0)

    # ------------------------------------------------------------------ operations
    def minkowski_sum(self, other):
        """``P ⊕ Q`` (module docstring): float hull normals, rigorous offsets ``h_P + h_Q``, so the
        result contains the exact sum.  Q: any set with vertices and a support function."""
        self._check_dim(other, "HPolytope.minkowski_sum")
        Vp = self.vertices()
        Vq = other.vertices()
        sums = (Vp[:, None, :] + Vq[None, :, :]).reshape(-1, self.dim)
        hull = HPolytope.from_vertices(sums)
        with np.errstate(over="ignore", invalid="ignore"):
            b = rigor.up(np.asarray(self.support_upper(hull.A)) + np.asarray(other.support_upper(hull.A)))
        if not np.all(np.isfinite(b)):
            raise SetError("HPolytope.minkowski_sum: expected verified support bounds of both operands, "
                           "found none for some facet normal (an operand is unbounded or ill-conditioned)")
        return HPolytope.with_known_frame(hull.A, b, hull.frame())

    def pontryagin_difference(self, other):
        """``{x : x + s in P for all s in S} = {A x <= b - h_S(A_i)}`` with ``h_S`` rounded up (the
        result lies in the exact difference)."""
        self._check_dim(other, "HPolytope.pontryagin_difference")
        h = np.asarray(other.support_upper(self.A), dtype=float)
        if not np.all(np.isfinite(h)):
            raise SetError("pontryagin_difference: expected a bounded subtrahend, found an unbounded support value")
        return HPolytope(self.A, rigor.sub_down(self.b, h))

    def linear_map(self, M):
        """Image ``{M x : x in P}`` (module docstring for the method); a float construction."""
        M = as_matrix(M, "linear_map matrix", cols=self.dim)
        if M.shape[0] == self.dim and np.linalg.cond(M) < LINEAR_MAP_CONDITION:
            return HPolytope(self.A @ np.linalg.inv(M), self.b)
        return HPolytope.from_vertices(self.vertices() @ M.T)

    def affine_map(self, M, t):
        image = self.linear_map(M)
        t = as_vector(t, "translation", image.dim)
        return HPolytope(image.A, image.b + image.A @ t)

    def intersect(self, other):
        """``P ∩ Q``: the rows of both (Q a box: exact; a zonotope: its outer H-representation)."""
        other_h = other.to_hpolytope()
        self._check_dim(other_h, "HPolytope.intersect")
        return HPolytope(np.vstack([self.A, other_h.A]), np.concatenate([self.b, other_h.b])).remove_duplicates()

    def cartesian_product(self, other):
        other_h = other.to_hpolytope()
        return HPolytope(scipy.linalg.block_diag(self.A, other_h.A), np.concatenate([self.b, other_h.b]))

    def to_hpolytope(self):
        return self

    def to_hpolytope_inner(self, margin=0.0):
        """The polytope itself (its rows are exact); ``margin`` is accepted for a uniform interface."""
        return self

    # ------------------------------------------------------------------ queries
    def chebyshev_ball(self):
        """Centre and radius of the largest inscribed Euclidean ball (float LP in the frame).

        Returns ``(None, -inf)`` for an empty polytope and ``(point, inf)`` for an unbounded one;
        a flat polytope has radius 0 (or a tiny float radius) and a centre in it.
        """
        if self._cheb is None:
            F = self.frame()
            if F.status == "empty":
                self._cheb = (None, -np.inf)
            else:
                status, z, rho = chebyshev_lp(self.A, self.b, F)
                if status == "infeasible":
                    self._cheb = (None, -np.inf)
                elif status == "unbounded":
                    self._cheb = (F.center, np.inf)
                elif status != "optimal":
                    raise SetError("Chebyshev ball LP failed")
                else:
                    self._cheb = (z, rho)
        return self._cheb

    def verified_inner_radius(self, center):
        """Rigorous lower bound of the radius of the largest ball about ``center`` inside P
        (negative when ``center`` violates a row)."""
        center = as_vector(center, "center", self.dim)
        _, hi = rigor.matvec_enclosure(self.A, center)
        num = rigor.dn(self.b - hi)
        sq_hi = rigor.nonneg_sum_upper(rigor.mul_upper(np.abs(self.A), np.abs(self.A)), axis=1)
        den_hi = rigor.up(np.sqrt(sq_hi))
        sq_lo = np.maximum(rigor.sum_enclosure(rigor.mul_lower(np.abs(self.A), np.abs(self.A)), axis=1)[0], 0.0)
        den_lo = rigor.dn(np.sqrt(sq_lo))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(num >= 0, rigor.dn(num / den_hi),
                         np.where(den_lo > 0, rigor.dn(num / den_lo), -np.inf))
        r = np.where((den_hi == 0) & (num >= 0), np.inf, r)       # a zero row 0 <= b with b >= 0
        return float(np.min(r))

    def is_empty(self):
        """Float decision: the polytope's LP is infeasible at the resolution of its frame
        (:data:`.tolerances.LP_FEASIBILITY` of its own extent).  A flat set is not empty."""
        return self.frame().status == "empty"

    def is_bounded(self):
        """Float decision (the frame's LPs are bounded); :meth:`verified_radius` is the rigorous one."""
        return self.frame().status == "bounded"

    def remove_duplicates(self):
        """Drop rows whose coefficients equal another row's exactly, keeping the smallest
        offset: the set is unchanged.  (Rows that are only nearly parallel are kept.)"""
        keep = {}
        for i, row in enumerate(self.A):
            key = row.tobytes()
            if key not in keep or self.b[i] < self.b[keep[key]]:
                keep[key] = i
        idx = np.array(sorted(keep.values()), dtype=int)
        P = HPolytope(self.A[idx], self.b[idx])
        P._frame = self._frame
        return P

    def merge_near_duplicates(self):
        """Merge rows whose unit normals differ by at most :data:`.tolerances.DUPLICATE_ROW` and
        whose offsets, in the frame of the polytope (relative to its extent about its centre),
        differ by at most the same; each group keeps its loosest row.

        A float simplification for hulls computed by qhull, whose triangulated facets repeat
        with rounding differences: the result contains the original set and exceeds it by about
        the tolerance times the extent, so it is used only where the set is a float construction
        or every row is an outer bound.
        """
        norms = rigor.row_norms(self.A)
        keep = norms > 0
        if not np.any(keep):
            return self
        F = self.frame()
        A = self.A[keep] / norms[keep, None]
        off = (self.b[keep] - self.A[keep] @ F.center) / (norms[keep] * F.extent)
        idx = _merge_indices(A, off)
        P = HPolytope(self.A[keep][idx], self.b[keep][idx])
        P._frame = self._frame
        return P

    def remove_redundancy(self):
        """Drop rows implied by the others (an LP each, in the frame of the polytope).

        Row i is redundant when ``max A_i x`` over the other rows and the relaxed row i
        (``b_i + REDUNDANCY_RELAXATION`` in frame units, which keeps the LP bounded) is at most
        ``b_i - REDUNDANCY`` (frame units: relative to the set's extent).  A row that is
        redundant by less than the tolerance is kept, so the result is the same set up to the
        accuracy of the float LP (a construction step: certificates are checked on the resulting
        set).  An empty polytope is returned as it is.
        """
        P = self.remove_duplicates()
        F = P.frame()
        if F.status == "empty" or P.n_constraints == 0:
            return P
        M, r, nonzero = P._frame_rows(F)
        rows = np.flatnonzero(nonzero)
        keep = np.ones(M.shape[0], dtype=bool)
        for i in range(M.shape[0]):
            keep[i] = False
            others = np.flatnonzero(keep)
            A_i = np.vstack([M[others], M[i]])
            b_i = np.concatenate([r[others], [r[i] + REDUNDANCY_RELAXATION]])
            res = lp_max(M[i], A_i, b_i)
            if not (res.status == "optimal" and res.value <= r[i] - REDUNDANCY):
                keep[i] = True
        Q = HPolytope(P.A[rows[keep]], P.b[rows[keep]])
        Q._frame = P._frame
        return Q

    def contains(self, other, tol=None):
        """Float membership of points / containment of sets (support function per facet), with a
        slack of ``tol * ||A_i|| * extent`` per row (relative to the set's extent).

        Not a certificate: see :meth:`contains_verified`.
        """
        if isinstance(other, ConvexSet):
            self._check_dim(other, "HPolytope.contains")
            tol = CONTAINMENT if tol is None else tol
            h = np.asarray(other.support(self.A), dtype=float)
            slack = tol * self._row_scale() if tol else 0.0
            return bool(np.all(h <= self.b + slack))
        tol = MEMBERSHIP if tol is None else tol
        p = np.asarray(other, dtype=float)
        if p.shape[-1] != self.dim:
            raise DimensionError(f"HPolytope.contains: expected points of dimension {self.dim}, got {p.shape}")
        slack = tol * self._row_scale() if tol else 0.0
        inside = np.all(p @ self.A.T <= self.b + slack, axis=-1)
        return bool(inside) if p.ndim == 1 else inside

    def contains_verified(self, other):
        """Rigorous containment ``other ⊆ self`` (a set or a point): ``"pass"``, ``"fail"`` or
        ``"inconclusive"``, with a detail dict (:func:`.verify.contains_rows`).

        Pass when a rigorous upper bound of ``h_other(A_i)`` is at most ``b_i`` for every row
        (float-rigorous first, then exact rational arithmetic for the rows it leaves open); fail
        when a rigorous lower bound exceeds ``b_i`` (with a witness point of ``other``).
        """
        return contains_rows(self.A, self.b, None, other, self.dim, "HPolytope.contains_verified")

    def vertices(self):
        """Vertices (rows): qhull's halfspace intersection in the frame of the polytope; a flat
        polytope's vertices inside its affine hull (module docstring).  Points closer than
        :data:`.tolerances.VERTEX_MERGE` in frame units (relative to the set's extent) are one."""
        if self._vertices is not None:
            return self._vertices
        F = self._bounded_frame("vertices")
        M, r, _ = self._frame_rows(F)
        J = np.flatnonzero(~F.flat)
        k = J.size
        if k == 0:
            V = F.center[None, :]
        else:
            MJ = M[:, J]
            nJ = rigor.row_norms(MJ)
            use = nJ > FLAT                    # rows with a normal inside the flat directions define the hull
            MJ, rJ = MJ[use] / nJ[use, None], r[use] / nJ[use]
            if k == 1:
                a = MJ[:, 0]
                hi = np.min(rJ[a > 0] / a[a > 0]) if np.any(a > 0) else np.inf
                lo = np.max(rJ[a < 0] / a[a < 0]) if np.any(a < 0) else -np.inf
                if not (np.isfinite(hi) and np.isfinite(lo)):
                    raise SetError("vertices: expected a bounded polytope, found it unbounded inside its affine hull")
                Y = np.array([[min(lo, hi)], [max(lo, hi)]])
            else:
                status, z, rho = chebyshev_lp(MJ, rJ)
                if status != "optimal" or not rho > 0:
                    raise SetError(f"vertices: no interior point inside the affine hull (LP {status}, radius {rho:.3g})")
                try:
                    hs = scipy.spatial.HalfspaceIntersection(np.hstack([MJ, -rJ[:, None]]), z)
                except scipy.spatial.QhullError as exc:
                    raise SetError("vertices: qhull failed in the frame of the polytope: "
                                   f"{str(exc).splitlines()[0]}") from None
                Y = hs.intersections
                if not np.all(np.isfinite(Y)):
                    raise SetError("vertices: expected a bounded polytope, found it unbounded "
                                   "(qhull returned a point at infinity)")
            Y = Y[_cluster(Y, VERTEX_MERGE)]
            V = F.center + Y @ F.axes[:, J].T
        self._vertices = frozen(np.asarray(V, dtype=float))
        return self._vertices

    def volume(self):
        """Volume (0 for a flat polytope), from the hull of the vertices in the frame."""
        F = self._bounded_frame("volume")
        if F.rank < self.dim:
            return 0.0
        V = self.vertices()
        Y = np.linalg.solve(F.axes, (V - F.center).T).T
        det = abs(float(np.linalg.det(F.axes)))
        if self.dim == 1:
            return float((Y.max() - Y.min()) * det)
        return float(scipy.spatial.ConvexHull(Y).volume * det)

    def bounding_box(self):
        """Float bounding box (2n LPs in the frame).  See :meth:`bounding_box_outer` for a rigorous one."""
        self._bounded_frame("bounding_box")
        n = self.dim
        hi = self.support(np.eye(n))
        lo = -self.support(-np.eye(n))
        return Box(np.minimum(lo, hi), np.maximum(lo, hi))

    def bounding_box_outer(self):
        """A box that contains the polytope, from verified LP bounds (cached)."""
        if self._bbox is None:
            self._bounded_frame("bounding_box_outer")
            n = self.dim
            hi = self.support_upper(np.eye(n))
            lo = -self.support_upper(-np.eye(n))
            if not (np.all(np.isfinite(hi)) and np.all(np.isfinite(lo))):
                raise SetError("bounding_box_outer: expected verified bounds, found none (ill-conditioned LP)")
            self._bbox = Box(lo, hi)
        return self._bbox

    def scale(self, factor):
        """``factor * P = {factor x : x in P}`` (about the origin, as for every set type; a
        negative factor reflects, 0 gives the origin), with offsets rounded up so that the
        result contains the exact scaled set."""
        f = float(factor)
        if f == 0.0:
            if self.is_empty():
                raise SetError("scale: expected a nonempty polytope for the factor 0, found it empty")
            n = self.dim
            return HPolytope(np.vstack([np.eye(n), -np.eye(n)]), np.zeros(2 * n))
        A = self.A if f > 0 else -self.A
        return HPolytope(A, rigor.mul_upper_tight(abs(f), self.b))


def _principal_frame(V):
    """Principal frame of a point cloud (rows of V, not all equal): centre ``mid`` of its box,
    orthonormal ``basis`` of its affine hull (singular values above ``RANK`` times the largest;
    thin SVD, memory linear in the number of points) and ``null`` of the rest, and the points'
    coordinates ``Ys`` in the basis, centred at ``ymid`` and scaled by their half-ranges ``half``."""
    N, n = V.shape
    mid = 0.5 * V.min(axis=0) + 0.5 * V.max(axis=0)
    X = V - mid
    _, s, Vt = np.linalg.svd(X, full_matrices=N < n)
    s = np.concatenate([s, np.zeros(n - s.size)])
    r = int(np.sum(s > RANK * s[0]))
    basis, null = Vt[:r].T, Vt[r:].T
    Y = X @ basis
    half = 0.5 * (Y.max(axis=0) - Y.min(axis=0))
    ymid = 0.5 * (Y.max(axis=0) + Y.min(axis=0))
    return mid, basis, null, ymid, half, (Y - ymid) / half


def convex_hull_vertices(V):
    """The rows of V that are vertices of their convex hull (qhull in the points' principal
    frame, inside their affine hull): a float construction that keeps thin hulls."""
    V = as_matrix(V, "points")
    if len(V) <= 1 or np.all(V == V[0]):
        return V[:1].copy()
    _, basis, _, _, _, Ys = _principal_frame(V)
    if basis.shape[1] == 1:
        return V[[int(np.argmin(Ys[:, 0])), int(np.argmax(Ys[:, 0]))]]
    try:
        return V[scipy.spatial.ConvexHull(Ys).vertices]
    except scipy.spatial.QhullError as exc:
        raise SetError(f"convex_hull_vertices: qhull failed: {str(exc).splitlines()[0]}") from None


def _cluster(P, tol):
    """Indices of representatives of the points of P (rows), one per group of points closer
    than ``tol`` (greedy over a k-d tree)."""
    if len(P) <= 1:
        return np.arange(len(P))
    tree = scipy.spatial.cKDTree(P)
    taken = np.zeros(len(P), dtype=bool)
    reps = []
    for i in range(len(P)):
        if taken[i]:
            continue
        reps.append(i)
        for j in tree.query_ball_point(P[i], tol):
            taken[j] = True
    return np.array(reps, dtype=int)


def _merge_indices(A, off, tol=DUPLICATE_ROW):
    """Representatives of groups of rows (unit normals A, frame offsets ``off``) that agree to
    ``tol`` in both; each group is represented by its loosest row (largest offset)."""
    key = np.hstack([A, off[:, None]])
    if len(key) <= 1:
        return np.arange(len(key))
    tree = scipy.spatial.cKDTree(key)
    taken = np.zeros(len(key), dtype=bool)
    reps = []
    for i in np.argsort(-off, kind="stable"):
        if taken[i]:
            continue
        reps.append(i)
        for j in tree.query_ball_point(key[i], tol * np.sqrt(key.shape[1])):
            taken[j] = True
    return np.sort(np.array(reps, dtype=int))


def _merge_rows(A, b):
    """Unit normals of the rows that remain after merging near duplicates (hull equations in a
    well-rounded frame, offsets there of order 1)."""
    A = A / rigor.row_norms(A)[:, None]
    return A[_merge_indices(A, b)]
