"""Claim ``fl_derivation``: the feedback linearization is valid where the method uses it.

* symbolically, ``M (f + G u(x, v)) ≡ A_c T + B_c v`` (the closed loop is the Brunovsky chain);
* ``R(x)`` nonsingular on a box containing ``Ω ⊕ E`` and the one-period tube from Ω;
* ``T`` injective on a box containing ``X ⊕ E`` and the tube (a regular interval Jacobian);
* a closed-form ``T⁻¹`` is the right branch there.
"""

import numpy as np
import sympy

from verifiedrmpc.errors import LinearizationError
from verifiedrmpc.reach.boxes import box_add, box_hull
from verifiedrmpc.reach.regularity import decoupling_regularity, inverse_branch_check, jacobian_regularity
from verifiedrmpc.symbolic.linearization import is_identically_zero

from .base import claim

ID = "fl_derivation"


def check(ctx):
    lin, plant, d = ctx.lin, ctx.plant, ctx.design
    closed = lin.M * (plant.f + plant.G * lin.u) - lin.A_c * lin.T - lin.B_c * sympy.Matrix(lin.v)
    symbols = list(lin.states) + list(lin.v)
    try:
        undecided = [i for i, e in enumerate(closed) if not is_identically_zero(sympy.expand(e), symbols)]
    except LinearizationError as exc:
        return claim(ID, "inconclusive", "rigorous", f"the Brunovsky identity could not be decided: {exc}")
    if undecided:
        return claim(ID, "fail", "rigorous", f"M (f + G u(x, v)) differs from A_c T + B_c v in row(s) "
                                              f"{[i + 1 for i in undecided]}", witness={"rows": [i + 1 for i in undecided]})
    missing = ctx.missing("Omega_E", "intersample_tube", "injectivity_box")
    if missing:
        return claim(ID, "inconclusive", "rigorous", f"the identity holds, but the regions were not computed "
                                                     f"(design refused: {'; '.join(d.reasons)})")
    omE, tube, inj = d.sets["Omega_E"], d.sets["intersample_tube"], d.sets["injectivity_box"]
    r_box = box_hull(list(omE.lower), list(omE.upper), list(tube.lower), list(tube.upper))
    r_box = (np.array(r_box[0]), np.array(r_box[1]))
    XE = (np.asarray(d.sets["X"].lower), np.asarray(d.sets["X"].upper))
    XE = box_add(list(XE[0]), list(XE[1]), list(d.sets["E"].lower), list(d.sets["E"].upper))
    big = box_hull(*XE, list(tube.lower), list(tube.upper))
    if not (np.all(np.asarray(inj.lower) <= big[0]) and np.all(np.asarray(inj.upper) >= big[1])):
        return claim(ID, "fail", "rigorous", "the design's injectivity box does not contain X ⊕ E and the tube")
    box = (np.asarray(inj.lower), np.asarray(inj.upper))
    parts = {"R": decoupling_regularity(lin, r_box, backend=ctx.backend),
             "T": jacobian_regularity(lin, box, backend=ctx.backend),
             "T_inv": inverse_branch_check(lin, box, backend=ctx.backend)}
    statuses = [p["status"] for p in parts.values() if p["status"] != "not_applicable"]
    detail = (f"Brunovsky identity holds symbolically; R on hull(Ω ⊕ E, tube): {parts['R']['status']}; "
              f"T injective on hull(X ⊕ E, tube): {parts['T']['status']}; closed-form T^-1 branch: "
              f"{parts['T_inv']['status']}")
    if all(s == "pass" for s in statuses):
        return claim(ID, "pass", "rigorous", detail, parts=parts)
    worst = "fail" if "fail" in statuses else "inconclusive"
    witness = next((p["witness"] for p in parts.values() if p["status"] == "fail"), None)
    return claim(ID, worst, "rigorous", detail + ". " + "; ".join(f"{k}: {p['detail']}" for k, p in parts.items()
                                                                  if p["status"] not in ("pass", "not_applicable")),
                 witness=witness, parts=parts)
