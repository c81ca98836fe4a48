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
    zero_in = _contains_zero(stored.center, GE, rho)
    if contains and zero_in:
        return claim(ID, "pass", "rigorous",
                     f"Ẽ_max contains the recomputed Ẽ(hull Ω) ⊕ [−r̄, r̄] (remainder included) and 0; "
                     f"support in ±e_i up to {np.round(stored.support(np.eye(n)), 6).tolist()}")
    witness = _witness(ctx, stored, omega)
    if witness is not None:
        return claim(ID, "fail", "rigorous", "a true error T(x+e) − T(x) (x in Ω, e in E, 200-bit value) lies outside "
                                              "Ẽ_max: beyond its exact support in the witness direction", witness)
    return claim(ID, "inconclusive", "rigorous",
                 "the stored Ẽ_max does not provably contain the recomputed enclosure" if not contains
                 else "0 is not provably inside Ẽ_max")


def _contains_zero(c, GE, rho):
    """Rigorous ``0 ∈ {c + G_E ξ + diag(ρ) η : |ξ|, |η| <= 1}``: a float ξ with |ξ| <= 1 (least
    squares for ``G_E ξ = −c``, clipped), then ``|c + G_E ξ| <= ρ`` with outward rounding (η
    takes up the rest)."""
    xi = np.clip(np.linalg.lstsq(GE, -c, rcond=None)[0], -1.0, 1.0)
    # c + G_E ξ enclosed as one product: the diagonal columns add c (c_i times 1)
    lo, hi = rigor.matvec_enclosure(np.hstack([GE, np.diag(c)]), np.concatenate([xi, np.ones(len(c))]))
    return bool(np.all(np.maximum(np.abs(lo), np.abs(hi)) <= rho))


def _witness(ctx, stored, omega, samples=64, seed=0):
    """A point x of Ω (T(x) verified in Z), an error e at a vertex of E and a direction d with
    ``d · (T(x+e) − T(x)) > h_{Ẽ_max}(d)`` — the left side at 200 bits, the right side exact."""
    import itertools

    import mpmath
    import sympy

    from ._regions import z_member
    n = ctx.model.n
    member = z_member(ctx)
    T = sympy.lambdify(ctx.lin.states, list(ctx.lin.T), "mpmath")
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(omega.lower), np.asarray(omega.upper)
    Elo, Ehi = np.asarray(ctx.model.E_lo_inner), np.asarray(ctx.model.E_hi_inner)
    dirs = np.vstack([np.eye(n), -np.eye(n), stored.generators.T[:n], -stored.generators.T[:n]])
    corners = list(itertools.product([0, 1], repeat=n))
    with mpmath.workprec(200):
        for k in range(samples):
            x = lo + (hi - lo) * (np.array(corners[k % len(corners)]) if k < len(corners) else rng.random(n))
            if not member(list(x)):
                continue
            e = np.where(np.array(corners[(3 * k + 1) % len(corners)]) == 1, Ehi, Elo)
            xm = [mpmath.mpf(float(v)) for v in x]
            em = [mpmath.mpf(float(v)) for v in e]
            z1 = T(*[a + b for a, b in zip(xm, em)])
            z0 = T(*xm)
            zt = [a - b for a, b in zip(z1, z0)]
            for d in dirs:
                value = sum(mpmath.mpf(float(di)) * zi for di, zi in zip(d, zt))
                bound = stored.support_exact(d)
                if value > mpmath.mpf(bound.numerator) / bound.denominator:
                    return {"x": [float(v) for v in x], "e": [float(v) for v in e], "direction": [float(v) for v in d],
                            "value": mpmath.nstr(value, 20), "support": float(bound)}
    return None
