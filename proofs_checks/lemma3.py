"""Claim ``lemma3`` (empirical, from the campaign): every true state ``x_{k+j}`` lay in its reach
set ``X_{k+j|k}`` (Lemma 3), checked at every step of every run."""

from ._campaign import no_campaign, witness
from .base import claim

ID = "lemma3"


def check(ctx):
    if no_campaign(ctx):
        return claim(ID, "inconclusive", "empirical", "no campaign ran (the design is refused)")
    c = ctx.campaign
    bad = int(c.get("lemma3_violations", 0))
    runs, steps = c.get("runs"), c.get("steps")
    if bad:
        return claim(ID, "fail", "empirical", f"{bad} violation(s) in {runs} runs x {steps} steps", witness(ctx, "lemma3"))
    return claim(ID, "pass", "empirical", "every true state x_(k+j) lay in its reach set X_(k+j|k): "
                                          f"no violation in {runs} runs x {steps} steps")
