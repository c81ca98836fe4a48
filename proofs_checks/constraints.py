"""Claim ``constraints`` (empirical): ``x(t) ∈ X`` at and between the samples and ``u ∈ U`` on
the true plant, over the whole campaign."""

from ._campaign import no_campaign, witness
from .base import claim

ID = "constraints"


def check(ctx):
    if no_campaign(ctx):
        return claim(ID, "inconclusive", "empirical", "no campaign ran (the design is refused)")
    c = ctx.campaign
    xs, us = int(c.get("state_violations", 0)), int(c.get("input_violations", 0))
    if xs or us:
        return claim(ID, "fail", "empirical", f"{xs} state and {us} input violation(s)", witness(ctx, "constraints"))
    return claim(ID, "pass", "empirical", f"x(t) in X (also between samples) and u in U in all {c.get('runs')} runs "
                                          f"x {c.get('steps')} steps")
