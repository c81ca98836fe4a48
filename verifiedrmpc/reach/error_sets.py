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

from ..intervals import batch
from ..intervals.scalar import add_stepped, mul_stepped, sqr
from ..intervals.rounding import down, down_array, up, up_array
from ..sets import rigor
from ..sets import Box, Zonotope
from . import compiled
from .boxes import as_box, box_add, box_intersect
from .tolerances import ONE_BOX_LIMIT, R_BAR_REL

__all__ = ["error_set", "error_set_lists", "r_bar_bound", "error_sets_batch", "support_bounds_batch", "zonotope_of"]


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
            p, q, _ = mul_stepped(a, b, Elo[j], Ehi[j])
            lo, hi, _ = add_stepped(lo, hi, p, q)
        out_lo.append(lo)
        out_hi.append(hi)
    return out_lo, out_hi


def _quadratic_term(Hlo, Hhi, Elo, Ehi, n):
    """``½ eᵀ H_i e`` over ``e ∈ E`` and ``H_i`` in the interval Hessian, per row i, outward:
    ``½ Σ_j H_jj e_j² + Σ_{j<l} H_jl e_j e_l``."""
    sq = [sqr(Elo[j], Ehi[j])[:2] for j in range(n)]
    out_lo, out_hi = [], []
    for i in range(n):
        lo = hi = 0.0
        base = i * n * n
        for j in range(n):
            a, b = Hlo[base + j * n + j], Hhi[base + j * n + j]
            if not (a == 0.0 and b == 0.0):
                p, q, _ = mul_stepped(a, b, *sq[j])
                lo, hi, _ = add_stepped(lo, hi, down(0.5 * p), up(0.5 * q))     # halving is exact but for subnormals
            for l in range(j + 1, n):
                a, b = Hlo[base + j * n + l], Hhi[base + j * n + l]
                if a == 0.0 and b == 0.0:
                    continue
                el_lo, el_hi, _ = mul_stepped(Elo[j], Ehi[j], Elo[l], Ehi[l])
                p, q, _ = mul_stepped(a, b, el_lo, el_hi)
                lo, hi, _ = add_stepped(lo, hi, p, q)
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


def error_sets_batch(model, lo, hi, r_bar=None):
    """``Ẽ(S_j)`` for ``k`` boxes at once (rows of ``lo``, ``hi``), zonotope form, as arrays.

    Returns ``(centers (k, n), Mc (k, n, n), r_E (n,), rho (k, n))`` with
    ``Ẽ(S_j) ⊆ {centers_j + Mc_j diag(r_E) ξ + diag(rho_j) η : |ξ|, |η| <= 1}`` — the same
    construction as :func:`error_set_lists` / :func:`zonotope_of` (Taylor residual ∩ mean-value
    residual, ``r̄`` included), vectorized with the batch backend.
    """
    lo = np.atleast_2d(np.asarray(lo, dtype=float))
    hi = np.atleast_2d(np.asarray(hi, dtype=float))
    k, n = lo.shape
    Elo, Ehi = np.asarray(model.E_lo, dtype=float), np.asarray(model.E_hi, dtype=float)
    packed = compiled.error_programs(model) if k <= ONE_BOX_LIMIT else None
    if packed is not None and np.all(Elo == -Ehi):
        # compiled: the M_c and residual box of error_set_lists per box (the same doubles)
        rb = np.zeros(n) if r_bar is None else np.asarray(r_bar, dtype=float)
        out = compiled.error_zonotopes(packed, np.ascontiguousarray(lo), np.ascontiguousarray(hi), Elo, Ehi, rb)
        if out is not None:
            centers, Mc, rho = out
            return centers, Mc, up_array(Ehi), rho
    SElo, SEhi = down_array(lo + Elo), up_array(hi + Ehi)
    # a few boxes: one-box calls (NumPy's per-operation cost dominates small batches)
    evaluate = "boxes" if k <= ONE_BOX_LIMIT else "batch"
    mslo, mshi = getattr(model.M, evaluate)(lo, hi)
    mselo, msehi = getattr(model.M, evaluate)(SElo, SEhi)
    # the Hessian term is O(|E|^2): its natural enclosure is tight enough and much cheaper
    hlo, hhi = getattr(model.hessians, evaluate)(SElo, SEhi, form="natural")
    mslo, mshi = mslo.reshape(k, n, n), mshi.reshape(k, n, n)
    mselo, msehi = mselo.reshape(k, n, n), msehi.reshape(k, n, n)
    Mc = mslo + 0.5 * (mshi - mslo)

    def linear(Mlo, Mhi):
        dlo, dhi = down_array(Mlo - Mc), up_array(Mhi - Mc)
        plo, phi = batch.b_mul(dlo, dhi, Elo[None, None, :], Ehi[None, None, :])
        return rigor.sum_enclosure(plo, axis=2)[0], rigor.sum_enclosure(phi, axis=2)[1]

    # 1/2 e^T H_i e: squares on the diagonal, products off it (H symmetric: both halves counted)
    EElo, EEhi = batch.b_mul(Elo[:, None], Ehi[:, None], Elo[None, :], Ehi[None, :])
    sqlo, sqhi = batch.b_sqr(Elo, Ehi)
    idx = np.arange(n)
    EElo[idx, idx], EEhi[idx, idx] = sqlo, sqhi
    Hlo, Hhi = hlo.reshape(k, n, n, n), hhi.reshape(k, n, n, n)
    qlo, qhi = batch.b_mul(Hlo, Hhi, EElo[None, None], EEhi[None, None])
    qlo = rigor.sum_enclosure(qlo.reshape(k, n, n * n), axis=2)[0]
    qhi = rigor.sum_enclosure(qhi.reshape(k, n, n * n), axis=2)[1]
    qlo, qhi = down_array(0.5 * qlo), up_array(0.5 * qhi)
    alo, ahi = linear(mslo, mshi)
    alo, ahi = down_array(alo + qlo), up_array(ahi + qhi)
    blo, bhi = linear(mselo, msehi)
    rlo, rhi = np.maximum(alo, blo), np.minimum(ahi, bhi)
    bad = rlo > rhi                                   # cannot happen in exact arithmetic
    rlo, rhi = np.where(bad, alo, rlo), np.where(bad, ahi, rhi)
    if r_bar is not None:
        rb = np.asarray(r_bar, dtype=float)
        rlo, rhi = down_array(rlo - rb), up_array(rhi + rb)
    cE = Elo + 0.5 * (Ehi - Elo)
    rE = up_array(np.maximum(Ehi - cE, cE - Elo))
    mid = rlo + 0.5 * (rhi - rlo)
    rho = up_array(np.maximum(rhi - mid, mid - rlo))
    if np.any(cE != 0):
        clo, chi = rigor.matvec_enclosure(Mc.reshape(k * n, n), cE)
        clo, chi = clo.reshape(k, n), chi.reshape(k, n)
        cm = clo + 0.5 * (chi - clo)
        rho = up_array(rho + up_array(np.maximum(chi - cm, cm - clo)))
        centers = cm + mid
        rho = up_array(rho + np.spacing(np.abs(centers)))
    else:
        centers = mid
    return centers, Mc, rE, rho


def support_bounds_batch(Dlo, Dhi, centers, Mc, rE, rho):
    """Rigorous upper bounds (q, k) of the supports of the k zonotopes of
    :func:`error_sets_batch` at the q interval directions ``[Dlo, Dhi]`` (rows):
    ``h(d) <= d̃ᵀc + Σ_l |d̃ᵀ Mc[:, l]| r_E,l + Σ_i |d̃_i| ρ_i + rad(d)ᵀ(|c| + |Mc| r_E + ρ)``
    with ``d̃`` the midpoint of the direction."""
    out = compiled.support_upper(Dlo, Dhi, centers, Mc, rE, rho)       # None: the compiled code is off
    if out is not None:
        return out
    Dlo = np.asarray(Dlo, dtype=float)
    Dhi = np.asarray(Dhi, dtype=float)
    k, n = centers.shape
    q = Dlo.shape[0]
    Dm = Dlo + 0.5 * (Dhi - Dlo)
    Dr = up_array(np.maximum(Dhi - Dm, Dm - Dlo))
    stack = np.transpose(Mc, (1, 0, 2)).reshape(n, k * n)          # [Mc_0 | Mc_1 | ...]
    plo, phi = rigor.matvec_enclosure(Dm, stack)
    pabs = np.maximum(np.abs(plo), np.abs(phi)).reshape(q, k, n)
    gen = rigor.nonneg_sum_upper(up_array(pabs * rE), axis=2)
    c_hi = rigor.matvec_enclosure(Dm, centers.T)[1]
    r_hi = rigor.matvec_enclosure(np.abs(Dm), rho.T)[1]
    total = up_array(up_array(c_hi + gen) + r_hi)
    if np.any(Dr):
        mag = rigor.matvec_enclosure(np.abs(Mc).reshape(k * n, n), rE)[1].reshape(k, n)
        bound = up_array(up_array(np.abs(centers) + mag) + rho)
        total = up_array(total + rigor.matvec_enclosure(Dr, bound.T)[1])
    return total
