"""The bounds formed over Ω' with Arb balls: ``v_inner_sound`` (the inner input boxes, the
reach sets of the initial ones), ``intersample``, ``e_tilde_sound`` and ``w_sound``."""

import itertools
from fractions import Fraction
from math import factorial

import sympy

from .balls import bisect_until, compile_expr, Enclosure, endpoints, evaluate, exact, SecondOrder, Undecided
from .context import (axes_of, balls_of, box_add, box_hull, box_inside, BUDGET, CONFIRMED, IMAGE_CELLS,
                       IMAGE_SUBSTEPS, intersect, linear_range, NOT, pieces_text, REACH_BUDGET,
                       REACH_SUBSTEPS, REFUTED, SUBSTEPS, W_BUDGET, within)
from .flow import Flow
from .invariance import zonotope_of
from .linear import dot, vec
from .preimage import preimage


def inside_u(ctx, box, V, budget):
    """``(status, pieces)``: ``u(x, v) ∈ U`` for every ``x`` in ``box`` and ``v`` in ``V`` (Arb,
    bisection to ``budget``).  One input: ``u = (v − b)/R`` is monotone in ``v``, so the check is
    ``b + R·U_lo ≤ V_lo`` and ``V_hi ≤ b + R·U_hi`` where ``R > 0`` (reversed where ``R < 0``), on
    pieces of ``box`` alone; several inputs: ``u = R⁻¹(v − b)`` on pieces of ``box × V``."""
    U = ctx.given("U", True)
    m = len(ctx.plant.inputs)
    xs = ctx.der.states
    if m == 1:
        if "u_siso" not in ctx.cache:
            ctx.cache["u_siso"] = Enclosure([ctx.der.R[0, 0], ctx.der.b[0]], xs)
        enc = ctx.cache["u_siso"]
        ulo, uhi, vlo, vhi = exact(U[0][0]), exact(U[1][0]), exact(V[0][0]), exact(V[1][0])

        def verdict(lo, hi):
            r, b = enc(lo, hi)
            if r > 0:
                ok = (b + r * ulo <= vlo) and (vhi <= b + r * uhi)
                bad = (b + r * ulo > vlo) or (vhi > b + r * uhi)
            elif r < 0:
                ok = (b + r * uhi <= vlo) and (vhi <= b + r * ulo)
                bad = (b + r * uhi > vlo) or (vhi > b + r * ulo)
            else:
                return None
            return True if ok else (False if bad else None)

        def holds_siso(lo, hi):
            try:
                if verdict(lo, hi):
                    return True
                centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo, hi)]
                # a proven violation at one point refutes (the search stops there)
                return False if verdict(centre, centre) is False else None
            except Undecided:
                return None

        return bisect_until(box[0], box[1], holds_siso, budget)
    vs = list(sympy.symbols(" ".join(f"v{i + 1}" for i in range(m)), real=True))
    if "u_fns" not in ctx.cache:
        u = ctx.der.R.inv() * (sympy.Matrix(vs) - sympy.Matrix(ctx.der.b))
        ctx.cache["u_fns"] = [compile_expr(e, xs + vs) for e in u]
    fns = ctx.cache["u_fns"]

    def holds(lo, hi):
        try:
            vals = evaluate(fns, balls_of(lo, hi))
        except Undecided:
            return None
        return True if all(within(v, a, b) for v, a, b in zip(vals, U[0], U[1])) else None

    return bisect_until(list(box[0]) + list(V[0]), list(box[1]) + list(V[1]), holds, budget)


def _refuted_at(ctx, piece, box_name="Ω ⊕ E"):
    """``(REFUTED, text)`` when the refuting piece's centre lies in the certificate's own Ω ⊕ E
    (so the claim as the certificate states it is false there), else ``(NOT, text)``."""
    lo, hi = piece
    n = ctx.n
    centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo[:n], hi[:n])]
    stated = ctx.box("Omega", ctx.cert.get("regions") or {})
    E = ctx.box("E")
    where = ", ".join(f"{s} = {float(v):.6g}" for s, v in zip(ctx.plant.states, centre))
    if stated is not None and E is not None and box_inside((centre, centre), box_add(stated, E)):
        return REFUTED, f"at x = ({where}) in {box_name}, some v of the box gives u(x, v) outside U (proven)"
    return NOT, f"at x = ({where}), just outside the certificate's {box_name}, u(x, v) leaves U for some v"


def v_inner_sound(ctx):
    _, omega, why = preimage(ctx)
    V = ctx.box("V_inner_global")
    if omega is None or V is None:
        return NOT, f"no Ω' or V_inner_global: {why}"
    E = box_hull(ctx.box("E"), ctx.given("E", False))
    omE = box_add(omega, E)
    status, pieces, piece = inside_u(ctx, omE, V, 4 * BUDGET)
    if status == "refuted":
        return _refuted_at(ctx, piece)
    if status != "proven":
        return NOT, f"u(x, v) ∈ U on (Ω' ⊕ E) × V_inner_global not decided within {4 * BUDGET} pieces"
    detail = f"u(x, v) ∈ U on (Ω' ⊕ E) × V_inner_global ({pieces_text(pieces)})"
    init = ctx.ctrl.get("initial_input_boxes") or {}
    boxes = init.get("boxes") or []
    if not boxes:
        return CONFIRMED, detail + "; no initial input boxes"
    X0, reach = ctx.box("X0"), init.get("reach") or []
    if X0 is None or len(reach) < len(boxes):
        return NOT, detail + "; the certificate does not carry the reach sets the initial input boxes were verified on"
    stated = ctx.box("Omega", ctx.cert.get("regions") or {})
    Rs = [(vec(r[0]), vec(r[1])) for r in reach]
    # a reach set the tool clipped at a face of its Ω is taken up to the same face of Ω' (the box
    # this re-check proved to contain T^-1(Z)): the two may differ by the rounding of the faces
    Rs = [Rs[0]] + [_clip_faces(R, stated, omega) for R in Rs[1:]]
    if not box_inside(X0, Rs[0]):
        return REFUTED, detail + "; the first reach set does not contain X0"
    flow, U = Flow(ctx.plant), ctx.given("U", False)
    tau, Rt, own = ctx.tau, Rs[0], 0
    for t, (vlo, vhi) in enumerate(boxes):
        RE = intersect(box_add(Rt, E), omE)
        if RE is None:
            return NOT, detail + f"; the reach set of time {t} misses Ω' ⊕ E"
        status, _, _ = inside_u(ctx, RE, (vec(vlo), vec(vhi)), BUDGET)
        if status != "proven":
            return NOT, detail + f"; the initial input box of time {t} is not confirmed inside V(x) on its reach set"
        if t + 1 < len(boxes):
            status = _reach_contained(flow, Rt, U, tau, omega, Rs[t + 1])
            if status == "refuted" and Rt is Rs[t]:
                return NOT, detail + f"; the flow from R_{t} leaves R_{t + 1} inside Ω' (proven at one start and input)"
            if status == "proven":
                Rt = Rs[t + 1]
            else:                       # (refuted from a widened set: a start outside the tool's R_t)
                # the tool's reach set may be tighter than this re-check's flow enclosures can
                # show (the DC motor's R_1 is 4.5e-11 above the exact linear flow in x1): the
                # next input box is then checked on the hull of the certificate's set and an
                # enclosure formed here, which contains the reachable states either way
                Rt, own = box_hull(Rs[t + 1], _reach_image(flow, Rt, U, tau, omega)), own + 1
    replaced = f", {own} of them widened by this re-check's own enclosure of the flow" if own else ""
    return CONFIRMED, detail + (f"; {len(boxes)} initial input boxes confirmed on reach sets shown to contain the "
                                f"states one period from the set before (∩ Ω'){replaced}")


def _reach_image(flow, R, U, tau, omega):
    """A box containing ``RT_τ(R, U) ∩ Ω'``: the hull of validated flow enclosures
    (``IMAGE_SUBSTEPS`` steps) over a grid of ``R × U`` (``IMAGE_CELLS`` cuts per coordinate)."""
    n = len(R[0])
    lo, hi = list(R[0]) + list(U[0]), list(R[1]) + list(U[1])
    grids = [[a + (b - a) * k / IMAGE_CELLS for k in range(IMAGE_CELLS + 1)] if b > a else [a, a]
             for a, b in zip(map(Fraction, lo), map(Fraction, hi))]
    out = None
    for idx in itertools.product(*[range(len(g) - 1) for g in grids]):
        plo = [g[k] for g, k in zip(grids, idx)]
        phi = [g[k + 1] for g, k in zip(grids, idx)]
        end = flow.period((plo[:n], phi[:n]), (plo[n:], phi[n:]), tau, IMAGE_SUBSTEPS)[1]
        out = end if out is None else box_hull(out, end)
    cut = intersect(out, omega)
    if cut is None:
        raise Undecided("the flow's enclosure misses Ω'")
    return cut


def _clip_faces(R, stated, omega):
    """``R`` with each bound that lies on (or beyond) the face of the certificate's Ω moved to Ω'."""
    if stated is None:
        return R
    lo = [o if r <= s else r for r, s, o in zip(R[0], stated[0], omega[0])]
    hi = [o if r >= s else r for r, s, o in zip(R[1], stated[1], omega[1])]
    return lo, hi


def _reach_contained(flow, R, U, tau, omega, target, substeps=REACH_SUBSTEPS):
    """``RT_τ(R, U) ∩ Ω' ⊆ target``, bisecting ``R × U`` (the states and the held input): on
    small pieces the Taylor enclosure tends to the true image, so a target with any slack over
    the true reach set is confirmed within the budget."""
    n = len(R[0])

    def image(lo, hi):
        return flow.period((lo[:n], hi[:n]), (lo[n:], hi[n:]), tau, substeps)[1]

    def holds(lo, hi):
        try:
            cut = intersect(image(lo, hi), omega)
            if cut is None or box_inside(cut, target):
                return True
            centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo, hi)]
            end = image(centre, centre)
        except Undecided:
            return None
        # the flow of one start and input lands, proven, inside Ω' and outside the target
        outside = any(a > t_hi or b < t_lo for a, b, t_lo, t_hi in zip(end[0], end[1], target[0], target[1]))
        return False if outside and box_inside(end, omega) else None

    return bisect_until(list(R[0]) + list(U[0]), list(R[1]) + list(U[1]), holds, REACH_BUDGET)[0]


def intersample(ctx):
    if ctx.constraints == "sampled":
        return "not applicable", "sample-time constraints"
    _, omega, why = preimage(ctx)
    X = ctx.given("X", True)
    if omega is None or X is None:
        return NOT, f"no Ω' or X is not a box: {why}"
    flow, U = Flow(ctx.plant), ctx.given("U", False)
    tau = ctx.tau

    def holds(lo, hi):
        try:
            tube, _ = flow.period((lo, hi), U, tau, SUBSTEPS)
        except Undecided:
            return None
        return True if box_inside(tube, X) else None

    status, pieces, _ = bisect_until(omega[0], omega[1], holds, BUDGET // 4)
    if status != "proven":
        return NOT, f"the one-period tube from Ω' under U not confirmed inside X within {BUDGET // 4} pieces"
    return CONFIRMED, f"the one-period tube from Ω' under U lies in X ({pieces_text(pieces)} of Ω', {SUBSTEPS} first-order steps each)"




def _det_exact(M):
    if not M:
        return Fraction(1)
    if len(M) == 1:
        return M[0][0]
    return sum(((-1) ** j * M[0][j] * _det_exact([row[:j] + row[j + 1:] for row in M[1:]])
                for j in range(len(M)) if M[0][j] != 0), Fraction(0))


def zonotope_facets(center, generators):
    """The facets of a full-dimensional zonotope, exactly: ``[(c, h)]`` with the zonotope equal to
    ``{y : c^T (y − center) <= h}`` over the list (each normal with both signs).  A normal is the
    generalized cross product of ``n − 1`` generators (Ziegler, *Lectures on Polytopes*, 1995,
    sec. 7.3); None when the generators span less than the space."""
    n, p = len(center), len(generators[0])
    cols = [[generators[i][j] for i in range(n)] for j in range(p)]
    seen, out = set(), []
    for subset in itertools.combinations(range(p), n - 1):
        c = [(-1) ** k * _det_exact([[cols[j][i] for j in subset] for i in range(n) if i != k]) for k in range(n)]
        if not any(c):
            continue
        g = max(abs(v) for v in c)
        key = tuple(v / g for v in c)
        if key in seen or tuple(-v for v in key) in seen:
            continue
        seen.add(key)
        h = sum((abs(dot(c, col)) for col in cols), Fraction(0))
        out += [(c, h), ([-v for v in c], h)]
    return out or None


def e_tilde_sound(ctx):
    Et = zonotope_of(ctx, "E_tilde_max")
    _, omega, why = preimage(ctx)
    E = ctx.given("E", False)
    if Et is None or omega is None or E is None:
        return NOT, f"no Ẽ_max zonotope, Ω' or box E: {why}"
    facets = zonotope_facets(*Et)
    if facets is None:
        return NOT, "Ẽ_max is not full-dimensional (its facets are not enumerated)"
    if any(dot(c, [-v for v in Et[0]]) > h for c, h in facets):
        return REFUTED, "0 is not in Ẽ_max (exact)"
    n, xs = ctx.n, ctx.der.states
    rbar = vec(ctx.ctrl.get("r_bar") or [0] * n)
    es = list(sympy.symbols(" ".join(f"e_{k}" for k in range(n)), real=True)) if n > 1 else [sympy.Symbol("e_0", real=True)]
    shift = dict(zip(xs, [x + e for x, e in zip(xs, es)]))
    diffs = [t.xreplace(shift) - t for t in ctx.der.T]
    lo0, hi0 = list(omega[0]) + list(E[0]), list(omega[1]) + list(E[1])
    total = 0
    for c, h in facets:
        need = h + dot(c, Et[0]) - sum((abs(ci) * r for ci, r in zip(c, rbar)), Fraction(0))
        phi = sympy.expand(sum((sympy.Rational(ci.numerator, ci.denominator) * d for ci, d in zip(c, diffs) if ci),
                               sympy.Integer(0)))
        if phi == 0:
            if need < 0:
                return REFUTED, "a facet of Ẽ_max excludes 0 ⊕ ±r̄ (exact)"
            continue
        affine = linear_range(phi, xs + es, lo0, hi0)
        if affine is not None:
            if affine[1] > need:
                return NOT, "an affine facet of Ẽ_max is exceeded (exact)"
            continue
        enc = SecondOrder([phi], xs + es)
        need_ball = exact(need)

        def holds(lo, hi, enc=enc, need_ball=need_ball):
            """On a piece of Ω' × E: φ = cᵀ(T(x+e) − T(x)) by natural ∩ mean-value balls (∇_x φ is
            small, so the form tends to the true range as the pieces shrink)."""
            try:
                v = enc(lo, hi)[0]
            except Undecided:
                return None
            return True if v <= need_ball else None

        status, pieces, _ = bisect_until(lo0, hi0, holds, 4 * BUDGET, axes_of(phi, xs + es))
        total += pieces
        if status != "proven":
            return NOT, (f"{{T(x+e) − T(x) : x ∈ Ω', e ∈ E}} ⊕ ±r̄ ⊆ Ẽ_max not decided on one of its {len(facets)} "
                         f"facets within {4 * BUDGET} pieces of Ω' × E")
    return CONFIRMED, (f"{{T(x+e) − T(x) : x ∈ Ω', e ∈ E}} ⊕ ±r̄ ⊆ Ẽ_max on each of its {len(facets)} facets "
                       f"(exact normals; cᵀ(T(x+e) − T(x)) by second-order Taylor balls on {pieces_text(total)} of Ω' × E); "
                       "0 ∈ Ẽ_max")




class _Tiered:
    """The mean-value form of one expression, and its second-order Taylor form in the
    coordinates ``second`` (built on first use: its Hessian is the costly part) for the pieces
    the first does not decide."""

    def __init__(self, expr, symbols, second):
        self.expr, self.symbols, self.s = expr, symbols, second
        self.first, self.second = Enclosure([expr], symbols), None

    def __call__(self, lo, hi, tier=0):
        if tier == 0:
            return self.first(lo, hi)
        if self.second is None:
            self.second = SecondOrder([self.expr], self.symbols, self.s)
        return self.second(lo, hi)


def w_sound(ctx):
    """``W ⊇ W_sound``: for output ``i`` (chain length ``r``) and position ``j``, with
    ``ν = b + R u`` and ``k = r − j``, the mismatch of one period is
    ``w_ij = ∫₀^τ (τ−s)^k/k! (ν(x(s)) − ν(x̂)) ds`` (``u`` held, ``x̂ = x + e``), and
    ``ν(x(s)) − ν(x̂) = (ν(x) − ν(x + e)) + s L_F ν(x) + s²/2 L_F² ν(ξ)`` (F = f + G u, ξ on the
    one-period tube), so ``w_ij ∈ c₀ (ν(x) − ν(x+e)) + c₁ L_F ν(x) + c₂ L_F² ν(tube)`` with
    ``c_p = τ^{k+1+p}/(k+1+p)!``, plus ``c₀ |R| ū`` for the rounding ``ū`` of the applied input."""
    if ctx.sets.get("D") is not None:
        return NOT, "a plant with an exogenous disturbance D is not re-checked yet"
    W = ctx.box("W") or ctx.box("W_sound")
    _, omega, why = preimage(ctx)
    E, U = ctx.given("E", False), ctx.given("U", False)
    if W is None or omega is None or E is None or U is None:
        return NOT, f"no W box, Ω', E or U: {why}"
    xs, us = ctx.der.states, list(ctx.plant.inputs)
    n, m = ctx.n, len(us)
    field = list(ctx.plant.f + ctx.plant.G * sympy.Matrix(us))
    tau = ctx.tau
    es = list(sympy.symbols(" ".join(f"e_{k}" for k in range(n)), real=True)) if n > 1 else [sympy.Symbol("e_0", real=True)]
    shift = dict(zip(xs, [x + e for x, e in zip(xs, es)]))
    terms = []
    for i, r in enumerate(ctx.der.degrees):
        nu = ctx.der.b[i] + sum((ctx.der.R[i, k] * us[k] for k in range(m)), sympy.Integer(0))
        a = sum((sympy.diff(nu, x) * fx for x, fx in zip(xs, field)), sympy.Integer(0))
        beta = sum((sympy.diff(a, x) * fx for x, fx in zip(xs, field)), sympy.Integer(0))
        terms.append((r, nu - nu.xreplace(shift), a, beta, [ctx.der.R[i, k] for k in range(m)]))
    flow = Flow(ctx.plant)
    u_round = Fraction(ctx.ctrl.get("u_rounding") or 0)
    vars_ = xs + us + es
    # per row (position k from the chain's end) the e-difference and the drift in one
    # expression, c0 (ν(x) − ν(x+e) + τ/(k+2) L_F ν(x)), in a second-order Taylor form: it keeps
    # the correlation of the two through x and u (enclosed apart in mean-value forms, their sum
    # stayed 5-9 % above the tool's W on the coupled oscillators after 4096 pieces; this form
    # decides it in 667)
    tau_s = sympy.Rational(tau.numerator, tau.denominator)
    encs = [(r, [_Tiered(d_e + tau_s / (r - j + 1) * a, vars_, range(n + m)) for j in range(r)], compile_expr(beta, xs + us),
             [compile_expr(g, xs) for g in gains]) for r, d_e, a, beta, gains in terms]

    def coeff(k, p):
        return tau ** (k + 1 + p) / factorial(k + 1 + p)

    def holds(lo, hi):
        verdict = bounds_inside(lo, hi, E)
        if verdict is None:
            # at the piece's centre with e = 0: a mismatch proven outside W refutes the claim
            centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo, hi)]
            zero = ([Fraction(0)] * n, [Fraction(0)] * n)
            if bounds_inside(centre, centre, zero, outside=True):
                return False
        return verdict

    def bounds_inside(lo, hi, E, outside=False):
        """True when the piece's enclosure of w lies in W; with ``outside``, True when it lies,
        in some coordinate, entirely outside W; None otherwise."""
        x_lo, x_hi, u_lo, u_hi = lo[:n], hi[:n], lo[n:], hi[n:]
        try:
            # ξ lies on the piece's own one-period tube under the piece's inputs
            tube = flow.apriori((x_lo, x_hi), (u_lo, u_hi), tau)
            tb = balls_of(list(tube[0]) + list(u_lo), list(tube[1]) + list(u_hi))
            betas = [endpoints(evaluate([fb], tb)[0]) for _, _, fb, _ in encs]
        except Undecided:
            return None
        row = 0
        point = (list(x_lo) + list(u_lo) + list(E[0]), list(x_hi) + list(u_hi) + list(E[1]))
        for (r, rows, _, gains), beta in zip(encs, betas):
            try:
                gb = [endpoints(v) for v in evaluate(gains, balls_of(x_lo, x_hi))]
            except Undecided:
                return None
            rnd = sum((max(abs(g[0]), abs(g[1])) for g in gb), Fraction(0)) * u_round
            for j in range(r):
                k = r - 1 - j
                c0, c2 = coeff(k, 0), coeff(k, 2)
                for tier in (0, 1):
                    try:
                        g = endpoints(rows[j](*point, tier=tier)[0])
                    except Undecided:
                        return None
                    w_lo = c0 * g[0] + c2 * beta[0] - c0 * rnd
                    w_hi = c0 * g[1] + c2 * beta[1] + c0 * rnd
                    if outside and (w_lo > W[1][row] or w_hi < W[0][row]):
                        return True
                    if not outside and W[0][row] <= w_lo and w_hi <= W[1][row]:
                        break
                else:
                    return None
                row += 1
        return None if outside else True

    status, pieces, piece = bisect_until(list(omega[0]) + list(U[0]), list(omega[1]) + list(U[1]), holds, W_BUDGET)
    if status == "refuted":
        centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(*piece)]
        where = ", ".join(f"{v} = {float(c):.6g}" for v, c in zip(list(ctx.plant.states) + us, centre))
        stated = ctx.box("Omega", ctx.cert.get("regions") or {})
        inside = stated is not None and box_inside((centre[:n], centre[:n]), stated)
        return (REFUTED if inside else NOT), (f"at ({where}), e = 0, the one-period mismatch lies outside W "
                                              f"(proven){'' if inside else ', at a point outside the certificate Ω'}")
    if status != "proven":
        return NOT, f"W ⊇ the sampled-data mismatch over Ω' × E × U not decided within {W_BUDGET} pieces"
    return CONFIRMED, (f"W contains the one-period mismatch over Ω' × E × U ({pieces_text(pieces)} of Ω' × U; "
                       "Taylor in s to order 2, a second-order Taylor form in (x, u) where the mean-value form does not decide, the applied input's rounding included)")


