"""Claim ``initial_feasibility``: the most constrained QP at k = 0 (global sets, the stored initial
input boxes, the solve margin; tube scheme: λ = 0, ``Z ⊖ S``, ``K(S ⊕ Ẽ_max)``) is feasible at
every vertex of a box ``B0 ⊇ T(X0 ⊕ E) ⊕ [−r̄, r̄]``: each of the 2ⁿ stored vertex plans is
checked again with outward rounding against the rows built again from the stored sets, and
``B0`` is checked to contain the recomputed enclosure of ``T(X0 ⊕ E) ⊕ [−r̄, r̄]``.  By
convexity (the feasible set in ẑ is a projection of a polytope) the QP is then feasible on all
of B0.  That the initial input boxes are inner boxes is ``v_inner_sound``'s part."""

import itertools

import numpy as np

from verifiedrmpc.reach.boxes import box_add
from verifiedrmpc.rmpc.initial import initial_problem
from verifiedrmpc.rmpc.region import region_initial_feasibility
from verifiedrmpc.rmpc.tube import tube_tightening
from verifiedrmpc.rmpc.regions import image_hull

from .base import claim

ID = "initial_feasibility"


def _outside_b0(ctx, X0, B0):
    """A corner x of X0 whose rigorous point enclosure of T(x) lies outside B0 in a coordinate."""
    for corner in itertools.product(*zip(X0.lower, X0.upper)):
        x = [float(v) for v in corner]
        tlo, thi = ctx.model.T.natural(x, x)
        for i, (a, b) in enumerate(zip(tlo, thi)):
            if a > B0[1][i] or b < B0[0][i]:
                return {"x": x, "coordinate": i, "T_lower": a, "T_upper": b, "B0": [B0[0][i], B0[1][i]]}
    return None


def stored_problem(ctx):
    """The most constrained QP at k = 0 formed again from the stored sets and the stored initial
    input boxes (tube scheme: ``Z ⊖ S`` and ``K(S ⊕ Ẽ_max)`` from the stored S)."""
    d = ctx.design
    Z, V = d.sets["Z"], d.sets["V_inner_global"]
    Zl, Vl = (list(Z.lower), list(Z.upper)), (list(V.lower), list(V.upper))
    boxes = (d.controller.get("initial_input_boxes") or {}).get("boxes") or None
    V_steps = None if not boxes else [(list(lo), list(hi)) for lo, hi in boxes]
    scheme = d.controller.get("scheme", "paper")
    g_S = tV = None
    if scheme == "tube":
        _, tV, g_S, _ = tube_tightening(d.sets["S"], d.sets["E_tilde_max"], np.asarray(d.controller["K"], float), Zl, Vl)
    return initial_problem(scheme, d.data, d.controller, d.glob, Zl, Vl, d.sets["P_f"], V_steps, g_S=g_S, tV=tV)


def check(ctx):
    d = ctx.design
    tube = d.controller.get("scheme", "paper") == "tube"
    if ctx.missing("P_f", "V_inner_global", *(("S",) if tube else ())) or d.glob is None:
        return claim(ID, "inconclusive", "rigorous", "no X0 or terminal set: " + "; ".join(d.reasons))
    if d.sets.get("Z0") is not None:
        region = d.controller.get("region") or {}
        if not d.vertex_plans or "P_b" not in region:
            return claim(ID, "inconclusive", "rigorous", "the start region carries no verified plans")
        status, detail, witness = region_initial_feasibility(stored_problem(ctx), d.sets["Z0"], d.vertex_plans,
                                                            region["P_b"], d.sets["E_tilde_max"], d.controller["r_bar"])
        return claim(ID, status, "rigorous", detail, witness)
    B0 = d.checks.get("initial_feasibility", {}).get("B0")
    if d.sets.get("X0") is None:
        return claim(ID, "inconclusive", "rigorous", "no X0 was established: " + "; ".join(d.reasons))
    if B0 is None or not d.vertex_plans:
        return claim(ID, "inconclusive", "rigorous", "the design holds no verified vertex plans")
    X0 = d.sets["X0"]
    r_bar = list(map(float, d.controller["r_bar"]))
    lo, hi = image_hull(ctx.model, *box_add(list(X0.lower), list(X0.upper), list(ctx.model.E_lo), list(ctx.model.E_hi)))
    lo, hi = box_add(lo, hi, [-r for r in r_bar], r_bar)
    if not (np.all(np.asarray(B0[0]) <= lo) and np.all(np.asarray(B0[1]) >= hi)):
        witness = _outside_b0(ctx, X0, B0)
        if witness is not None:
            return claim(ID, "fail", "rigorous", "B0 does not contain T(X0 ⊕ E): T at a point of X0 lies outside it",
                         witness)
        return claim(ID, "inconclusive", "rigorous", "B0 is not proved to contain T(X0 ⊕ E) ⊕ [−r̄, r̄]")
    problem = stored_problem(ctx)
    plans = {tuple(p["vertex"]): np.asarray(p["plan"], dtype=float) for p in d.vertex_plans}
    worst = np.inf
    for corner in itertools.product(*zip(*B0)):
        key = tuple(float(c) for c in corner)
        if key not in plans:
            return claim(ID, "inconclusive", "rigorous", f"no plan stored for the vertex {list(key)}")
        z = np.array(key)
        if plans[key].shape != (problem.plan_length, ctx.model.m):
            return claim(ID, "inconclusive", "rigorous", f"the stored plan at vertex {list(key)} has shape "
                         f"{plans[key].shape}, expected {(problem.plan_length, ctx.model.m)}")
        chk = problem.check(z, plans[key])
        if not chk.ok:
            return claim(ID, "inconclusive", "rigorous", f"the stored plan at vertex {list(key)} fails the rigorous "
                         f"check at {chk.worst}")
        worst = min(worst, chk.min_slack)
    return claim(ID, "pass", "rigorous", f"verified plans at all {len(plans)} vertices of B0 ⊇ T(X0 ⊕ E) ⊕ [−r̄, r̄] "
                                          f"(smallest slack {worst:.3g})")
