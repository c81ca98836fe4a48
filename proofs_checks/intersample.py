"""Claim ``intersample``: the validated one-period tube from Ω under U lies in X (continuous-time
constraint semantics); ``not_applicable`` under sample-time semantics, as the certificate states."""

from verifiedrmpc.rmpc.regions import violation_text, set_contains_box

from .base import claim
from .w_sound import audit

ID = "intersample"


def check(ctx):
    if ctx.plant.constraints == "sampled":
        return claim(ID, "not_applicable", "rigorous", "sample-time semantics: the constraints are claimed at the "
                                                       "sampling instants only")
    if ctx.missing("Omega"):
        return claim(ID, "inconclusive", "rigorous", "Ω was not established: " + "; ".join(ctx.design.reasons))
    tube = audit(ctx).tube
    status, worst = set_contains_box(ctx.plant.sets["X"], list(tube.lower), list(tube.upper))
    if status == "pass":
        return claim(ID, "pass", "rigorous", f"the validated tube from Ω under U over one period lies in X "
                                              f"(tube upper {[round(float(v), 4) for v in tube.upper]})")
    # an outer tube beyond X proves nothing about a true trajectory: inconclusive, with the amount
    return claim(ID, "inconclusive", "rigorous", f"the validated tube from Ω is not inside X ({violation_text(ctx.plant.sets['X'], worst)})")
