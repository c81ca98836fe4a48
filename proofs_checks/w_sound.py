"""Claim ``w_sound``: the W the design uses contains ``W_sound``, the rigorous bound of the
sampled-data mismatch over ``x_k ∈ Ω``, ``e_k ∈ E``, ``u_k ∈ U`` (with the input rounding).

``W_sound`` is recomputed here (W audit with this run's backend).  *fail* only with a witness —
a state of Ω, an error of E and an input of U whose validated one-period mismatch leaves W —
otherwise *inconclusive*, with W_sound's size relative to W.
"""

from verifiedrmpc.reach import audit_w, check_w
from verifiedrmpc.rmpc.tolerances import AUDIT_BUDGET, AUDIT_GRID, AUDIT_TIME_PIECES

from ._regions import z_member
from .base import claim

ID = "w_sound"


def audit(ctx):
    if "audit" not in ctx.cache:
        omega = ctx.cache.get("omega") or ctx.design.sets.get("Omega")
        ctx.cache["audit"] = audit_w(ctx.model, omega, grid=AUDIT_GRID, budget=AUDIT_BUDGET,
                                     time_pieces=AUDIT_TIME_PIECES)
    return ctx.cache["audit"]


def check(ctx):
    if ctx.missing("Omega", "W"):
        return claim(ID, "inconclusive", "rigorous", "Ω or W was not established: " + "; ".join(ctx.design.reasons))
    a = audit(ctx)
    W = ctx.design.sets["W"]
    if hasattr(W, "lower"):
        res = check_w(ctx.model, (list(W.lower), list(W.upper)), a, member=z_member(ctx))
        source = "W = W_sound (auto)" if ctx.plant.w_auto else "the configured W"
        detail = f"{source}: {res['detail']}; W_sound upper = {[float(f'{v:.4g}') for v in a.W_sound.upper]}"
        return claim(ID, res["status"], "rigorous", detail, res["witness"], ratio=res["ratio"])
    status, detail = W.contains_verified(a.W_sound)
    return claim(ID, "pass" if status == "pass" else "inconclusive", "rigorous",
                 f"W (H-polytope) ⊇ W_sound: {status} ({detail})")
