"""Claim ``x0_sound``: ``T(X0) ⊆ Z`` and ``X0 ⊆ X`` (outward-rounded enclosures, bisected); with a
start region Z0 (tube scheme) also: the stored rows' exact vertex set is the stored one, Z0 ⊆ Z,
``T(X0) ⊆ Z0`` and ``X0_reach ⊇ {x ∈ X : T(x) ∈ Z0}`` (the preimage hull of Z0's box hull,
enclosed again)."""

from fractions import Fraction

import numpy as np

from verifiedrmpc.rmpc.region import exact_vertices, interval_dot_upper, region_box
from verifiedrmpc.rmpc.regions import image_hull, preimage_hull, violation_text, set_contains_box, verify_x0

from ._regions import closed_form_ok, injectivity_box, z_box
from .base import claim

ID = "x0_sound"


def check(ctx):
    if ctx.missing("Z", "X0"):
        return claim(ID, "inconclusive", "rigorous", "no X0 was established: " + "; ".join(ctx.design.reasons))
    X0 = ctx.design.sets["X0"]
    box = (list(map(float, X0.lower)), list(map(float, X0.upper)))
    status, worst = set_contains_box(ctx.plant.sets["X"], *box)
    if status != "pass":
        witness = None
        X = ctx.plant.sets["X"]
        if status == "fail" and hasattr(X, "lower"):
            i = worst[0]
            side = box[1][i] if float(box[1][i]) > float(X.upper[i]) else box[0][i]
            witness = {"coordinate": i, "x0_end": float(side), "X": [str(X.lower[i]), str(X.upper[i])]}
        return claim(ID, status if witness is not None else "inconclusive", "rigorous",
                     f"X0 is not inside X ({violation_text(X, worst)})", witness)
    res = verify_x0(ctx.model, box, z_box(ctx))
    if res["status"] == "pass" and ctx.design.sets.get("Z0") is not None:
        return _region(ctx, box)
    return claim(ID, res["status"], "rigorous", res["detail"] + ("; X0 lies in X" if res["status"] == "pass" else ""),
                 res["witness"])


def _region(ctx, X0):
    """The start region's part of the claim (module docstring)."""
    Z0 = ctx.design.sets["Z0"]
    stored = getattr(Z0, "exact_vertices", None)
    if not stored:
        return claim(ID, "inconclusive", "rigorous", "the start region Z0 carries no exact vertex set")
    got = exact_vertices(Z0.A, Z0.b)
    if set(got) != set(stored):
        return claim(ID, "fail", "rigorous", f"the stored vertices of Z0 ({len(stored)}) are not the exact vertex set "
                                             f"of its rows ({len(got)} vertices)")
    zlo, zhi = z_box(ctx)
    for w in got:
        if any(v < Fraction(a) or v > Fraction(b) for v, a, b in zip(w, zlo, zhi)):
            return claim(ID, "fail", "rigorous", f"the vertex {[float(v) for v in w]} of Z0 lies outside Z",
                         {"vertex": [str(v) for v in w]})
    tlo, thi = image_hull(ctx.model, *X0)
    if not np.all(interval_dot_upper(Z0.A, np.asarray(tlo), np.asarray(thi)) <= Z0.b):
        return claim(ID, "inconclusive", "rigorous", "T(X0) ⊆ Z0 is not proven (the image hull of X0 crosses a row)")
    reach = (ctx.design.controller.get("initial_input_boxes") or {}).get("X0_reach")
    if reach is None:
        return claim(ID, "inconclusive", "rigorous", "the design gives no X0_reach")
    search = injectivity_box(ctx)
    hull, why = preimage_hull(ctx.model, region_box(got), search, closed_form=closed_form_ok(ctx, search))
    if hull is None:
        return claim(ID, "inconclusive", "rigorous", f"the preimage of Z0's box hull is not enclosed: {why}")
    lo, hi = np.asarray(hull.lower), np.asarray(hull.upper)
    inside = np.all(lo >= np.asarray(reach[0])) and np.all(hi <= np.asarray(reach[1]))
    if not inside:                                     # fails on NaN too
        return claim(ID, "inconclusive", "rigorous", "the preimage of Z0's box hull is not proven inside X0_reach")
    return claim(ID, "pass", "rigorous", f"Z0 = {{z : A z <= b}} has exactly the {len(got)} stored vertices (rational "
                                         "enumeration), all inside Z; X0 lies in X with T(X0) ⊆ Z0; {x ∈ X : T(x) ∈ Z0} "
                                         "⊆ X0_reach (the preimage hull of Z0's box hull, enclosed again)")
