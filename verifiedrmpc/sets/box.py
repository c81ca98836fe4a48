"""Axis-aligned boxes ``{x : lower <= x <= upper}``: the lowest set type of the layer.

This module imports no other set type (the modules import each other one way only:
box <- hpolytope <- zonotope).  The conversions of a box to the higher types are constructors of
those types, ``HPolytope.from_box(B)`` and ``Zonotope.from_box(B)``; the methods
:meth:`Box.to_hpolytope`, :meth:`Box.to_zonotope` and :meth:`Box.linear_map` call them through
the registry of :mod:`.base` (``set_type``), not through an import.  The H-representation of a
box is exact (:meth:`Box.halfspaces`).
"""

from fractions import Fraction

import numpy as np

from ..errors import DimensionError, SetError
from . import exact, rigor
from .base import ConvexSet, as_directions, as_vector, frozen, register_set_type, set_type
from .lp import Frame
from .verify import contains_rows

__all__ = ["Box"]


@register_set_type
class Box(ConvexSet):
    """The box ``[lower, upper]`` in ``R^n``; immutable.  A box with ``lower == upper`` in some
    coordinates is flat, not empty; ``lower > upper`` is refused.

    Support function (closed form): ``h(d) = sum_j max(d_j lower_j, d_j upper_j)``.
    """

    def __init__(self, lower, upper):
        lower = as_vector(lower, "Box lower")
        upper = as_vector(upper, "Box upper", lower.size)
        if np.any(lower > upper):
            i = int(np.argmax(lower > upper))
            raise SetError(f"Box: expected lower <= upper, found lower[{i}] = {lower[i]} exceeds upper[{i}] = {upper[i]}")
        self.lower = frozen(lower)
        self.upper = frozen(upper)
        self.dim = lower.size

    def __repr__(self):
        return f"Box(lower={self.lower.tolist()}, upper={self.upper.tolist()})"

    @property
    def center(self):
        """The float midpoint (rounded; see :meth:`center_radius_outer` for an enclosing pair)."""
        return 0.5 * self.lower + 0.5 * self.upper

    @property
    def radius(self):
        """Float half-widths (rounded; see :meth:`center_radius_outer`)."""
        return 0.5 * self.upper - 0.5 * self.lower

    def center_radius_outer(self):
        """A float centre ``c`` and radius ``r`` with ``[lower, upper] ⊆ [c - r, c + r]`` exactly."""
        c = self.center
        r = np.maximum(rigor.up(self.upper - c), rigor.up(c - self.lower))
        return c, np.where(self.lower == self.upper, 0.0, np.maximum(r, 0.0))

    def frame(self):
        """The exact frame of the box (see :class:`.lp.Frame`)."""
        c, r = self.center_radius_outer()
        return Frame.of_box(c, r)

    def halfspaces(self):
        """The exact H-representation ``(A, b)``: rows ``e_j x <= upper_j``, ``-e_j x <= -lower_j``."""
        n = self.dim
        return np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([self.upper, -self.lower])

    # ------------------------------------------------------------------ support function
    def support(self, d):
        D, single = as_directions(d, self.dim)
        h = np.maximum(D * self.lower, D * self.upper).sum(axis=1)
        return float(h[0]) if single else h

    def support_upper(self, d):
        """Rigorous upper bound of ``h(d)``: products rounded up, the sum enclosed."""
        D, single = as_directions(d, self.dim)
        terms = np.maximum(rigor.mul_upper(D, self.lower), rigor.mul_upper(D, self.upper))
        h = rigor.sum_enclosure(terms, axis=1)[1]
        return float(h[0]) if single else h

    def support_lower(self, d):
        """Rigorous lower bound of ``h(d)``."""
        D, single = as_directions(d, self.dim)
        terms = np.maximum(rigor.mul_lower(D, self.lower), rigor.mul_lower(D, self.upper))
        h = rigor.sum_enclosure(terms, axis=1)[0]
        return float(h[0]) if single else h

    def support_exact(self, d):
        """The exact support value for one float direction, as a Fraction."""
        return self.support_bounds_exact(exact.fractions_of(as_vector(d, "direction", self.dim)))[1]

    def support_bounds_exact(self, a):
        """``(h, h)``: the exact support value for a rational direction ``a`` (Fractions)."""
        total = Fraction(0)
        for aj, lo, hi in zip(a, self.lower, self.upper):
            if aj:
                total += aj * Fraction(float(hi if aj > 0 else lo))
        return total, total

    def support_upper_interval(self, d_lo, d_hi):
        """Rigorous upper bound of ``max h(d)`` over the directions ``d_lo <= d <= d_hi``."""
        d_lo = np.atleast_2d(np.asarray(d_lo, dtype=float))
        d_hi = np.atleast_2d(np.asarray(d_hi, dtype=float))
        terms = np.maximum(np.maximum(rigor.mul_upper(d_lo, self.lower), rigor.mul_upper(d_lo, self.upper)),
                           np.maximum(rigor.mul_upper(d_hi, self.lower), rigor.mul_upper(d_hi, self.upper)))
        return rigor.sum_enclosure(terms, axis=1)[1]

    def support_point(self, a):
        """A point of the box attaining ``max a^T x`` (a: Fractions or floats)."""
        return np.array([hi if aj > 0 else lo for aj, lo, hi in zip(a, self.lower, self.upper)])

    def radius_about(self, x0):
        """Rigorous ``r`` with ``|x_j - x0_j| <= r_j`` for every x in the box."""
        x0 = as_vector(x0, "x0", self.dim)
        return np.maximum(np.maximum(rigor.up(self.upper - x0), rigor.up(x0 - self.lower)), 0.0)

    # ------------------------------------------------------------------ conversions
    def to_hpolytope(self):
        """The exact H-representation, as an :class:`~.hpolytope.HPolytope` (``HPolytope.from_box``)."""
        return set_type("HPolytope").from_box(self)

    def to_hpolytope_inner(self, margin=0.0):
        """The same exact H-representation (a box needs no inner rounding)."""
        return self.to_hpolytope()

    def to_zonotope(self):
        """A zonotope containing the box (``Zonotope.from_box``: centre and ``diag(radius)``,
        exact when the float midpoint is exact, else the radius covers its rounding)."""
        return set_type("Zonotope").from_box(self)

    def linear_map(self, M):
        """``M B`` as a zonotope: ``Zonotope.from_box(B).linear_map(M)`` (a float construction; see
        ``linear_map_outer`` for an enclosure of the exact image)."""
        return self.to_zonotope().linear_map(M)

    def linear_map_outer(self, M):
        """A zonotope containing the exact ``M B``."""
        return self.to_zonotope().linear_map_outer(M)

    def bounding_box(self):
        return self

    def bounding_box_outer(self):
        return self

    # ------------------------------------------------------------------ operations
    def minkowski_sum(self, other):
        """Box ⊕ Box with outward rounding (contains the exact sum); other sets do the sum."""
        self._check_dim(other, "Box.minkowski_sum")
        if isinstance(other, Box):
            return Box(rigor.add_down(self.lower, other.lower), rigor.add_up(self.upper, other.upper))
        return other.minkowski_sum(self)

    def pontryagin_difference(self, other):
        """``[lower + h_S(-e_j), upper - h_S(e_j)]`` per axis (exact for any subtrahend S), with
        ``h_S`` bounded from above and the result rounded inward: the box returned lies in the
        exact difference.  Where the rounded bounds cross (a result that is flat, or empty only
        by rounding), the coordinate is decided in exact arithmetic for boxes and zonotopes."""
        self._check_dim(other, "Box.pontryagin_difference")
        n = self.dim
        E = np.eye(n)
        hp = np.asarray(other.support_upper(E), dtype=float)
        hm = np.asarray(other.support_upper(-E), dtype=float)
        if not (np.all(np.isfinite(hp)) and np.all(np.isfinite(hm))):
            raise SetError("Box.pontryagin_difference: expected a bounded subtrahend, found an unbounded support value")
        lower = rigor.add_up(self.lower, hm)
        upper = rigor.sub_down(self.upper, hp)
        for j in np.flatnonzero(lower > upper):
            if not hasattr(other, "support_bounds_exact"):
                continue
            ej = [Fraction(int(i == j)) for i in range(n)]
            lo_ex = Fraction(float(self.lower[j])) + other.support_bounds_exact([-v for v in ej])[1]
            hi_ex = Fraction(float(self.upper[j])) - other.support_bounds_exact(ej)[1]
            if lo_ex > hi_ex:
                break
            lower[j] = exact.fraction_up(lo_ex)
            upper[j] = exact.fraction_down(hi_ex)
            if lower[j] > upper[j]:
                raise SetError(f"Box.pontryagin_difference: expected a float box inside the difference, found none: "
                               f"coordinate {j} of the exact difference is an interval narrower than one ulp "
                               "with no float inside")
        if np.any(lower > upper):
            j = int(np.argmax(lower > upper))
            raise SetError(f"Box.pontryagin_difference: the result is empty (coordinate {j}: expected the subtrahend's "
                           f"width {float(hp[j] + hm[j]):.6g} to be at most the box's "
                           f"{float(self.upper[j] - self.lower[j]):.6g})")
        return Box(lower, upper)

    def intersect(self, other):
        """Box ∩ Box (exact; disjoint boxes raise); other sets do the intersection."""
        if isinstance(other, Box):
            self._check_dim(other, "Box.intersect")
            lo = np.maximum(self.lower, other.lower)
            hi = np.minimum(self.upper, other.upper)
            if np.any(lo > hi):
                raise SetError("Box.intersect: the boxes are disjoint (expected a nonempty intersection)")
            return Box(lo, hi)
        return other.intersect(self)

    def cartesian_product(self, other):
        """Box × Box is a box; with another set, an H-polytope (through ``other``'s own type)."""
        if isinstance(other, Box):
            return Box(np.concatenate([self.lower, other.lower]), np.concatenate([self.upper, other.upper]))
        return self.to_hpolytope().cartesian_product(other)

    def contains(self, other, tol=0.0):
        """Float point (array) or set membership (sets via their support function), with a slack
        of ``tol`` times the box's largest half-width (relative, like every set type; the default
        0 compares exactly).  Not a certificate: see :meth:`contains_verified`."""
        slack = tol * float(np.max(self.radius)) if tol else 0.0
        if isinstance(other, ConvexSet):
            self._check_dim(other, "Box.contains")
            n = self.dim
            return bool(np.all(other.support(np.eye(n)) <= self.upper + slack)
                        and np.all(-other.support(-np.eye(n)) >= self.lower - slack))
        p = np.asarray(other, dtype=float)
        if p.shape[-1] != self.dim:
            raise DimensionError(f"Box.contains: expected points of dimension {self.dim}, got {p.shape}")
        inside = np.all((p >= self.lower - slack) & (p <= self.upper + slack), axis=-1)
        return bool(inside) if p.ndim == 1 else inside

    def contains_verified(self, other):
        """Rigorous containment ``other ⊆ self`` (a set or a point): ``(status, detail)`` with
        status ``pass | fail | inconclusive`` (see :func:`.verify.contains_rows`)."""
        A, b = self.halfspaces()
        return contains_rows(A, b, None, other, self.dim, "Box.contains_verified")

    def is_empty(self):
        return False

    def is_bounded(self):
        return True

    def vertices(self):
        """The ``2^n`` corners (distinct ones only, for a flat box)."""
        n = self.dim
        signs = np.array(np.meshgrid(*[[0, 1]] * n, indexing="ij")).reshape(n, -1).T
        V = np.where(signs == 1, self.upper, self.lower)
        return np.unique(V, axis=0) if np.any(self.lower == self.upper) else V

    def volume(self):
        return float(np.prod(self.upper - self.lower))

    def chebyshev_ball(self):
        return self.center, float(np.min(self.radius))

    def scale(self, factor):
        """``factor * B = {factor x : x in B}`` (about the origin, as for every set type; a
        negative factor reflects), rounded outward so that it contains the exact scaled box."""
        f = float(factor)
        lo = np.minimum(rigor.mul_lower_tight(f, self.lower), rigor.mul_lower_tight(f, self.upper))
        hi = np.maximum(rigor.mul_upper_tight(f, self.lower), rigor.mul_upper_tight(f, self.upper))
        return Box(lo, hi)
