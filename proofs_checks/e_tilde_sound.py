"""Claim ``e_tilde_sound``: ``Ẽ_max ⊇ {T(x+e) − T(x) : x ∈ Ω, e ∈ E} ⊕ [−r̄, r̄]``, remainder
included, and ``0 ∈ Ẽ_max``.

Ẽ(hull Ω) is recomputed with this run's backend (zonotope form: Taylor residual with the Hessian
term ∩ mean-value residual) and the stored Ẽ_max must contain it.  For two zonotopes of the
same structure ``c + G_E ξ + diag(ρ) η`` (the E part and a box), ``Z' ⊆ Z`` holds when
``|c' − c| + |G_E' − G_E| 1 + ρ' <= ρ`` componentwise (write Z' = c + G_E ξ + [the rest] and bound
the rest by a box); ``0 ∈ Z`` when ``|c| <= ρ`` (take ξ = 0).  Both tests are exact comparisons
of floats, after outward rounding of the left-hand sides.
"""

import numpy as np

from verifiedrmpc.reach import error_set
from verifiedrmpc.sets import rigor

from .base import claim

ID = "e_tilde_sound"


def _split(Z, n):
    G = Z.generators
    if G.shape[1] != 2 * n:
        return None
    box = G[:, n:]
    if np.any(box - np.diag(np.diag(box))):
        return None
    return G[:, :n], np.diag(box)


def check(ctx):
    if ctx.missing("Omega", "E_tilde_max"):
        return claim(ID, "inconclusive", "rigorous", "Ω or Ẽ_max was not established: " + "; ".join(ctx.design.reasons))
    d = ctx.design
    n = ctx.model.n
    stored = d.sets["E_tilde_max"]
    r_bar = list(map(float, d.controller["r_bar"]))
    omega = d.sets["Omega"]
    fresh = error_set(ctx.model, (list(omega.lower), list(omega.upper)), r_bar=r_bar)
    a, b = _split(stored, n), _split(fresh, n)
    if a is None or b is None:
        return claim(ID, "inconclusive", "rigorous", "Ẽ_max does not have the structure of the zonotope form")
    (GE, rho), (GE2, rho2) = a, b
    extra = rigor.up(rigor.up(np.abs(fresh.center - stored.center)) +
                     rigor.nonneg_sum_upper(rigor.up(np.abs(GE2 - GE)), axis=1))
    exact = (fresh.center == stored.center).all(axis=0) & (GE2 == GE).all(axis=1)
    # where the two agree exactly nothing is added; elsewhere the sum is rounded up
    need = np.where(exact, rho2, rigor.up(extra + rho2))
    contains = bool(np.all(need <= rho))
    zero_in = bool(np.all(np.abs(stored.center) <= rho))
    if contains and zero_in:
        return claim(ID, "pass", "rigorous",
                     f"Ẽ_max contains the recomputed Ẽ(hull Ω) ⊕ [−r̄, r̄] (remainder included) and 0; "
                     f"support in ±e_i up to {np.round(stored.support(np.eye(n)), 6).tolist()}")
    return claim(ID, "inconclusive", "rigorous",
                 "the stored Ẽ_max does not provably contain the recomputed enclosure" if not contains
                 else "0 is not provably inside Ẽ_max")
