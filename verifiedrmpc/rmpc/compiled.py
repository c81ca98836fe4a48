"""The rigorous plan check of :mod:`.plan`, compiled (Numba): the online step's last proof.

:func:`check_plan_compiled` proves the same claim as :func:`.plan.check_plan` -- the exact plan
satisfies the exact tightened rows -- by plain interval arithmetic: every product of the exact
prediction ``z̄ = Pz ẑ + Pv v`` (enclosed matrices, float ẑ and v) and of the terminal rows is
the outward-rounded interval product of :mod:`verifiedrmpc.intervals.scalar`, every sum is
rounded outward, every slack rounded down.  (The NumPy version bounds the same sums through
the dot-product error bound of :mod:`verifiedrmpc.sets.rigor`; the two bounds differ in the
last bits, both enclose the exact values.)
"""

import math

import numpy as np

from ..intervals import scalar
from ..intervals.jit import compiled
from ..intervals.kernel import guarded, step_dn, step_up
from ..intervals.rounding import INF as _INF

__all__ = ["check_plan_compiled", "prediction_rows_compiled"]


@guarded
def check_plan_compiled(data, z, v, g_state, v_lo, v_hi, A_P, b_P):
    """``(ok, min_slack, worst)`` as :func:`.plan.check_plan` for a point ``ẑ``."""
    c = np.ascontiguousarray
    ok, worst, kind, a, b = _check_plan(data.Pz_lo, data.Pz_hi, data.Pv_lo, data.Pv_hi, data.n, c(z, dtype=float),
                                   c(v, dtype=float), c(g_state, dtype=float), c(v_lo, dtype=float),
                                   c(v_hi, dtype=float), c(A_P, dtype=float), c(b_P, dtype=float))
    where = (("state", a, b), ("input", a, b), ("terminal", a), ("not finite",))[kind]
    return bool(ok), float(worst), where


@guarded
def prediction_rows_compiled(pred, z, v, r0, r1):
    """``(lo, hi)`` enclosing rows ``r0 … r1−1`` of the exact prediction ``Pz z + Pv v`` of ``pred``
    at the points ``z``, ``v``; ``(None, None)`` for a non-finite point (None: the compiled code is
    off)."""
    c = np.ascontiguousarray
    lo, hi, ok = _prediction_rows(pred.Pz_lo, pred.Pz_hi, pred.Pv_lo, pred.Pv_hi, c(z, dtype=float),
                                  c(np.asarray(v, dtype=float).reshape(-1)), int(r0), int(r1))
    return (lo, hi) if ok else (None, None)


# ---------------------------------------------------------------- the compiled functions
@compiled
def _row_enclosure(Mlo, Mhi, r, xlo, xhi):
    """Enclosure of row ``r`` of the interval matrix times the interval vector; ok False on NaN."""
    lo = 0.0
    hi = 0.0
    for j in range(xlo.shape[0]):
        a = Mlo[r, j]
        b = Mhi[r, j]
        if a == 0.0 and b == 0.0:
            continue
        pl, ph, ok = scalar.mul(a, b, xlo[j], xhi[j])
        if not ok:
            return 0.0, 0.0, False
        lo = step_dn(lo + pl)
        hi = step_up(hi + ph)
    return lo, hi, True


@compiled
def _prediction_rows(Pz_lo, Pz_hi, Pv_lo, Pv_hi, z, v, r0, r1):
    """Enclosures ``(lo, hi, ok)`` of rows ``r0 … r1−1`` of the exact stacked prediction
    ``Pz z + Pv v`` at the points ``z``, ``v`` (flat); ok False on NaN or an infinity."""
    lo = np.empty(r1 - r0)
    hi = np.empty(r1 - r0)
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return lo, hi, False
    for i in range(z.shape[0]):
        if not math.isfinite(z[i]):
            return lo, hi, False
    for r in range(r0, r1):
        a, b, ok = _row_enclosure(Pz_lo, Pz_hi, r, z, z)
        if not ok:
            return lo, hi, False
        c, d, ok = _row_enclosure(Pv_lo, Pv_hi, r, v, v)
        if not ok:
            return lo, hi, False
        lo[r - r0] = step_dn(a + c)
        hi[r - r0] = step_up(b + d)
    return lo, hi, True


@compiled
def _check_plan(Pz_lo, Pz_hi, Pv_lo, Pv_hi, n, z, v, g_state, v_lo, v_hi, A_P, b_P):
    """The plan check of :func:`check_plan_compiled`: ``(ok, min_slack, kind, w0, w1)``, ``kind`` 0 state,
    1 input, 2 terminal, 3 not finite; every product and sum outward, every slack rounded down."""
    steps, m = v.shape
    N = steps - 1
    vv = v.copy().reshape(-1)
    # a plan and a state that are not real vectors prove nothing (a zero coefficient would skip
    # a NaN or an infinity below, so they are refused here)
    for i in range(vv.shape[0]):
        if not math.isfinite(vv[i]):
            return False, -_INF, 3, 0, 0
    for i in range(z.shape[0]):
        if not math.isfinite(z[i]):
            return False, -_INF, 3, 0, 0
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
        lo[r] = step_dn(a + c)
        hi[r] = step_up(b + d)
    good = True
    worst = _INF
    kind, w0, w1 = 0, 0, 0
    for j in range(N + 1):                               # state rows [I; -I] z_j <= g_j
        for i in range(2 * n):
            ub = hi[j * n + i] if i < n else -lo[j * n + i - n]
            s = step_dn(g_state[j, i] - ub)
            if not s >= 0.0:
                good = False
            if s != s:
                s = -_INF
            if s < worst or (j == 0 and i == 0):
                worst, kind, w0, w1 = s, 0, j, i
    for j in range(N):                                   # input rows
        for i in range(m):
            s = step_dn(v_hi[j, i] - v[j, i])
            t = step_dn(v[j, i] - v_lo[j, i])
            if not (s >= 0.0 and t >= 0.0):              # (a NaN bound fails here)
                good = False
            if t < s or t != t:
                s = t
            if s != s:
                s = -_INF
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
        s = step_dn(b_P[r] - b)
        if not s >= 0.0:
            good = False
        if s != s:
            s = -_INF
        if s < worst:
            worst, kind, w0, w1 = s, 2, r, 0
    return good, worst, kind, w0, w1
