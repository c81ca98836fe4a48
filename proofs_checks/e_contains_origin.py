"""Claim ``e_contains_origin``: E (and D) are convex and contain 0 (decided exactly).

Boxes and H-polytopes are convex by construction; ``0 ∈ E`` is decided on the plant file's exact
numbers (SymPy comparisons, no float conversion).
"""

from .base import claim

ID = "e_contains_origin"


def check(ctx):
    bad = [name for name in ("E", "D") if name in ctx.plant.sets and not ctx.plant.sets[name].contains_origin()]
    if bad:
        return claim(ID, "fail", "rigorous", f"{', '.join(bad)} does not contain the origin (exact check)",
                     witness={"sets": bad, "point": [0] * ctx.plant.n})
    names = "E and D" if "D" in ctx.plant.sets else "E"
    return claim(ID, "pass", "rigorous", f"{names} convex (box / H-polytope) with 0 inside (exact rational check)")
