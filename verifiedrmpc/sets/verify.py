"""Rigorous containment of a set in an intersection of half-spaces: the one algorithm behind every
``contains_verified`` of the layer and the inclusion steps of :func:`~.invariant.certify_rpi`.

A container is given by rows ``a_i . x <= beta_i`` that describe it *exactly*: the float rows
of an H-polytope or a box, or the exact rational facets of a zonotope
(:class:`~.exact.ZonotopeStructure`) with float approximations ``A_i`` of their normals.  For a
set ``X`` (any set type of the layer, or a point), ``X`` lies in the container iff
``h_X(a_i) <= beta_i`` for every row.  Each row is decided in two stages:

1. a float-rigorous bound: ``h_X(a) <= h_X^up(A_i) + delta . x0 + sum_j |delta_j| r_j`` with
   ``delta = a - A_i`` (exact; zero for float rows) and ``r_j >= max_{x in X} |x_j - x0_j|``
   (subadditivity of the support function); ``x0`` is the container's centre, so the
   correction is relative to the container's extent, not to ``|x|``;
2. where stage 1 leaves the row open, exact rational arithmetic: the exact support value for a
   box, a zonotope or a point, and for an H-polytope the LP dual bound evaluated exactly
   (:func:`.lp.dual_bound_exact`) with a lower bound from an exactly feasible LP point.

Result: ``pass`` when every row holds, ``fail`` when a rigorous lower bound of ``h_X(a_i)``
exceeds ``beta_i`` (with the offending point of ``X`` as witness where one is known),
``inconclusive`` otherwise.  Nothing here imports a set type: the sets provide the methods.
"""

from fractions import Fraction

import numpy as np

from ..errors import DimensionError
from . import exact, rigor

__all__ = ["contains_rows", "Point"]


class Point:
    """A single point as a set, for membership tests (its support function is exact)."""

    def __init__(self, p):
        self.p = np.asarray(p, dtype=float).reshape(-1)
        self.dim = self.p.size

    def support_upper(self, D):
        return rigor.matvec_enclosure(np.atleast_2d(D), self.p)[1]

    def support_lower(self, D):
        return rigor.matvec_enclosure(np.atleast_2d(D), self.p)[0]

    def support_bounds_exact(self, a):
        h = exact.exact_dot(a, self.p)
        return h, h

    def support_point(self, a):
        return self.p

    def radius_about(self, x0):
        x0 = np.asarray(x0, dtype=float)
        return np.maximum(rigor.up(self.p - x0), rigor.up(x0 - self.p))


def _as_checked(other, dim, what):
    if hasattr(other, "support_upper"):
        if other.dim != dim:
            raise DimensionError(f"{what}: expected a set of dimension {dim}, got {other.dim}")
        return other
    p = np.asarray(other, dtype=float)
    if p.shape != (dim,):
        raise DimensionError(f"{what}: expected a point of shape ({dim},) or a set, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise DimensionError(f"{what}: expected a finite point, got {p.tolist()}")
    return Point(p)


def contains_rows(A, b, rows, other, dim, what, center=None):
    """Rigorous ``other ⊆ {x : a_i . x <= beta_i}`` (module docstring): ``(status, detail)``.

    ``A``, ``b``: float rows and offsets.  ``rows``: ``None`` when ``A``, ``b`` are the exact
    rows, else a list of ``(a_i, beta_i)`` in Fractions (``A`` then approximates the ``a_i``).
    ``center``: the container's centre (for the correction of stage 1).  ``detail`` holds
    ``min_margin_lower_bound`` on pass, else the deciding ``row``, and on fail
    ``violation_lower_bound`` (for that row scaled to max-norm 1) and a ``witness`` point of
    ``other`` where one is known.
    """
    X = _as_checked(other, dim, what)
    A = np.atleast_2d(np.asarray(A, dtype=float))
    m = A.shape[0]
    if m == 0:
        return "pass", {"min_margin_lower_bound": float("inf")}
    upper = np.asarray(X.support_upper(A), dtype=float).reshape(-1)
    margins = np.full(m, -np.inf)
    open_rows = []
    if rows is None:
        b = np.asarray(b, dtype=float)
        ok = upper <= b
        margins[ok] = rigor.sub_down(b[ok], upper[ok])
        open_rows = list(np.flatnonzero(~ok))
        exact_rows = None
    else:
        x0 = np.zeros(dim) if center is None else np.asarray(center, dtype=float)
        r = None
        exact_rows = rows
        x0q = exact.fractions_of(x0)
        for i, (a, beta) in enumerate(rows):
            delta = [aj - Fraction(float(fj)) for aj, fj in zip(a, A[i])]
            corr = Fraction(0)
            if any(delta):
                if r is None:
                    r = np.asarray(X.radius_about(x0), dtype=float)
                corr = sum((dj * xj + abs(dj) * Fraction(float(rj)) for dj, xj, rj in zip(delta, x0q, r)), Fraction(0))
            if np.isfinite(upper[i]) and Fraction(float(upper[i])) + corr <= beta:
                margins[i] = exact.fraction_down(beta - Fraction(float(upper[i])) - corr)
            else:
                open_rows.append(i)
    undecided = []
    for i in open_rows:
        a = exact.fractions_of(A[i]) if exact_rows is None else exact_rows[i][0]
        beta = Fraction(float(b[i])) if exact_rows is None else exact_rows[i][1]
        lo, hi = X.support_bounds_exact(a)
        if hi is not None and hi <= beta:
            margins[i] = exact.fraction_down(beta - hi)
            continue
        if lo is not None and lo > beta:
            scale = max(abs(q) for q in a)               # violation of the row scaled to max-norm 1
            detail = {"row": int(i), "violation_lower_bound": exact.fraction_down((lo - beta) / scale)}
            if hasattr(X, "support_point"):
                point = X.support_point(a)
                if point is not None:
                    detail["witness"] = [float(v) for v in point]
            return "fail", detail
        undecided.append(int(i))
    if not undecided:
        return "pass", {"min_margin_lower_bound": float(np.min(margins))}
    return "inconclusive", {"row": undecided[0], "undecided_rows": len(undecided)}
