"""Claim ``recursive_feasibility`` (empirical, from the campaign): every step after a feasible start had a plan that passed the outward-rounded check."""

from ._campaign import Finding, empirical_claim, runs_x_steps

ID = "recursive_feasibility"


def check(ctx):
    return empirical_claim(ctx, ID, judge)


def judge(campaign, design):
    return Finding(int(campaign.get("recursive_feasibility_violations", 0)),
                   "every step after a feasible start had a plan that passed the outward-rounded check: "
                   f"no violation in {runs_x_steps(campaign)}; {campaign.get('fallbacks', 0)} fallback(s) to the "
                   f"verified candidate, {campaign.get('infeasible', 0)} QP(s) infeasible or rejected")
