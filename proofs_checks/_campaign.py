"""Shared by the empirical claims: the campaign statistics and the first witness of a kind."""


def no_campaign(ctx):
    return ctx.campaign is None


def witness(ctx, key):
    """The first run summary with a violation of ``key`` (its seed, strategy, step, data)."""
    for run in ctx.campaign.get("per_run", []):
        w = (run.get("witnesses") or {}).get(key)
        if w is not None:
            out = {"run": run.get("index"), "seed": run.get("seed"), "strategy": run.get("strategy")}
            out.update(w)
            return out
    return None
