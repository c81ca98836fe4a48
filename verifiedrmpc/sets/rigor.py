"""Outward-rounded linear algebra for certificates: enclosures of sums, products, ``A @ x`` and
products of interval matrices.

What it rests on: IEEE binary64 in round-to-nearest with unit roundoff ``u = 2^-53``.  For a
sum or dot product of ``n`` terms computed in *any* order (BLAS blocking, FMA or not), the
classical bound ``|fl(sum) - sum| <= gamma_n sum|t_i|`` with ``gamma_n = n u / (1 - n u)``
holds (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM 2002, §3.1).
A sum of floats has no underflow term (an addition whose result is subnormal is exact); a dot
product adds at most ``n 2^-1074`` for products that underflow.  The helpers bound ``sum|t_i|``
from its computed value, use the factor ``c_n = 2 (n + 2) u`` (which dominates
``gamma_n (1 + gamma_n) / (1 - gamma_n)`` for ``n u < 1/4``), and step every result outward
through :mod:`verifiedrmpc.intervals.rounding`, the package's one place of directed rounding.
Where every term is exactly zero the result is exactly zero (no step): a flat set keeps a zero
width in its flat directions.
"""

import numpy as np

from ..intervals.rounding import down_array, up_array

__all__ = ["dn", "up", "sum_enclosure", "matvec_enclosure", "abs_upper", "mul_upper",
           "nonneg_sum_upper", "UNIT_ROUNDOFF", "abs_lower", "mul_lower", "interval_matmul",
           "midpoint_radius", "two_sum", "two_product", "row_norms", "mul_lower_tight", "mul_upper_tight",
           "add_down", "add_up", "sub_down", "sub_up"]

UNIT_ROUNDOFF = 2.0 ** -53
_TINY = 5e-324

#: One step toward -inf / +inf, elementwise (the helpers of :mod:`verifiedrmpc.intervals.rounding`).
dn = down_array
up = up_array


def _factor(n):
    if n * UNIT_ROUNDOFF >= 0.25:
        raise ValueError(f"sum of {n} terms too long for the error bound")
    return 2.0 * (n + 2) * UNIT_ROUNDOFF


def _enclose(s, abs_sum, n, underflow, exact_zero):
    """Enclosure of an exact sum of n terms from its computed value ``s`` and the computed sum of
    the terms' magnitudes (see the module docstring); ``exact_zero`` marks entries whose terms
    are all exactly zero."""
    with np.errstate(over="ignore", invalid="ignore"):
        err = up(_factor(n) * abs_sum)
        if underflow:
            err = up(err + (n + 1) * _TINY)
        lo = dn(s - err)
        hi = up(s + err)
        if np.any(exact_zero):
            lo = np.where(exact_zero, 0.0, lo)
            hi = np.where(exact_zero, 0.0, hi)
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(err))):
            bad = ~np.isfinite(s) | ~np.isfinite(err)
            lo = np.where(bad, -np.inf, lo)
            hi = np.where(bad, np.inf, hi)
    return lo, hi


def sum_enclosure(T, axis=-1):
    """``(lo, hi)`` with ``lo <= sum(T, axis) <= hi`` for the exact sum of the float array T."""
    T = np.asarray(T, dtype=float)
    n = T.shape[axis] if T.ndim else 1
    with np.errstate(over="ignore", invalid="ignore"):
        abs_sum = np.sum(np.abs(T), axis=axis)
        return _enclose(np.sum(T, axis=axis), abs_sum, n, underflow=False, exact_zero=abs_sum == 0)


def nonneg_sum_upper(T, axis=-1):
    """Upper bound of the exact sum of a float array of non-negative terms."""
    return sum_enclosure(T, axis)[1]


def matvec_enclosure(A, X):
    """``(lo, hi)`` enclosing the exact ``A @ X`` (``X`` a vector or a matrix of columns)."""
    A = np.asarray(A, dtype=float)
    X = np.asarray(X, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        abs_sum = np.abs(A) @ np.abs(X)
        zero = abs_sum == 0
        if np.any(zero):
            # exactly zero only where no product of two nonzeros occurs (a product may underflow)
            zero = zero & (((A != 0).astype(float) @ (X != 0).astype(float)) == 0)
        return _enclose(A @ X, abs_sum, A.shape[-1], underflow=True, exact_zero=zero)


def abs_upper(lo, hi):
    """Upper bound of |t| for t in [lo, hi]."""
    return np.maximum(np.abs(lo), np.abs(hi))


def abs_lower(lo, hi):
    """Lower bound of |t| for t in [lo, hi]."""
    return np.where(lo >= 0, lo, np.where(hi <= 0, -hi, 0.0))


_SPLIT = 134217729.0            # 2^27 + 1 (Veltkamp splitting of a double into two halves)
_SPLIT_MAX = 2.0 ** 995         # beyond this the splitting may overflow
_ERROR_MIN = 2.0 ** -969        # below this the product's error may not be representable


def two_product(a, b):
    """``(p, e)`` with ``p = fl(a b)`` and ``p + e = a b`` exactly (Dekker's TwoProduct with
    Veltkamp splitting, T. J. Dekker, "A floating-point technique for extending the available
    precision", Numer. Math. 18, 1971); ``e`` is NaN where the split could overflow or the error
    could underflow (then the product is treated as inexact)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        p = a * b
        t = _SPLIT * a
        ah = t - (t - a)
        al = a - ah
        t = _SPLIT * b
        bh = t - (t - b)
        bl = b - bh
        e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    valid = np.isfinite(p) & (np.abs(a) < _SPLIT_MAX) & (np.abs(b) < _SPLIT_MAX) & (np.abs(p) >= _ERROR_MIN)
    return p, np.where(valid, e, np.nan)


def mul_lower(a, b):
    """Lower bound of the exact elementwise product of floats a and b (exact when a factor is 0)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.where((a == 0) | (b == 0), 0.0, dn(a * b))


def mul_upper(a, b):
    """Upper bound of the exact elementwise product of floats a and b (exact when a factor is 0)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.where((a == 0) | (b == 0), 0.0, up(a * b))


def mul_lower_tight(a, b):
    """Lower bound of the exact product, with no step where the product is exact (a power of
    two, short mantissas: decided by :func:`two_product`); slower than :func:`mul_lower`."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    p, e = two_product(a, b)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.where((a == 0) | (b == 0), 0.0, np.where(e >= 0, p, dn(p)))


def mul_upper_tight(a, b):
    """Upper bound of the exact product, with no step where the product is exact."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    p, e = two_product(a, b)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.where((a == 0) | (b == 0), 0.0, np.where(e <= 0, p, up(p)))


def row_norms(M):
    """Euclidean norms of the rows of M without overflow or underflow (scaled by each row's
    largest magnitude first)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    m = np.abs(M).max(axis=1) if M.shape[1] else np.zeros(M.shape[0])
    safe = np.where(m > 0, m, 1.0)
    return m * np.sqrt(((M / safe[:, None]) ** 2).sum(axis=1))


def midpoint_radius(lo, hi):
    """Float ``(mid, rad)`` with ``[lo, hi]`` inside ``[mid - rad, mid + rad]`` elementwise."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        mid = np.where(lo == hi, lo, 0.5 * lo + 0.5 * hi)
        rad = np.maximum(up(hi - mid), up(mid - lo))
    return mid, np.where(lo == hi, 0.0, np.maximum(rad, 0.0))


def interval_matmul(A_lo, A_hi, B_lo, B_hi):
    """``(lo, hi)`` enclosing every product ``A @ B`` with ``A`` in ``[A_lo, A_hi]`` and ``B`` in
    ``[B_lo, B_hi]`` (elementwise intervals; matrices or a matrix and a vector).

    Midpoint-radius form (S. M. Rump, "Fast and parallel interval arithmetic", BIT 39, 1999):
    ``A B`` lies in ``Am Bm ± (|Am| Br + Ar (|Bm| + Br))``, with ``Am Bm`` and the radius term
    bounded by :func:`matvec_enclosure`.
    """
    Am, Ar = midpoint_radius(A_lo, A_hi)
    Bm, Br = midpoint_radius(B_lo, B_hi)
    lo, hi = matvec_enclosure(Am, Bm)
    rad = matvec_enclosure(np.abs(Am), Br)[1]
    rad = up(rad + matvec_enclosure(Ar, up(np.abs(Bm) + Br))[1])
    with np.errstate(over="ignore", invalid="ignore"):
        return dn(lo - rad), up(hi + rad)


def two_sum(a, b):
    """``(s, e)`` with ``s = fl(a + b)`` and ``s + e = a + b`` exactly (Knuth's TwoSum, valid in
    round-to-nearest without overflow); ``e`` is NaN where ``s`` overflowed."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        s = a + b
        bb = s - a
        e = (a - (s - bb)) + (b - bb)
    return s, np.where(np.isfinite(s), e, np.nan)


def add_down(a, b):
    """Largest float ``<= a + b`` (no step when the sum is exact)."""
    s, e = two_sum(a, b)
    return np.where(e >= 0, s, np.where(e < 0, dn(s), np.where(s > 0, np.finfo(float).max, -np.inf)))


def add_up(a, b):
    """Smallest float ``>= a + b`` (no step when the sum is exact)."""
    s, e = two_sum(a, b)
    return np.where(e <= 0, s, np.where(e > 0, up(s), np.where(s < 0, -np.finfo(float).max, np.inf)))


def sub_down(a, b):
    """Largest float ``<= a - b``."""
    return add_down(a, -np.asarray(b, dtype=float))


def sub_up(a, b):
    """Smallest float ``>= a - b``."""
    return add_up(a, -np.asarray(b, dtype=float))
