"""The W audit: a rigorous bound ``W_sound`` of the feedback-linearization mismatch of the real
sampled-data loop, and the intersample excursion from the same validated tubes.

Under zero-order hold the controller applies ``u_k = u(x̂_k, v_k)`` with ``x̂_k = x_k + e_k``
over one period while ``x(t)`` follows the nonlinear ODE, so ``v_k = q(x̂_k, u_k)`` with
``q(x, u) = b(x) + R(x) u`` and, in z-coordinates (``z' = A_c z + B_c q(x, u)``),

    w_k := T(x_{k+1}) − A T(x_k) − B v_k = ∫_0^τ e^{A_c (τ−s)} B_c δ(s) ds,
    δ(s) = q(x(s), u_k) − q(x̂_k, u_k)

(plus ``∫ e^{A_c (τ−s)} M(x(s)) d(s) ds`` when the plant has a disturbance ``d ∈ D``).
:func:`audit_w` bounds ``w_k`` over ``x_k ∈ S`` (a box containing Ω), ``e_k ∈ E``, ``u_k ∈ U``:

* the region is cut into pieces ``S_p``; each gets a validated a-priori enclosure ``B_p`` of
  ``[0, τ]`` and, on pieces ``[t_a, t_b]`` of the period, the validated displacement
  ``Φ = x(s) − x_k`` (Taylor form in time, with remainder);
* by the mean-value theorem on the segment from ``x̂_k`` to ``x(s)`` (inside the convex box
  ``Ξ = hull(S_p ⊕ Φ, S_p ⊕ E)``), ``δ(s) ∈ ∂q/∂x(Ξ, U) · (Φ − E)`` — the naive difference
  ``q(Ξ) − q(Ξ)`` would be far too wide;
* ``δ`` varies over the period, so the integral is **not** a linear image of the range of δ:
  it is bounded componentwise on each time piece (every entry of ``e^{A_c (τ−s)} B_c`` is ``>= 0``,
  so ``∫ k δ ∈ (∫ k) · [min δ, max δ]``);
* the applied ``u_k`` is a float within ``ε_u`` of the exact law (the online step checks this),
  which adds ``B R(S ⊕ E) [−ε_u, ε_u]``;
* pieces whose bounds reach the current extremes are bisected until a budget is spent.

``W_sound`` is the hull over all pieces; the intersample tube is the hull of the validated tube
pieces.  :func:`check_w` compares a configured ``W`` with it: *pass* when ``W ⊇ W_sound``,
*fail* only with a witness (a point ``x_k, e_k, u_k`` whose validated mismatch leaves W), else
*inconclusive*, with the ratio of ``W_sound`` to ``W``.
"""

import itertools
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from ..errors import ReachError
from ..intervals.rounding import down, fraction_enclosure, up
from ..intervals.scalar import mul_stepped
from ..sets import Box
from .boxes import as_box, box_add, box_hull, box_intersect, point_box
from .integrate import (add_kernel_product, apriori_enclosure, disturbance_radius, interval_matvec,
                        kernel_integrals, remainder_box, step_lists)
from .tolerances import TIME_PIECES, U_ROUNDING_REL

__all__ = ["WAudit", "audit_w", "check_w", "w_mismatch_at", "u_rounding_bound"]


@dataclass(frozen=True)
class WAudit:
    """``W_sound`` (Box) ⊇ every sampled-data mismatch from the region, ``tube`` (Box) ⊇ every
    state between samples, and what was done (``pieces``, ``time_pieces``, ``region``)."""

    W_sound: Box
    tube: Box
    pieces: int
    time_pieces: int
    region: Box
    detail: dict = field(default_factory=dict)


def u_rounding_bound(model):
    """``ε_u``: the bound on ``|u_applied − u(x̂, v)|`` that W_sound carries (relative to |U|)."""
    return up(U_ROUNDING_REL * up(1.0 + max(max(abs(a), abs(b)) for a, b in zip(model.U_lo, model.U_hi))))


def _exact_matrix(M):
    return [[fraction_enclosure(Fraction(int(v.p), int(v.q))) for v in M.row(i)] for i in range(M.rows)]


def _piece_bound(model, Slo, Shi, pieces, eps_u):
    """(w_lo, w_hi, tube_lo, tube_hi) for one spatial piece, or None (no a-priori enclosure)."""
    n, m = model.n, model.m
    Ulo, Uhi = model.U_lo, model.U_hi
    Elo, Ehi = model.E_lo, model.E_hi
    tau = model.tau
    h_lo, h_hi = fraction_enclosure(tau)
    B = apriori_enclosure(model, Slo, Shi, Ulo, Uhi, h_hi)
    if B is None:
        return None
    Blo, Bhi = B
    SElo, SEhi = box_add(Slo, Shi, Elo, Ehi)
    kernels = kernel_integrals(model, tau, pieces)
    dkernels = kernel_integrals(model, tau, pieces, with_inputs=False) if model.D_lo is not None else None
    wlo, whi = [0.0] * n, [0.0] * n
    tube = None
    for p in range(pieces):
        a = max(fraction_enclosure(tau * p / pieces)[0], 0.0)
        b = fraction_enclosure(tau * (p + 1) / pieces)[1]
        dlo, dhi = model.displacement.both(Slo + Ulo + [a], Shi + Uhi + [b])
        rlo, rhi = remainder_box(model, a, b, Blo, Bhi, Ulo, Uhi, t_from_zero=a <= 0)
        plo, phi = box_add(dlo, dhi, rlo, rhi)
        if model.D_lo is not None:
            r = disturbance_radius(model, b, Blo, Bhi, Ulo, Uhi)
            plo, phi = [down(v - r) for v in plo], [up(v + r) for v in phi]
        piece = box_intersect(*box_add(Slo, Shi, plo, phi), Blo, Bhi) or (Blo, Bhi)
        tube = piece if tube is None else box_hull(*tube, *piece)
        Xi = box_hull(*piece, SElo, SEhi)
        jlo, jhi = model.dq_dx.both(Xi[0] + Ulo, Xi[1] + Uhi)
        diff_lo = [down(v - e) for v, e in zip(plo, Ehi)]
        diff_hi = [up(v - e) for v, e in zip(phi, Elo)]
        delta = interval_matvec(jlo, jhi, diff_lo, diff_hi, m, n)
        wlo, whi = add_kernel_product(wlo, whi, kernels[p], *delta, n, m)
        if dkernels is not None:
            mlo, mhi = model.M.both(*piece)
            md = interval_matvec(mlo, mhi, model.D_lo, model.D_hi, n, n)
            wlo, whi = add_kernel_product(wlo, whi, dkernels[p], *md, n, n)
    # the float rounding of the applied input: B R(x̂) [-eps_u, eps_u], x̂ in S ⊕ E
    Rlo, Rhi = model.R.both(SElo, SEhi)
    ru = interval_matvec(Rlo, Rhi, [-eps_u] * m, [eps_u] * m, m, m)
    wlo, whi = add_kernel_product(wlo, whi, _exact_matrix(model.lin.B), *ru, n, m)
    return wlo, whi, tube[0], tube[1]


def _split(lo, hi, scale):
    j = max(range(len(lo)), key=lambda i: (hi[i] - lo[i]) / scale[i])
    cut = lo[j] + 0.5 * (hi[j] - lo[j])
    left_hi = list(hi)
    left_hi[j] = cut
    right_lo = list(lo)
    right_lo[j] = cut
    return (lo, left_hi), (right_lo, hi)


def audit_w(model, region, grid=2, budget=512, time_pieces=2 * TIME_PIECES, progress=None):
    """``W_sound`` and the intersample tube over ``x_k ∈ region`` (see the module docstring).

    Parameters
    ----------
    model : CompiledPlant
    region : Box or (lower, upper)
        A box containing Ω (the true states the controller can meet).
    grid : int
        Initial pieces per coordinate.
    budget : int
        Largest number of pieces evaluated in all (bisection of the pieces that reach an extreme).
    time_pieces : int
        Pieces of the period for the componentwise integral bound.
    progress : callable, optional
        Called with the number of pieces evaluated so far.

    Raises
    ------
    ReachError
        No validated a-priori enclosure on some piece even after bisecting it.
    """
    Rlo, Rhi = as_box(region, model.n, "audit_w region")
    n = model.n
    eps_u = u_rounding_bound(model)
    scale = [max(b - a, 1e-300) for a, b in zip(Rlo, Rhi)]
    pieces = [(list(lo), list(hi)) for lo, hi in _grid(Rlo, Rhi, grid)]
    results = []          # (box, w_lo, w_hi)
    tube = None
    evaluated = 0
    pending = list(pieces)
    while pending:
        lo, hi = pending.pop()
        out = _piece_bound(model, lo, hi, time_pieces, eps_u)
        evaluated += 1
        if out is None:
            if evaluated > budget * 4:
                raise ReachError(f"W audit: no a-priori enclosure on the piece {lo}..{hi} of the region, "
                                 f"tau = {model.tau}")
            pending.extend(_split(lo, hi, scale))
            continue
        wlo, whi, tlo, thi = out
        tube = (tlo, thi) if tube is None else box_hull(*tube, tlo, thi)
        results.append(((lo, hi), wlo, whi))
        if progress is not None:
            progress(evaluated)
    # refine: bisect the pieces that attain an extreme, while the budget lasts
    while evaluated < budget:
        target = _worst_piece(results, n)
        if target is None:
            break
        idx = target
        (lo, hi), _, _ = results.pop(idx)
        children = []
        for child in _split(lo, hi, scale):
            out = _piece_bound(model, child[0], child[1], time_pieces, eps_u)
            evaluated += 1
            if out is None:
                children = None
                break
            children.append((child, out[0], out[1]))
            tube = box_hull(*tube, out[2], out[3])
        if children is None:             # keep the parent's sound bound
            results.append(((lo, hi), _, _))
            break
        results.extend(children)
        if progress is not None:
            progress(evaluated)
    W_lo = [min(r[1][i] for r in results) for i in range(n)]
    W_hi = [max(r[2][i] for r in results) for i in range(n)]
    return WAudit(W_sound=Box(W_lo, W_hi), tube=Box(*tube), pieces=evaluated, time_pieces=time_pieces,
                  region=Box(Rlo, Rhi), detail={"u_rounding_bound": eps_u, "final_pieces": len(results)})


def _grid(lo, hi, k):
    n = len(lo)
    edges = [[lo[i] + (hi[i] - lo[i]) * j / k for j in range(k)] + [hi[i]] for i in range(n)]
    for idx in itertools.product(range(k), repeat=n):
        yield [edges[i][idx[i]] for i in range(n)], [edges[i][idx[i] + 1] for i in range(n)]


def _worst_piece(results, n):
    """Index of the piece whose bound attains an extreme of the hull with the largest width."""
    best, best_width = None, -1.0
    for i in range(n):
        lo_idx = min(range(len(results)), key=lambda r: results[r][1][i])
        hi_idx = max(range(len(results)), key=lambda r: results[r][2][i])
        for r in (lo_idx, hi_idx):
            box = results[r][0]
            width = max((b - a) for a, b in zip(*box))
            if width > best_width:
                best, best_width = r, width
    return best


# ---------------------------------------------------------------------- witnesses
def w_mismatch_at(model, x, e, u):
    """Validated enclosure ``(lo, hi)`` of ``w = T(x(τ)) − A T(x) − B v`` for one sampled-data step
    from the point ``x`` with estimate ``x + e`` and held input ``u`` (``v = q(x + e, u)``)."""
    n, m = model.n, model.m
    xlo, xhi = point_box(x)
    ulo, uhi = point_box(u)
    end_lo, end_hi, _, _, _, _ = step_lists(model, xlo, xhi, ulo, uhi, z_form=False)
    z1 = model.T.both(end_lo, end_hi)
    z0 = model.T.both(xlo, xhi)
    xh = [down(a + b) for a, b in zip(x, e)], [up(a + b) for a, b in zip(x, e)]
    v = model.q.both(xh[0] + ulo, xh[1] + uhi)
    A = _exact_matrix(model.lin.A)
    Bm = _exact_matrix(model.lin.B)
    lo, hi = list(z1[0]), list(z1[1])
    for i in range(n):
        for j in range(n):
            a_lo, a_hi = A[i][j]
            if a_hi == 0.0 and a_lo == 0.0:
                continue
            p = mul_stepped(a_lo, a_hi, z0[0][j], z0[1][j])
            lo[i], hi[i] = down(lo[i] - p[1]), up(hi[i] - p[0])
        for j in range(m):
            b_lo, b_hi = Bm[i][j]
            if b_hi == 0.0 and b_lo == 0.0:
                continue
            p = mul_stepped(b_lo, b_hi, v[0][j], v[1][j])
            lo[i], hi[i] = down(lo[i] - p[1]), up(hi[i] - p[0])
    return lo, hi


def _search_witness(model, region_lo, region_hi, W_lo, W_hi, coordinate, side, samples=64, seed=0, member=None):
    """A point (x, e, u) whose validated mismatch leaves W in ``coordinate`` on ``side``, or None.
    ``member(x)`` (optional) must be True for the witness state (e.g. a verified ``T(x) ∈ Z``)."""
    rng = np.random.default_rng(seed)
    n, m = model.n, model.m
    best = None
    corners = np.array(list(itertools.product([0.0, 1.0], repeat=n)))
    for k in range(samples):
        frac = corners[rng.integers(len(corners))] if k % 2 == 0 else rng.random(n)
        x = [float(a + (b - a) * f) for a, b, f in zip(region_lo, region_hi, frac)]
        if member is not None and not member(x):
            continue
        # vertices of the float boxes inside the exact E and U: the witness is a true datum
        e = [model.E_lo_inner[i] if rng.random() < 0.5 else model.E_hi_inner[i] for i in range(n)]
        u = [model.U_lo_inner[j] if rng.random() < 0.5 else model.U_hi_inner[j] for j in range(m)]
        try:
            lo, hi = w_mismatch_at(model, x, e, u)
        except ReachError:
            continue
        value = lo[coordinate] - W_hi[coordinate] if side > 0 else W_lo[coordinate] - hi[coordinate]
        if best is None or value > best[0]:
            best = (value, x, e, u, lo, hi)
    if best is not None and best[0] > 0:
        _, x, e, u, lo, hi = best
        return {"x": x, "e": e, "u": u, "coordinate": coordinate, "w_lower": lo[coordinate],
                "w_upper": hi[coordinate], "W": [W_lo[coordinate], W_hi[coordinate]]}
    return None


def check_w(model, W, audit, samples=64, seed=0, member=None):
    """Compare a configured ``W`` (exact box: ``(lo_inner, hi_inner)`` floats rounded inward)
    with ``audit.W_sound``: ``{status, detail, witness, ratio}`` (see the module docstring).
    ``member(x)``, when given, restricts witnesses to states it accepts (the audit region is a
    box around Ω; a witness must be a state of Ω itself)."""
    W_lo, W_hi = as_box(W, model.n, "check_w W")
    S_lo, S_hi = audit.W_sound.lower, audit.W_sound.upper
    ratio = [max(abs(a) / max(abs(c), 1e-300), abs(b) / max(abs(d), 1e-300))
             for a, b, c, d in zip(S_lo, S_hi, W_lo, W_hi)]
    if all(a >= c for a, c in zip(S_lo, W_lo)) and all(b <= d for b, d in zip(S_hi, W_hi)):
        return {"status": "pass", "detail": "W contains W_sound", "witness": None, "ratio": ratio}
    region = audit.region
    for i in range(model.n):
        for side in (1, -1):
            exceeded = S_hi[i] > W_hi[i] if side > 0 else S_lo[i] < W_lo[i]
            if not exceeded:
                continue
            w = _search_witness(model, list(region.lower), list(region.upper), W_lo, W_hi, i, side, samples, seed,
                                member)
            if w is not None:
                return {"status": "fail",
                        "detail": f"a sampled-data step from the region has a validated mismatch outside W in "
                                  f"z{i + 1}; W_sound/W per coordinate: {', '.join(f'{r:.3g}' for r in ratio)}",
                        "witness": w, "ratio": ratio}
    return {"status": "inconclusive",
            "detail": "W_sound exceeds W but no sampled step was found outside W; W_sound/W per coordinate: "
                      + ", ".join(f"{r:.3g}" for r in ratio), "witness": None, "ratio": ratio}

