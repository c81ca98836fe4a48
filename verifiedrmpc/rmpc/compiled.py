"""The rigorous plan check of :mod:`.plan`, compiled (Numba): the online step's last proof.

:func:`check_plan_compiled` proves the same claim as :func:`.plan.check_plan` -- the exact plan
satisfies the exact tightened rows -- by plain interval arithmetic: every product of the exact
prediction ``z̄ = Pz ẑ + Pv v`` (enclosed matrices, float ẑ and v) and of the terminal rows is
the outward-rounded interval product of :mod:`verifiedrmpc.intervals.kernel`, every sum is
rounded outward, every slack rounded down.  (The NumPy version bounds the same sums through
the dot-product error bound of :mod:`verifiedrmpc.sets.rigor`; the two bounds differ in the
last bits, both enclose the exact values.)
"""

import numpy as np

from ..intervals import kernel
from ..intervals.kernel import _dn, _up, k_mul

__all__ = ["check_plan_compiled"]

_jit = kernel._jit
_INF = np.inf


@_jit
def _row_enclosure(Mlo, Mhi, r, xlo, xhi):
    """Enclosure of row ``r`` of the interval matrix times the interval vector; ok False on NaN."""
    lo = 0.0
    hi = 0.0
    for j in range(xlo.shape[0]):
        a = Mlo[r, j]
        b = Mhi[r, j]
        if a == 0.0 and b == 0.0:
            continue
        pl, ph, ok = k_mul(a, b, xlo[j], xhi[j])
        if not ok:
            return 0.0, 0.0, False
        lo = _dn(lo + pl)
        hi = _up(hi + ph)
    return lo, hi, True


@_jit
def _check(Pz_lo, Pz_hi, Pv_lo, Pv_hi, n, z, v, g_state, v_lo, v_hi, A_P, b_P):
    steps, m = v.shape
    N = steps - 1
    vv = v.copy().reshape(-1)
    rows = (N + 2) * n
    lo = np.empty(rows)
    hi = np.empty(rows)
    for r in range(rows):
        a, b, ok = _row_enclosure(Pz_lo, Pz_hi, r, z, z)
        if not ok:
            return False, -_INF, 3, 0, 0
        c, d, ok = _row_enclosure(Pv_lo, Pv_hi, r, vv, vv)
        if not ok:
            return False, -_INF, 3, 0, 0
        lo[r] = _dn(a + c)
        hi[r] = _up(b + d)
    good = True
    worst = _INF
    kind, w0, w1 = 0, 0, 0
    for j in range(N + 1):                               # state rows [I; -I] z_j <= g_j
        for i in range(2 * n):
            ub = hi[j * n + i] if i < n else -lo[j * n + i - n]
            s = _dn(g_state[j, i] - ub)
            if not s >= 0.0:
                good = False
            if s < worst or (j == 0 and i == 0):
                worst, kind, w0, w1 = s, 0, j, i
    for j in range(N):                                   # input rows
        for i in range(m):
            s = _dn(v_hi[j, i] - v[j, i])
            t = _dn(v[j, i] - v_lo[j, i])
            if t < s:
                s = t
            if not s >= 0.0:
                good = False
            if s < worst:
                worst, kind, w0, w1 = s, 1, j, i
    plo = np.empty(n + m)                                # terminal rows on (z_{N+1}, v_N)
    phi = np.empty(n + m)
    for i in range(n):
        plo[i] = lo[(N + 1) * n + i]
        phi[i] = hi[(N + 1) * n + i]
    for i in range(m):
        plo[n + i] = v[N, i]
        phi[n + i] = v[N, i]
    for r in range(A_P.shape[0]):
        a, b, ok = _row_enclosure(A_P, A_P, r, plo, phi)
        if not ok:
            return False, -_INF, 3, 0, 0
        s = _dn(b_P[r] - b)
        if not s >= 0.0:
            good = False
        if s < worst:
            worst, kind, w0, w1 = s, 2, r, 0
    return good, worst, kind, w0, w1


def check_plan_compiled(data, z, v, g_state, v_lo, v_hi, A_P, b_P):
    """``(ok, min_slack, worst)`` as :func:`.plan.check_plan` for a point ``ẑ``."""
    c = np.ascontiguousarray
    ok, worst, kind, a, b = _check(data.Pz_lo, data.Pz_hi, data.Pv_lo, data.Pv_hi, data.n, c(z, dtype=float),
                                   c(v, dtype=float), c(g_state, dtype=float), c(v_lo, dtype=float),
                                   c(v_hi, dtype=float), c(A_P, dtype=float), c(b_P, dtype=float))
    where = (("state", a, b), ("input", a, b), ("terminal", a), ("not finite",))[kind]
    return bool(ok), float(worst), where
