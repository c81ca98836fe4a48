"""Exact rational matrices for the tightening, and their outward float enclosures.

The discrete matrices ``A``, ``B`` are exact rationals (``A_c`` is nilpotent) and the gain
``K`` is a float, hence an exact rational too; the transition matrices ``L_i = (A + BK)^i``, the
constraint directions ``L_iᵀ F_rᵀ`` and ``D_N`` are therefore computed exactly (Fractions) and
only then enclosed by float intervals ``[lo, hi]``.  A set's support at an interval direction is
bounded by :func:`support_upper_interval`, so no float product of matrices ever enters a
tightening unaccounted for.
"""

from fractions import Fraction

import numpy as np

from ..intervals.rounding import fraction_enclosure
from ..sets import rigor

__all__ = ["to_fractions", "fmatmul", "fpower_list", "enclose", "support_upper_interval",
           "abs_bound", "interval_map_outer"]


def to_fractions(M):
    """A 2-D object array of Fractions from a SymPy Matrix, a float array or nested lists."""
    if hasattr(M, "tolist") and not isinstance(M, np.ndarray):
        rows = M.tolist()
    else:
        rows = np.asarray(M).tolist() if isinstance(M, np.ndarray) else M
    out = np.empty((len(rows), len(rows[0]) if rows else 0), dtype=object)
    for i, row in enumerate(rows):
        for j, v in enumerate(row):
            out[i, j] = _fraction(v)
    return out


def _fraction(v):
    if isinstance(v, Fraction):
        return v
    if isinstance(v, (int, np.integer)):
        return Fraction(int(v))
    if isinstance(v, (float, np.floating)):
        return Fraction(float(v))
    if hasattr(v, "p") and hasattr(v, "q"):            # SymPy Rational
        return Fraction(int(v.p), int(v.q))
    raise TypeError(f"expected a rational or a float, found {type(v).__name__} {v}")


def fmatmul(A, B):
    """Exact product of two object arrays of Fractions."""
    return np.dot(A, B)


def fpower_list(M, count):
    """``[I, M, M², …, M^count]`` exactly."""
    n = M.shape[0]
    eye = np.empty((n, n), dtype=object)
    for i in range(n):
        for j in range(n):
            eye[i, j] = Fraction(int(i == j))
    out = [eye]
    for _ in range(count):
        out.append(fmatmul(M, out[-1]))
    return out


def enclose(M):
    """``(lo, hi)`` float arrays with ``lo <= M <= hi`` entrywise (the tightest doubles)."""
    M = np.asarray(M, dtype=object)
    lo = np.empty(M.shape)
    hi = np.empty(M.shape)
    for idx, v in np.ndenumerate(M):
        lo[idx], hi[idx] = fraction_enclosure(v)
    return lo, hi


def abs_bound(S):
    """Rigorous ``b`` with ``|x_i| <= b_i`` on the set ``S`` (from its support bounds)."""
    n = S.dim
    eye = np.eye(n)
    return np.maximum(np.abs(np.asarray(S.support_upper(eye), dtype=float)),
                      np.abs(np.asarray(S.support_upper(-eye), dtype=float)))


def support_upper_interval(S, Dlo, Dhi, bound=None):
    """Rigorous upper bounds of ``max_{d ∈ [Dlo_k, Dhi_k]} h_S(d)`` for each row k.

    ``h_S(d) <= h_S(d_mid) + |d - d_mid|ᵀ |x|max`` with ``|x| <= bound`` on S (:func:`abs_bound`
    unless given).
    """
    Dlo = np.atleast_2d(np.asarray(Dlo, dtype=float))
    Dhi = np.atleast_2d(np.asarray(Dhi, dtype=float))
    mid = Dlo + 0.5 * (Dhi - Dlo)
    rad = rigor.up(np.maximum(Dhi - mid, mid - Dlo))
    base = np.asarray(S.support_upper(mid), dtype=float).reshape(-1)
    if not np.any(rad):
        return base
    b = abs_bound(S) if bound is None else bound
    spread = rigor.matvec_enclosure(rad, b)[1]
    return rigor.up(base + spread)


def interval_map_outer(Z, Mlo, Mhi):
    """A zonotope containing ``{M x : M ∈ [Mlo, Mhi], x ∈ Z}`` for a zonotope Z (outward)."""
    from ..sets import Zonotope
    Mlo = np.asarray(Mlo, dtype=float)
    Mhi = np.asarray(Mhi, dtype=float)
    mid = Mlo + 0.5 * (Mhi - Mlo)
    rad = rigor.up(np.maximum(Mhi - mid, mid - Mlo))
    image = Z.linear_map_outer(mid)
    if not np.any(rad):
        return image
    spread = rigor.matvec_enclosure(rad, abs_bound(Z))[1]
    return Zonotope(image.center, np.hstack([image.generators, np.diag(spread)]))
