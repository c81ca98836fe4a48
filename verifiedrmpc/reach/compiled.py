"""One validated sub-step of :mod:`.integrate`, compiled (Numba): a-priori box and Taylor endpoint.

:func:`substep` is :func:`.integrate.apriori_enclosure` followed by the Taylor endpoint of
``_endpoint`` (plants without a disturbance ``D``), transcribed statement for statement on
NumPy arrays and run through the compiled programs of :mod:`verifiedrmpc.intervals.kernel`:
the same operations in the same order, so the same doubles (the test-suite checks the end box,
the a-priori box and the remainder share bit for bit against the Python step).  Whenever the
Python step would do anything but return (an evaluation that may leave its domain, a program
that is not compiled, disjoint Taylor and a-priori boxes), :func:`substep` says so and the
caller runs the Python step, which then does exactly what it always does.
"""

import math

import numpy as np

from ..intervals import kernel
from ..intervals.kernel import FALLBACK, OK, run_mean_value, run_natural
from .tolerances import INFLATION_ABS_REL, INFLATION_REL, PICARD_ITERATIONS, PICARD_TIGHTEN

__all__ = ["NO_APRIORI", "substep", "programs"]

#: Status of :func:`substep`: no a-priori enclosure in ``PICARD_ITERATIONS`` inflations.
NO_APRIORI = 2
_TINY = 5e-324
_INF = math.inf

_jit = kernel._jit


@_jit
def _natural(F, lo, hi):
    return run_natural(F[0], F[1], F[2], F[3], lo, hi)


@_jit
def _both(P, lo, hi):
    return run_mean_value(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], lo, hi)


@_jit
def _cat(a, b):
    out = np.empty(a.shape[0] + b.shape[0])
    out[:a.shape[0]] = a
    out[a.shape[0]:] = b
    return out


@_jit
def _scaled_sum(Slo, Shi, h_hi, flo, fhi):
    """``S + box_scale_time(h_hi, f)`` (reach.boxes), outward."""
    n = Slo.shape[0]
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        d = np.nextafter(h_hi * flo[i], -_INF)
        t = 0.0 if not d < 0.0 else d              # min(0.0, d)
        lo[i] = np.nextafter(Slo[i] + t, -_INF)
        d = np.nextafter(h_hi * fhi[i], _INF)
        t = 0.0 if not d > 0.0 else d              # max(0.0, d)
        hi[i] = np.nextafter(Shi[i] + t, _INF)
    return lo, hi


@_jit
def _apriori(F, Slo, Shi, Ulo, Uhi, h_hi):
    """integrate.apriori_enclosure: (status, Nlo, Nhi)."""
    n = Slo.shape[0]
    status, flo, fhi = _natural(F, _cat(Slo, Ulo), _cat(Shi, Uhi))
    if status != OK:
        return FALLBACK, Slo, Shi
    Blo, Bhi = _scaled_sum(Slo, Shi, h_hi, flo, fhi)
    for _ in range(PICARD_ITERATIONS):
        for i in range(n):                          # box_inflate with the absolute part
            a = Blo[i]
            b = Bhi[i]
            m = abs(a)
            if abs(b) > m:
                m = abs(b)
            e = INFLATION_ABS_REL * m + _TINY
            d = INFLATION_REL * (b - a) + e
            Blo[i] = np.nextafter(a - d, -_INF)
            Bhi[i] = np.nextafter(b + d, _INF)
        status, flo, fhi = _natural(F, _cat(Blo, Ulo), _cat(Bhi, Uhi))
        if status != OK:
            return FALLBACK, Slo, Shi
        for i in range(flo.shape[0]):
            if not (math.isfinite(flo[i]) and math.isfinite(fhi[i])):
                return NO_APRIORI, Slo, Shi
        Nlo, Nhi = _scaled_sum(Slo, Shi, h_hi, flo, fhi)
        inside = True
        for i in range(n):
            if not (Blo[i] <= Nlo[i] and Bhi[i] >= Nhi[i]):
                inside = False
        if inside:
            for _ in range(PICARD_TIGHTEN):
                status, flo, fhi = _natural(F, _cat(Nlo, Ulo), _cat(Nhi, Uhi))
                if status != OK:
                    return FALLBACK, Slo, Shi
                Tlo, Thi = _scaled_sum(Slo, Shi, h_hi, flo, fhi)
                empty = False
                for i in range(n):                  # box_intersect(N, T)
                    if Tlo[i] > Nlo[i]:
                        Tlo[i] = Tlo[i]
                    else:
                        Tlo[i] = Nlo[i]
                    if Thi[i] < Nhi[i]:
                        Thi[i] = Thi[i]
                    else:
                        Thi[i] = Nhi[i]
                    if Tlo[i] > Thi[i]:
                        empty = True
                if empty:
                    break
                Nlo = Tlo
                Nhi = Thi
            return OK, Nlo, Nhi
        for i in range(n):                          # box_hull(B, N)
            if Nlo[i] < Blo[i]:
                Blo[i] = Nlo[i]
            if Nhi[i] > Bhi[i]:
                Bhi[i] = Nhi[i]
    return NO_APRIORI, Slo, Shi


@_jit
def _substep(F, P, Rc, Slo, Shi, Ulo, Uhi, h_hi, c_lo, c_hi):
    status, Blo, Bhi = _apriori(F, Slo, Shi, Ulo, Uhi, h_hi)
    n = Slo.shape[0]
    if status != OK:
        return status, Blo, Bhi, Slo, Shi, 0.0
    SU_lo = _cat(Slo, Ulo)
    SU_hi = _cat(Shi, Uhi)
    status, plo, phi = _both(P, SU_lo, SU_hi)
    if status != OK:
        return FALLBACK, Blo, Bhi, Slo, Shi, 0.0
    status, rlo, rhi = _natural(Rc, _cat(Blo, Ulo), _cat(Bhi, Uhi))
    if status != OK:
        return FALLBACK, Blo, Bhi, Slo, Shi, 0.0
    lo = np.empty(n)
    hi = np.empty(n)
    share = 0.0
    first = True
    for i in range(n):
        a = rlo[i]                                   # integrate._imul_pos(c_lo, c_hi, a, b)
        b = rhi[i]
        ra = np.nextafter(c_lo * a, -_INF) if a >= 0 else np.nextafter(c_hi * a, -_INF)
        rb = np.nextafter(c_hi * b, _INF) if b >= 0 else np.nextafter(c_lo * b, _INF)
        x = np.nextafter(plo[i] + ra, -_INF)          # box_add
        y = np.nextafter(phi[i] + rb, _INF)
        if Blo[i] > x:                               # box_intersect(., B): max(x, Blo)
            x = Blo[i]
        if Bhi[i] < y:
            y = Bhi[i]
        if x > y:
            return FALLBACK, Blo, Bhi, Slo, Shi, 0.0
        lo[i] = x
        hi[i] = y
        den = y - x                                  # max(d - c, 1e-3 (bh - bl), _TINY)
        t = 1e-3 * (Bhi[i] - Blo[i])
        if t > den:
            den = t
        if _TINY > den:
            den = _TINY
        s = (rb - ra) / den
        if first or s > share:
            share = s
            first = False
    return OK, Blo, Bhi, lo, hi, share


def programs(model, h):
    """The packed programs of ``F``, ``P(., ., h)`` and the remainder coefficient, or None (a
    plant with a disturbance, the reference backend, a program that is not compiled)."""
    if model.D_lo is not None:             # checked on every call: the compiled step has no D term
        return None
    cache = model.__dict__.setdefault("_compiled_programs", {})
    if h not in cache:
        F = model.F.fn
        P = model.taylor_at(h).fn
        Rc = model.remainder_coefficient.fn
        mv = P._mean_value_box() if P._mv_box is None else P._mv_box
        packed = None
        if kernel.ENABLED and model.backend == "fast" and mv is not None:
            if F._box.kernel is not None and mv.kernel is not None and Rc._box.kernel is not None:
                packed = (F._box.kernel, mv.kernel, Rc._box.kernel)
        cache[h] = packed
    return cache[h]


def substep(packed, Slo, Shi, Ulo, Uhi, h_hi, c_lo, c_hi):
    """One sub-step: ``(status, (Blo, Bhi), (end_lo, end_hi), share)`` as float lists.

    ``status`` is :data:`~verifiedrmpc.intervals.kernel.OK`, :data:`NO_APRIORI` (the Python
    a-priori search fails too) or :data:`~verifiedrmpc.intervals.kernel.FALLBACK` (run the Python
    sub-step); ``c_lo, c_hi`` enclose ``h^{k+1}/(k+1)!`` as the Python remainder computes them.
    """
    F, P, Rc = packed
    status, Blo, Bhi, lo, hi, share = _substep(F, P, Rc, np.array(Slo, dtype=float), np.array(Shi, dtype=float),
                                               np.array(Ulo, dtype=float), np.array(Uhi, dtype=float),
                                               h_hi, c_lo, c_hi)
    if status != OK:
        return status, None, None, 0.0
    return OK, (Blo.tolist(), Bhi.tolist()), (lo.tolist(), hi.tolist()), share
