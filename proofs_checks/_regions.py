"""Shared by the region claims: the injectivity box and whether the closed-form inverse is usable."""

import numpy as np

from verifiedrmpc.reach.regularity import inverse_branch_check


def injectivity_box(ctx):
    b = ctx.design.sets.get("injectivity_box")
    if b is None:
        X, E = ctx.design.sets["X"], ctx.design.sets["E"]
        from verifiedrmpc.reach.boxes import box_add
        return box_add(list(X.lower), list(X.upper), list(E.lower), list(E.upper))
    return list(map(float, b.lower)), list(map(float, b.upper))


def closed_form_ok(ctx, box):
    key = ("closed_form", tuple(box[0]), tuple(box[1]))
    if key not in ctx.cache:
        res = inverse_branch_check(ctx.lin, (np.array(box[0]), np.array(box[1])), backend=ctx.backend)
        ctx.cache[key] = res["status"] == "pass"
    return ctx.cache[key]


def z_box(ctx):
    Z = ctx.design.sets["Z"]
    return list(map(float, Z.lower)), list(map(float, Z.upper))


def z_member(ctx):
    """``x ↦ T(x) ∈ Z`` verified (rigorous point enclosure inside Z)."""
    zlo, zhi = z_box(ctx)

    def member(x):
        lo, hi = ctx.model.T.natural(list(x), list(x))
        return all(a >= b for a, b in zip(lo, zlo)) and all(a <= b for a, b in zip(hi, zhi))
    return member
