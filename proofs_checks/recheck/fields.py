"""The certificate's stated fields that no claim re-derives, compared with their source.

The claims re-check the sets.  The online controller also reads numbers that no claim's
statement contains: the period as a float, the horizon, the gain and weights, the float A and B
it propagates the nominal with, and — under the tube scheme — the constant rows of its QP
(``g_S``: the offsets of ``Z ⊖ S``; ``tV``: the input tightening ``h_{K(S ⊕ Ẽ_max)}``; ``g_V``,
``hS``).  :func:`stated_fields` compares each with its source: the plant file where the file
gives it, the exact discretization, or the sets the claims check (a tightening looser than the
sets give is refuted, with a point of S as the witness).  :func:`verdict` refuses a *certified*
verdict that a claim of the certificate does not support.
"""

from fractions import Fraction

from .context import CONFIRMED, fmt, NOT, REFUTED
from .linear import Polytope, vec

__all__ = ["stated_fields", "verdict", "EMPIRICAL"]

#: the empirical claims a certified verdict rests on (their ids in the certificate)
EMPIRICAL = ("lemma3", "nesting", "recursive_feasibility", "constraints", "stability")


def _exact(x):
    """A SymPy number (rational) of the plant file as a Fraction."""
    import sympy
    r = sympy.Rational(x)
    return Fraction(int(r.p), int(r.q))


def _float_of(q):
    """The double nearest to the rational ``q`` (Python's int division rounds correctly)."""
    return q.numerator / q.denominator


def _same_matrix(stated, exact, key):
    """Differences between a stated float matrix and the doubles nearest the exact entries."""
    out = []
    for i, (srow, erow) in enumerate(zip(stated, exact)):
        for j, (s, e) in enumerate(zip(srow, erow)):
            if Fraction(s) != Fraction(_float_of(e)):
                out.append(f"{key}[{i + 1},{j + 1}] = {s!r}, the exact value's double is {_float_of(e)!r}")
                break
        if out:
            break
    return out


def _plant_settings(ctx):
    """``tau`` against ``tau_exact``; ``N``, ``K``, ``Q``, ``R`` against the plant file (where it
    gives them); ``A``, ``B`` (controller and derivation) against the exact discretization."""
    ctrl, plant, der, out = ctx.ctrl, ctx.plant, ctx.der, []
    try:
        tau_exact = Fraction(str(ctrl.get("tau_exact")))
    except (ValueError, ZeroDivisionError):
        tau_exact = None
    if tau_exact is None or Fraction(ctrl["tau"]) != Fraction(_float_of(tau_exact)):
        out.append(f"controller.tau = {ctrl['tau']!r} is not the double of controller.tau_exact = "
                   f"{ctrl.get('tau_exact')!r}")
    if int(ctrl["N"]) != int(plant.N):
        out.append(f"controller.N = {ctrl['N']}, the plant file's N = {plant.N}")
    for key, mat in (("K", plant.K), ("Q", plant.Q), ("R", plant.R)):
        if mat is None or key not in ctrl:
            continue
        exact = [[_exact(mat[i, j]) for j in range(mat.shape[1])] for i in range(mat.shape[0])]
        out += _same_matrix(ctrl[key], exact, f"controller.{key} against the plant file's")
    out += _same_matrix(ctrl["A"], der.A, "controller.A")
    out += _same_matrix(ctrl["B"], der.B, "controller.B")
    d = ctx.cert.get("derivation") or {}
    for key, exact in (("A_float", der.A), ("B_float", der.B)):
        if key in d:
            out += _same_matrix(d[key], exact, f"derivation.{key}")
    names = {"states": [x.name for x in plant.states], "inputs": [u.name for u in plant.inputs],
             "constraints": plant.constraints}
    for key, want in names.items():
        if key in d and d[key] != want:
            out.append(f"derivation.{key} = {d[key]!r}, the plant file's {want!r}")
    if "tau" in d and str(d["tau"]) != str(ctrl.get("tau_exact")):
        out.append(f"derivation.tau = {d['tau']!r}, controller.tau_exact = {ctrl.get('tau_exact')!r}")
    for key, exact in (("A", der.A), ("B", der.B)):
        if key in d:
            try:
                stated = [[Fraction(str(x)) for x in row] for row in d[key]]
            except (ValueError, ZeroDivisionError, TypeError):
                stated = None
            if stated != exact:
                out.append(f"derivation.{key} is not the exact discretization of the Brunovsky chains at τ")
    return out


def _tube_rows(ctx):
    """``(problems, proven)``: the tube's stated rows against the sets (``S``, ``Z``, ``Ẽ_max``,
    ``V_inner_global``, ``K``) — ``hS >= h_S([I; −I])``, ``tV >= h_{K(S ⊕ Ẽ_max)}([K; −K])``,
    ``g_S <= (Z_hi, −Z_lo) − h_S`` and ``g_V <= (V_hi, −V_lo) − h_{K(S ⊕ Ẽ_max)}`` — decided with
    upper bounds of the supports (exact dual bounds) and refuted with lower ones (exact points of
    S); ``proven`` tells whether each problem is a refutation."""
    from .invariance import tube_rows, zonotope_of
    tube = ctx.ctrl.get("tube") or {}
    S_set, Et, Z, V = ctx.sets.get("S"), zonotope_of(ctx, "E_tilde_max"), ctx.box("Z"), ctx.box("V_inner_global")
    if S_set is None or Et is None or Z is None:
        return ["the certificate gives no S, Ẽ_max or Z to check the tube's rows against"], False
    S = Polytope(S_set["A"], S_set["b"])
    K = [vec(r) for r in ctx.ctrl["K"]]
    n, m = ctx.n, len(K)
    upper, lower = tube_rows(ctx, S, Et, K), tube_rows(ctx, S, Et, K, lower=True)
    if upper is None:
        return ["a support of S or K S could not be bounded"], False
    hS, g_S, tV = vec(tube["hS"]), vec(tube["g_S"]), vec(tube["tV"])
    g_V = vec(tube["g_V"]) if tube.get("g_V") is not None else None
    z_rows = [Z[1][i] for i in range(n)] + [-Z[0][i] for i in range(n)]
    v_rows = None if V is None else [V[1][i] for i in range(m)] + [-V[0][i] for i in range(m)]

    def supports(rows):
        hs_hi, hs_lo, t_hi, t_lo = rows
        return hs_hi + hs_lo, t_hi + t_lo

    h_up, t_up = supports(upper)
    h_dn, t_dn = supports(lower) if lower is not None else (None, None)
    problems, proven = [], True
    checks = [("hS", r, hS[r] >= h_up[r], h_dn is not None and hS[r] < h_dn[r],
               f"h_S of row {r + 1} is at least {fmt(h_dn[r]) if h_dn else '?'}") for r in range(2 * n)]
    checks += [("g_S", r, g_S[r] <= z_rows[r] - h_up[r], h_dn is not None and g_S[r] > z_rows[r] - h_dn[r],
                f"Z ⊖ S allows at most {fmt(z_rows[r] - h_up[r])}") for r in range(2 * n)]
    checks += [("tV", r, tV[r] >= t_up[r], t_dn is not None and tV[r] < t_dn[r],
                f"h_K(S ⊕ Ẽ_max) of row {r + 1} is at least {fmt(t_dn[r]) if t_dn else '?'}") for r in range(2 * m)]
    if g_V is not None:
        if v_rows is None:
            problems.append("controller.tube.g_V is stated but the certificate gives no V_inner_global")
            proven = False
        else:
            checks += [("g_V", r, g_V[r] <= v_rows[r] - t_up[r], t_dn is not None and g_V[r] > v_rows[r] - t_dn[r],
                        f"V_inner_global ⊖ K(S ⊕ Ẽ_max) allows at most {fmt(v_rows[r] - t_up[r])}")
                       for r in range(2 * m)]
    for key, r, holds, refuted, why in checks:
        if not holds:
            problems.append(f"controller.tube.{key}[{r + 1}] = {fmt(vec(tube[key])[r])}: {why}" +
                            ("" if refuted else " (not decided)"))
            proven = proven and refuted
    return problems, proven


def _x0_reach(ctx):
    """``X0_reach`` is the box the initial input boxes were grown from: it contains X0 and is the
    first reach set the boxes were verified on (``reach[0]``)."""
    boxes = ctx.ctrl.get("initial_input_boxes")
    if not isinstance(boxes, dict) or boxes.get("X0_reach") is None:
        return []
    R0 = [vec(v) for v in boxes["X0_reach"]]
    X0 = ctx.box("X0")
    out = []
    if X0 is not None and not all(a <= b and c <= d for a, b, c, d in zip(R0[0], X0[0], X0[1], R0[1])):
        out.append("controller.initial_input_boxes.X0_reach does not contain X0")
    reach = boxes.get("reach") or []
    if reach and [vec(v) for v in reach[0]] != R0:
        out.append("controller.initial_input_boxes.X0_reach is not reach[0], the set the first box was verified on")
    return out


def stated_fields(ctx):
    """``(status, detail)``: the controller's stated numbers that no claim contains, compared with
    their sources (refuted on a proven difference, not confirmed where a bound is undecided)."""
    out = _plant_settings(ctx) + _x0_reach(ctx)
    proven = True
    if ctx.scheme == "tube":
        rows, rows_proven = _tube_rows(ctx)
        out += rows
        proven = rows_proven or not rows
    if not out:
        what = "τ is tau_exact's double; N, K, Q, R are the plant file's (where it gives them); A, B are the exact " \
               "discretization's doubles"
        if ctx.scheme == "tube":
            what += "; the tube's rows hS, tV (≥ the supports of S and K(S ⊕ Ẽ_max)) and g_S, g_V (≤ Z ⊖ S and " \
                    "V_inner_global ⊖ K(S ⊕ Ẽ_max)) follow from the sets (exact)"
        return CONFIRMED, what
    return (REFUTED if proven else NOT), "; ".join(out)


def verdict(ctx):
    """A *certified* verdict needs every claim of the certificate to pass (or not apply): the
    rigorous ones, which the re-check confirms, and the empirical ones (Lemma 3, nesting,
    recursive feasibility, constraints, stability), which it cannot re-run but reads."""
    cert = ctx.cert
    if cert.get("verdict") != "certified":
        return CONFIRMED, f"the verdict is {cert.get('verdict')!r}: nothing to support"
    bad = [f"{c['id']} ({c['kind']}) is {c['status']}" for c in cert["claims"]
           if c.get("status") not in ("pass", "not_applicable")]
    ids = {c.get("id") for c in cert["claims"]}
    bad += [f"{cid} is missing" for cid in EMPIRICAL if cid not in ids]
    if bad:
        return REFUTED, "the verdict says certified, but " + "; ".join(bad)
    empirical = [c["id"] for c in cert["claims"] if c.get("kind") == "empirical"]
    return CONFIRMED, (f"certified, and every claim passes or does not apply (the empirical {', '.join(empirical)} "
                       "as stated: the re-check does not re-run the campaign)")
