"""The reach layer's compiled paths (Numba): the validated sub-step, the chain, Ẽ and support values.

* :func:`substep` is :func:`.integrate.apriori_enclosure` followed by the Taylor endpoint of
  ``_endpoint`` (plants without a disturbance ``D``), and :func:`chain` the loop of
  :func:`.chain.chain_lists` around it, transcribed statement for statement on NumPy arrays and
  run through the compiled programs of :mod:`verifiedrmpc.intervals.kernel`: the same
  operations in the same order, so the same doubles (the test-suite checks end boxes, a-priori
  boxes, remainder shares and whole chains bit for bit against the Python step).  Whenever the
  Python step would do anything but return (an evaluation that may leave its domain, a program
  that is not compiled, disjoint boxes, a sub-step), the compiled code says so and the caller
  runs the Python code from there, which then does exactly what it always does.
* :func:`error_zonotopes` gives, per box, the ``M_c`` and residual box of
  :func:`.error_sets.error_set_lists` (the same doubles) as the zonotope of
  :func:`.error_sets.error_sets_batch`; :func:`support_upper` bounds their support values.

The compiled functions are defined here (below the entry points that pack their arguments) and
run the compiled programs and scalar operations of the interval layer; the on-disk cache of
:mod:`verifiedrmpc.intervals.jit` is keyed by this file and every file it imports from, so the
tolerances of :mod:`.tolerances` are read directly.
"""

import math

import numpy as np

from ..intervals import kernel, scalar
from ..intervals.jit import compiled
from ..intervals.kernel import FALLBACK, OK, run_mean_value, run_natural, step_dn, step_up
from ..intervals.rounding import INF
from ..sets.rigor import UNIT_ROUNDOFF
from . import tolerances

__all__ = ["NO_APRIORI", "OK", "FALLBACK", "programs", "substep", "chain", "error_programs",
           "error_zonotopes", "support_upper"]

NO_APRIORI = 2                         # status: no a-priori enclosure in PICARD_ITERATIONS inflations
_TINY = 5e-324
_INF = INF


def programs(model, h):
    """The packed programs of ``F``, ``P(., ., h)`` and the remainder coefficient, or None (a
    plant with a disturbance, the reference backend, a program that is not compiled)."""
    if model.D_lo is not None:                             # checked on every call: no D term compiled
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


@kernel.guarded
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


# ------------------------------------------------------------------------- error sets Ẽ(S)


def error_programs(model):
    """The packed mean-value programs of ``M`` and the Hessians of ``T``, or None."""
    cache = model.__dict__.get("_compiled_error_programs", False)
    if cache is False:
        cache = None
        if kernel.ENABLED and model.backend == "fast":
            M, H = model.M.fn, model.hessians.fn
            mv_M = M._mean_value_box() if M._mv_box is None else M._mv_box
            mv_H = H._mean_value_box() if H._mv_box is None else H._mv_box
            if mv_M is not None and mv_H is not None and mv_M.kernel is not None and mv_H.kernel is not None:
                cache = (mv_M.kernel, mv_H.kernel)
        model.__dict__["_compiled_error_programs"] = cache
    return cache


@kernel.guarded
def error_zonotopes(packed, lo, hi, Elo, Ehi, r_bar):
    """Per box ``S_s`` (rows of ``lo``, ``hi``): ``(centers, Mc, rho)`` of the zonotope
    ``centers_s + Mc_s E + diag(rho_s) [−1, 1]^n ⊇ Ẽ(S_s) ⊕ [−r̄, r̄]`` for a symmetric ``E``, from
    the ``M_c`` and residual box of :func:`.error_sets.error_set_lists` (the same doubles), or
    None (run the NumPy version)."""
    Mp, Hp = packed
    status, centers, Mc, rho = _error_zonotopes(Mp, Hp, lo, hi, Elo, Ehi, r_bar)
    return None if status != OK else (centers, Mc, rho)


@kernel.guarded
def support_upper(Dlo, Dhi, centers, Mc, rE, rho):
    """Upper bounds ``(q, k)`` of the supports of the zonotopes ``centers_s + Mc_s diag(rE) ξ +
    diag(rho_s) η`` (``|ξ|, |η| <= 1``) at the interval directions ``[Dlo, Dhi]``:
    ``h(d) <= d̃ᵀc + Σ_l |d̃ᵀ Mc[:, l]| r_E,l + Σ_i |d̃_i| ρ_i + rad(d)ᵀ(|c| + |Mc| r_E + ρ)``,
    each dot product bounded as in :mod:`verifiedrmpc.sets.rigor`."""
    return _support_upper(np.ascontiguousarray(Dlo, dtype=float), np.ascontiguousarray(Dhi, dtype=float),
                          np.ascontiguousarray(centers, dtype=float), np.ascontiguousarray(Mc, dtype=float),
                          np.ascontiguousarray(rE, dtype=float), np.ascontiguousarray(rho, dtype=float))


_EMPTY = np.empty(0)
_EMPTY2 = np.empty((0, 0))


@kernel.guarded
def chain(packed, factors, h_hi, x, N, omega, previous, Elo, Ehi, Ulo, Uhi, share_limit):
    """The compiled part of the chain (see :func:`_chain`): ``(j, intersected, sets, tubes)`` with
    ``sets`` the ``(lo, hi)`` lists of rows ``0 … j`` (row ``j`` as :func:`_chain` says) and
    ``tubes`` those of ``0 … j−1``."""
    F, P, Rc = packed
    olo, ohi = (_EMPTY, _EMPTY) if omega is None else (np.asarray(omega[0], dtype=float), np.asarray(omega[1], dtype=float))
    if previous is None:
        plo = phi = _EMPTY2
        n_prev = 0
    else:
        plo = np.array([p[0] for p in previous], dtype=float)
        phi = np.array([p[1] for p in previous], dtype=float)
        n_prev = len(previous)
    j, intersected, slo, shi, tlo, thi = _chain(F, P, Rc, np.asarray(x, dtype=float), N, olo, ohi, plo, phi, n_prev,
                                                np.asarray(Elo, dtype=float), np.asarray(Ehi, dtype=float),
                                                np.asarray(Ulo, dtype=float), np.asarray(Uhi, dtype=float),
                                                h_hi, factors[0], factors[1], share_limit)
    rows = min(j, N) + 1
    a, b = slo[:rows].tolist(), shi[:rows].tolist()
    c, d = tlo[:min(j, N)].tolist(), thi[:min(j, N)].tolist()
    return j, intersected, list(zip(a, b)), list(zip(c, d))           # fresh lists of (lo, hi) pairs


# ================================================================== the compiled functions
@compiled
def _natural(F, lo, hi):
    """A packed natural program (:func:`~verifiedrmpc.intervals.kernel.run_natural`) on a box."""
    return run_natural(F[0], F[1], F[2], F[3], lo, hi)


@compiled
def _both(P, lo, hi):
    """A packed mean-value program (:func:`~verifiedrmpc.intervals.kernel.run_mean_value`) on a box."""
    return run_mean_value(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], lo, hi)


@compiled
def _cat(a, b):
    """The concatenation of two 1-D arrays (state box, input box)."""
    out = np.empty(a.shape[0] + b.shape[0])
    out[:a.shape[0]] = a
    out[a.shape[0]:] = b
    return out


@compiled
def _scaled_sum(Slo, Shi, h_hi, flo, fhi):
    """``S + box_scale_time(h_hi, f)`` (reach.boxes), outward."""
    n = Slo.shape[0]
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        d = step_dn(h_hi * flo[i])
        t = 0.0 if not d < 0.0 else d              # min(0.0, d)
        lo[i] = step_dn(Slo[i] + t)
        d = step_up(h_hi * fhi[i])
        t = 0.0 if not d > 0.0 else d              # max(0.0, d)
        hi[i] = step_up(Shi[i] + t)
    return lo, hi


@compiled
def _apriori(F, Slo, Shi, Ulo, Uhi, h_hi):
    """integrate.apriori_enclosure: (status, Nlo, Nhi)."""
    n = Slo.shape[0]
    status, flo, fhi = _natural(F, _cat(Slo, Ulo), _cat(Shi, Uhi))
    if status != OK:
        return FALLBACK, Slo, Shi
    Blo, Bhi = _scaled_sum(Slo, Shi, h_hi, flo, fhi)
    for _ in range(tolerances.PICARD_ITERATIONS):
        for i in range(n):                          # box_inflate with the absolute part
            a = Blo[i]
            b = Bhi[i]
            m = abs(a)
            if abs(b) > m:
                m = abs(b)
            e = tolerances.INFLATION_ABS_REL * m + _TINY
            d = tolerances.INFLATION_REL * (b - a) + e
            Blo[i] = step_dn(a - d)
            Bhi[i] = step_up(b + d)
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
            for _ in range(tolerances.PICARD_TIGHTEN):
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


@compiled
def _substep(F, P, Rc, Slo, Shi, Ulo, Uhi, h_hi, c_lo, c_hi):
    """integrate.apriori_enclosure, then the Taylor endpoint ``P(S, U) + c R(B, U)`` with the
    remainder share of integrate._endpoint: ``(status, Blo, Bhi, end_lo, end_hi, share)``."""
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
        a = rlo[i]                                   # integrate.imul_nonneg(c_lo, c_hi, a, b)
        b = rhi[i]
        ra = step_dn(c_lo * a) if a >= 0 else step_dn(c_hi * a)
        rb = step_up(c_hi * b) if b >= 0 else step_up(c_lo * b)
        x = step_dn(plo[i] + ra)          # box_add
        y = step_up(phi[i] + rb)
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


@compiled
def _linear_term(Mlo, Mhi, Mc, Elo, Ehi, n):
    """error_sets._linear_term with an offset: ``Σ_j (M_ij − Mc_ij) E_j`` per row."""
    out_lo = np.empty(n)
    out_hi = np.empty(n)
    for i in range(n):
        lo = 0.0
        hi = 0.0
        for j in range(n):
            o = Mc[i * n + j]
            a = step_dn(Mlo[i * n + j] - o)
            b = step_up(Mhi[i * n + j] - o)
            if a == 0.0 and b == 0.0:
                continue
            p, q, ok = scalar.mul_stepped(a, b, Elo[j], Ehi[j])
            if not ok:
                return False, out_lo, out_hi
            lo, hi, _ = scalar.add_stepped(lo, hi, p, q)
        out_lo[i] = lo
        out_hi[i] = hi
    return True, out_lo, out_hi


@compiled
def _quadratic_term(Hlo, Hhi, Elo, Ehi, n):
    """error_sets._quadratic_term: ``½ eᵀ H_i e`` per row."""
    out_lo = np.empty(n)
    out_hi = np.empty(n)
    sq_lo = np.empty(n)
    sq_hi = np.empty(n)
    for j in range(n):
        sq_lo[j], sq_hi[j], _ = scalar.sqr(Elo[j], Ehi[j])
    for i in range(n):
        lo = 0.0
        hi = 0.0
        base = i * n * n
        for j in range(n):
            a = Hlo[base + j * n + j]
            b = Hhi[base + j * n + j]
            if not (a == 0.0 and b == 0.0):
                p, q, ok = scalar.mul_stepped(a, b, sq_lo[j], sq_hi[j])
                if not ok:
                    return False, out_lo, out_hi
                lo, hi, _ = scalar.add_stepped(lo, hi, step_dn(0.5 * p), step_up(0.5 * q))
            for l in range(j + 1, n):
                a = Hlo[base + j * n + l]
                b = Hhi[base + j * n + l]
                if a == 0.0 and b == 0.0:
                    continue
                el, eh, ok = scalar.mul_stepped(Elo[j], Ehi[j], Elo[l], Ehi[l])
                if not ok:
                    return False, out_lo, out_hi
                p, q, ok = scalar.mul_stepped(a, b, el, eh)
                if not ok:
                    return False, out_lo, out_hi
                lo, hi, _ = scalar.add_stepped(lo, hi, p, q)
        out_lo[i] = lo
        out_hi[i] = hi
    return True, out_lo, out_hi


@compiled
def _error_residual(Mp, Hp, Slo, Shi, Elo, Ehi):
    """The ``M_c`` and residual box of error_sets.error_set_lists (without r̄): (status, Mc, lo, hi)."""
    n = Slo.shape[0]
    SElo = np.empty(n)
    SEhi = np.empty(n)
    for i in range(n):
        SElo[i] = step_dn(Slo[i] + Elo[i])
        SEhi[i] = step_up(Shi[i] + Ehi[i])
    status, mslo, mshi = _both(Mp, Slo, Shi)
    Mc = np.empty(n * n)
    if status != OK:
        return FALLBACK, Mc, Slo, Shi
    status, mselo, msehi = _both(Mp, SElo, SEhi)
    if status != OK:
        return FALLBACK, Mc, Slo, Shi
    status, hlo, hhi = _both(Hp, SElo, SEhi)
    if status != OK:
        return FALLBACK, Mc, Slo, Shi
    ok, qlo, qhi = _quadratic_term(hlo, hhi, Elo, Ehi, n)
    if not ok:
        return FALLBACK, Mc, Slo, Shi
    for t in range(n * n):
        Mc[t] = mslo[t] + 0.5 * (mshi[t] - mslo[t])
    ok, tlo, thi = _linear_term(mslo, mshi, Mc, Elo, Ehi, n)
    if not ok:
        return FALLBACK, Mc, Slo, Shi
    ok, vlo, vhi = _linear_term(mselo, msehi, Mc, Elo, Ehi, n)
    if not ok:
        return FALLBACK, Mc, Slo, Shi
    rlo = np.empty(n)
    rhi = np.empty(n)
    empty = False
    for i in range(n):
        a = step_dn(tlo[i] + qlo[i])       # box_add(linear, quad)
        b = step_up(thi[i] + qhi[i])
        tlo[i] = a
        thi[i] = b
        rlo[i] = a if not vlo[i] > a else vlo[i]      # box_intersect(taylor, mean value)
        rhi[i] = b if not vhi[i] < b else vhi[i]
        if rlo[i] > rhi[i]:
            empty = True
    if empty:
        return OK, Mc, tlo, thi
    return OK, Mc, rlo, rhi


@compiled
def _error_zonotopes(Mp, Hp, lo, hi, Elo, Ehi, rb):
    """Per box (rows of ``lo``, ``hi``), the zonotope of :func:`error_zonotopes`: ``(status, centers,
    Mc, rho)``."""
    k, n = lo.shape
    centers = np.empty((k, n))
    Mc = np.empty((k, n, n))
    rho = np.empty((k, n))
    for s in range(k):
        status, mc, rlo, rhi = _error_residual(Mp, Hp, lo[s], hi[s], Elo, Ehi)
        if status != OK:
            return FALLBACK, centers, Mc, rho
        for i in range(n):
            a = step_dn(rlo[i] - rb[i])
            b = step_up(rhi[i] + rb[i])
            mid = a + 0.5 * (b - a)
            d = b - mid
            if mid - a > d:
                d = mid - a
            centers[s, i] = mid
            rho[s, i] = step_up(d)
            for j in range(n):
                Mc[s, i, j] = mc[i * n + j]
    return OK, centers, Mc, rho


@compiled
def _support_upper(Dlo, Dhi, centers, Mc, rE, rho):
    """The support bounds of :func:`support_upper`, each dot product bounded as in sets.rigor
    (computed sum plus ``c_n`` times the sum of magnitudes plus the underflow slack, rounded up)."""
    q, n = Dlo.shape
    k = centers.shape[0]
    out = np.empty((q, k))
    Dm = np.empty(n)
    Dr = np.empty(n)
    bound = np.empty((k, n))
    c_n = 2.0 * (n + 2) * UNIT_ROUNDOFF                            # the dot-product bound of sets.rigor
    slack = (n + 1) * _TINY
    for s in range(k):                                   # |c| + |Mc| r_E + ρ, rounded up
        for i in range(n):
            t = 0.0
            for l in range(n):
                t = step_up(t + step_up(abs(Mc[s, i, l]) * rE[l]))
            bound[s, i] = step_up(step_up(abs(centers[s, i]) + t) + rho[s, i])
    for p in range(q):
        wide = False
        for i in range(n):
            m = Dlo[p, i] + 0.5 * (Dhi[p, i] - Dlo[p, i])
            r = Dhi[p, i] - m
            if m - Dlo[p, i] > r:
                r = m - Dlo[p, i]
            Dm[i] = m
            if r != 0.0:                                 # r = 0 only for Dlo = m = Dhi exactly
                Dr[i] = step_up(r)
                wide = True
            else:
                Dr[i] = 0.0
        for s in range(k):
            # each bound: computed sum + up(c_n Σ|terms|) + (n + 1) 2^-1074, rounded up
            sc = 0.0
            ac = 0.0
            sr = 0.0
            ar = 0.0
            sw = 0.0
            aw = 0.0
            for i in range(n):
                t = Dm[i] * centers[s, i]
                sc += t
                ac += abs(t)
                t = abs(Dm[i]) * rho[s, i]
                sr += t
                ar += t
                if wide:
                    t = Dr[i] * bound[s, i]
                    sw += t
                    aw += t
            sg = 0.0
            ag = 0.0
            for l in range(n):
                sl = 0.0
                al = 0.0
                for i in range(n):
                    t = Dm[i] * Mc[s, i, l]
                    sl += t
                    al += abs(t)
                mag = step_up(abs(sl) + step_up(step_up(c_n * al) + slack))
                t = mag * rE[l]
                sg += t
                ag += t
            total = 0.0
            for v, a in ((sc, ac), (sg, ag), (sr, ar), (sw, aw)):
                b = step_up(v + step_up(step_up(c_n * a) + slack))
                total = step_up(total + b)
            if not math.isfinite(total):
                total = _INF
            out[p, s] = total
    return out


@compiled
def _chain(F, P, Rc, x, N, omega_lo, omega_hi, prev_lo, prev_hi, n_prev, Elo, Ehi, Ulo, Uhi, h_hi, c_lo, c_hi,
           share_limit):
    """reach.chain.chain_lists (one sub-step per period, no z-form), as far as it gets:
    ``(j, intersected, sets_lo, sets_hi, tubes_lo, tubes_hi)``.  Sets ``0 … j−1`` and tubes
    ``0 … j−1`` are done (``j = N + 1``: all); row ``j`` holds set ``j`` after its intersections
    (``intersected``: the Python chain goes on with its step) or before them (it goes on with
    the intersections, which are empty)."""
    n = x.shape[0]
    sets_lo = np.empty((N + 2, n))
    sets_hi = np.empty((N + 2, n))
    tubes_lo = np.empty((N + 1, n))
    tubes_hi = np.empty((N + 1, n))
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        lo[i] = step_dn(x[i] - Ehi[i])
        hi[i] = step_up(x[i] - Elo[i])
    use_omega = omega_lo.shape[0] == n
    for j in range(N + 1):
        sets_lo[j] = lo
        sets_hi[j] = hi
        for i in range(n):                                    # the intersections (box_intersect)
            a = lo[i]
            b = hi[i]
            if use_omega:
                if omega_lo[i] > a:
                    a = omega_lo[i]
                if omega_hi[i] < b:
                    b = omega_hi[i]
            if j + 1 < n_prev:
                if prev_lo[j + 1, i] > a:
                    a = prev_lo[j + 1, i]
                if prev_hi[j + 1, i] < b:
                    b = prev_hi[j + 1, i]
            if a > b:
                return j, False, sets_lo, sets_hi, tubes_lo, tubes_hi      # empty: Python raises
            lo[i] = a
            hi[i] = b
        sets_lo[j] = lo
        sets_hi[j] = hi
        if j == N:
            break
        status, Blo, Bhi, nlo, nhi, share = _substep(F, P, Rc, lo, hi, Ulo, Uhi, h_hi, c_lo, c_hi)
        if status != OK or share > share_limit:
            return j, True, sets_lo, sets_hi, tubes_lo, tubes_hi          # sub-steps or a failure: Python
        tubes_lo[j] = Blo
        tubes_hi[j] = Bhi
        lo = np.empty(n)
        hi = np.empty(n)
        for i in range(n):                                    # S ⊕ E ⊕ (−E)
            lo[i] = step_dn(step_dn(nlo[i] + Elo[i]) - Ehi[i])
            hi[i] = step_up(step_up(nhi[i] + Ehi[i]) - Elo[i])
    return N + 1, True, sets_lo, sets_hi, tubes_lo, tubes_hi
