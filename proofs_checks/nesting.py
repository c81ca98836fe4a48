"""Claim ``nesting`` (empirical, from the campaign): reach sets at k+1 inside those at k, support values non-increasing and capped, input boxes growing."""

from ._campaign import Finding, empirical_claim, runs_x_steps

ID = "nesting"


def check(ctx):
    return empirical_claim(ctx, ID, judge)


def judge(campaign, design):
    what = ("reach sets at k+1 inside those at k, input boxes growing (the tube scheme's tightening is constant)"
            if design.controller.get("scheme", "paper") == "tube" else
            "reach sets at k+1 inside those at k, support values non-increasing and capped, input boxes growing")
    return Finding(int(campaign.get("nesting_violations", 0)), f"{what}: no violation in {runs_x_steps(campaign)}")
