"""The bounds formed over Ω' with Arb balls: ``v_inner_sound`` (the inner input boxes, the
reach sets of the initial ones), ``intersample``, ``e_tilde_sound`` and ``w_sound``."""

import itertools
from fractions import Fraction
from math import factorial

import sympy

from .balls import (bisect_until, compile_expr, compile_many, Enclosure, endpoints, evaluate, exact, interval,
                    SecondOrder, Undecided)
from .context import (axes_of, balls_of, flow_of, box_add, box_hull, box_inside, BUDGET, CONFIRMED, IMAGE_CELLS,
                       IMAGE_SUBSTEPS, intersect, linear_range, NOT, pieces_text, REACH_BUDGET,
                       REACH_SUBSTEPS, REFUTED, SUBSTEPS, W_BUDGET, within)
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
            # v at the input bounds, b + R u_lo and b + R u_hi, each one expression: enclosed
            # apart, b's and R's variations over a piece add where they cancel in the sum (the
            # cubic-output test plant: a margin of 4e-4 against 2.7 times the piece's width)
            R, b = ctx.der.R[0, 0], ctx.der.b[0]
            ends = [b + R * sympy.Rational(q.numerator, q.denominator) for q in (U[0][0], U[1][0])]
            ctx.cache["u_siso"] = Enclosure([R] + ends, xs)
        enc = ctx.cache["u_siso"]
        vlo, vhi = exact(V[0][0]), exact(V[1][0])

        def verdict(lo, hi):
            r, at_lo, at_hi = enc(lo, hi)
            if r > 0:
                ok = (at_lo <= vlo) and (vhi <= at_hi)
                bad = (at_lo > vlo) or (vhi > at_hi)
            elif r < 0:
                ok = (at_hi <= vlo) and (vhi <= at_lo)
                bad = (at_hi > vlo) or (vhi > at_lo)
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
    flow, U = flow_of(ctx), ctx.given("U", False)
    if flow is None:
        return NOT, detail + "; the plant's disturbance D is not a box (not re-checked yet)"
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


#: the Taylor order of a period's end box where the flow's own order does not decide a piece: the
#: Lagrange remainder ``τ^p/p! L_p(a-priori box)`` does not shrink with the piece (from a point it
#: is still ``τ^p/p!`` times the range of ``L_p`` over the tube), so that no subdivision can prove
#: a target with less slack than it.  On the flexible joint manipulator with U = ±9 the tool's R_1
#: lies 7.0e-8 above the flow of R_0's vertices in x4, where order 4 in one step leaves 7.7e-6
#: from a point (order 6: 6.4e-9)
REACH_ORDER_STEP = 2


def _reach_contained(flow, R, U, tau, omega, target, substeps=REACH_SUBSTEPS):
    """``RT_τ(R, U) ∩ Ω' ⊆ target``, bisecting ``R × U`` (the states and the held input): on
    small pieces the Taylor enclosure tends to the true image up to its Lagrange remainder, so a
    piece the flow's own order does not decide is enclosed again with the order raised by
    ``REACH_ORDER_STEP`` (then a target with slack over the true reach set above that order's
    remainder is confirmed within the budget)."""
    n = len(R[0])
    # (none raised with a disturbance, where the end box is the first-order one alone, nor for a
    # field whose higher Lie derivatives SymPy forms only in minutes: Flow.raised)
    orders = [flow.order] + [p for p in [flow.raised(REACH_ORDER_STEP)] if p is not None]

    def image(lo, hi, order):
        return flow.period((lo[:n], hi[:n]), (lo[n:], hi[n:]), tau, substeps, order)[1]

    def holds(lo, hi):
        try:
            for order in orders:
                cut = intersect(image(lo, hi, order), omega)
                if cut is None or box_inside(cut, target):
                    return True
            centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo, hi)]
            end = image(centre, centre, orders[-1])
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
    flow, U = flow_of(ctx), ctx.given("U", False)
    if flow is None:
        return NOT, "the plant's disturbance D is not a box (not re-checked yet)"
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


def _product_range(E, p, q):
    """The range of ``e_p e_q`` over the box ``E`` (exact rationals; ``e_p²`` from 0)."""
    if p == q:
        top = max(abs(E[0][p]), abs(E[1][p]))
        lo = Fraction(0) if E[0][p] <= 0 <= E[1][p] else min(abs(E[0][p]), abs(E[1][p])) ** 2
        return interval(lo, top * top)
    c = [a * b for a in (E[0][p], E[1][p]) for b in (E[0][q], E[1][q])]
    return interval(min(c), max(c))


def _dot_ranges(a, b):
    """``Σ a_i b_i`` over exact rational ranges ``(lo, hi)``."""
    lo = hi = Fraction(0)
    for (a0, a1), (b0, b1) in zip(a, b):
        c = [a0 * b0, a0 * b1, a1 * b0, a1 * b1]
        lo, hi = lo + min(c), hi + max(c)
    return lo, hi


def _remainder(hessian, e_products):
    """``½ Σ_pq ∂²ν/∂x_p∂x_q(ζ) e_p e_q`` (the upper triangle, off-diagonal pairs counted twice in
    ``e_products``); not finite → undecided."""
    total = exact(0)
    for h, ee in zip(hessian, e_products):
        total = total + h * ee
    if not total.is_finite():
        raise Undecided("the e-remainder is not finite on this piece")
    return total / 2


def _stated_witness(ctx, claim_id, omega, E, U):
    """The certificate's own witness ``{x, e, u}`` of a failed claim, as exact rationals
    ``(x + u, e)`` clipped into Ω' × U and E (a witness is written in floats: a vertex of E may
    round outside it; clipped into the sets rounded inward, it is a point of them, so what is
    proven there holds);
    None when the certificate has none (it is only ever evaluated)."""
    for c in ctx.cert.get("claims") or []:
        w = c.get("witness") if c.get("id") == claim_id else None
        if not isinstance(w, dict) or not all(isinstance(w.get(k), list) for k in ("x", "e", "u")):
            continue
        try:
            x, e, u = ([Fraction(v) for v in w[k]] for k in ("x", "e", "u"))
        except (TypeError, ValueError, OverflowError):
            return None
        if len(x) == ctx.n and len(e) == ctx.n and len(u) == len(U[0]):
            return _clip(x, omega) + _clip(u, U), _clip(e, E)
    return None


def _clip(point, box):
    return [min(max(v, lo), hi) for v, lo, hi in zip(point, box[0], box[1])]


class Mismatch:
    """Enclosures of the one-period sampled-data mismatch ``w`` row by row (the derivation is
    :func:`w_sound`'s docstring): :meth:`rows` on a piece of Ω' × U with e in a box."""

    def __init__(self, ctx):
        xs, us = ctx.der.states, list(ctx.plant.inputs)
        self.n, self.m = n, m = ctx.n, len(us)
        field = list(ctx.plant.f + ctx.plant.G * sympy.Matrix(us))
        self.tau = tau = ctx.tau
        es = list(sympy.symbols(" ".join(f"e_{k}" for k in range(n)), real=True)) if n > 1 else [sympy.Symbol("e_0", real=True)]
        self.pairs = [(p, q) for p in range(n) for q in range(p, n)]
        tau_s = sympy.Rational(tau.numerator, tau.denominator)
        # with a disturbance d(t) ∈ D: first order in s (Taylor's formula in s would need ḋ)
        self.D = ctx.given("D", False) if ctx.plant.sets.get("D") is not None else None
        self.outputs, slopes = [], []
        for i, r in enumerate(ctx.der.degrees):
            nu = ctx.der.b[i] + sum((ctx.der.R[i, k] * us[k] for k in range(m)), sympy.Integer(0))
            a = sum((sympy.diff(nu, x) * fx for x, fx in zip(xs, field)), sympy.Integer(0))
            beta = sum((sympy.diff(a, x) * fx for x, fx in zip(xs, field)), sympy.Integer(0))
            linear = -sum((sympy.diff(nu, x) * e for x, e in zip(xs, es)), sympy.Integer(0))
            # per row (position k from the chain's end) the linear part of the e-difference and
            # the drift in one expression, −∇ₓν(x)·e + τ/(k+2) L_F ν(x), in a second-order Taylor
            # form: it keeps the correlation of the two through x and u (enclosed apart in
            # mean-value forms, their sum stayed 5-9 % above the tool's W on the coupled
            # oscillators after 4096 pieces)
            drift = [tau_s / (r - j + 1) * a if self.D is None else sympy.Integer(0) for j in range(r)]
            rows = [_Tiered(linear + drift[j], xs + us + es, range(2 * n + m)) for j in range(r)]
            self.outputs.append((r, rows, compile_expr(beta, xs + us), [compile_expr(ctx.der.R[i, k], xs) for k in range(m)],
                                 compile_many([sympy.diff(nu, xs[p], xs[q]) for p, q in self.pairs], xs + us)))
            slopes += [sympy.diff(nu, x) for x in xs]
        self.slopes = compile_many(slopes, xs + us)
        self.field = compile_many(field, xs + us)
        self.M = compile_many(list(ctx.der.M), xs)
        self.flow = flow_of(ctx)
        self.u_round = Fraction(ctx.ctrl.get("u_rounding") or 0)

    def rows(self, lo, hi, E, tier):
        """``[(w_lo, w_hi), …]`` (exact rationals), one per row of z, enclosing the mismatch from
        every ``x`` in ``lo[:n]..hi[:n]``, held input in ``lo[n:]..hi[n:]``, estimate error in the
        box ``E``; ``tier`` 0 is the mean-value form of the main term, 1 its second-order form.
        Raises :class:`Undecided` where an enclosure is not finite."""
        n, tau = self.n, self.tau
        x_lo, x_hi, u_lo, u_hi = lo[:n], hi[:n], lo[n:], hi[n:]
        # ξ lies on the piece's own one-period tube under the piece's inputs
        tube = self.flow.apriori((x_lo, x_hi), (u_lo, u_hi), tau)
        tb = balls_of(list(tube[0]) + list(u_lo), list(tube[1]) + list(u_hi))
        # ζ between x and x + e: the hull of the piece and the piece ⊕ E, inputs held
        zeta = balls_of([min(a, a + d) for a, d in zip(x_lo, E[0])] + list(u_lo),
                        [max(a, a + d) for a, d in zip(x_hi, E[1])] + list(u_hi))
        # e_p e_q over E (e_p² from 0), each off-diagonal pair twice
        e_products = [_product_range(E, p, q) * (1 if p == q else 2) for p, q in self.pairs]
        point = (list(x_lo) + list(u_lo) + list(E[0]), list(x_hi) + list(u_hi) + list(E[1]))
        if self.D is not None:
            first, direct = self._disturbed(tb, tube)
        out, offset = [], 0
        for i, (r, rows, beta_fn, gains, hessian) in enumerate(self.outputs):
            if self.D is None:
                beta, c_beta = endpoints(evaluate([beta_fn], tb)[0]), 3      # c₂ L_F² ν(tube)
            else:
                beta, c_beta = first[i], 2                                   # c₁ ∇ₓν(tube)·(F + D)
            rem = endpoints(_remainder(hessian(zeta), e_products))
            # the applied input's rounding enters as R(x̂) δ, x̂ = x + e in the piece ⊕ E
            gb = [endpoints(v) for v in evaluate(gains, zeta[:n])]
            rnd = sum((max(abs(g[0]), abs(g[1])) for g in gb), Fraction(0)) * self.u_round
            for j in range(r):
                k = r - 1 - j
                c0, cb = tau ** (k + 1) / factorial(k + 1), tau ** (k + c_beta) / factorial(k + c_beta)
                g = endpoints(rows[j](*point, tier=tier)[0])
                lo_, hi_ = c0 * (g[0] - rem[1]) + cb * beta[0] - c0 * rnd, c0 * (g[1] - rem[0]) + cb * beta[1] + c0 * rnd
                if self.D is not None:
                    # ∫ (τ−s)^p/p! (M d)_{j+p} ds over p = 0..k, (M d) over the tube × D
                    for p in range(k + 1):
                        c = tau ** (p + 1) / factorial(p + 1)
                        lo_, hi_ = lo_ + c * direct[offset + j + p][0], hi_ + c * direct[offset + j + p][1]
                out.append((lo_, hi_))
            offset += r
        return out

    def _disturbed(self, tb, tube):
        """With d(t) ∈ D: per output, ``∇ₓν(tube)·(F(tube, u) + D)`` (so that
        ``ν(x(s)) − ν(x) ∈ s ·`` that, by the mean value theorem on the tube), and per row of z
        the range of ``(M(x) d)`` over the tube × D.  The products with D are formed on exact
        endpoints: a ball of D's width carries a 30-bit radius, 1e-9 of D, where W may be tight
        to the last bits (a D-only mismatch)."""
        n = self.n
        F = [endpoints(v) for v in self.field(tb)]
        speed = [(f[0] + a, f[1] + b) for f, a, b in zip(F, self.D[0], self.D[1])]
        grads = [endpoints(v) for v in self.slopes(tb)]
        first = [_dot_ranges(grads[i * n:(i + 1) * n], speed) for i in range(len(self.outputs))]
        M = [endpoints(v) for v in self.M(balls_of(tube[0], tube[1]))]
        D = list(zip(self.D[0], self.D[1]))
        direct = [_dot_ranges(M[row * n:(row + 1) * n], D) for row in range(n)]
        return first, direct

    def worst_errors(self, centre, E):
        """e = 0 and, per output, the vertices of E that make ``−∇ₓν·e`` largest and smallest
        at ``centre`` (where a mismatch outside W is likeliest)."""
        n = self.n
        out = [[Fraction(0)] * n]
        try:
            d = [endpoints(v) for v in self.slopes(balls_of(centre, centre))]
        except Undecided:
            return out
        for i in range(len(self.outputs)):
            up = [E[0][p] if g[0] > 0 else E[1][p] for p, g in enumerate(d[i * n:(i + 1) * n])]
            out += [up, [E[0][p] + E[1][p] - v for p, v in enumerate(up)]]
        return out


def w_sound(ctx):
    """``W ⊇ W_sound``: for output ``i`` (chain length ``r``) and position ``j``, with
    ``ν = b + R u`` and ``k = r − j``, the mismatch of one period is
    ``w_ij = ∫₀^τ (τ−s)^k/k! (ν(x(s)) − ν(x̂)) ds`` (``u`` held, ``x̂ = x + e``), and
    ``ν(x(s)) − ν(x̂) = (ν(x) − ν(x + e)) + s L_F ν(x) + s²/2 L_F² ν(ξ)`` (F = f + G u, ξ on the
    one-period tube), so ``w_ij ∈ c₀ (ν(x) − ν(x+e)) + c₁ L_F ν(x) + c₂ L_F² ν(tube)`` with
    ``c_p = τ^{k+1+p}/(k+1+p)!``, plus ``c₀ |R| ū`` for the rounding ``ū`` of the applied input.

    The e-difference is not enclosed as a difference (two wide enclosures of nearly equal values
    do not cancel: on the two-link arm its Hessian in q₂ alone was 20 times W) but by Taylor's
    formula in ``e`` with Lagrange's remainder, ``ν(x) − ν(x+e) = −∇ₓν(x)·e − ½ eᵀ∇ₓ²ν(ζ)e``,
    ``ζ`` on the segment from ``x`` to ``x + e`` (so in hull(piece, piece ⊕ E)); the linear part
    joins the drift in one expression (second-order Taylor form in (x, u, e)), the remainder is
    enclosed on that hull.  A point (the certificate's own witness of a failed claim, or a
    piece's centre with a vertex of E) whose enclosure lies outside W refutes.

    With a disturbance ``d(t) ∈ D`` (a box) the expansion in s stops at first order,
    ``ν(x(s)) − ν(x) ∈ s ∇ₓν(tube)·(F(tube, u) + D)`` (its ``c₁`` term), and the direct term
    ``Σ_{p≤k} τ^{p+1}/(p+1)! (M(tube) D)_{j+p}`` is added (``z' = A_c z + B_c ν + M(x) d``)."""
    if ctx.plant.sets.get("D") is not None and ctx.given("D", False) is None:
        return NOT, "the plant's disturbance D is not a box (not re-checked yet)"
    W = ctx.box("W") or ctx.box("W_sound")
    _, omega, why = preimage(ctx)
    E, U = ctx.given("E", False), ctx.given("U", False)
    if W is None or omega is None or E is None or U is None:
        return NOT, f"no W box, Ω', E or U: {why}"
    n, us = ctx.n, list(ctx.plant.inputs)
    E_in, U_in = ctx.given("E", True), ctx.given("U", True)
    mismatch = Mismatch(ctx)

    def inside(lo, hi):
        """True when the enclosure lies in W (the cheap form first, row by row)."""
        try:
            tiers = [mismatch.rows(lo, hi, E, 0)]
            for row, (w_lo, w_hi) in enumerate(tiers[0]):
                if not (W[0][row] <= w_lo and w_hi <= W[1][row]):
                    if len(tiers) == 1:
                        tiers.append(mismatch.rows(lo, hi, E, 1))
                    w_lo, w_hi = tiers[1][row]
                    if not (W[0][row] <= w_lo and w_hi <= W[1][row]):
                        return None
        except Undecided:
            return None
        return True

    def outside(point, e):
        """True when at the point (x, u) with the error e the mismatch lies, in some row, entirely
        outside W (on a point both forms are the value: the mean-value form suffices)."""
        try:
            got = mismatch.rows(point, point, (e, e), 0)
        except Undecided:
            return False
        return any(w_lo > W[1][row] or w_hi < W[0][row] for row, (w_lo, w_hi) in enumerate(got))

    witness = {}

    def holds(lo, hi):
        verdict = inside(lo, hi)
        if verdict is None:
            centre = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo, hi)]
            for e in mismatch.worst_errors(centre, E_in):
                if outside(centre, e):
                    witness.update(point=centre, e=e)
                    return False
        return verdict

    # points that refute must be points of the sets themselves: E and U rounded inward
    stated = _stated_witness(ctx, "w_sound", omega, E_in, U_in)
    if stated is not None and outside(*stated):
        witness.update(point=stated[0], e=stated[1])
        status, pieces = "refuted", 0
    else:
        status, pieces, _ = bisect_until(list(omega[0]) + list(U[0]), list(omega[1]) + list(U[1]), holds, W_BUDGET)
    if status == "refuted":
        centre = witness["point"]
        where = ", ".join(f"{v} = {float(c):.6g}" for v, c in zip(list(ctx.plant.states) + us, centre))
        region = ctx.box("Omega", ctx.cert.get("regions") or {})
        in_region = region is not None and box_inside((centre[:n], centre[:n]), region)
        e_text = ", ".join(f"{float(v):.6g}" for v in witness["e"])
        return (REFUTED if in_region else NOT), (f"at ({where}), e = ({e_text}), the one-period mismatch lies outside W "
                                                 f"(proven){'' if in_region else ', at a point outside the certificate Ω'}")
    if status != "proven":
        return NOT, f"W ⊇ the sampled-data mismatch over Ω' × E × U not decided within {W_BUDGET} pieces"
    in_s = ("first order in s under the disturbance D, its direct term ∫ e^{A(τ−s)} M d ds included"
            if mismatch.D is not None else "Taylor in s to order 2")
    return CONFIRMED, (f"W contains the one-period mismatch over Ω' × E × U ({pieces_text(pieces)} of Ω' × U; "
                       f"{in_s}; the e-difference by Taylor in e with its Lagrange remainder; a "
                       "second-order Taylor form in (x, u, e) where the mean-value form does not decide; the applied "
                       "input's rounding included)")
