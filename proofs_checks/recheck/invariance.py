"""The linear claims, decided in exact rationals: ``pf_nonempty``, ``tube_invariant``,
``cp_invariant`` (both schemes) and ``initial_feasibility`` (the vertex plans)."""

import itertools
from fractions import Fraction

from .balls import bisect_until, Enclosure, Undecided
from .context import (axes_of, box_add, BUDGET, CONFIRMED, fmt, linear_range, NOT, pieces_text, REFUTED,
                       within)
from .linear import box_support, dot, F, matmul, matvec, Polytope, vec, zonotope_support


def pf_nonempty(ctx):
    P = ctx.sets.get("P_f")
    if P is None:
        return NOT, "the certificate gives no P_f"
    H, h = [vec(r) for r in P["A"]], vec(P["b"])
    if any(b <= 0 for b in h):
        return NOT, "some row of P_f has b <= 0: the origin is not proven interior"
    radius = min(b / sum(abs(a) for a in row) for row, b in zip(H, h) if any(row))
    return CONFIRMED, f"every b of P_f is > 0: the ball of radius {fmt(radius)} about 0 lies in P_f (exact)"




def closed_loop(ctx):
    K = [vec(r) for r in ctx.ctrl["K"]]
    return [[a + bk for a, bk in zip(ra, rb)] for ra, rb in zip(ctx.der.A, matmul(ctx.der.B, K))], K


def zonotope_of(ctx, name):
    s = ctx.sets.get(name)
    if s is None or "generators" not in s:
        return None
    return vec(s["center"]), [vec(r) for r in s["generators"]]


def _box_or_zero(ctx, name):
    b = ctx.box(name)
    return b if b is not None else ([Fraction(0)] * ctx.n, [Fraction(0)] * ctx.n)


def _mapped_zono_support(c, M, zono):
    """Support of ``M · zono`` in ``c``: the zonotope's support in ``M^T c``."""
    ct = [sum((c[i] * M[i][j] for i in range(len(c))), Fraction(0)) for j in range(len(M[0]))]
    return zonotope_support(ct, *zono)


def _rows_hold(rows, bound_of, what):
    """Every row ``(c, rhs)`` has a rigorous bound ``<= rhs``; returns (status, detail, margin)."""
    worst = None
    for k, (c, rhs) in enumerate(rows):
        bound = bound_of(c)
        if bound is None:
            return NOT, f"{what}: row {k + 1}: no exact bound (LP undecided)", None
        margin = rhs - bound
        worst = margin if worst is None else min(worst, margin)
        if margin < 0:
            return NOT, f"{what}: row {k + 1}: bound {fmt(bound)} > {fmt(rhs)}", None
    return CONFIRMED, what, worst


def tube_invariant(ctx):
    if ctx.scheme != "tube":
        return "not applicable", "paper scheme"
    S_set, Et = ctx.sets.get("S"), zonotope_of(ctx, "E_tilde_max")
    if S_set is None or Et is None:
        return NOT, "the certificate gives no S or Ẽ_max zonotope"
    S = Polytope(S_set["A"], S_set["b"])
    ABK, K = closed_loop(ctx)
    BK = matmul(ctx.der.B, K)
    W = ctx.box("W") or ctx.box("W_sound")        # the W that w_sound shows to contain the mismatch
    rho = vec(ctx.ctrl.get("tube", {}).get("rho_bar", [0] * ctx.n))
    rho_box = ([-r for r in rho], rho)
    rows = list(zip(S.H, S.h))

    def invariance(c):
        s = S.support([dot(c, [ABK[i][j] for i in range(ctx.n)]) for j in range(ctx.n)])
        if s is None:
            return None
        return s + _mapped_zono_support(c, BK, Et) + box_support(c, *W) + box_support(c, *rho_box)

    st, detail, m1 = _rows_hold(rows, invariance, "(A+BK)S ⊕ BK·Ẽ_max ⊕ W ⊕ ρ̄ ⊆ S")
    if st != CONFIRMED:
        return st, detail
    neg = (vec([-x for x in Et[0]]), [[-g for g in row] for row in Et[1]])
    st, detail2, m2 = _rows_hold(rows, lambda c: zonotope_support(c, *neg) + box_support(c, *rho_box),
                                 "−Ẽ_max ⊕ ρ̄ ⊆ S")
    if st != CONFIRMED:
        return st, detail2
    return CONFIRMED, f"{len(rows)} rows: {detail} (smallest margin {fmt(m1)}); {detail2} (smallest {fmt(m2)}), exact"


def _w_hat(ctx, Et):
    """Ŵ_max formed here: ``W ⊕ Ẽ_max ⊕ (−A Ẽ_max) ⊕ [−ε, ε]`` as a zonotope (centre, generators),
    from the certificate's W, Ẽ_max and ε (never its Ŵ_max)."""
    n, A = ctx.n, ctx.der.A
    W = ctx.box("W") or ctx.box("W_sound")        # the W that w_sound shows to contain the mismatch
    eps = F(ctx.ctrl.get("eps") or 0)
    c_e, G_e = Et
    centre = [(a + b) / 2 + ce - sum((A[i][j] * c_e[j] for j in range(n)), Fraction(0))
              for i, (a, b, ce) in enumerate(zip(W[0], W[1], c_e))]
    p = len(G_e[0])
    cols = [[(W[1][i] - W[0][i]) / 2 if i == k else Fraction(0) for i in range(n)] for k in range(n)]
    cols += [[G_e[i][j] for i in range(n)] for j in range(p)]
    cols += [[-sum((A[i][k] * G_e[k][j] for k in range(n)), Fraction(0)) for i in range(n)] for j in range(p)]
    cols += [[eps if i == k else Fraction(0) for i in range(n)] for k in range(n)]
    return centre, [[col[i] for col in cols] for i in range(n)]


def _paper_cp_invariant(ctx):
    """Paper scheme: ``C_p ⊆ Y`` (Y's offsets formed here from Z, Ŵ_max, Ẽ_max, V_inner_global),
    ``Φ C_p ⊕ D_N Ŵ_max ⊆ C_p`` and ``P_f ⊕ D_N Ŵ_max ⊆ C_p``, with ``Φ = [[A+BK, 0], [K, 0]]``,
    ``L_i = (A+BK)^i``, ``D_N = [L_N; K L_{N−1}]`` (exact rationals)."""
    C_set, P_set, Et = ctx.sets.get("C_p"), ctx.sets.get("P_f"), zonotope_of(ctx, "E_tilde_max")
    Z, V = ctx.box("Z"), ctx.box("V_inner_global")
    if None in (C_set, P_set, Et, Z, V):
        return NOT, "the certificate lacks C_p, P_f, Ẽ_max, Z or V_inner_global"
    n, N = ctx.n, int(ctx.ctrl["N"])
    ABK, K = closed_loop(ctx)
    m = len(K)
    Wh = _w_hat(ctx, Et)
    L = [[[Fraction(int(i == j)) for j in range(n)] for i in range(n)]]
    for _ in range(N):
        L.append(matmul(ABK, L[-1]))
    KL = [matmul(K, Li) for Li in L]

    def h_w(c, M):
        """Support of M Ŵ in c (M maps the z-space)."""
        return zonotope_support([sum((c[i] * M[i][j] for i in range(len(c))), Fraction(0)) for j in range(n)], *Wh)

    C, P = Polytope(C_set["A"], C_set["b"]), Polytope(P_set["A"], P_set["b"])
    if C.n != n + m:
        return NOT, f"C_p has {C.n} columns, expected n + m = {n + m}"
    rows = []
    neg = (vec([-x for x in Et[0]]), [[-g for g in row] for row in Et[1]])
    for i in range(n):
        for sgn, bound in ((1, Z[1][i]), (-1, -Z[0][i])):
            c = [Fraction(sgn if k == i else 0) for k in range(n)]
            g = bound - sum((h_w(c, L[t]) for t in range(N)), Fraction(0)) - zonotope_support(c, *neg)
            rows.append((c + [Fraction(0)] * m, g))
    for i in range(m):
        for sgn, bound in ((1, V[1][i]), (-1, -V[0][i])):
            c = [Fraction(sgn if k == i else 0) for k in range(m)]
            g = bound - sum((h_w(c, KL[t]) for t in range(N - 1)), Fraction(0))
            rows.append(([Fraction(0)] * n + c, g))
    st, d1, m1 = _rows_hold(rows, C.support, "C_p ⊆ Y")
    if st != CONFIRMED:
        return st, d1

    def d_support(a):
        return h_w(a[:n], L[N]) + h_w(a[n:], KL[N - 1])

    def phi_row(a):
        az, av = a[:n], a[n:]
        # aᵀ Φ p = (az (A+BK) + av K) z
        img = [sum((az[i] * ABK[i][j] for i in range(n)), Fraction(0)) +
               sum((av[i] * K[i][j] for i in range(m)), Fraction(0)) for j in range(n)] + [Fraction(0)] * m
        s_ = C.support(img)
        return None if s_ is None else s_ + d_support(a)

    st, d2, m2 = _rows_hold(list(zip(C.H, C.h)), phi_row, "Φ C_p ⊕ D_N Ŵ_max ⊆ C_p")
    if st != CONFIRMED:
        return st, d2

    def pf_row(a):
        s_ = P.support(a)
        return None if s_ is None else s_ + d_support(a)

    st, d3, m3 = _rows_hold(list(zip(C.H, C.h)), pf_row, "P_f ⊕ D_N Ŵ_max ⊆ C_p")
    if st != CONFIRMED:
        return st, d3
    return CONFIRMED, (f"{d1} (Y formed here, smallest margin {fmt(m1)}); {d2} ({len(C.H)} facets, smallest "
                       f"{fmt(m2)}); {d3} (smallest {fmt(m3)}); Ŵ_max formed here as W ⊕ Ẽ_max ⊕ (−A Ẽ_max) ⊕ ±ε, exact")


def cp_invariant(ctx):
    if ctx.scheme != "tube":
        return _paper_cp_invariant(ctx)
    P_set, S_set, Et = ctx.sets.get("P_f"), ctx.sets.get("S"), zonotope_of(ctx, "E_tilde_max")
    Z, V = ctx.box("Z"), ctx.box("V_inner_global")
    if P_set is None or S_set is None or Et is None or Z is None or V is None:
        return NOT, "the certificate lacks P_f, S, Ẽ_max, Z or V_inner_global"
    P, S = Polytope(P_set["A"], P_set["b"]), Polytope(S_set["A"], S_set["b"])
    ABK, K = closed_loop(ctx)
    n, m = ctx.n, len(K)

    def mapped(c):
        return P.support([dot(c, [ABK[i][j] for i in range(n)]) for j in range(n)])

    st, d1, m1 = _rows_hold(list(zip(P.H, P.h)), mapped, "(A+BK)P_f ⊆ P_f")
    if st != CONFIRMED:
        return st, d1
    unit = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    z_rows = [(unit[i], Z[1][i]) for i in range(n)] + [([-x for x in unit[i]], -Z[0][i]) for i in range(n)]

    def in_z(c):
        a, b = P.support(c), S.support(c)
        return None if a is None or b is None else a + b

    st, d2, m2 = _rows_hold(z_rows, in_z, "P_f ⊆ Z ⊖ S")
    if st != CONFIRMED:
        return st, d2
    eye = [[Fraction(int(i == j)) for j in range(m)] for i in range(m)]
    v_rows = [(eye[i], V[1][i]) for i in range(m)] + [([-x for x in eye[i]], -V[0][i]) for i in range(m)]

    def in_v(c):
        ck = [dot(c, [K[i][j] for i in range(m)]) for j in range(n)]
        a, b = P.support(ck), S.support(ck)
        return None if a is None or b is None else a + b + zonotope_support(ck, *Et)

    st, d3, m3 = _rows_hold(v_rows, in_v, "K P_f ⊆ V_inner_global ⊖ K(S ⊕ Ẽ_max)")
    if st != CONFIRMED:
        return st, d3
    # the online QP's terminal step meets the rows the certificate states (controller.tube): P_f
    # inside z <= g_S and K P_f inside V_inner_global tightened by tV, or the shifted candidate
    # of Theorem 1 would not be a plan of the QP the controller solves
    tube = ctx.ctrl.get("tube") or {}
    if tube.get("g_S") is None or tube.get("tV") is None:
        return NOT, "the certificate gives no tube rows g_S, tV (the online QP's rows)"
    g_S, tV = vec(tube["g_S"]), vec(tube["tV"])
    online = [(z_rows[k][0], g_S[k]) for k in range(2 * n)]
    k_rows = [([K[i][j] for j in range(n)], V[1][i] - tV[i]) for i in range(m)]
    k_rows += [([-K[i][j] for j in range(n)], -V[0][i] - tV[m + i]) for i in range(m)]
    st, d4, m4 = _rows_hold(online + k_rows, P.support, "P_f inside the stated rows g_S and K P_f inside "
                                                        "V_inner_global tightened by the stated tV")
    if st != CONFIRMED:
        return st, d4
    return CONFIRMED, (f"{d1} ({len(P.H)} rows, smallest margin {fmt(m1)}); {d2} (smallest {fmt(m2)}); "
                       f"{d3} (smallest {fmt(m3)}); {d4} (smallest {fmt(m4)}), exact")




def _b0_contains_image(ctx, B0):
    """``T(X0 ⊕ E) ⊕ [−r̄, r̄] ⊆ B0`` (Arb, each component on its own, cutting its coordinates)."""
    X0 = ctx.box("X0")
    E = ctx.given("E", False)
    region = box_add(X0, E)
    rbar = vec(ctx.ctrl.get("r_bar") or [0] * ctx.n)
    total = 0
    for i, t in enumerate(ctx.der.T):
        lo_i, hi_i = B0[0][i] + rbar[i], B0[1][i] - rbar[i]
        exact_range = linear_range(t, ctx.der.states, *region)
        if exact_range is not None:
            if not (lo_i <= exact_range[0] and exact_range[1] <= hi_i):
                return False, total
            continue
        enc = Enclosure([t], ctx.der.states)

        def holds(lo, hi, enc=enc, lo_i=lo_i, hi_i=hi_i):
            try:
                v = enc(lo, hi)[0]
            except Undecided:
                return None
            return True if within(v, lo_i, hi_i) else None

        status, pieces, _ = bisect_until(region[0], region[1], holds, BUDGET, axes_of(t, ctx.der.states))
        total += pieces
        if status != "proven":
            return False, total
    return True, total


def _vertex_box(ctx):
    """``(plans, vertices, B0, pieces, why)``: the vertex plans, their points, the box they span,
    and whether ``T(X0 ⊕ E) ⊕ [−r̄, r̄] ⊆ B0`` was proven (``why`` is None when all holds)."""
    plans = ctx.ctrl.get("vertex_plans") or []
    n = ctx.n
    if not plans or len(plans) != 2 ** n:
        return plans, None, None, 0, "the certificate does not carry a plan for each vertex of B0"
    verts = [vec(p["vertex"]) for p in plans]
    B0 = ([min(v[i] for v in verts) for i in range(n)], [max(v[i] for v in verts) for i in range(n)])
    corners = {tuple(v) for v in verts}
    if len(corners) != 2 ** n or any(tuple(B0[1][i] if c else B0[0][i] for i, c in enumerate(bits)) not in corners
                                     for bits in itertools.product([0, 1], repeat=n)):
        return plans, verts, B0, 0, "the plans' points are not the vertices of one box"
    ok, pieces = _b0_contains_image(ctx, B0)
    return plans, verts, B0, pieces, None if ok else "T(X0 ⊕ E) ⊕ [−r̄, r̄] ⊆ B0 not decided"


def _replay_plans(ctx, plans, verts, steps, slacks, terminal, P, loose=None):
    """Each vertex plan propagated exactly through ``z⁺ = A z + B v`` (the Brunovsky chains):
    ``slacks(j, z_j, v_j)`` (the scheme's rows at step j) all ``>= 0`` for ``j < steps``, and the
    point ``terminal(z_steps, plan)`` in P_f.  ``(None, smallest slack)``, or ``(status, why)``
    at the first plan that breaks a row or has the wrong length (not confirmed).  A broken row
    refutes only if it is broken on ``loose(j, z_j, v_j)`` too: the rows formed with *lower*
    bounds of the supports they subtract (``slacks`` itself where its rows are exact) — a row
    formed with an upper bound is tighter than the true one, and breaking it proves nothing."""
    loose = slacks if loose is None else loose
    A, B = ctx.der.A, ctx.der.B
    worst = None
    for p, z0 in zip(plans, verts):
        plan = [vec(row) for row in p["plan"]]
        if len(plan) != steps:
            return NOT, f"a plan has {len(plan)} inputs, the scheme's horizon asks for {steps}"
        z = list(z0)
        for j in range(steps):
            low = min(slacks(j, z, plan[j]))
            worst = low if worst is None else min(worst, low)
            if low < 0:
                lows = loose(j, z, plan[j])
                proven = lows is not None and min(lows) < 0
                return (REFUTED if proven else NOT), (
                    f"the plan at the vertex {[fmt(v) for v in z0]} violates a row of step {j} by {fmt(-low)} "
                    + ("(exact)" if proven else "(against rows formed with upper bounds of support LPs, or the "
                                                "online rows the certificate states: not a refutation)"))
            z = [a + b for a, b in zip(matvec(A, z), matvec(B, plan[j]))]
        end = terminal(z, plan)
        for row, b in zip(P.H, P.h):
            low = b - dot(row, end)
            worst = min(worst, low)
            if low < 0:
                return REFUTED, f"the plan at the vertex {[fmt(v) for v in z0]} ends outside P_f (exact)"
    return None, worst


def _paper_initial_feasibility(ctx):
    """Paper scheme: at each vertex ẑ of B0 the plan ``(v_0 … v_N)`` meets, exactly,
    ``z̄_j ∈ Z ⊖ ⊕_{i<j} L_i Ŵ_max ⊖ (−Ẽ_max)`` (j = 0 … N), ``v_j ∈ V_j ⊖ ⊕_{i<j} K L_i Ŵ_max``
    (j < N; V_j the initial input box of time j, else V_inner_global) and ``(z̄_{N+1}, v_N) ∈ P_f``."""
    plans, verts, B0, pieces, why = _vertex_box(ctx)
    if why:
        return NOT, why
    P_set, Et, Z, V = ctx.sets.get("P_f"), zonotope_of(ctx, "E_tilde_max"), ctx.box("Z"), ctx.box("V_inner_global")
    if None in (P_set, Et, Z, V):
        return NOT, "the certificate lacks P_f, Ẽ_max, Z or V_inner_global"
    n, m, N = ctx.n, len(ctx.plant.inputs), int(ctx.ctrl["N"])
    ABK, K = closed_loop(ctx)
    Wh = _w_hat(ctx, Et)
    neg = (vec([-x for x in Et[0]]), [[-g for g in row] for row in Et[1]])
    L = [[[Fraction(int(i == j)) for j in range(n)] for i in range(n)]]
    for _ in range(N):
        L.append(matmul(ABK, L[-1]))

    def h(c, M):
        return zonotope_support([sum((c[i] * M[i][j] for i in range(len(c))), Fraction(0)) for j in range(n)], *Wh)

    dirs_z = [[Fraction(s_ if k == i else 0) for k in range(n)] for s_ in (1, -1) for i in range(n)]
    dirs_v = [[Fraction(s_ if k == i else 0) for k in range(m)] for s_ in (1, -1) for i in range(m)]
    bz = [Z[1][i] for i in range(n)] + [-Z[0][i] for i in range(n)]
    g_state, acc = [], [zonotope_support(d, *neg) for d in dirs_z]
    for j in range(N + 1):
        g_state.append([b - a for b, a in zip(bz, acc)])
        acc = [a + h(d, L[j]) for a, d in zip(acc, dirs_z)]
    boxes = [(vec(lo), vec(hi)) for lo, hi in (ctx.ctrl.get("initial_input_boxes") or {}).get("boxes") or []]
    g_input, accv = [], [Fraction(0)] * (2 * m)
    for j in range(N):
        Vj = boxes[j] if j < len(boxes) else V
        bv = [Vj[1][i] for i in range(m)] + [-Vj[0][i] for i in range(m)]
        g_input.append([b - a for b, a in zip(bv, accv)])
        KL = matmul(K, L[j])
        accv = [a + h(d, KL) for a, d in zip(accv, dirs_v)]
    def slacks(j, z, v):
        out = [g - x for g, x in zip(g_state[j], z + [-x for x in z])]
        return out + ([g - x for g, x in zip(g_input[j], v + [-x for x in v])] if j < N else [])

    status, worst = _replay_plans(ctx, plans, verts, N + 1, slacks, lambda z, plan: z + plan[N],
                                  Polytope(P_set["A"], P_set["b"]))
    if status is not None:
        return status, worst
    return CONFIRMED, (f"every one of the {len(plans)} vertex plans meets the global state and input rows (formed here "
                       f"from Z, Ŵ_max = W ⊕ Ẽ_max ⊕ (−A Ẽ_max) ⊕ ±ε, Ẽ_max, the input boxes) and P_f exactly "
                       f"(smallest slack {fmt(worst)}); T(X0 ⊕ E) ⊕ [−r̄, r̄] ⊆ B0 ({pieces_text(pieces)}); by "
                       "convexity every start in B0 is feasible")


def tube_rows(ctx, S, Et, K, lower=False):
    """The tube scheme's constant tightenings: ``(hS_hi, hS_lo, t_hi, t_lo)`` with ``hS_hi[i]``,
    ``hS_lo[i]`` bounds of ``h_S(e_i)``, ``h_S(−e_i)`` (so ``Z ⊖ S`` is ``−Z_lo − hS_lo ≤ ... ``,
    ``z_i ≤ Z_hi − hS_hi``) and ``t_hi``, ``t_lo`` of ``h_{K(S ⊕ Ẽ_max)}(±K_i)``: upper bounds of
    the supports (the rows are then sound), or with ``lower`` lower bounds (the loosest rows the
    sets can give: a stated row beyond them is refuted).  None when a support is not bounded."""
    n, m = ctx.n, len(K)
    unit = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    bound = S.lower if lower else S.support
    hs_hi, hs_lo = [], []
    for i in range(n):
        a, b = bound(unit[i]), bound([-x for x in unit[i]])
        if a is None or b is None:
            return None
        hs_hi.append(a)
        hs_lo.append(b)
    t_hi, t_lo = [], []
    for i in range(m):
        ck = [K[i][j] for j in range(n)]
        a, b = bound(ck), bound([-x for x in ck])
        if a is None or b is None:
            return None
        t_hi.append(a + zonotope_support(ck, *Et))
        t_lo.append(b + zonotope_support([-x for x in ck], *Et))
    return hs_hi, hs_lo, t_hi, t_lo


def stated_tube_rows(ctx):
    """The online QP's rows as the certificate states them (``controller.tube``: ``z_i <= g_S[i]``,
    ``−z_i <= g_S[n+i]``; after ``j = 0`` the input box ``V_j`` tightened by ``tV``, ``v_i <= V_j,hi −
    tV[i]``, ``−v_i <= −V_j,lo − tV[m+i]``; ``v <= g_V`` rows when stated) as
    ``online(j, z, v, V_j) -> slacks``.  ``stated_fields`` shows them at most as loose as the sets
    allow; here the plans must meet them too, or the controller described would never find them."""
    tube = ctx.ctrl.get("tube") or {}
    if tube.get("g_S") is None or tube.get("tV") is None:
        return None
    n, m = ctx.n, len(ctx.plant.inputs)
    g_S, tV = vec(tube["g_S"]), vec(tube["tV"])

    def online(j, z, v, Vj):
        out = [g_S[i] - z[i] for i in range(n)] + [g_S[n + i] + z[i] for i in range(n)]
        if j > 0:
            out += [Vj[1][i] - tV[i] - v[i] for i in range(m)] + [v[i] - Vj[0][i] + tV[m + i] for i in range(m)]
        return out
    return online


def initial_feasibility(ctx):
    if ctx.scheme != "tube":
        return _paper_initial_feasibility(ctx)
    region = ctx.sets.get("Z0") is not None
    if region:
        from .region import region_points
        plans, verts, failed = region_points(ctx)
        if failed:
            return failed
    else:
        plans, verts, B0, pieces, why = _vertex_box(ctx)
        if why:
            return NOT, why
    n, m = ctx.n, len(ctx.plant.inputs)
    S_set, P_set, Et, Z, V = (ctx.sets.get("S"), ctx.sets.get("P_f"), zonotope_of(ctx, "E_tilde_max"), ctx.box("Z"),
                              ctx.box("V_inner_global"))
    if None in (S_set, P_set, Et, Z, V):
        return NOT, "the certificate lacks S, P_f, Ẽ_max, Z or V_inner_global"
    S, P = Polytope(S_set["A"], S_set["b"]), Polytope(P_set["A"], P_set["b"])
    _, K = closed_loop(ctx)
    rows = tube_rows(ctx, S, Et, K)
    if rows is None:
        return NOT, "a support of S or K S could not be bounded"
    boxes = [(vec(lo), vec(hi)) for lo, hi in (ctx.ctrl.get("initial_input_boxes") or {}).get("boxes") or []]
    stated = stated_tube_rows(ctx)

    def slacks_of(r, online=None):
        """The rows at step j formed from the supports ``r``; with ``online`` (the stated rows the
        controller's QP uses) also those: a plan the online QP could not return proves nothing."""
        if r is None:
            return None
        g_hi, g_lo, t_hi, t_lo = r

        def slacks(j, z, v):
            Vj = boxes[j] if j < len(boxes) else V
            vlo, vhi = (Vj if j == 0 else ([a + t for a, t in zip(Vj[0], t_lo)], [b - t for b, t in zip(Vj[1], t_hi)]))
            out = ([Z[1][i] - g_hi[i] - z[i] for i in range(n)] + [z[i] - Z[0][i] - g_lo[i] for i in range(n)] +
                   [vhi[i] - v[i] for i in range(m)] + [v[i] - vlo[i] for i in range(m)])
            if online is not None:
                out += online(j, z, v, Vj)
            return out
        return slacks

    loose_rows = tube_rows(ctx, S, Et, K, lower=True)
    loose = slacks_of(loose_rows)
    status, worst = _replay_plans(ctx, plans, verts, int(ctx.ctrl["N"]), slacks_of(rows, stated), lambda z, plan: z, P,
                                  loose=loose if loose is not None else (lambda j, z, v: None))
    if status is not None:
        return status, worst
    if region:
        return CONFIRMED, (f"every one of the {len(plans)} plans at the exact vertices of P = {{A z <= P_b}} meets "
                           f"Z ⊖ S, the input boxes (V_0 at j = 0, then ⊖ K(S ⊕ Ẽ_max)) and P_f exactly (smallest "
                           f"slack {fmt(worst)}); P ⊇ Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄] row by row (exact supports); by "
                           "convexity every estimate of a start in the region is feasible")
    return CONFIRMED, (f"every one of the {len(plans)} vertex plans meets Z ⊖ S, the input boxes (V_0 at j = 0, "
                       f"then ⊖ K(S ⊕ Ẽ_max)) and P_f exactly (smallest slack {fmt(worst)}); "
                       f"T(X0 ⊕ E) ⊕ [−r̄, r̄] ⊆ B0 ({pieces_text(pieces)}); by convexity every start in B0 is feasible")


