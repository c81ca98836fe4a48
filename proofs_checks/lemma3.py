"""Claim ``lemma3`` (empirical, from the campaign): every true state ``x_{k+j}`` lay in its reach
set ``X_{k+j|k}`` (Lemma 3), checked at every step of every run."""

from ._campaign import Finding, empirical_claim, runs_x_steps

ID = "lemma3"


def check(ctx):
    return empirical_claim(ctx, ID, judge)


def judge(campaign, design):
    return Finding(int(campaign.get("lemma3_violations", 0)),
                   "every true state x_(k+j) lay in its reach set X_(k+j|k): "
                   f"no violation in {runs_x_steps(campaign)}")
