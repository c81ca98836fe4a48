"""Shared by the empirical claims: the campaign block and the first witness of a claim."""


def no_campaign(ctx):
    return ctx.campaign is None


def witness(ctx, key):
    """The first witness of ``key`` over the runs (run, seed, strategy, step and the data to
    re-check it; :func:`verifiedrmpc.sim.campaign.replay_run` reruns the run)."""
    return (ctx.campaign.get("witnesses") or {}).get(key)
