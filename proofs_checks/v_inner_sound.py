"""Claim ``v_inner_sound``: ``V_inner_global ⊆ V(x)`` for every ``x ∈ Ω ⊕ E``, i.e.
``u(x, v) ∈ U`` on ``(Ω ⊕ E) × V_inner_global`` — the control law enclosed by bisection
(natural ∩ mean-value forms), every piece inside the exact U.  *fail* with a corner point whose
rigorous enclosure of ``u`` lies outside U."""

import itertools

import numpy as np

from verifiedrmpc.intervals import bound_range

from .base import claim

ID = "v_inner_sound"


def check(ctx):
    if ctx.missing("Omega_E", "V_inner_global"):
        return claim(ID, "inconclusive", "rigorous", "Ω ⊕ E or V_inner_global was not established: "
                     + "; ".join(ctx.design.reasons))
    d, model = ctx.design, ctx.model
    S, V = d.sets["Omega_E"], d.sets["V_inner_global"]
    lo = np.concatenate([S.lower, V.lower])
    hi = np.concatenate([S.upper, V.upper])
    ulo, uhi, info = bound_range(model.control_law.fn, lo, hi, budget=4096, tol=1e-9, backend=model.backend)
    ulo, uhi = ulo.ravel(), uhi.ravel()
    inside = np.all(ulo >= model.U_lo_inner) and np.all(uhi <= model.U_hi_inner)
    if inside:
        return claim(ID, "pass", "rigorous", f"u(x, v) ∈ U on (Ω ⊕ E) × V_inner_global: enclosure "
                     f"[{', '.join(f'{a:.6g}' for a in ulo)}] .. [{', '.join(f'{b:.6g}' for b in uhi)}] "
                     f"({info['pieces']} pieces)")
    for corner in itertools.product(*zip(lo, hi)):
        c = list(corner)
        a, b = model.control_law.natural(c, c)
        if any(x > h for x, h in zip(a, model.U_hi)) or any(y < l for y, l in zip(b, model.U_lo)):
            return claim(ID, "fail", "rigorous", "a corner of (Ω ⊕ E) × V_inner_global maps outside U",
                         witness={"x": c[:model.n], "v": c[model.n:], "u_lower": list(a), "u_upper": list(b)})
    return claim(ID, "inconclusive", "rigorous", "the enclosure of u over (Ω ⊕ E) × V_inner_global exceeds U; "
                 "no corner maps outside U")
