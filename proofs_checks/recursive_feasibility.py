"""Claim ``recursive_feasibility`` (empirical, from the campaign): every step after a feasible start had a plan that passed the outward-rounded check."""

from ._campaign import no_campaign, witness
from .base import claim

ID = "recursive_feasibility"


def check(ctx):
    if no_campaign(ctx):
        return claim(ID, "inconclusive", "empirical", "no campaign ran (the design is refused)")
    c = ctx.campaign
    bad = int(c.get("recursive_feasibility_violations", 0))
    runs, steps = c.get("runs"), c.get("steps")
    if bad:
        return claim(ID, "fail", "empirical", f"{bad} violation(s) in {runs} runs x {steps} steps", witness(ctx, "recursive_feasibility"))
    extra = ""
    if ID == "recursive_feasibility":
        extra = f"; {c.get('fallbacks', 0)} fallback(s) to the verified candidate, {c.get('infeasible', 0)} QP(s) infeasible or rejected"
    return claim(ID, "pass", "empirical", f"every step after a feasible start had a plan that passed the outward-rounded check: no violation in {runs} runs x {steps} steps" + extra)
