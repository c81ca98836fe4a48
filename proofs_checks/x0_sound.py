"""Claim ``x0_sound``: ``T(X0) ⊆ Z`` and ``X0 ⊆ X`` (outward-rounded enclosures, bisected)."""

from verifiedrmpc.rmpc.regions import violation_text, set_contains_box, verify_x0

from ._regions import z_box
from .base import claim

ID = "x0_sound"


def check(ctx):
    if ctx.missing("Z", "X0"):
        return claim(ID, "inconclusive", "rigorous", "no X0 was established: " + "; ".join(ctx.design.reasons))
    X0 = ctx.design.sets["X0"]
    box = (list(map(float, X0.lower)), list(map(float, X0.upper)))
    status, worst = set_contains_box(ctx.plant.sets["X"], *box)
    if status != "pass":
        witness = None
        X = ctx.plant.sets["X"]
        if status == "fail" and hasattr(X, "lower"):
            i = worst[0]
            side = box[1][i] if float(box[1][i]) > float(X.upper[i]) else box[0][i]
            witness = {"coordinate": i, "x0_end": float(side), "X": [str(X.lower[i]), str(X.upper[i])]}
        return claim(ID, status if witness is not None else "inconclusive", "rigorous",
                     f"X0 is not inside X ({violation_text(X, worst)})", witness)
    res = verify_x0(ctx.model, box, z_box(ctx))
    return claim(ID, res["status"], "rigorous", res["detail"] + ("; X0 lies in X" if res["status"] == "pass" else ""),
                 res["witness"])
