"""Claim ``constraints`` (empirical): ``x(t) ∈ X`` at and between the samples and ``u ∈ U`` on
the true plant, over the whole campaign."""

from ._campaign import Finding, empirical_claim

ID = "constraints"


def check(ctx):
    return empirical_claim(ctx, ID, judge)


def judge(campaign, design):
    xs, us = int(campaign.get("state_violations", 0)), int(campaign.get("input_violations", 0))
    return Finding(xs + us, f"x(t) in X (also between samples) and u in U in all {campaign.get('runs')} runs "
                            f"x {campaign.get('steps')} steps",
                   failure=f"{xs} state and {us} input violation(s)")
