"""Claim ``stability`` (empirical).  Paper scheme (Theorem 2): the true ``z_k`` of every run enters
the z-projection of ``C_p`` (the terminal controller's robust invariant set) and stays there.
Tube scheme: the nominal ``z̄_{0|k}`` enters ``P_f`` and the true ``z_k`` enters ``P_f ⊕ S``, and
both stay.  The entry step of each run is reported."""

from ._campaign import Finding, empirical_claim

ID = "stability"


def check(ctx):
    return empirical_claim(ctx, ID, judge)


def judge(campaign, design):
    runs = campaign.get("summaries", [])
    target = ("z̄_0 in P_f and z in P_f ⊕ S" if design.controller.get("scheme", "paper") == "tube"
              else "proj_z(C_p)")
    entries = [r.get("stability_entry_step") for r in runs]
    missing = [r for r in runs if r.get("stability_entry_step") is None]
    if missing:
        r = missing[0]
        return Finding(len(missing), None, failure=f"{len(missing)} run(s) did not enter {target} and stay",
                       fallback={"run": r.get("index"), "seed": r.get("seed"), "strategy": r.get("strategy")},
                       extra={"entry_steps": entries})
    worst = max(entries) if entries else None
    return Finding(0, f"every run entered {target} and stayed; latest entry at step {worst}",
                   extra={"entry_steps": entries})
