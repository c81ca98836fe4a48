"""Validated integration of ``x' = f(x) + G(x) u (+ d)`` over one sampling period (zero-order hold).

One step from a box ``S`` of initial states under every constant input ``u in U`` (and every
measurable disturbance ``d(t) in D``):

1. **A-priori enclosure** ``B`` of ``x([0, h])``: Picard–Lindelöf with epsilon-inflation — if
   ``S + [0, h] F(B, U) ⊆ B`` then every solution stays in ``B`` on ``[0, h]`` (Schauder's
   fixed-point theorem; R. J. Lohner, *Einschließung der Lösung gewöhnlicher Anfangs- und
   Randwertaufgaben*, PhD thesis, Karlsruhe 1988), and then even in ``S + [0, h] F(B, U)``.
2. **Endpoint** by the Taylor series of the flow in time with Lagrange remainder,
   ``x(h) = P(x_0, u, h) + h^{k+1}/(k+1)! c_{k+1}(x(ξ), u)``, ``c_{k+1}`` over ``B``; the
   polynomial part is enclosed over ``S × U`` with the mean-value form (which plays the role of
   the variational equation: its Jacobian in ``(x_0, u)`` is enclosed over the whole box).
3. **Disturbance** ``d ∈ D``: the nominal (``d = 0``) endpoint plus the deviation bound
   ``||δ(h)||_∞ <= ||D||_∞ h e^{μ⁺ h}`` with ``μ`` an upper bound of the ∞-logarithmic norm of
   ``∂F/∂x`` over ``B`` (``δ' = J̄ δ + d`` with ``J̄ ∈ ∂F/∂x(B)``; G. Söderlind, "The
   logarithmic norm", BIT 46, 2006).
4. **z-space form** (a second sound enclosure): ``z(h) = e^{A_c h} T(x_0) + ∫_0^h
   e^{A_c (h-s)} B_c q(x(s), u) ds`` with ``q = b + R u``; the integral of the *time-varying*
   ``q`` is bounded componentwise over pieces of ``[0, h]`` (every entry of the kernel is
   ``>= 0``) — never as the segment ``(∫ e^{A_c s} B_c ds) · Q``, which misses states.  The
   z-box refines the x-box by a Krawczyk contraction (every ``x`` in the box with ``T(x)`` in the
   z-box lies in the Krawczyk image), so no inverse of ``T`` is needed.

If no a-priori enclosure is found, or the remainder makes up more than ``REMAINDER_SHARE`` of
the end box, the step is halved (up to ``MAX_SUBSTEPS`` pieces); without an a-priori enclosure
even then, a :class:`~verifiedrmpc.errors.ReachError` names the box and the period.  Nothing here returns
a float simulation.
"""

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..errors import ReachError
from ..intervals.rounding import down, fraction_enclosure, up
from ..sets import Box
from ..sets import rigor
from . import compiled
from ..intervals.scalar import add_stepped, exp_upper, mul_stepped
from .boxes import (as_box, box_add, box_contains, box_hull, box_inflate, box_intersect, box_mid,
                    box_scale_time)
from .tolerances import (INFLATION_ABS_REL, INFLATION_REL, KRAWCZYK_ITERATIONS, MAX_SUBSTEPS,
                         PICARD_ITERATIONS, PICARD_TIGHTEN, REMAINDER_SHARE, TIME_PIECES)

__all__ = ["ReachStep", "reach_step", "apriori_enclosure", "krawczyk_contract", "krawczyk_image", "step_lists",
           "tube_piece", "z_space_endpoint", "imul_nonneg", "remainder_box", "disturbance_radius", "kernel_integrals",
           "add_kernel_product", "interval_matvec", "substep_data"]

_TINY = 5e-324


@dataclass(frozen=True)
class ReachStep:
    """Result of :func:`reach_step`: ``end`` ⊇ ``RT_τ(S, U)``, ``tube`` ⊇ ``x([0, τ])`` (Boxes),
    ``substeps`` used, and ``z_end`` (the z-space box of the end, or None)."""

    end: Box
    tube: Box
    substeps: int
    z_end: object = None


def imul_nonneg(c_lo, c_hi, a_lo, a_hi):
    """Enclosure of ``[c_lo, c_hi] * [a_lo, a_hi]`` for ``0 <= c_lo <= c_hi`` (scalars)."""
    lo = down(c_lo * a_lo) if a_lo >= 0 else down(c_hi * a_lo)
    hi = up(c_hi * a_hi) if a_hi >= 0 else up(c_lo * a_hi)
    return lo, hi


def _with_disturbance(model, flo, fhi):
    if model.D_lo is None:
        return flo, fhi
    return box_add(flo, fhi, model.D_lo, model.D_hi)


def apriori_enclosure(model, Slo, Shi, Ulo, Uhi, h_hi):
    """A box ``B`` with ``x(t) ∈ B`` for ``t ∈ [0, h]``, every ``x(0) ∈ S``, ``u ∈ U`` (and
    ``d ∈ D``), validated by the Picard inclusion ``S + [0, h] F(B, U) ⊆ B``; ``None`` if none
    is found in ``PICARD_ITERATIONS`` inflations.  ``h_hi`` is an upper bound of the step."""
    F = model.F.natural
    flo, fhi = _with_disturbance(model, *F(Slo + Ulo, Shi + Uhi))
    Blo, Bhi = box_add(Slo, Shi, *box_scale_time(h_hi, flo, fhi))
    for _ in range(PICARD_ITERATIONS):
        absolute = [INFLATION_ABS_REL * max(abs(a), abs(b)) + _TINY for a, b in zip(Blo, Bhi)]
        Blo, Bhi = box_inflate(Blo, Bhi, INFLATION_REL, absolute)
        flo, fhi = _with_disturbance(model, *F(Blo + Ulo, Bhi + Uhi))
        if not all(math.isfinite(v) for v in flo + fhi):
            return None
        Nlo, Nhi = box_add(Slo, Shi, *box_scale_time(h_hi, flo, fhi))
        if box_contains(Blo, Bhi, Nlo, Nhi):
            # validated: every solution lies in N; each further Picard image of N contains it too
            for _ in range(PICARD_TIGHTEN):
                flo, fhi = _with_disturbance(model, *F(Nlo + Ulo, Nhi + Uhi))
                tight = box_intersect(Nlo, Nhi, *box_add(Slo, Shi, *box_scale_time(h_hi, flo, fhi)))
                if tight is None:          # cannot happen in exact arithmetic; keep N
                    break
                Nlo, Nhi = tight
            return Nlo, Nhi
        Blo, Bhi = box_hull(Blo, Bhi, Nlo, Nhi)
    return None


def _remainder_factors(model, h_lo, h_hi, t_from_zero=True):
    """Enclosure ``(c_lo, c_hi)`` of ``t^{k+1}/(k+1)!`` for ``t`` in ``[0 or h_lo, h_hi]``."""
    k1 = model.order + 1
    fact = math.factorial(k1)
    c_hi = up(up(h_hi ** k1) / fact) if h_hi > 0 else 0.0
    c_lo = 0.0 if t_from_zero else max(down(down(h_lo ** k1) / fact), 0.0)
    return c_lo, c_hi


def remainder_box(model, h_lo, h_hi, Blo, Bhi, Ulo, Uhi, t_from_zero=True):
    """``[0 or h_lo, h_hi]^{k+1}/(k+1)! * c_{k+1}(B, U)``, componentwise (outward)."""
    c_lo, c_hi = _remainder_factors(model, h_lo, h_hi, t_from_zero)
    # the remainder is O(h^{k+1}): the natural form over B is enough
    rlo, rhi = model.remainder_coefficient.natural(Blo + Ulo, Bhi + Uhi)
    out_lo, out_hi = [], []
    for a, b in zip(rlo, rhi):
        lo, hi = imul_nonneg(c_lo, c_hi, a, b)
        out_lo.append(lo)
        out_hi.append(hi)
    return out_lo, out_hi


def disturbance_radius(model, h_hi, Blo, Bhi, Ulo, Uhi):
    """``||D||_∞ h e^{μ⁺ h}``, μ an upper bound of the ∞-log-norm of ∂F/∂x over B (rounded up)."""
    n = model.n
    jlo, jhi = model.dF_dx.both(Blo + Ulo, Bhi + Uhi)
    mu = -math.inf
    for i in range(n):
        row = jhi[i * n + i]
        for j in range(n):
            if j != i:
                row = up(row + max(abs(jlo[i * n + j]), abs(jhi[i * n + j])))
        mu = max(mu, row)
    dbar = max(max(abs(a), abs(b)) for a, b in zip(model.D_lo, model.D_hi))
    growth = exp_upper(up(max(mu, 0.0) * h_hi))
    return up(up(dbar * h_hi) * growth)


def tube_piece(model, Slo, Shi, Ulo, Uhi, t_lo, t_hi, Blo, Bhi):
    """Enclosure of ``x(t)`` for ``t ∈ [t_lo, t_hi] ⊆ [0, h]`` from the Taylor form in time, inside
    the a-priori box ``B`` of ``[0, h]`` (floats ``t_lo <= t_hi`` enclose the exact times)."""
    plo, phi = model.taylor.both(Slo + Ulo + [t_lo], Shi + Uhi + [t_hi])
    rlo, rhi = remainder_box(model, t_lo, t_hi, Blo, Bhi, Ulo, Uhi, t_from_zero=t_lo <= 0)
    lo, hi = box_add(plo, phi, rlo, rhi)
    if model.D_lo is not None:
        r = disturbance_radius(model, t_hi, Blo, Bhi, Ulo, Uhi)
        lo, hi = [down(a - r) for a in lo], [up(b + r) for b in hi]
    out = box_intersect(lo, hi, Blo, Bhi)
    return (Blo, Bhi) if out is None else out


def _endpoint(model, Slo, Shi, Ulo, Uhi, h, Blo, Bhi):
    h_lo, h_hi = fraction_enclosure(h)
    plo, phi = model.taylor_at(h).both(Slo + Ulo, Shi + Uhi)
    rlo, rhi = remainder_box(model, h_lo, h_hi, Blo, Bhi, Ulo, Uhi, t_from_zero=False)
    lo, hi = box_add(plo, phi, rlo, rhi)
    if model.D_lo is not None:
        r = disturbance_radius(model, h_hi, Blo, Bhi, Ulo, Uhi)
        lo, hi = [down(a - r) for a in lo], [up(b + r) for b in hi]
    out = box_intersect(lo, hi, Blo, Bhi)
    if out is None:
        raise ReachError(f"validated step: the Taylor endpoint and the a-priori enclosure are disjoint "
                         f"(box {Slo}..{Shi}, step {h}); the plant's expressions may not be smooth")
    # how much of the end box the remainder makes up (a sub-step is taken when it dominates); a
    # thin end box (a point of initial states) is measured against the motion over the step
    share = max(((b - a) / max(d - c, 1e-3 * (bh - bl), _TINY)
                 for a, b, c, d, bl, bh in zip(rlo, rhi, *out, Blo, Bhi)), default=0.0)
    return out[0], out[1], share


def kernel_integrals(model, h, pieces, with_inputs=True):
    """Float enclosures ``(lo, hi)`` of ``int e^{A_c (h-s)} B_c ds`` over each time piece; cached."""
    cache = model.__dict__.setdefault("_kernel_cache", {})
    key = (h, pieces, with_inputs)
    if key not in cache:
        out = []
        for p in range(pieces):
            K = model.kernel_integral(h, h * p / pieces, h * (p + 1) / pieces, with_inputs)
            enc = [[fraction_enclosure(v) for v in row] for row in K]
            out.append(enc)
        cache[key] = out
    return cache[key]


def z_space_endpoint(model, Slo, Shi, Ulo, Uhi, h, Blo, Bhi, pieces=TIME_PIECES):
    """Enclosure of ``z(h) = T(x(h))``: ``e^{A_c h} T(x_0)`` (mean-value form over S) plus the
    componentwise bound of ``∫ e^{A_c (h-s)} B_c q(s) ds`` over ``pieces`` tube pieces (and
    ``∫ e^{A_c (h-s)} M(x(s)) d(s) ds`` when the plant has a disturbance)."""
    h_lo, h_hi = fraction_enclosure(h)
    zlo, zhi = model.T_flow.both(Slo + [h_lo], Shi + [h_hi])
    n, m = model.n, model.m
    kernels = kernel_integrals(model, h, pieces)
    dkernels = kernel_integrals(model, h, pieces, with_inputs=False) if model.D_lo is not None else None
    for p in range(pieces):
        a_lo = fraction_enclosure(h * p / pieces)[0]
        b_hi = fraction_enclosure(h * (p + 1) / pieces)[1]
        tlo, thi = tube_piece(model, Slo, Shi, Ulo, Uhi, max(a_lo, 0.0), b_hi, Blo, Bhi)
        qlo, qhi = model.q.both(tlo + Ulo, thi + Uhi)
        zlo, zhi = add_kernel_product(zlo, zhi, kernels[p], qlo, qhi, n, m)
        if dkernels is not None:
            mlo, mhi = model.M.both(tlo, thi)
            dlo, dhi = interval_matvec(mlo, mhi, model.D_lo, model.D_hi, n, n)
            zlo, zhi = add_kernel_product(zlo, zhi, dkernels[p], dlo, dhi, n, n)
    return zlo, zhi


def add_kernel_product(zlo, zhi, K, qlo, qhi, n, m):
    """``z + K q`` for a non-negative interval matrix K (n x m, entries (lo, hi)) and a box q."""
    out_lo, out_hi = list(zlo), list(zhi)
    for i in range(n):
        lo, hi = out_lo[i], out_hi[i]
        for j in range(m):
            k_lo, k_hi = K[i][j]
            if k_hi == 0.0:
                continue
            a, b = imul_nonneg(k_lo, k_hi, qlo[j], qhi[j])
            lo, hi = down(lo + a), up(hi + b)
        out_lo[i], out_hi[i] = lo, hi
    return out_lo, out_hi


def interval_matvec(Alo, Ahi, xlo, xhi, rows, cols):
    """Interval matrix (flat row-major lists) times an interval vector, outward."""
    out_lo, out_hi = [], []
    for i in range(rows):
        lo = hi = 0.0
        for j in range(cols):
            a_lo, a_hi = Alo[i * cols + j], Ahi[i * cols + j]
            if a_lo == 0.0 and a_hi == 0.0:
                continue
            p_lo, p_hi, _ = mul_stepped(a_lo, a_hi, xlo[j], xhi[j])
            lo, hi, _ = add_stepped(lo, hi, p_lo, p_hi)
        out_lo.append(lo)
        out_hi.append(hi)
    return out_lo, out_hi


def _mid_rad(lo, hi):
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    mid = lo + 0.5 * (hi - lo)
    rad = rigor.up(np.maximum(hi - mid, mid - lo))
    return mid, rad


def _imat_times(Cm, Mlo, Mhi):
    """``(lo, hi)`` of the float matrix ``Cm`` times the interval matrix ``[Mlo, Mhi]`` (outward)."""
    mid, rad = _mid_rad(Mlo, Mhi)
    lo, hi = rigor.matvec_enclosure(Cm, mid)
    spread = rigor.matvec_enclosure(np.abs(Cm), rad)[1]
    return rigor.dn(lo - spread), rigor.up(hi + spread)


def krawczyk_image(model, Xlo, Xhi, Zlo, Zhi, center=None):
    """Krawczyk's operator ``K(X) = x̃ − C (T(x̃) − Z) + (I − C M(X)) (X − x̃)`` as float lists,
    or ``None`` when it cannot be formed (singular midpoint matrix, overflow).

    ``x̃`` is ``center`` (default the midpoint of X) and ``C`` a float inverse of
    ``mid M(X)``.  Every zero of ``T(x) − z`` in ``X`` lies in ``K(X)`` for every ``z ∈ Z``; if
    ``K(X)`` lies in the interior of ``X``, every ``z ∈ Z`` has exactly one zero in ``X``
    (R. Krawczyk, Computing 4, 1969; A. Neumaier, *Interval Methods for Systems of Equations*,
    CUP 1990, §5.2).  All products are outward-rounded.
    """
    n = model.n
    xt = box_mid(Xlo, Xhi) if center is None else list(center)
    tlo, thi = model.T.natural(xt, xt)
    mlo, mhi = model.M.both(Xlo, Xhi)
    Mlo = np.array(mlo).reshape(n, n)
    Mhi = np.array(mhi).reshape(n, n)
    mid = Mlo + 0.5 * (Mhi - Mlo)
    try:
        C = np.linalg.inv(mid)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(C)):
        return None
    # C (T(x̃) − Z)
    alo, ahi = rigor.dn(np.array(tlo) - np.array(Zhi)), rigor.up(np.array(thi) - np.array(Zlo))
    a_mid, a_rad = _mid_rad(alo, ahi)
    ca_lo, ca_hi = rigor.matvec_enclosure(C, a_mid)
    ca_s = rigor.matvec_enclosure(np.abs(C), a_rad)[1]
    ca_lo, ca_hi = rigor.dn(ca_lo - ca_s), rigor.up(ca_hi + ca_s)
    # G = I − C M(X)
    cm_lo, cm_hi = _imat_times(C, Mlo, Mhi)
    eye = np.eye(n)
    g_lo, g_hi = rigor.dn(eye - cm_hi), rigor.up(eye - cm_lo)
    # G (X − x̃)
    d_lo = rigor.dn(np.array(Xlo) - np.array(xt))
    d_hi = rigor.up(np.array(Xhi) - np.array(xt))
    g_mid, g_rad = _mid_rad(g_lo, g_hi)
    d_mid, d_rad = _mid_rad(d_lo, d_hi)
    gd_lo, gd_hi = rigor.matvec_enclosure(g_mid, d_mid)
    spread = rigor.matvec_enclosure(np.abs(g_mid), d_rad)[1]
    spread = rigor.up(spread + rigor.matvec_enclosure(g_rad, np.abs(d_mid) + d_rad)[1])
    gd_lo, gd_hi = rigor.dn(gd_lo - spread), rigor.up(gd_hi + spread)
    k_lo = rigor.dn(rigor.dn(np.array(xt) - ca_hi) + gd_lo)
    k_hi = rigor.up(rigor.up(np.array(xt) - ca_lo) + gd_hi)
    if not (np.all(np.isfinite(k_lo)) and np.all(np.isfinite(k_hi))):
        return None
    return k_lo.tolist(), k_hi.tolist()


def krawczyk_contract(model, Xlo, Xhi, Zlo, Zhi, iterations=KRAWCZYK_ITERATIONS):
    """Contract the box ``X`` to one that holds every ``x ∈ X`` with ``T(x) ∈ Z``
    (``X ∩ K(X)``, iterated; see :func:`krawczyk_image`).  Returns float lists, or ``None``
    when the intersection is empty (no such ``x`` in ``X``)."""
    for _ in range(iterations):
        K = krawczyk_image(model, Xlo, Xhi, Zlo, Zhi)
        if K is None:
            break
        nxt = box_intersect(Xlo, Xhi, *K)
        if nxt is None:
            return None
        if nxt == (Xlo, Xhi):
            break
        Xlo, Xhi = nxt
    return Xlo, Xhi


def step_lists(model, Slo, Shi, Ulo=None, Uhi=None, h=None, z_form=True, want_tube=False):
    """One validated period on float lists: ``(end_lo, end_hi, tube_lo, tube_hi, substeps, z)``.

    The hot path of the reach chain; :func:`reach_step` is the checked public wrapper.
    ``tube`` is the hull of the a-priori boxes (validated Taylor tube pieces when
    ``want_tube``), ``z`` the z-space box of the last sub-step (``None`` when not formed).
    """
    if Ulo is None:
        Ulo, Uhi = model.U_lo, model.U_hi
    tau = model.tau if h is None else Fraction(h)
    for substeps in _substep_counts():
        hs, h_hi, packed, factors = substep_data(model, tau, substeps)
        lo, hi = Slo, Shi
        tube = None
        ok = True
        z = None
        for _ in range(substeps):
            # the compiled sub-step gives the very doubles of the Python one (see .compiled)
            status = compiled.substep(packed, lo, hi, Ulo, Uhi, h_hi, *factors) if packed is not None else None
            status = (compiled.FALLBACK,) if status is None else status
            if status[0] == compiled.NO_APRIORI:
                ok = False
                break
            if status[0] == compiled.OK:
                (Blo, Bhi), (nlo, nhi), share = status[1:]
            else:
                B = apriori_enclosure(model, lo, hi, Ulo, Uhi, h_hi)
                if B is None:
                    ok = False
                    break
                Blo, Bhi = B
                nlo, nhi, share = _endpoint(model, lo, hi, Ulo, Uhi, hs, Blo, Bhi)
            piece = _tube_of_step(model, lo, hi, Ulo, Uhi, hs, Blo, Bhi) if want_tube else (Blo, Bhi)
            tube = piece if tube is None else box_hull(*tube, *piece)
            if share > REMAINDER_SHARE and substeps < MAX_SUBSTEPS:
                ok = False                 # the remainder dominates: a shorter step is tighter
                break
            if z_form:
                z = z_space_endpoint(model, lo, hi, Ulo, Uhi, hs, Blo, Bhi)
                refined = krawczyk_contract(model, nlo, nhi, *z)
                if refined is None:
                    raise ReachError(f"validated step: the x-space and z-space enclosures of the end of "
                                     f"box {lo}..{hi}, step {hs} are inconsistent")
                nlo, nhi = refined
            lo, hi = nlo, nhi
        if ok:
            return lo, hi, tube[0], tube[1], substeps, z
    raise ReachError(f"validated step: no a-priori enclosure for box {Slo}..{Shi} under U = {Ulo}..{Uhi} "
                     f"within {MAX_SUBSTEPS} sub-steps of tau = {tau}")


def substep_data(model, tau, substeps):
    """``(h, h_hi, packed programs, remainder factors)`` of a sub-step ``h = tau / substeps``
    (cached per plant: exact rational work kept out of the hot path)."""
    cache = model.__dict__.setdefault("substep_data", {})
    key = (tau, substeps)
    out = cache.get(key)
    if out is None or out[2] is not compiled.programs(model, out[0]):
        hs = tau / substeps
        h_lo, h_hi = fraction_enclosure(hs)
        packed = compiled.programs(model, hs)
        out = (hs, h_hi, packed, _remainder_factors(model, h_lo, h_hi, t_from_zero=False))
        cache[key] = out
    return out


def _substep_counts():
    k = 1
    while k <= MAX_SUBSTEPS:
        yield k
        k *= 2


def _tube_of_step(model, Slo, Shi, Ulo, Uhi, h, Blo, Bhi, pieces=TIME_PIECES):
    """Hull of validated Taylor tube pieces over ``[0, h]`` (tighter than the a-priori box)."""
    tube = None
    for p in range(pieces):
        a = fraction_enclosure(h * p / pieces)[0]
        b = fraction_enclosure(h * (p + 1) / pieces)[1]
        piece = tube_piece(model, Slo, Shi, Ulo, Uhi, max(a, 0.0), b, Blo, Bhi)
        tube = piece if tube is None else box_hull(*tube, *piece)
    return tube


def reach_step(model, S, U=None, tau=None, z_form=True, tube=True):
    """Validated one-period reach set ``RT_τ(S, U)`` (paper eq. 12) and the tube over ``[0, τ]``.

    Parameters
    ----------
    model : CompiledPlant
    S : Box or (lower, upper)
        Initial states.
    U : Box or (lower, upper), optional
        Constant inputs (zero-order hold); default the plant's ``U``.
    tau : Fraction or str, optional
        The period; default the plant's.  Exact (a float would not be).
    z_form : bool
        Intersect with the z-space form (default).
    tube : bool
        Validated Taylor pieces for the tube (else the a-priori boxes).

    Returns
    -------
    ReachStep
    """
    Slo, Shi = as_box(S, model.n, "reach_step S")
    Ulo, Uhi = (model.U_lo, model.U_hi) if U is None else as_box(U, model.m, "reach_step U")
    h = None if tau is None else Fraction(tau)
    lo, hi, tlo, thi, subs, z = step_lists(model, Slo, Shi, Ulo, Uhi, h, z_form=z_form, want_tube=tube)
    return ReachStep(end=Box(lo, hi), tube=Box(tlo, thi), substeps=subs,
                     z_end=None if z is None else Box(*z))
