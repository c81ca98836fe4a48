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

The compiled functions themselves live in :mod:`verifiedrmpc.intervals.kernel` (one source
file, see there); this module packs the programs and arrays they take.
"""

import numpy as np

from ..intervals import kernel
from ..intervals.kernel import (FALLBACK, NO_APRIORI, OK, _chain, _error_zonotopes, _substep,  # noqa: F401
                                _support_upper)
from . import tolerances

__all__ = ["NO_APRIORI", "OK", "FALLBACK", "TOLERANCES_MATCH", "programs", "substep", "chain", "error_programs",
           "error_zonotopes", "support_upper"]

#: The a-priori search's tolerances as compiled (written out in the kernel: Numba freezes the
#: globals of a cached function) equal those of :mod:`.tolerances`; else nothing is compiled.
TOLERANCES_MATCH = (kernel.INFLATION_REL == tolerances.INFLATION_REL
                    and kernel.INFLATION_ABS_REL == tolerances.INFLATION_ABS_REL
                    and kernel.PICARD_ITERATIONS == tolerances.PICARD_ITERATIONS
                    and kernel.PICARD_TIGHTEN == tolerances.PICARD_TIGHTEN)


def programs(model, h):
    """The packed programs of ``F``, ``P(., ., h)`` and the remainder coefficient, or None (a
    plant with a disturbance, the reference backend, a program that is not compiled)."""
    if model.D_lo is not None or not TOLERANCES_MATCH:     # checked on every call: no D term compiled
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
