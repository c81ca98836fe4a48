"""Claim ``z_sound``: ``T⁻¹(Z) ⊆ X`` (every state of the injectivity box that T maps into Z lies in X).

Re-verified from the stored Z: the preimage hull is enclosed again (closed-form ``T⁻¹`` where its
branch is verified on the box, Krawczyk branch and bound otherwise) and compared with X; a
refusal names the coordinate and a point of Z whose verified preimage leaves X.
"""

from verifiedrmpc.rmpc.regions import verify_z

from ._regions import closed_form_ok, injectivity_box, z_box
from .base import claim

ID = "z_sound"


def check(ctx):
    if ctx.missing("Z"):
        return claim(ID, "inconclusive", "rigorous", "no Z was established: " + "; ".join(ctx.design.reasons))
    box = injectivity_box(ctx)
    res = verify_z(ctx.model, z_box(ctx), box, ctx.plant.sets["X"], closed_form=closed_form_ok(ctx, box))
    ctx.cache["omega"] = res.get("omega")
    return claim(ID, res["status"], "rigorous", res["detail"], res["witness"])
