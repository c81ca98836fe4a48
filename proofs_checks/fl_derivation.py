"""Claim ``fl_derivation``: the feedback linearization is valid where the method uses it.

* symbolically, ``M (f + G u(x, v)) ≡ A_c T + B_c v`` (the closed loop is the Brunovsky chain);
* ``R(x)`` nonsingular on a box containing ``Ω ⊕ E`` and the one-period tube from Ω;
* ``T`` injective on a box containing ``X ⊕ E`` and the tube (a regular interval Jacobian);
* a closed-form ``T⁻¹`` is the right branch there;
* the equilibrium the controller regulates to, ``x_e = 0``, has ``T(0) = 0`` and ``f(0) = 0``.
"""

import numpy as np
import sympy

from verifiedrmpc.errors import LinearizationError
from verifiedrmpc.reach.boxes import box_add, box_hull
from verifiedrmpc.reach.regularity import (decoupling_regularity, equilibrium_check, inverse_branch_check,
                                           jacobian_regularity)
from verifiedrmpc.symbolic.linearization import is_identically_zero

from .base import claim

ID = "fl_derivation"


def brunovsky_pieces(plant, lin):
    """The identity ``M (f + G u(x, v)) ≡ A_c T + B_c v`` cut into small identities, each decided
    on its own (the whole expression can be too large for SymPy to simplify):

    * inside each chain, ``M_r f ≡ T_{r+1}`` and ``M_r G ≡ 0``;
    * at a chain's end, ``M_r f ≡ b_i`` and ``M_r G ≡ R_i``;
    * ``u ≡ R⁻¹ (v − b)``, i.e. ``R u + b − v ≡ 0``, decided once with the entries of R and b as
      independent symbols (a rational identity) and once for the derived ``u`` itself.

    Yields ``(label, expression, symbols)``; the identity holds when every expression is 0."""
    x = list(lin.states)
    Mf, MG = lin.M * plant.f, lin.M * plant.G
    start = 0
    for i, rho in enumerate(lin.relative_degree):
        for k in range(rho):
            r = start + k
            if k < rho - 1:
                yield f"row {r + 1}: M f = T_{r + 2}", Mf[r] - lin.T[r + 1], x
                for j in range(lin.m):
                    yield f"row {r + 1}: (M G)[{j + 1}] = 0", MG[r, j], x
            else:
                yield f"row {r + 1}: M f = b_{i + 1}", Mf[r] - lin.b[i], x
                for j in range(lin.m):
                    yield f"row {r + 1}: (M G)[{j + 1}] = R[{i + 1},{j + 1}]", MG[r, j] - lin.R[i, j], x
        start += rho
    m = lin.m
    Rs = sympy.Matrix(m, m, lambda a, b: sympy.Symbol(f"r{a}{b}"))
    bs = sympy.Matrix(m, 1, lambda a, b: sympy.Symbol(f"b{a}"))
    vs = sympy.Matrix(lin.v)
    generic = Rs * (Rs.adjugate() * (vs - bs) / Rs.det()) + bs - vs
    for a in range(m):
        yield f"R adj(R) (v - b) / det R + b = v (generic, row {a + 1})", sympy.cancel(generic[a]), list(Rs) + list(bs) + list(vs)
    law = lin.R * lin.u + lin.b - vs
    for a in range(m):
        yield f"R u + b = v (row {a + 1})", law[a], x + list(lin.v)


def check(ctx):
    lin, plant, d = ctx.lin, ctx.plant, ctx.design
    failed, undecided = [], []
    for label, expr, symbols in brunovsky_pieces(plant, lin):
        try:
            if not is_identically_zero(sympy.expand(expr), symbols):
                failed.append(label)
        except LinearizationError:
            try:
                if not is_identically_zero(sympy.simplify(sympy.cancel(sympy.together(expr))), symbols):
                    failed.append(label)
            except LinearizationError:
                undecided.append(label)
    if failed:
        return claim(ID, "fail", "rigorous", "M (f + G u(x, v)) differs from A_c T + B_c v: " + "; ".join(failed),
                     witness={"identities": failed})
    eq = equilibrium_check(plant, lin)
    if eq["status"] != "pass":
        return claim(ID, "fail" if eq["status"] == "fail" else "inconclusive", "rigorous",
                     f"the equilibrium x_e = 0 the controller regulates to: {eq['detail']}", eq.get("witness"))
    if undecided:
        return claim(ID, "inconclusive", "rigorous", "SymPy could not decide: " + "; ".join(undecided))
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
        # the regions the method uses are not covered: nothing about T is proved there
        return claim(ID, "inconclusive", "rigorous", "the design's injectivity box does not contain X ⊕ E and the "
                                                     "tube, so T's injectivity there is not established")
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
