"""Shared by the empirical claims: one rule for reading a claim's result off the campaign.

Every empirical claim is *inconclusive* when no campaign ran (the design is refused), *fail*
when the campaign found a violation (with the claim's first witness over the runs), and *pass*
otherwise.  A claim module says only what it counts and how its result reads
(:class:`Finding`); :func:`empirical_claim` applies the rule.
"""

from dataclasses import dataclass, field

from .base import claim

__all__ = ["Finding", "empirical_claim", "runs_x_steps", "witness", "NO_CAMPAIGN"]

#: The detail of an empirical claim when no campaign ran.
NO_CAMPAIGN = "no campaign ran (the design is refused)"


@dataclass(frozen=True)
class Finding:
    """What the campaign shows for one claim: the number of ``violations``, the ``success``
    detail (read when there is none; ``None`` otherwise), the ``failure`` detail (default: the count over the
    campaign's runs and steps), a ``fallback`` witness for a claim whose runs recorded none, and
    ``extra`` keys of the result (either way)."""

    violations: int
    success: str
    failure: str = None
    fallback: dict = None
    extra: dict = field(default_factory=dict)


def runs_x_steps(campaign):
    """``"R runs x S steps"`` of a campaign block."""
    return f"{campaign.get('runs')} runs x {campaign.get('steps')} steps"


def witness(ctx, key):
    """The first witness of ``key`` over the runs (run, seed, strategy, step and the data to
    re-check it; :func:`verifiedrmpc.sim.campaign.replay_run` reruns the run)."""
    return (ctx.campaign.get("witnesses") or {}).get(key)


def empirical_claim(ctx, id_, judge):
    """The result of the empirical claim ``id_`` (module docstring): ``judge(campaign, design)``
    returns its :class:`Finding` when a campaign ran."""
    if ctx.campaign is None:
        return claim(id_, "inconclusive", "empirical", NO_CAMPAIGN)
    found = judge(ctx.campaign, ctx.design)
    if not found.violations:
        return claim(id_, "pass", "empirical", found.success, **found.extra)
    failure = found.failure
    if failure is None:
        failure = f"{found.violations} violation(s) in {runs_x_steps(ctx.campaign)}"
    first = witness(ctx, id_)
    if not first and found.fallback is not None:
        first = found.fallback
    return claim(id_, "fail", "empirical", failure, first, **found.extra)
