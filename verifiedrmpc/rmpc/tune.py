"""Choosing the terminal gain K for margin (``verifiedrmpc tune PLANT``).

The tightening of every constraint row is a sum of support values ``h_Ŵ(L_iᵀ F_r)`` (state
rows) and ``h_Ŵ((K L_i)ᵀ F_r)`` (input rows) over ``i = 0, 1, …`` — the first N in the rows of
Y, the rest in what the terminal invariant set needs (:func:`.offline.terminal_tail`) — so the
worst normalized slack of the margin table is a function of ``K`` alone once Z, Ŵ_max, Ẽ_max and
V_inner_global are fixed.  The search:

1. the offline design with the plant's own weights gives Z and those sets;
2. LQR gains for many diagonal weights ``Q = diag(10^q)``, ``R = I`` (random log-weights and a
   few geometric ones) are scored by that worst slack, computed in floats (a construction:
   the design then recomputes everything rigorously);
3. the best gain is refined directly (Nelder–Mead on the entries of K, spectral radius of A + BK
   kept below 0.98);
4. the design is rerun with the result (Z re-chosen for it) and scored again.

It prints a ``[controller]`` block with ``Q``, ``R`` and the gain ``K``.
"""

import numpy as np
import scipy.optimize

from ..errors import SolverError
from .design import lqr_gain
from .tightening import box_rows

__all__ = ["tune", "controller_block", "margin_objective"]

_TAIL_TERMS = 600
_MAX_RHO = 0.98


def _support(Z, D):
    return D @ Z.center + np.abs(D @ Z.generators).sum(axis=1)


def margin_objective(A, B, K, W_hat, E_max, Z, V):
    """Worst normalized slack (float) of the margin table with the infinite tightening sums."""
    n, m = B.shape
    Acl = A + B @ K
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if not rho < _MAX_RHO:
        return -10.0 - rho
    Fz, Fv = box_rows(n), box_rows(m)
    tz = _support(E_max, -Fz)
    tv = np.zeros(2 * m)
    L = np.eye(n)
    for _ in range(_TAIL_TERMS):
        tz += _support(W_hat, Fz @ L)
        tv += _support(W_hat, Fv @ K @ L)
        L = Acl @ L
        if np.max(np.abs(L)) < 1e-14:
            break
    gz = np.concatenate([Z[1], -np.asarray(Z[0])])
    gv = np.concatenate([V[1], -np.asarray(V[0])])
    return float(min(np.min((gz - tz) / np.abs(gz)), np.min((gv - tv) / np.abs(gv))))


def _lqr(A, B, q):
    try:
        return lqr_gain(A, B, np.diag(10.0 ** np.asarray(q)), np.eye(B.shape[1]))
    except SolverError:
        return None


def _search(A, B, sets, candidates, rng, say, K0=None):
    n = A.shape[0]
    W_hat, E_max, Z, V = sets
    tries = [np.array([3.0 - k * s for k in range(n)]) for s in (0.0, 0.5, 1.0, 1.5)]
    tries += [np.array([4.0 - k * s for k in range(n)]) for s in (1.0, 2.0)]
    tries += [rng.uniform(-1.0, 5.0, n) for _ in range(candidates)]
    best = (-np.inf, None, None)
    for q in tries:
        K = _lqr(A, B, q)
        if K is None:
            continue
        value = margin_objective(A, B, K, W_hat, E_max, Z, V)
        if value > best[0]:
            best = (value, q, K)
    say(f"tune: best LQR weights log10 Q = {np.round(best[1], 2).tolist()}: worst slack {best[0]:.4g}")
    if K0 is not None:
        v0 = margin_objective(A, B, K0, W_hat, E_max, Z, V)
        say(f"tune: the current gain: worst slack {v0:.4g}")
        if v0 > best[0]:
            best = (v0, best[1], K0)
    value, q, K = best
    res = scipy.optimize.minimize(lambda k: -margin_objective(A, B, k.reshape(K.shape), W_hat, E_max, Z, V),
                                  K.ravel(), method="Nelder-Mead",
                                  options={"maxiter": 400 * K.size, "xatol": 1e-6, "fatol": 1e-7})
    K2 = res.x.reshape(K.shape)
    v2 = margin_objective(A, B, K2, W_hat, E_max, Z, V)
    say(f"tune: refined gain: worst slack {v2:.4g}")
    return (v2, q, K2) if v2 > value else (value, q, K)


def _sets_of(d):
    s = d.sets
    if s.get("W_hat_max") is None or s.get("E_tilde_max") is None or s.get("Z") is None or s.get("V_inner_global") is None:
        return None
    Z, V = s["Z"], s["V_inner_global"]
    return s["W_hat_max"], s["E_tilde_max"], (list(Z.lower), list(Z.upper)), (list(V.lower), list(V.upper))


def tune(plant, candidates=48, seed=0, progress=None, rounds=2):
    """Search a gain for margin (module docstring); returns a dict with ``Q`` (log10 diagonal),
    ``K``, ``worst_slack_fraction`` (of the final rigorous design), ``status`` and ``reasons``."""
    import dataclasses

    import sympy

    from .offline import design
    say = progress or (lambda text: None)
    rng = np.random.default_rng(seed)
    current = plant
    best = None
    for r in range(rounds):
        say(f"tune: design round {r + 1}")
        d = design(current, progress=None)
        sets = _sets_of(d)
        if sets is None:
            if best is not None:
                break
            return {"Q": None, "K": None, "worst_slack_fraction": -np.inf, "status": d.status, "reasons": d.reasons}
        A, B = d.controller["A"], d.controller["B"]
        value, q, K = _search(A, B, sets, candidates, rng, say, K0=np.asarray(d.controller["K"], dtype=float))
        Qm = sympy.diag(*[sympy.Rational(str(float(f"{10.0 ** v:.4g}"))) for v in q])
        Km = sympy.Matrix([[sympy.Rational(repr(float(v))) for v in row] for row in K])
        current = dataclasses.replace(plant, Q=Qm, R=sympy.eye(plant.m), K=Km)
        final = design(current, progress=None)
        worst = min(r["slack_fraction"] for r in final.margins) if final.margins else -np.inf
        say(f"tune: round {r + 1}: design {final.status}, worst slack of the rigorous design {worst:.4g}")
        if best is None or (final.ok, worst) > (best["status"] == "ok", best["worst_slack_fraction"]):
            best = {"Q": [float(f"{10.0 ** v:.4g}") for v in q], "K": K.tolist(), "worst_slack_fraction": worst,
                    "status": final.status, "reasons": final.reasons, "design": final}
    return best


def controller_block(plant, result):
    """A ``[controller]`` TOML block for the plant file."""
    if result.get("K") is None:
        return "# no gain found: " + "; ".join(result.get("reasons", []))
    n = plant.n
    Q = [[result["Q"][i] if i == j else 0 for j in range(n)] for i in range(n)]
    lines = ["[controller]", f'tau = "{plant.tau}"', f"N = {plant.N}",
             "Q = [" + ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in Q) + "]",
             "R = [" + ", ".join("[" + ", ".join("1" if i == j else "0" for j in range(plant.m)) + "]"
                                 for i in range(plant.m)) + "]",
             "K = [" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in result["K"]) + "]",
             f'constraints = "{plant.constraints}"',
             f"# worst normalized slack of the margin table: {result['worst_slack_fraction']:.4g} "
             f"(design {result['status']})"]
    return "\n".join(lines)
