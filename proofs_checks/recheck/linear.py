"""Exact rational arithmetic for everything linear: supports of boxes, zonotopes and H-polytopes.

Every float a certificate stores is a dyadic rational; :class:`fractions.Fraction` turns it into
that exact value, so the sets the certificate names are decided exactly here.  The support of an
H-polytope ``{x : H x <= h}`` in a direction ``c`` is bounded by weak duality: for any ``y >= 0``
with ``H^T y = c``, ``c^T x = y^T H x <= y^T h`` on the polytope.  SciPy's HiGHS proposes the
active rows (an untrusted search); the multipliers are then solved exactly on those rows
(Gaussian elimination in rationals), and accepted only if they are ``>= 0`` and reproduce ``c``
exactly.  When the active rows do not determine them, the float multipliers are used with their
exact residual ``r = c - H^T y``, bounded by ``|r|^T R`` with ``R`` the box the polytope's own
coordinate rows give (A. Neumaier and O. Shcherbina, Math. Programming 99, 2004).
"""

import itertools
from fractions import Fraction

import numpy as np
import scipy.optimize

__all__ = ["F", "vec", "mat", "matmul", "matvec", "dot", "box_support", "zonotope_support", "Polytope"]


#: candidate active rows tried beyond the dimension when the multipliers are solved exactly
CANDIDATES = 4
#: a polytope with at most this many rows has every row tried as a candidate
SMALL = 12


def F(x):
    """The exact rational value of a float, integer or rational string."""
    return Fraction(x) if not isinstance(x, str) else Fraction(x)


def vec(v):
    return [F(x) for x in v]


def mat(M):
    return [[F(x) for x in row] for row in M]


def matmul(A, B):
    return [[sum((A[i][k] * B[k][j] for k in range(len(B))), Fraction(0)) for j in range(len(B[0]))]
            for i in range(len(A))]


def matvec(A, x):
    return [sum((a * b for a, b in zip(row, x)), Fraction(0)) for row in A]


def dot(a, b):
    return sum((x * y for x, y in zip(a, b)), Fraction(0))


def box_support(c, lower, upper):
    """``max c^T x`` over the box, exactly."""
    return sum((ci * (u if ci > 0 else lo) for ci, lo, u in zip(c, lower, upper)), Fraction(0))


def zonotope_support(c, center, generators):
    """``max c^T x`` over the zonotope ``center + G [-1, 1]^p`` (``generators`` n x p), exactly."""
    p = len(generators[0]) if generators else 0
    return dot(c, center) + sum((abs(sum((c[i] * generators[i][j] for i in range(len(c))), Fraction(0)))
                                 for j in range(p)), Fraction(0))


def _solve(A, b):
    """An exact solution of the rational system ``A y = b`` (``A`` is r × k), or None when it has
    none or more than one (rank below k)."""
    rows, k = len(A), len(A[0])
    M = [list(row) + [bi] for row, bi in zip(A, b)]
    piv_rows = []
    r = 0
    for col in range(k):
        piv = next((i for i in range(r, rows) if M[i][col] != 0), None)
        if piv is None:
            return None
        M[r], M[piv] = M[piv], M[r]
        for i in range(rows):
            if i != r and M[i][col] != 0:
                f = M[i][col] / M[r][col]
                M[i] = [a - f * c for a, c in zip(M[i], M[r])]
        piv_rows.append(r)
        r += 1
    if any(M[i][k] != 0 for i in range(r, rows)):
        return None                                   # inconsistent: c is not in the rows' span
    return [M[i][k] / M[i][i] for i in range(k)]


class Polytope:
    """``{x : H x <= h}`` from a certificate's ``A``, ``b`` (exact rationals)."""

    def __init__(self, A, b):
        self.H, self.h = mat(A), vec(b)
        self._Hf = np.array(A, dtype=float)
        self._hf = np.array(b, dtype=float)
        self.n = len(self.H[0])
        self.radius = self._coordinate_box()

    def _coordinate_box(self):
        """``max |x_j|`` over the polytope from its rows ``±e_j`` (None where a row is missing)."""
        up, down = [None] * self.n, [None] * self.n
        for row, b in zip(self.H, self.h):
            nz = [j for j, a in enumerate(row) if a != 0]
            if len(nz) == 1:
                j, a = nz[0], row[nz[0]]
                if a > 0:
                    up[j] = b / a if up[j] is None else min(up[j], b / a)
                else:
                    down[j] = -b / a if down[j] is None else max(down[j], -b / a)
        return [None if u is None or d is None else max(abs(u), abs(d)) for u, d in zip(up, down)]

    _bounding = False

    def _bound_coordinate(self, j):
        """``max |x_j|`` over the polytope from two support bounds (when it has no row ``±e_j``)."""
        self._bounding = True
        try:
            e = [Fraction(int(i == j)) for i in range(self.n)]
            up, down = self.support(e), self.support([-v for v in e])
        finally:
            self._bounding = False
        if up is not None and down is not None:
            self.radius[j] = max(abs(up), abs(down))

    def _exact_multipliers(self, c, y, slack):
        """``(min y^T h, S)`` over exact solutions ``y >= 0`` of ``H_S^T y = c`` for the sets ``S`` of
        at most ``n`` candidate rows (the rows HiGHS marks active: the largest float multipliers
        and the smallest primal slacks; every row of a small polytope), or None.  Tried in turn because a float solution's
        spurious small multipliers or a degenerate vertex (more than ``n`` active rows) can put a
        wrong row among the ``n`` largest.  The basis HiGHS reports is tried first and accepted
        unless HiGHS's optimum breaks a row (by its feasibility tolerance, ~1e-9): then the
        reported basis is not the optimal one, and the basis that row enters gives a smaller
        bound."""
        scale = float(np.max(y)) if y.size and np.max(y) > 0 else 1.0
        by_y = [i for i in np.argsort(-y) if y[i] > 1e-12 * scale]
        by_slack = [i for i in np.argsort(slack) if slack[i] <= 1e-9 * (1.0 + abs(self._hf[i]))]
        cands = list(dict.fromkeys(by_y[:self.n + CANDIDATES] + by_slack[:self.n + CANDIDATES]))[:self.n + CANDIDATES]
        if len(self.H) <= SMALL:
            # few rows: every one is a candidate (a degenerate optimum can need rows HiGHS leaves
            # slack: the arm's P_f has couplings of 1e-13 below its tolerance)
            cands = list(dict.fromkeys(cands + list(range(len(self.H)))))
        best = None
        first = [tuple(by_y[:self.n])] if by_y else []        # usually the basis itself
        broken = slack.size and float(np.min(slack)) < 0.0
        for size in range(min(self.n, len(cands)), 0, -1):
            for rows in itertools.chain(first if size == min(self.n, len(cands)) else [],
                                        itertools.combinations(cands, size)):
                bound = self._basis_bound(c, [int(i) for i in rows])
                if bound is not None:
                    if best is None or bound < best[0]:
                        best = (bound, [int(i) for i in rows])
                    if rows in first and not broken:
                        return best
            if best is not None:
                return best
        return None

    def _basis_bound(self, c, rows):
        """``y^T h`` for the exact solution ``y >= 0`` of ``H_rows^T y = c``, or None."""
        if not rows or len(rows) > self.n or any(not (isinstance(i, int) and 0 <= i < len(self.H)) for i in rows):
            return None
        ya = _solve([[self.H[i][j] for i in rows] for j in range(self.n)], c)
        if ya is None or any(v < 0 for v in ya):
            return None
        return sum((v * self.h[i] for v, i in zip(ya, rows)), Fraction(0))

    def _residual_bound(self, c, y):
        """``y^T h + |r|^T R`` for float multipliers ``y`` (a dict row -> value, taken >= 0) with
        the exact residual ``r = c - H^T y`` and ``R`` the polytope's coordinate radii (weak
        duality with the residual bounded on the polytope; Neumaier and Shcherbina 2004), or None
        when a coordinate with a residual has no radius."""
        yq = {i: F(float(v)) for i, v in y.items() if float(v) > 0}
        r = [cj - sum((v * self.H[i][j] for i, v in yq.items()), Fraction(0)) for j, cj in enumerate(c)]
        for j, rj in enumerate(r):
            if rj != 0 and self.radius[j] is None and not self._bounding:
                self._bound_coordinate(j)
        if any(rj != 0 and self.radius[j] is None for j, rj in enumerate(r)):
            return None
        return (sum((v * self.h[i] for i, v in yq.items()), Fraction(0)) +
                sum((abs(rj) * self.radius[j] for j, rj in enumerate(r) if rj != 0), Fraction(0)))

    def _verify(self, c, item):
        """The bound from a recorded item: a basis (row indices, exact multipliers solved here) or
        float multipliers (``[[row, value], …]``, exact residual); None when it does not verify."""
        if not isinstance(item, list) or not item:
            return None
        if all(isinstance(i, int) and not isinstance(i, bool) for i in item):
            return self._basis_bound(c, item)
        try:
            y = {int(i): float(v) for i, v in item}
        except (TypeError, ValueError):
            return None
        if any(not 0 <= i < len(self.H) or not np.isfinite(v) for i, v in y.items()):
            return None
        return self._residual_bound(c, y)

    def support(self, c):
        """A rigorous upper bound of ``max c^T x`` over the polytope (a Fraction), or None.

        Within a re-check (:mod:`.evidence`) the item the certificate recorded for this call (a
        basis, or float multipliers) is tried first — verified exactly, no LP solved — and the
        item behind this bound is recorded.
        """
        from .evidence import current

        c = [F(x) for x in c]
        ev = current() if not self._bounding else None
        if ev is not None:
            stored = ev.take("bases")
            bound = self._verify(c, stored)
            if bound is not None:
                ev.record("bases", stored, True)
                return bound
        bound, item = self._search(c)
        if ev is not None:
            ev.record("bases", item, False)
        return bound

    def lower(self, c):
        """A rigorous *lower* bound of ``max c^T x`` over the polytope: ``c^T p`` at a point ``p``
        proven (exactly) to lie in it — HiGHS's optimal vertex, pulled towards the origin by
        ``2^-k`` until every row holds exactly (the origin lies in the sets this is asked of);
        None when no such point is found.  A refutation needs this side: an upper bound that a
        stated number exceeds proves nothing wrong with the number."""
        c = [F(x) for x in c]
        res = scipy.optimize.linprog(-np.array([float(x) for x in c]), A_ub=self._Hf, b_ub=self._hf,
                                     bounds=[(None, None)] * self.n, method="highs")
        if res.status != 0 or res.x is None:
            return None
        x = [F(float(v)) for v in res.x]
        for k in (0, 40, 30, 20, 10):
            p = [v * (1 - Fraction(1, 2 ** k)) if k else v for v in x]
            if all(dot(row, p) <= b for row, b in zip(self.H, self.h)):
                return dot(c, p)
        return None

    def _search(self, c):
        """``(bound, item)``: the bound from HiGHS's proposal and what it rests on (a basis, or the
        float multipliers; None without a bound)."""
        res = scipy.optimize.linprog(-np.array([float(x) for x in c]), A_ub=self._Hf, b_ub=self._hf,
                                     bounds=[(None, None)] * self.n, method="highs")
        if res.status != 0 or res.ineqlin is None:
            return None, None
        y = np.maximum(-np.asarray(res.ineqlin.marginals, dtype=float), 0.0)
        exact_bound = self._exact_multipliers(c, y, np.asarray(res.ineqlin.residual, dtype=float))
        if exact_bound is not None:
            return exact_bound
        sparse = {int(i): float(y[i]) for i in np.flatnonzero(y > 0)}
        bound = self._residual_bound(c, sparse)
        return bound, (None if bound is None else [[i, v] for i, v in sorted(sparse.items())])
