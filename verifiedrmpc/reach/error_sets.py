"""Enclosures of the estimation error in z-space, ``Ẽ(S) ⊇ {T(x+e) − T(x) : x ∈ S, e ∈ E}``
(paper §IV-C, eqs. 16–17, with the Hessian remainder the paper drops in its experiments).

Two sound box forms, intersected:

* Taylor form: ``T(x+e) − T(x) = M(x) e + ½ eᵀ ∇²T(ξ) e`` with ``x ∈ S`` and ``ξ ∈ S ⊕ E``;
* mean-value form: ``T(x+e) − T(x) = M̄ e`` with ``M̄ ∈ M(S ⊕ E)`` (the segment lies in the
  convex box ``S ⊕ E``).

The **zonotope form** keeps the correlation between the components of ``z̃``: with ``M_c`` the
float midpoint of ``M(S)``, the residual ``r(x, e) = T(x+e) − T(x) − M_c e`` lies in both
``(M(S) − M_c) E + ½ eᵀ∇²T(S⊕E) e`` and ``(M(S⊕E) − M_c) E`` — two bounds of the same function,
so in their intersection — and ``Ẽ(S) ⊆ M_c E ⊕ box(r)``: an exact linear image of the box
``E`` (outward-rounded) plus a box.

Every form is widened by ``r̄`` (the bound on the float error of ``ẑ = T(x̂)``) when given; each
contains 0 because ``0 ∈ E`` and the residual vanishes at ``e = 0``.
"""

import numpy as np

from ..intervals import fast
from ..intervals.rounding import down, up, up_array
from ..sets import Box, Zonotope
from .boxes import as_box, box_add, box_intersect
from .tolerances import R_BAR_REL

__all__ = ["error_set", "error_set_lists", "r_bar_bound"]

_mul, _add = fast.s_mul, fast.s_add


def _linear_term(Mlo, Mhi, Elo, Ehi, n, offset=None):
    """``Σ_j (M_ij − offset_ij) E_j`` per row i (interval), outward."""
    out_lo, out_hi = [], []
    for i in range(n):
        lo = hi = 0.0
        for j in range(n):
            a, b = Mlo[i * n + j], Mhi[i * n + j]
            if offset is not None:
                o = offset[i * n + j]
                a, b = down(a - o), up(b - o)
            if a == 0.0 and b == 0.0:
                continue
            p, q = _mul(a, b, Elo[j], Ehi[j])
            lo, hi = _add(lo, hi, p, q)
        out_lo.append(lo)
        out_hi.append(hi)
    return out_lo, out_hi


def _quadratic_term(Hlo, Hhi, Elo, Ehi, n):
    """``½ eᵀ H_i e`` over ``e ∈ E`` and ``H_i`` in the interval Hessian, per row i, outward:
    ``½ Σ_j H_jj e_j² + Σ_{j<l} H_jl e_j e_l``."""
    sq = [fast.s_sqr(Elo[j], Ehi[j]) for j in range(n)]
    out_lo, out_hi = [], []
    for i in range(n):
        lo = hi = 0.0
        base = i * n * n
        for j in range(n):
            a, b = Hlo[base + j * n + j], Hhi[base + j * n + j]
            if not (a == 0.0 and b == 0.0):
                p, q = _mul(a, b, *sq[j])
                lo, hi = _add(lo, hi, down(0.5 * p), up(0.5 * q))     # halving is exact but for subnormals
            for l in range(j + 1, n):
                a, b = Hlo[base + j * n + l], Hhi[base + j * n + l]
                if a == 0.0 and b == 0.0:
                    continue
                el = _mul(Elo[j], Ehi[j], Elo[l], Ehi[l])
                p, q = _mul(a, b, *el)
                lo, hi = _add(lo, hi, p, q)
        out_lo.append(lo)
        out_hi.append(hi)
    return out_lo, out_hi


def error_set_lists(model, Slo, Shi, r_bar=None):
    """Ẽ(S) on float lists: ``(box_lo, box_hi, M_c, res_lo, res_hi)``.

    ``box`` is the box form (Taylor ∩ mean-value), ``M_c`` the row-major float midpoint of
    ``M(S)`` and ``res`` the residual box of the zonotope form ``M_c E ⊕ box(res)``; both are
    widened by ``r_bar``.
    """
    n = model.n
    Elo, Ehi = model.E_lo, model.E_hi
    SElo, SEhi = box_add(Slo, Shi, Elo, Ehi)
    mslo, mshi = model.M.both(Slo, Shi)
    mselo, msehi = model.M.both(SElo, SEhi)
    hlo, hhi = model.hessians.both(SElo, SEhi)
    quad = _quadratic_term(hlo, hhi, Elo, Ehi, n)
    taylor = box_add(*_linear_term(mslo, mshi, Elo, Ehi, n), *quad)
    mean_value = _linear_term(mselo, msehi, Elo, Ehi, n)
    box = box_intersect(*taylor, *mean_value) or taylor      # both contain the true set
    Mc = [a + 0.5 * (b - a) for a, b in zip(mslo, mshi)]
    res_taylor = box_add(*_linear_term(mslo, mshi, Elo, Ehi, n, Mc), *quad)
    res_mv = _linear_term(mselo, msehi, Elo, Ehi, n, Mc)
    res = box_intersect(*res_taylor, *res_mv) or res_taylor
    if r_bar is not None:
        box = box_add(*box, [-r for r in r_bar], list(r_bar))
        res = box_add(*res, [-r for r in r_bar], list(r_bar))
    return box[0], box[1], Mc, res[0], res[1]


def zonotope_of(model, Mc, res_lo, res_hi):
    """The zonotope ``M_c E ⊕ box(res)`` containing the exact set (outward rounding)."""
    n = model.n
    M = np.array(Mc, dtype=float).reshape(n, n)
    lin = Box(model.E_lo, model.E_hi).to_zonotope().linear_map_outer(M)
    G = lin.generators
    k = G.shape[1] - n                       # the last n columns are linear_map_outer's error box
    res_lo = np.asarray(res_lo)
    res_hi = np.asarray(res_hi)
    res_mid = res_lo + 0.5 * (res_hi - res_lo)
    center = lin.center + res_mid
    err = np.diag(G[:, k:]) if k >= 0 else np.zeros(n)
    rad = np.maximum(res_hi - res_mid, res_mid - res_lo)
    # rounding of the centre sum: at most one half-ulp of the result, covered by one ulp
    radius = up_array(up_array(up_array(err + rad) + np.spacing(np.abs(center))) + 5e-324)
    return Zonotope(center, np.hstack([G[:, :k], np.diag(radius)]))


def error_set(model, S, form="zonotope", r_bar=None):
    """``Ẽ(S)`` (paper eq. 16, remainder included): a :class:`Zonotope` (``form="zonotope"``,
    the tight one) or a :class:`Box` (``form="box"``, Taylor ∩ mean-value)."""
    Slo, Shi = as_box(S, model.n, "error_set S")
    blo, bhi, Mc, rlo, rhi = error_set_lists(model, Slo, Shi, r_bar)
    if form == "box":
        return Box(blo, bhi)
    if form != "zonotope":
        raise ValueError(f"error_set: expected form 'zonotope' or 'box', found {form!r}")
    return zonotope_of(model, Mc, rlo, rhi)


def r_bar_bound(model, region):
    """``r̄``: a bound on the float error of ``ẑ = mid T(x̂)`` (the midpoint of a point enclosure)
    for ``x̂`` in ``region`` (a box containing ``Ω ⊕ E``), ``R_BAR_REL (1 + |T_i|)`` per
    component.  The online step checks each ``ẑ_k``'s actual error bound against it."""
    lo, hi = as_box(region, model.n, "r_bar region")
    tlo, thi = model.T.both(lo, hi)
    return [up(R_BAR_REL * up(1.0 + max(abs(a), abs(b)))) for a, b in zip(tlo, thi)]
