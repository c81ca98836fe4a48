"""Robust positively invariant sets: maximal RPI subsets (Kolmanovsky & Gilbert 1998) and outer
epsilon-approximations of the minimal RPI set (Raković et al. 2005), with certificates.

A certificate never rests on a float conversion: :func:`certify_rpi` checks ``Phi C ⊕ D ⊆ C``
against the exact description of ``C`` (its own rows; the exact facets of a zonotope) and
``C ⊆ Y`` with ``Y``'s own rigorous containment test (``Y.contains_verified``).
"""

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..errors import DimensionError, NonTerminationError, SetError, SpectralRadiusError
from . import exact, rigor
from .base import as_matrix
from .box import Box
from .conversions import check_set, to_hpolytope_inner, to_zonotope
from .hpolytope import HPolytope, convex_hull_vertices
from .lp import lp_max
from .tolerances import (MAX_MIN_RPI_TERMS, MAX_RPI_ITERATIONS, MAX_SPECTRAL_RADIUS, RPI_CONSTRUCTION_MARGIN,
                         RPI_DETERMINED)
from .zonotope import Zonotope

__all__ = ["RPIInfo", "max_rpi", "certify_rpi", "min_rpi_outer", "rpi_alpha", "spectral_radius",
           "interval_powers"]


@dataclass
class RPIInfo:
    """What :func:`max_rpi` did: ``determinedness_index`` t* (the set is determined by the
    constraints for t = 0..t*), ``iterations``, ``spectral_radius``, ``empty`` (a float LP
    decision at the scale of Y), ``margin`` (the construction margin used: the requested one, or
    0 when it would have emptied the set), and ``certificate`` (``status`` pass | fail |
    inconclusive, with details)."""

    determinedness_index: int
    iterations: int
    spectral_radius: float
    empty: bool
    certificate: dict = field(default_factory=dict)
    margin: float = RPI_CONSTRUCTION_MARGIN


def spectral_radius(M):
    """Float spectral radius (a construction check; certificates do not use it)."""
    M = np.asarray(M, dtype=float)
    return float(np.max(np.abs(np.linalg.eigvals(M)))) if M.size else 0.0


def _square(M, name):
    try:
        M = as_matrix(M, name)
    except DimensionError:
        raise
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{name}: expected a square matrix of numbers, got {exc}") from None
    if M.shape[0] != M.shape[1]:
        raise DimensionError(f"{name}: expected a square matrix, got shape {M.shape}")
    return M


def _bounded_nonempty(S, name):
    """Refuse an empty or unbounded set with a message that says which."""
    if isinstance(S, HPolytope):
        F = S.frame()
        if F.status == "empty":
            raise SetError(f"{name}: expected a nonempty set, found {name} empty (its LP is infeasible)")
        if F.status == "unbounded":
            d = np.asarray(F.direction, dtype=float)
            raise SetError(f"{name}: expected a bounded set, found {name} unbounded "
                           f"(in direction {np.round(d / np.abs(d).max(), 6).tolist()})")


def _exact_support(S, directions):
    """Per row of ``directions``, a rigorous upper bound of ``h_S`` as a Fraction: exact for boxes
    and zonotopes, the verified LP bound for H-polytopes."""
    if isinstance(S, HPolytope):
        h = np.asarray(S.support_upper(directions), dtype=float).reshape(-1)
        if not np.all(np.isfinite(h)):
            raise SetError("max_rpi: expected verified support bounds of D, found none (D ill-conditioned)")
        return [Fraction(float(v)) for v in h]
    return [S.support_bounds_exact(exact.fractions_of(d))[1] for d in directions]


def max_rpi(Phi, Y, D, max_iterations=MAX_RPI_ITERATIONS, margin=RPI_CONSTRUCTION_MARGIN, certify=True):
    """Maximal robust positively invariant subset of ``Y`` for ``p+ = Phi p + d``, ``d in D``.

    Algorithm (I. Kolmanovsky and E. G. Gilbert, "Theory and computation of disturbance
    invariant sets for discrete-time linear systems", Math. Probl. Eng. 4, 1998, Alg. 6.1):
    ``O_t = {p : F Phi^s p <= g - sum_{r<s} h_D((Phi^r)^T F_i), s = 0..t}`` with ``{F p <= g}``
    an inner H-representation of Y (exact for H-polytopes and boxes); stop at the first ``t``
    whose new rows are all implied by the current ones up to ``RPI_DETERMINED`` (an LP each, in
    the frame of Y, so relative to Y's extent): then ``O_inf = O_{t-1}`` and ``t - 1`` is the
    determinedness index.  The offsets are accumulated exactly (exact
    support values of boxes and zonotopes, verified bounds for H-polytopes) and rounded down.
    The disturbance support is enlarged by ``margin * ||F_i Phi^s||_1 * R_Y`` per step (``R_Y``
    the bounding radius of Y about the origin, the scale of the offsets), so that the result is
    invariant for ``D`` with slack and its certificate does not hinge on rounding; if that
    margin empties the set (a flat maximal RPI set has no slack), the set is built again
    without it.  Emptiness is LP infeasibility at the scale of the data, never a small
    Chebyshev radius: a flat set is not empty.  The certificate (:func:`certify_rpi`) then
    checks ``Phi C ⊕ D ⊆ C`` and ``C ⊆ Y`` rigorously, against Y itself.

    Parameters
    ----------
    Phi : (n, n) array
    Y : HPolytope, Box or Zonotope (bounded, nonempty)
    D : HPolytope, Box or Zonotope (bounded, nonempty)

    Returns
    -------
    C : HPolytope
    info : RPIInfo

    Raises
    ------
    DimensionError
        ``Phi`` is not square or the dimensions disagree.
    SetError
        ``Y`` or ``D`` is empty or unbounded, or not a set.
    SpectralRadiusError
        ``Phi``'s spectral radius is at or above ``MAX_SPECTRAL_RADIUS``.
    NonTerminationError
        The iteration did not terminate within ``max_iterations``.
    """
    Phi = _square(Phi, "max_rpi Phi")
    n = Phi.shape[0]
    check_set(Y, "max_rpi Y", n)
    check_set(D, "max_rpi D", n)
    _bounded_nonempty(Y, "Y")
    _bounded_nonempty(D, "D")
    rho = spectral_radius(Phi)
    if not rho < MAX_SPECTRAL_RADIUS:
        raise SpectralRadiusError(
            f"max_rpi: spectral radius of Phi is {rho:.6g}; expected < {MAX_SPECTRAL_RADIUS} "
            "(at or near 1 the iteration does not terminate)")
    RY = float(np.max(Y.radius_about(np.zeros(n))))
    if not np.isfinite(RY):
        raise SetError("max_rpi: expected verified bounds of Y, found none (Y ill-conditioned)")
    C, determined, t, empty = _kg_iteration(Phi, Y, D, RY, margin, max_iterations, rho)
    used = margin
    if empty and margin > 0:
        C, determined, t, empty = _kg_iteration(Phi, Y, D, RY, 0.0, max_iterations, rho)
        used = 0.0 if not empty else margin
    if not empty:
        C = C.remove_redundancy()
    info = RPIInfo(determinedness_index=determined, iterations=t, spectral_radius=rho, empty=empty, margin=used)
    if empty:
        info.certificate = {"status": "fail", "reason": "the maximal RPI subset is empty (LP infeasibility at the "
                                                        "scale of Y)"}
    elif certify:
        status, detail = certify_rpi(C, Phi, D, Y)
        info.certificate = {"status": status, **detail}
    return C, info


def _kg_iteration(Phi, Y, D, RY, margin, max_iterations, rho):
    """The Kolmanovsky-Gilbert iteration of :func:`max_rpi`: ``(C, t*, iterations, empty)``."""
    n = Phi.shape[0]
    Yh = to_hpolytope_inner(Y, margin)
    FY = Yh.frame()
    if FY.status != "bounded":
        if FY.status == "empty" and not isinstance(Y, HPolytope):
            return Yh, 0, 0, True                          # the margin emptied a thin zonotope
        _bounded_nonempty(Yh, "Y")
    F, g = Yh.A, Yh.b
    gq = exact.fractions_of(g)
    rows_A = [F]
    rows_b = [g.copy()]
    tight = [Fraction(0)] * F.shape[0]
    power = np.eye(n)
    for t in range(1, max_iterations + 1):
        dirs = F @ power                                   # F Phi^{t-1}
        hD = _exact_support(D, dirs)
        pad = rigor.mul_upper(margin, rigor.mul_upper(rigor.nonneg_sum_upper(np.abs(dirs), axis=1), RY))
        tight = [tq + h + Fraction(float(p)) for tq, h, p in zip(tight, hD, pad)]
        power = Phi @ power
        new_A = F @ power
        new_b = np.array([exact.fraction_down(gi - tq) for gi, tq in zip(gq, tight)])
        A_cur = np.vstack(rows_A)
        b_cur = np.concatenate(rows_b)
        keep = []
        scale = rigor.row_norms(new_A @ FY.axes)        # row norms in the frame of Y
        for i in range(new_A.shape[0]):
            if scale[i] == 0:
                if new_b[i] < 0:                           # 0 <= negative: no point satisfies it
                    return HPolytope(A_cur, b_cur), t - 1, t, True
                continue
            res = lp_max(new_A[i], A_cur, b_cur, frame=FY)
            if res.status == "infeasible":
                return HPolytope(A_cur, b_cur), t - 1, t, True
            if not (res.status == "optimal" and (res.value - new_b[i]) <= RPI_DETERMINED * scale[i]):
                keep.append(i)
        if not keep:
            C = HPolytope(A_cur, b_cur)
            return C, t - 1, t, C.is_empty()
        rows_A.append(new_A[keep])
        rows_b.append(new_b[keep])
    raise NonTerminationError(
        f"max_rpi: not determined after {max_iterations} iterations (spectral radius {rho:.4g}); "
        "raise max_iterations or check that Y is bounded and D small enough")


def _container_rows(C):
    """``(A, b, rows, center)`` describing C exactly for :func:`.verify.contains_rows`."""
    if isinstance(C, HPolytope):
        return C.A, C.b, None, None
    if isinstance(C, Box):
        A, b = C.halfspaces()
        return A, b, None, None
    A, rows = C.exact_rows()
    return A, None, rows, C.center


def certify_rpi(C, Phi, D, Y=None):
    """Rigorous check that ``Phi C ⊕ D ⊆ C`` (and ``C ⊆ Y`` if given).

    ``C`` is checked against its exact description: the rows of an H-polytope or a box, the
    exact facets of a zonotope (never a float H-representation of it).  For each row
    ``a . x <= beta``: ``h_C(Phi^T a) + h_D(a) <= beta`` with a float-rigorous bound first (the
    direction ``Phi^T a`` enclosed by outward rounding, verified LP bounds for H-polytopes), and
    for rows left open, exact rational arithmetic (exact support values of boxes and
    zonotopes, the LP dual bound evaluated exactly for H-polytopes).  ``C ⊆ Y`` is
    ``Y.contains_verified(C)``, Y's own rigorous test.

    Returns ``(status, detail)``: ``pass`` when every row and the containment in Y are proved;
    ``fail`` when a rigorous lower bound violates a row (``detail["witness"]``: a float point
    near ``Phi p + d`` outside C) or C is proved not inside Y; ``inconclusive`` otherwise
    (never ``pass``).
    """
    Phi = _square(Phi, "certify_rpi Phi")
    n = Phi.shape[0]
    check_set(C, "certify_rpi C", n)
    check_set(D, "certify_rpi D", n)
    if Y is not None:
        check_set(Y, "certify_rpi Y", n)
    if isinstance(C, HPolytope):
        if not np.isfinite(C.verified_center_radius()[1]):
            return "inconclusive", {"reason": "no verified bounding radius for C (empty, unbounded or ill-conditioned)"}
    try:
        A, b, rows, center = _container_rows(C)
    except SetError as exc:
        return "inconclusive", {"reason": str(exc)}
    m = A.shape[0]
    # stage 1: float-rigorous bounds of h_C(Phi^T a) + h_D(a) per row
    c_lo, c_hi = rigor.matvec_enclosure(Phi.T, A.T)               # columns: Phi^T A_i
    c_lo, c_hi = c_lo.T, c_hi.T
    exact_rows = rows
    if rows is not None:
        deltas = [[q - Fraction(float(v)) for q, v in zip(aq, af)] for af, (aq, _) in zip(A, rows)]
        dabs = np.array([[exact.fraction_up(abs(d)) for d in row] for row in deltas])
        e = rigor.matvec_enclosure(np.abs(Phi).T, dabs.T)[1].T    # |Phi^T delta| <= |Phi|^T |delta|
        c_lo, c_hi = rigor.dn(c_lo - e), rigor.up(c_hi + e)
        betas = [beta for _, beta in rows]
        rD = D.radius_about(np.zeros(n))
        corrD = [sum((abs(d) * Fraction(float(r)) for d, r in zip(row, rD)), Fraction(0)) for row in deltas]
    else:
        betas = [Fraction(float(v)) for v in b]
        corrD = [Fraction(0)] * m
    hC = np.asarray(C.support_upper_interval(c_lo, c_hi), dtype=float).reshape(-1)
    hD = np.asarray(D.support_upper(A), dtype=float).reshape(-1)
    statuses = []
    worst, worst_row = np.inf, None
    witness = None
    for i in range(m):
        if np.isfinite(hC[i]) and np.isfinite(hD[i]):
            upper = Fraction(float(hC[i])) + Fraction(float(hD[i])) + corrD[i]
            if upper <= betas[i]:
                margin = exact.fraction_down(betas[i] - upper)
                if margin < worst:
                    worst, worst_row = margin, i
                statuses.append("pass")
                continue
        # stage 2: exact rational arithmetic
        a = exact.fractions_of(A[i]) if exact_rows is None else exact_rows[i][0]
        cq = [sum((Fraction(float(Phi[k, j])) * a[k] for k in range(n) if Phi[k, j] != 0 and a[k] != 0), Fraction(0))
              for j in range(n)]
        loC, hiC = C.support_bounds_exact(cq)
        loD, hiD = D.support_bounds_exact(a)
        if hiC is not None and hiD is not None and hiC + hiD <= betas[i]:
            margin = exact.fraction_down(betas[i] - hiC - hiD)
            if margin < worst:
                worst, worst_row = margin, i
            statuses.append("pass")
        elif loC is not None and loD is not None and loC + loD > betas[i]:
            statuses.append("fail")
            if witness is None:
                pC, pD = C.support_point(cq), D.support_point(a)
                if pC is not None and pD is not None:
                    witness = {"row": i, "point": (Phi @ np.asarray(pC, dtype=float) + np.asarray(pD, dtype=float)).tolist(),
                               "violation_lower_bound": exact.fraction_down(loC + loD - betas[i])}
        else:
            statuses.append("inconclusive")
            margin = -np.inf
            if margin < worst:
                worst, worst_row = margin, i
    detail = {"rows": int(m), "min_margin_lower_bound": float(worst), "worst_row": worst_row}
    if witness is not None:
        detail["witness"] = witness
    if Y is not None:
        contain, cdetail = Y.contains_verified(C)
        detail["contained_in_Y"] = contain
        detail["containment"] = cdetail
        statuses.append(contain)
    if all(s == "pass" for s in statuses):
        return "pass", detail
    if any(s == "fail" for s in statuses):
        return "fail", detail
    return "inconclusive", detail


def interval_powers(A, s):
    """Tightest float enclosures ``[lo_k, hi_k]`` of ``A^k`` for ``k = 0..s``.

    The powers are computed exactly: ``A = M / 2^e`` with an integer matrix ``M`` (every float is
    dyadic), ``A^k = M^k / 2^(k e)`` in integer arithmetic, and each entry is rounded outward to
    the neighbouring floats.  Repeated interval products would also be rigorous, but their
    widths grow like ``rho(|A|)^k`` (wrapping), which for a non-normal ``A`` swamps the decaying
    ``A^k`` within a few dozen steps; exact powers keep every enclosure one ulp wide.
    """
    powers = _ExactPowers(_square(A, "interval_powers A"))
    return [powers.next() for _ in range(s + 1)]


class _ExactPowers:
    """``A^0, A^1, ...`` one at a time, exactly in integers, each returned as float bounds."""

    def __init__(self, A):
        self.n = A.shape[0]
        self.M, self.e = exact.int_matrix(A)
        self.k = -1
        self.P = None

    def next(self):
        n = self.n
        self.k += 1
        if self.k == 0:
            self.P = [[int(i == j) for j in range(n)] for i in range(n)]
            return np.eye(n), np.eye(n)
        M, P = self.M, self.P
        self.P = P = [[sum(M[i][l] * P[l][j] for l in range(n) if M[i][l]) for j in range(n)] for i in range(n)]
        den = 1 << (self.k * self.e)
        lo = np.empty((n, n))
        hi = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                lo[i, j], hi[i, j] = exact.fraction_bounds(Fraction(P[i][j], den))
        return lo, hi


def _w_rows(W, what):
    """Exact rows ``(F_lo, F_hi, g_lo)`` of ``W = {f_i . w <= g_i}`` (float enclosures of the
    exact normals, lower bounds of the exact offsets), with 0 in the interior of W checked
    exactly (every ``g_i > 0``)."""
    if isinstance(W, Zonotope):
        A, rows = W.exact_rows()
        F_lo = np.array([[exact.fraction_down(q) for q in aq] for aq, _ in rows])
        F_hi = np.array([[exact.fraction_up(q) for q in aq] for aq, _ in rows])
        g = [beta for _, beta in rows]
    else:
        A, b = W.halfspaces() if isinstance(W, Box) else (W.A, W.b)
        F_lo = F_hi = A
        g = [Fraction(float(v)) for v in b]
    if not all(q > 0 for q in g):
        i = next(i for i, q in enumerate(g) if not q > 0)
        raise SetError(f"{what}: expected W with the origin in its interior, found a facet "
                       f"(row {i}) with offset {float(g[i]):.6g} <= 0" +
                       (" (W is flat)" if isinstance(W, Zonotope) and W.rank < W.dim else ""))
    return F_lo, F_hi, np.array([exact.fraction_down(q) for q in g])


def _alpha(P, W, rows):
    """Rigorous upper bound of ``alpha°(s) = max_i h_W((A^s)^T f_i) / g_i`` (RKKM05 eq. 11) for an
    enclosure ``P = (lo, hi)`` of ``A^s``."""
    F_lo, F_hi, g_lo = rows
    d_lo, d_hi = rigor.interval_matmul(F_lo, F_hi, P[0], P[1])       # rows f_i^T A^s
    num = np.asarray(W.support_upper_interval(d_lo, d_hi), dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.max(rigor.up(np.maximum(num, 0.0) / g_lo)))


def rpi_alpha(Acl, W, s):
    """``alpha°(s)``, the least ``alpha`` with ``Acl^s W ⊆ alpha W`` (RKKM05 eq. 11), bounded
    from above rigorously (exact facets of W, interval powers of ``Acl``); ``W`` must contain
    the origin in its interior."""
    Acl = _square(Acl, "rpi_alpha Acl")
    check_set(W, "rpi_alpha W", Acl.shape[0])
    _bounded_nonempty(W, "W")
    return _alpha(interval_powers(Acl, s)[-1], W, _w_rows(W, "rpi_alpha"))


def min_rpi_outer(Acl, W, eps, max_s=MAX_MIN_RPI_TERMS, margin=RPI_CONSTRUCTION_MARGIN):
    """Outer epsilon-approximation of the minimal RPI set of ``x+ = Acl x + w``, ``w in W``.

    S. V. Raković, E. C. Kerrigan, K. I. Kouramas, D. Q. Mayne, "Invariant approximations of
    the minimal robust positively invariant set", IEEE TAC 50(3), 2005, pp. 406-410: with
    ``F_s = W ⊕ Acl W ⊕ ... ⊕ Acl^{s-1} W``, ``alpha°(s) = max_i h_W((Acl^s)^T f_i) / g_i``
    (eq. 11, ``W = {f_i^T w <= g_i}`` with ``0`` in its interior) and
    ``M(s) = max_j max(h_{F_s}(e_j), h_{F_s}(-e_j))``, the smallest ``s`` with
    ``alpha°(s) <= eps / (eps + M(s))`` (eq. 13) gives the RPI set
    ``F(alpha, s) = (1 - alpha)^-1 F_s ⊆ F_inf ⊕ B_inf(eps)``.

    What is rigorous: the powers ``Acl^k`` are computed exactly and enclosed to one ulp
    (:func:`interval_powers`); ``alpha`` is an upper bound of ``alpha°(s)`` from the *exact*
    facets of W (exact rows of boxes and H-polytopes, the exact rational facets of a zonotope
    — never a float H-representation), ``M(s)`` an upper bound, and the criterion is checked
    as ``alpha (eps + M) <= eps`` with outward rounding.  The set is scaled by ``(1 + margin)``
    more (still RPI, now with slack for its certificate).  For a Box or Zonotope ``W`` the
    result is a zonotope containing the exact ``(1 + margin) F(alpha, s)`` (interval images of W,
    outward-rounded sums and scaling).  For an H-polytope ``W`` the facet normals of the result
    come from a float hull of vertex sums (hull vertices kept after each sum, so memory stays
    small) and each offset is a rigorous upper bound of the support of ``(1 + margin) F(alpha,
    s)``, so the H-polytope contains it too.  Only the spectral radius check (``< 1``) is a float
    decision.  The result contains an RPI set; whether it is RPI itself is what
    :func:`certify_rpi` checks.

    Returns
    -------
    F : Zonotope (for Box or Zonotope ``W``) or HPolytope
    alpha : float
    s : int
    """
    Acl = _square(Acl, "min_rpi_outer Acl")
    n = Acl.shape[0]
    check_set(W, "min_rpi_outer W", n)
    _bounded_nonempty(W, "W")
    rho = spectral_radius(Acl)
    if not rho < 1.0:
        raise SpectralRadiusError(f"min_rpi_outer: spectral radius of Acl is {rho:.6g}; expected < 1")
    if not (np.isfinite(eps) and eps > 0):
        raise SetError(f"min_rpi_outer: expected a finite eps > 0, got {eps}")
    rows = _w_rows(W, "min_rpi_outer")
    powers = _ExactPowers(Acl)
    P = [powers.next()]
    sum_pos = np.zeros(n)
    sum_neg = np.zeros(n)
    alpha = np.inf
    for s in range(1, max_s + 1):
        lo, hi = P[-1]
        sum_pos = rigor.up(sum_pos + W.support_upper_interval(lo, hi))       # h_W((A^{s-1})^T e_j)
        sum_neg = rigor.up(sum_neg + W.support_upper_interval(-hi, -lo))
        P.append(powers.next())
        alpha = _alpha(P[-1], W, rows)
        M = float(max(sum_pos.max(), sum_neg.max()))
        if alpha < 1.0 and float(rigor.mul_upper(alpha, rigor.add_up(eps, M))) <= eps:
            break
    else:
        raise NonTerminationError(f"min_rpi_outer: no s <= {max_s} meets the epsilon criterion")
    # (1 + margin) (1 - alpha)^-1 F_s is still RPI and has slack margin * h_W in every facet
    # direction, so that its certificate does not hinge on rounding (it stays within
    # eps + margin * M(s) of the minimal RPI set)
    factor = float(rigor.up(rigor.up(1.0 + margin) / rigor.dn(1.0 - alpha)))
    if isinstance(W, (Box, Zonotope)):
        Z = to_zonotope(W)
        Fs = Z
        for k in range(1, s):
            Fs = Fs.minkowski_sum(Z.linear_map_interval(*P[k]))
        return Fs.linear_map_outer(factor * np.eye(n)), alpha, s
    # H-polytope W: normals from a float hull of the vertex sums, rigorous offsets
    Vw = W.vertices()
    acc = Vw
    for k in range(1, s):
        mid = rigor.midpoint_radius(*P[k])[0]
        sums = (acc[:, None, :] + (Vw @ mid.T)[None, :, :]).reshape(-1, n)
        acc = convex_hull_vertices(sums)
    hull = HPolytope.from_vertices(acc)
    normals = hull.A
    total = np.zeros(normals.shape[0])
    for k in range(s):
        d_lo, d_hi = rigor.interval_matmul(normals, normals, *P[k])        # rows a^T A^k
        total = rigor.up(total + W.support_upper_interval(d_lo, d_hi))
    b = rigor.mul_upper(factor, total)
    if not np.all(np.isfinite(b)):
        raise SetError("min_rpi_outer: expected verified support bounds of W, found none (W ill-conditioned)")
    return HPolytope(normals, b), alpha, s
