"""Claim ``cp_invariant``.  Paper scheme: ``C_p ⊆ Y`` and ``Φ C_p ⊕ D_N Ŵ_max ⊆ C_p`` (one verified
LP per facet).  Tube scheme: ``(A+BK) P_f ⊆ P_f``, ``P_f ⊆ Z ⊖ S`` and
``K P_f ⊆ V_inner_global ⊖ K(S ⊕ Ẽ_max)`` — the rows of ``Z ⊖ S`` and of the input are formed again
from the stored S and Ẽ_max (:func:`verifiedrmpc.rmpc.tube.tube_tightening`), lowered by the
construction margin ε, and ``P_f`` is checked against them and for nominal invariance with the
exact ``A + BK``.

The terminal dynamics are those of the exact ``A``, ``B`` with the float gain ``K``:
``Φ = [[A + BK, 0], [K, 0]]`` enclosed exactly; the rounding of its float midpoint is moved into
the disturbance as the box ``|Φ − Φ_mid| |p|max`` (``|p|max`` a verified bound on C_p), so the
check of the sets layer (:func:`verifiedrmpc.sets.certify_rpi`) runs on a float matrix without
losing rigor.  ``D_N Ŵ_max`` is formed again from the stored Ŵ_max (ε-enlarged as the design).
"""

import numpy as np

from verifiedrmpc.rmpc.exact import enclose, fmatmul, interval_map_outer, to_fractions
from verifiedrmpc.rmpc.terminal import eps_zonotope
from verifiedrmpc.rmpc.tube import closed_loop_enclosure, terminal_rows, tube_tightening, verify_tube_terminal
from verifiedrmpc.sets import Zonotope, certify_rpi, rigor

from .base import claim

ID = "cp_invariant"


def phi_enclosure(ctx):
    lin, K = ctx.lin, np.asarray(ctx.design.controller["K"], dtype=float)
    A, B, Kf = to_fractions(lin.A), to_fractions(lin.B), to_fractions(K)
    n, m = A.shape[0], B.shape[1]
    top = np.hstack([A + fmatmul(B, Kf), to_fractions(np.zeros((n, m)))])
    bottom = np.hstack([Kf, to_fractions(np.zeros((m, m)))])
    return enclose(np.vstack([top, bottom]))


def disturbance(ctx):
    d = ctx.design
    return interval_map_outer(eps_zonotope(d.sets["W_hat_max"], float(d.controller["eps"])), d.data.DN_lo, d.data.DN_hi)


def _check_tube(ctx):
    d = ctx.design
    if ctx.missing("P_f", "S", "Z", "V_inner_global", "E_tilde_max"):
        return claim(ID, "inconclusive", "rigorous", "P_f was not established: " + "; ".join(d.reasons))
    P, S, Z, V = d.sets["P_f"], d.sets["S"], d.sets["Z"], d.sets["V_inner_global"]
    K = np.asarray(d.controller["K"], dtype=float)
    _, _, g_S, g_V = tube_tightening(S, d.sets["E_tilde_max"], K, (list(Z.lower), list(Z.upper)),
                                     (list(V.lower), list(V.upper)))
    Y = terminal_rows(K, g_S, g_V, float(d.controller["eps"]))
    (Acl_lo, Acl_hi), _ = closed_loop_enclosure(ctx.lin.A, ctx.lin.B, K)
    status, detail = verify_tube_terminal(P, Acl_lo, Acl_hi, Y)
    text = (f"{P.n_constraints} facets; (A+BK)P_f ⊆ P_f, P_f ⊆ Z ⊖ S and K P_f ⊆ V_inner_global ⊖ K(S ⊕ Ẽ_max): "
            f"{status} (smallest verified margin {detail.get('min_margin_lower_bound', float('nan')):.3g})")
    failed = detail.get("containment") or {}
    if detail.get("contained_in_Y") == "fail" and "row" in failed:
        # the rows of Y_T: [I; −I] (Z ⊖ S), then [K; −K] (the input rows)
        row, n = int(failed["row"]), P.A.shape[1]
        part = f"Z ⊖ S (row {row})" if row < 2 * n else f"V_inner_global ⊖ K(S ⊕ Ẽ_max) (input row {row - 2 * n})"
        text += f"; P_f leaves {part} by at least {failed.get('violation_lower_bound', float('nan')):.3g}"
    return _result(status, detail, text)


def _result(status, detail, text):
    """The claim of a :func:`~verifiedrmpc.sets.certify_rpi` outcome: *fail* only with a
    re-checkable witness point (else *inconclusive*: no refutation)."""
    witness = None
    if status == "fail":
        witness = detail.get("witness") or (detail.get("containment") or {}).get("witness")
        if witness is None:
            status = "inconclusive"
    return claim(ID, status, "rigorous", text, witness)


def check(ctx):
    if ctx.design.controller.get("scheme", "paper") == "tube":
        return _check_tube(ctx)
    if ctx.missing("C_p", "Y", "W_hat_max"):
        return claim(ID, "inconclusive", "rigorous", "C_p was not established: " + "; ".join(ctx.design.reasons))
    d = ctx.design
    C, Y = d.sets["C_p"], d.sets["Y"]
    lo, hi = phi_enclosure(ctx)
    mid = lo + 0.5 * (hi - lo)
    rad = rigor.up(np.maximum(hi - mid, mid - lo))
    box = C.bounding_box_outer()
    pmax = np.maximum(np.abs(box.lower), np.abs(box.upper))
    spread = rigor.matvec_enclosure(rad, pmax)[1]
    D = disturbance(ctx)
    D = Zonotope(D.center, np.hstack([D.generators, np.diag(spread)]))
    status, detail = certify_rpi(C, mid, D, Y)
    text = (f"{C.n_constraints} facets; Φ C_p ⊕ D_N Ŵ_max ⊆ C_p and C_p ⊆ Y: {status} "
            f"(smallest verified margin {detail.get('min_margin_lower_bound', float('nan')):.3g})")
    return _result(status, detail, text)


