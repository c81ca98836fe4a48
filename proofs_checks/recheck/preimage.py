"""The structure claims: the given sets, the feedback linearization (``fl_derivation``), E's
origin, and the regions ``z_sound`` and ``x0_sound`` — with the box Ω' ⊇ T⁻¹(Z) the other
claims are stated on."""

import itertools
import math
from fractions import Fraction

import sympy

from verifiedrmpc.plant.expressions import parse_expression

from .balls import (as_expr, bisect_until, compile_expr, Enclosure, endpoints, evaluate, exact, interval,
    Undecided)
from .context import (axes_of, balls_of, box_add, box_hull, box_inside, BUDGET, CONFIRMED, flow_of, fmt, linear_range,
                       NOT, pieces_text, REFUTED, SUBSTEPS, WIDEN, within)
from .derive import is_zero
from .linear import F, vec, zonotope_support


def given_sets(ctx):
    """The sets the design computed with contain the plant file's E, D and W (when given); X and U
    are taken from the plant file itself (rounded inward) by every check below."""
    out = []
    for name in ("E", "D", "W", "X0", "Z"):
        spec, got = ctx.plant.sets.get(name), ctx.box(name)
        if spec is None or not hasattr(spec, "lower"):
            continue
        if got is None:
            out.append(f"the certificate gives no box {name}")
            continue
        for i, (lo, hi) in enumerate(zip(spec.lower, spec.upper)):
            clo, chi = sympy.Rational(got[0][i].numerator, got[0][i].denominator), \
                sympy.Rational(got[1][i].numerator, got[1][i].denominator)
            if not bool(clo <= lo and chi >= hi):
                out.append(f"{name} coordinate {i + 1}: the certificate's [{fmt(got[0][i])}, {fmt(got[1][i])}] does "
                           f"not contain the plant file's [{lo}, {hi}]")
    for name in ("X", "U"):
        spec, got = ctx.plant.sets.get(name), ctx.box(name)
        if spec is None or not hasattr(spec, "lower") or got is None:
            continue
        for i, (lo, hi) in enumerate(zip(spec.lower, spec.upper)):
            # written rounded outward, the file's box to within an ulp or two (the checks use the
            # file's box itself, rounded inward; a consumer of the stated box rounds it inward too)
            clo, chi = sympy.Rational(got[0][i].numerator, got[0][i].denominator), \
                sympy.Rational(got[1][i].numerator, got[1][i].denominator)
            near = [float(sympy.N(v, 50)) for v in (lo, hi)]
            close = all(abs(float(c) - w) <= 2 * math.ulp(w) for c, w in zip((got[0][i], got[1][i]), near))
            if not (bool(clo <= lo and chi >= hi) and close):
                out.append(f"{name} coordinate {i + 1}: the certificate's [{float(got[0][i])!r}, {float(got[1][i])!r}] "
                           f"is not the plant file's [{lo}, {hi}] rounded outward")
    out += _stated_beyond_the_file(ctx)
    out += _box_forms(ctx.sets)
    if ctx.given("X", True) is None:
        out.append("X is not a box in the plant file (not re-checked yet)")
    stated = {"tau_exact": str(ctx.ctrl.get("tau_exact")), "scheme": ctx.ctrl.get("scheme"),
              "constraints": ctx.ctrl.get("constraints")}
    wanted = {"tau_exact": str(ctx.plant.tau), "scheme": ctx.plant.scheme, "constraints": ctx.plant.constraints}
    for key, value in wanted.items():
        if key == "tau_exact":
            try:
                same = Fraction(stated[key]) == Fraction(value)
            except (ValueError, ZeroDivisionError):
                same = False
        else:
            same = stated[key] == value
        if not same:
            out.append(f"controller.{key}: the certificate states {stated[key]!r}, the plant file {value!r}")
    return (CONFIRMED, "the certificate's E (D, W) contain the plant file's (exact), its X, U are the file's "
                       "rounded outward; X and U are read from the plant file, rounded inward; its period, scheme and constraint semantics are the file's") \
        if not out else (REFUTED, "; ".join(out))




def _stated_beyond_the_file(ctx):
    """What a certificate may not state beyond its plant file: a disturbance set D the file does not
    give (the claims are checked without one), a W other than its own W_sound where the file says
    ``W = "auto"``, rows of a zonotope (Ẽ_max, Ŵ_max) that do not contain it."""
    out = []
    D = ctx.box("D")
    if ctx.plant.sets.get("D") is None and ctx.sets.get("D") is not None:
        if D is None or any(v != 0 for v in D[0] + D[1]):
            out.append("the certificate states a disturbance set D; the plant file gives none (the claims are "
                       "re-checked without a disturbance)")
    if ctx.plant.sets.get("W") is None:
        W, Ws = ctx.box("W"), ctx.box("W_sound")
        if W is not None and Ws is not None and W != Ws:
            out.append('the plant file says W = "auto", but the certificate\'s W is not its W_sound')
    for name in ("E_tilde_max", "W_hat_max"):
        s = ctx.sets.get(name)
        if not isinstance(s, dict) or "generators" not in s or "A" not in s:
            continue
        centre, G = vec(s["center"]), [vec(r) for r in s["generators"]]
        for k, (row, b) in enumerate(zip(s["A"], s["b"])):
            if zonotope_support(vec(row), centre, G) > F(b):
                out.append(f"sets.{name}: row {k + 1} of A x <= b cuts the zonotope its centre and generators give")
                break
    return out


BOX_SETS = ("X", "U", "E", "D", "W", "W_sound", "Z", "X0", "V_inner_global", "intersample_tube")


def _box_forms(sets):
    """The certificate states each box twice, as bounds and as rows ``A x <= b``; the checks here
    read the bounds, so the rows must say the same: exactly the rows ``±e_i``, ``b`` the bound."""
    out = []
    for name in BOX_SETS:
        s = sets.get(name)
        if not isinstance(s, dict) or "lower" not in s or "A" not in s:
            continue
        lo, hi = [F(v) for v in s["lower"]], [F(v) for v in s["upper"]]
        want = {(i, 1): hi[i] for i in range(len(hi))} | {(i, -1): -lo[i] for i in range(len(lo))}
        got = {}
        for row, b in zip(s["A"], s["b"]):
            nz = [(i, F(a)) for i, a in enumerate(row) if F(a) != 0]
            if len(nz) != 1 or abs(nz[0][1]) != 1 or (nz[0][0], int(nz[0][1])) in got:
                got = None
                break
            got[(nz[0][0], int(nz[0][1]))] = F(b)
        if got != want:
            out.append(f"{name}: its rows A x <= b are not the box of its lower and upper bounds")
    return out


def _imul(a, b):
    """``[a] · [b]`` for intervals of exact rationals (exact: the extremes are endpoint products)."""
    p = [x * y for x in a for y in b]
    return min(p), max(p)


def interval_det(M):
    """An interval of exact rationals enclosing the determinant of every matrix with entries in
    the intervals ``M[i][j] = (lo, hi)`` (cofactor expansion evaluated in interval arithmetic).
    Exact endpoints, not balls: a product of two wide midpoint-radius balls is wider than the
    interval product (the DC motor's ``(1 - 2 xi2)(-xi3 - 1)`` times ``1 - 2 xi2`` spans 0 as balls
    and not as intervals)."""
    if len(M) == 1:
        return M[0][0]
    lo = hi = Fraction(0)
    for j in range(len(M)):
        if M[0][j] == (0, 0):
            continue
        minor = [row[:j] + row[j + 1:] for row in M[1:]]
        t_lo, t_hi = _imul(M[0][j], interval_det(minor))
        lo, hi = (lo + t_lo, hi + t_hi) if j % 2 == 0 else (lo - t_hi, hi - t_lo)
    return lo, hi


def _entry_hull(fns, lo, hi, axes, cells):
    """Exact intervals enclosing each entry over the box: the hull of the natural ball
    enclosures on ``cells`` equal cuts of each coordinate in ``axes`` (the hull of enclosures of
    the pieces encloses the entry on their union)."""
    grids = [[(Fraction(lo[i]) + (Fraction(hi[i]) - Fraction(lo[i])) * k / (cells if i in axes else 1))
              for k in range((cells if i in axes else 1) + 1)] for i in range(len(lo))]
    hull = None
    for idx in itertools.product(*[range(len(g) - 1) for g in grids]):
        vals = evaluate(fns, [interval(g[k], g[k + 1]) for g, k in zip(grids, idx)])
        if not all(v.is_finite() for v in vals):
            raise Undecided("an entry has no finite enclosure")
        ends = [endpoints(v) for v in vals]
        hull = ends if hull is None else [(min(a[0], b[0]), max(a[1], b[1])) for a, b in zip(hull, ends)]
    return hull


def regular_on(matrix, states, box, split):
    """Every matrix of the interval hull of ``matrix`` over each piece is nonsingular.  With
    ``split`` the pieces come from bisection (pointwise nonsingularity on their union); without,
    there is one piece, the whole box, whose hull may be tightened by taking the hull of the
    entries' enclosures on a grid (still an enclosure of ``matrix`` over the whole box)."""
    m = matrix.shape[0]
    fns = [compile_expr(e, states) for e in matrix]
    axes = [i for i, s in enumerate(states) if s in set().union(*(as_expr(e).free_symbols for e in matrix))]

    def regular(entries):
        d = interval_det([entries[i * m:(i + 1) * m] for i in range(m)])
        return d[0] > 0 or d[1] < 0

    def holds(lo, hi):
        try:
            return True if regular(_entry_hull(fns, lo, hi, axes, 1)) else None
        except Undecided:
            return None

    if split:
        return bisect_until(box[0], box[1], holds, BUDGET, axes)
    cells = 1
    while cells ** max(len(axes), 1) <= BUDGET:
        try:
            if regular(_entry_hull(fns, box[0], box[1], set(axes), cells)):
                return "proven", cells ** len(axes), None
        except Undecided:
            pass
        cells *= 2
    return "undecided", cells ** len(axes), None


def injectivity_box(ctx):
    """``box_hull(X ⊕ E, tube)``: the box on which ``fl_derivation`` proves T injective (the
    hull of M over it regular)."""
    E = box_hull(ctx.box("E"), ctx.given("E", False))
    return box_hull(box_add(ctx.given("X", False), E), ctx.box("intersample_tube"))


def own_tube(ctx, omega):
    """``(tube, why)``: this checker's own enclosure of every solution from Ω' under U and D on
    ``[0, τ]`` — the hull of the flow's one-period tubes over pieces of Ω' (``tube`` None when
    the flow cannot enclose them).  The certificate's ``intersample_tube`` is not trusted: it
    only sets how fine the pieces are cut (a piece is cut until its tube lies in
    ``box_hull(X ⊕ E, intersample_tube)``, else in X), and every box this checker proves T
    injective or R regular on is formed with this tube."""
    if "own_tube" in ctx.cache:
        return ctx.cache["own_tube"]
    flow, U = flow_of(ctx), ctx.given("U", False)
    if flow is None or U is None:
        ctx.cache["own_tube"] = (None, "no one-period tube: the plant's disturbance D or U is not a box "
                                       "(not re-checked yet)")
        return ctx.cache["own_tube"]
    X = ctx.given("X", False)
    stated = ctx.box("intersample_tube")
    E = box_hull(ctx.box("E"), ctx.given("E", False))
    target = box_hull(box_add(X, E), stated) if stated is not None and E is not None else X
    hull = [None, None]

    def holds(lo, hi):
        try:
            tube, _ = flow.period((lo, hi), U, ctx.tau, SUBSTEPS)
        except Undecided:
            return None
        if not box_inside(tube, target):
            return None
        hull[0] = tube[0] if hull[0] is None else [min(a, b) for a, b in zip(hull[0], tube[0])]
        hull[1] = tube[1] if hull[1] is None else [max(a, b) for a, b in zip(hull[1], tube[1])]
        return True

    status, pieces, _ = bisect_until(omega[0], omega[1], holds, BUDGET // 4)
    if status != "proven":
        ctx.cache["own_tube"] = (None, f"the one-period tube from Ω' not enclosed inside box_hull(X ⊕ E, "
                                       f"intersample_tube) within {BUDGET // 4} pieces")
    else:
        ctx.cache["own_tube"] = ((hull[0], hull[1]), f"the one-period tube from Ω' under U enclosed here "
                                                     f"({pieces_text(pieces)} of Ω', {SUBSTEPS} first-order steps each)")
    return ctx.cache["own_tube"]


def injective(ctx):
    """``(status, pieces)`` of the proof that T is injective on :func:`injectivity_box` (every
    matrix of the hull of M over it nonsingular; cached): Ω' encloses every state of that box
    that T maps into Z only with it, so :func:`preimage` gives no Ω' without it."""
    if "injective" not in ctx.cache:
        try:
            status, pieces, _ = regular_on(ctx.der.M, ctx.der.states, injectivity_box(ctx), False)
        except (TypeError, IndexError):
            status, pieces = "undecided", 0
        ctx.cache["injective"] = (status, pieces)
    return ctx.cache["injective"]


def _same(a, b):
    """True when the expressions are equal (expanded difference 0, else SymPy's simplification),
    False when they differ, None when SymPy cannot decide."""
    d = as_expr(a) - as_expr(b)
    if d == 0 or sympy.expand(d) == 0:
        return True
    return is_zero(d)


def stated_derivation(ctx):
    """The derivation the certificate states beyond T — the plant's f, G, h as parsed from its file,
    and M, the Hessians, b, R and u(x, v) — against the re-derivation (``u`` through ``R u + b ≡
    v``); ``None`` when all agree, else ``(status, why)`` (refuted on a proven difference)."""
    der, d, plant = ctx.der, ctx.cert["derivation"], ctx.plant
    xs = list(der.states)
    vs = sympy.symbols(" ".join(f"v{i + 1}" for i in range(len(plant.inputs))), real=True)
    vs = list(vs) if len(plant.inputs) > 1 else [vs]
    names = {s.name: s for s in xs} | {v.name: v for v in vs}
    hess = [[[sympy.diff(t, a, b) for b in xs] for a in xs] for t in der.T]
    u_stated = d.get("u")
    wanted = {"f": list(plant.f), "G": plant.G.tolist(), "h": list(plant.h), "M": der.M.tolist(),
              "hessians": hess, "b": list(der.b), "R": der.R.tolist()}

    def flat(x, prefix):
        if isinstance(x, list):
            for i, y in enumerate(x):
                yield from flat(y, prefix + (i + 1,))
        else:
            yield prefix, x

    for key, exact in wanted.items():
        if key not in d:
            continue
        got = dict(flat(d[key], ()))
        want = dict(flat(exact, ()))
        if set(got) != set(want):
            return REFUTED, f"derivation.{key} has the shape of {len(got)} entries, the re-derivation {len(want)}"
        for where, text in got.items():
            label = f"derivation.{key}[{','.join(map(str, where))}]"
            try:
                stated = parse_expression(text, names)
            except Exception as exc:  # noqa: BLE001 - a string the parser refuses is not evidence
                return NOT, f"{label} could not be parsed: {exc}"
            same = _same(stated, want[where])
            if same is not True:
                return (REFUTED if same is False else NOT), (f"{label} = {text} differs from the re-derived "
                                                             f"{want[where]}" + ("" if same is False else " (undecided)"))
    if u_stated is not None:
        try:
            u = [parse_expression(t, names) for t in u_stated]
        except Exception as exc:  # noqa: BLE001
            return NOT, f"derivation.u could not be parsed: {exc}"
        if len(u) != len(vs):
            return REFUTED, f"derivation.u has {len(u)} entries for {len(vs)} inputs"
        for i in range(len(vs)):
            same = _same(sum((der.R[i, j] * u[j] for j in range(len(vs))), der.b[i]), vs[i])
            if same is not True:
                return (REFUTED if same is False else NOT), (f"derivation.u: b + R u ≡ v fails in row {i + 1}" +
                                                             ("" if same is False else " (undecided)"))
    return None


def fl_derivation(ctx):
    der, cert = ctx.der, ctx.cert
    if sum(der.degrees) != ctx.n:
        return REFUTED, f"the relative degrees {der.degrees} do not sum to n = {ctx.n}"
    for c in der.zero_conditions:
        z = is_zero(c)
        if z is not True:
            return (REFUTED if z is False else NOT), f"L_g L_f^k h = {c} is not identically 0 below the relative degree"
    names = {s.name: s for s in ctx.plant.states}
    try:
        stated = [parse_expression(t, names) for t in cert["derivation"]["T"]]
    except Exception as exc:  # noqa: BLE001 - a certificate string the parser refuses is not evidence
        return NOT, f"the certificate's T could not be parsed: {exc}"
    if len(stated) != len(der.T):
        return REFUTED, f"the certificate's T has {len(stated)} components, the re-derived T {len(der.T)}"
    for i, (a, b) in enumerate(zip(der.T, stated)):
        if is_zero(a - b) is not True:
            return REFUTED, f"T[{i + 1}] of the certificate ({b}) differs from the re-derived {a}"
    differs = stated_derivation(ctx)
    if differs:
        return differs
    E = box_hull(ctx.box("E"), ctx.given("E", False))
    st, omega, why = preimage(ctx)
    if omega is None:
        return NOT, f"no box Ω' ⊇ T^-1(Z): {why}"
    tube, tube_why = own_tube(ctx, omega)
    if tube is None:
        return NOT, tube_why
    r_box = box_hull(box_add(omega, E), tube)
    r_status, r_pieces, _ = regular_on(der.R, der.states, r_box, True)
    if r_status != "proven":
        return NOT, f"R(x) not proven nonsingular on box_hull(Ω ⊕ E, tube) within {BUDGET} pieces"
    t_status, t_pieces = injective(ctx)
    if t_status == "proven" and not box_inside(tube, injectivity_box(ctx)):
        try:
            t_status, t_pieces, _ = regular_on(der.M, der.states, box_hull(injectivity_box(ctx), tube), False)
        except (TypeError, IndexError):
            t_status = "undecided"
    if t_status != "proven":
        return NOT, "the interval hull of M over box_hull(X ⊕ E, tube) is not proven regular (T injective undecided)"

    return CONFIRMED, (f"re-derived T equals the certificate's (and its stated f, G, h, M, Hessians, b, R and "
                       f"u(x, v)); {tube_why}; L_g L_f^k h ≡ 0 below the relative degrees "
                       f"{der.degrees}; R nonsingular on box_hull(Ω' ⊕ E, tube) ({pieces_text(r_pieces)}); every matrix of "
                       f"the hull of M over box_hull(X ⊕ E, tube) nonsingular (T injective there; entries enclosed on "
                       f"{pieces_text(t_pieces)})")




def e_contains_origin(ctx):
    for name in ("E", "D"):
        s = ctx.sets.get(name)
        if s is None:
            continue
        if any(F(b) < 0 for b in s["b"]):
            return REFUTED, f"0 is not in {name}: a row of A x <= b has b < 0"
    return CONFIRMED, "E (and D) are H-polytopes (convex) with every b >= 0, so 0 lies in them (exact)"


def t_inverse(ctx):
    d = ctx.cert["derivation"]
    if d.get("T_inv") in (None, "None"):
        return None
    zs = sympy.symbols(" ".join(f"z{i + 1}" for i in range(ctx.n)), real=True)
    zs = list(zs) if ctx.n > 1 else [zs]
    names = {z.name: z for z in zs}
    inv = [parse_expression(t, names) for t in d["T_inv"]]
    if len(inv) != ctx.n:
        return None
    sub = dict(zip(ctx.plant.states, inv))
    if not all(is_zero(t.xreplace(sub) - z) is True for t, z in zip(ctx.der.T, zs)):
        return None
    return inv, zs


class Krawczyk:
    """Preimages of z-boxes under T without a closed-form inverse: for a piece Z_p, a float
    Newton point x̃ for its centre and ``Y ≈ M(x̃)⁻¹`` (searches, never trusted), then in Arb balls
    ``K = x̃ − Y (T(x̃) − Z_p) + (I − Y M(X)) (X − x̃)`` on a trial box X about x̃; ``K ⊆ int X``
    proves that every z ∈ Z_p has exactly one preimage in X, and it lies in K (R. Krawczyk,
    Computing 4, 1969; A. Neumaier, *Interval Methods for Systems of Equations*, CUP 1990,
    §5.2).  With X inside the box where T is injective, that is *the* preimage there."""

    TRIES = 6

    def __init__(self, ctx, search):
        import numpy as np
        self.np, self.search, self.n = np, search, ctx.n
        xs = ctx.der.states
        self.T = [compile_expr(e, xs) for e in ctx.der.T]
        self.M = [compile_expr(e, xs) for e in ctx.der.M]
        self.T_f = sympy.lambdify([xs], list(ctx.der.T), "math")
        self.M_f = sympy.lambdify([xs], ctx.der.M.tolist(), "math")
        self.start = [0.0] * ctx.n

    def _image(self, box, c):
        """Exact bounds of T over ``box`` by the mean-value form about the point ``c`` (M over
        the hull of the box and c, which holds every segment from c), the products with the
        deviations formed on exact endpoints."""
        n = self.n
        Tc = [endpoints(v) for v in evaluate(self.T, [exact(v) for v in c])]
        Mb = evaluate(self.M, balls_of([min(a, v) for a, v in zip(box[0], c)], [max(b, v) for b, v in zip(box[1], c)]))
        if not all(v.is_finite() for v in Mb):
            raise Undecided("M is not finite on the slab")
        Mb = [endpoints(v) for v in Mb]
        out = []
        for k in range(n):
            lo, hi = Tc[k]
            for j in range(n):
                a, b = _imul(Mb[k * n + j], (box[0][j] - c[j], box[1][j] - c[j]))
                lo, hi = lo + a, hi + b
            out.append((lo, hi))
        return out

    def inside(self, K, lo, hi, target):
        """Every preimage in K of the z-piece ``lo..hi`` lies in ``target``: K inside it, or each
        slab of K beyond a face of ``target`` proven to map outside the piece (T on the slab, as
        natural ∩ mean-value balls, misses the piece in some coordinate)."""
        for i in range(self.n):
            for slab_lo, slab_hi in ((K[0][i], min(K[1][i], target[0][i])), (max(K[0][i], target[1][i]), K[1][i])):
                if slab_lo >= slab_hi and not (slab_lo == slab_hi and (slab_lo < target[0][i] or slab_lo > target[1][i])):
                    continue                       # no part of K beyond this face
                box = (list(K[0]), list(K[1]))
                box[0][i], box[1][i] = slab_lo, slab_hi
                # about the point of the slab on Ω''s face: the margin there can be 1e-14 while
                # a ball of the slab's width carries a 30-bit radius (1e-9 of the width)
                face = target[0][i] if slab_hi <= target[0][i] else target[1][i]
                try:
                    img = self._image(box, [face if k == i else (a + b) / 2 for k, (a, b) in enumerate(zip(*box))])
                except Undecided:
                    return False
                if not any(b < zl or a > zh for (a, b), zl, zh in zip(img, lo, hi)):
                    return False
        return True

    def _newton(self, z):
        np = self.np
        x = np.array(self.start, dtype=float)
        for _ in range(40):
            try:
                step = np.linalg.solve(np.array(self.M_f(list(x)), dtype=float), np.array(self.T_f(list(x)), dtype=float) - z)
            except (np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError):
                return None
            x = x - step
            if not np.all(np.isfinite(x)):
                return None
            if np.max(np.abs(step)) <= 1e-15 * (1 + np.max(np.abs(x))):
                break
        return x

    def piece(self, lo, hi):
        """The box K (exact rationals) enclosing the unique preimage in ``search`` of every z in
        ``lo..hi``, or None (not proven on this piece)."""
        np, n = self.np, self.n
        zc = np.array([float((Fraction(a) + Fraction(b)) / 2) for a, b in zip(lo, hi)])
        x = self._newton(zc)
        if x is None:
            return None
        try:
            Yf = np.linalg.inv(np.array(self.M_f(list(x)), dtype=float))
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError):
            return None
        if not np.all(np.isfinite(Yf)):
            return None
        self.start = list(x)
        xt = [Fraction(float(v)) for v in x]
        Y = [[Fraction(float(v)) for v in row] for row in Yf]
        try:
            Tx = evaluate(self.T, [exact(v) for v in xt])
        except Undecided:
            return None
        Zb = [interval(a, b) for a, b in zip(lo, hi)]
        resid = [Tx[j] - Zb[j] for j in range(n)]
        base = [exact(xt[i]) - sum((exact(Y[i][j]) * resid[j] for j in range(n)), exact(0)) for i in range(n)]
        spread = [max(abs(v) for v in endpoints(b - exact(xt[i]))) for i, b in enumerate(base)]
        r = [2 * s + Fraction(1, 2 ** 60) * (1 + abs(v)) for s, v in zip(spread, xt)]
        for _ in range(self.TRIES):
            X = ([a - b for a, b in zip(xt, r)], [a + b for a, b in zip(xt, r)])
            if not box_inside(X, self.search):
                return None
            try:
                MX = evaluate(self.M, balls_of(*X))
            except Undecided:
                return None
            dev = [interval(-v, v) for v in r]
            K = []
            for i in range(n):
                val = base[i]
                for j in range(n):
                    c = (exact(1) if i == j else exact(0)) - sum((exact(Y[i][l]) * MX[l * n + j] for l in range(n)), exact(0))
                    val = val + c * dev[j]
                if not val.is_finite():
                    return None
                K.append(endpoints(val))
            if all(X[0][i] < K[i][0] and K[i][1] < X[1][i] for i in range(n)):
                return [k[0] for k in K], [k[1] for k in K]
            r = [2 * max(abs(K[i][0] - xt[i]), abs(K[i][1] - xt[i])) for i in range(n)]
        return None


def enclose_inverse(inv, zs, fns, Z, target, budget):
    """``(status, pieces, hull)``: the closed-form T⁻¹ (components ``inv`` in the symbols ``zs``,
    compiled ``fns``) enclosed on pieces of the box Z, each component inside ``target``'s
    coordinate (cutting only the coordinates it contains); ``hull`` the hull of the enclosures."""
    n = len(inv)
    hull, total = [[None] * n, [None] * n], 0
    for i, (fn, e) in enumerate(zip(fns, inv)):
        exact_range = linear_range(e, zs, Z[0], Z[1])
        if exact_range is not None:
            if not (target[0][i] <= exact_range[0] and exact_range[1] <= target[1][i]):
                return "undecided", total, None
            hull[0][i], hull[1][i] = exact_range
            continue
        def holds(lo, hi, fn=fn, i=i):
            try:
                v = fn(lo, hi)[0]
            except Undecided:
                return None
            if not within(v, target[0][i], target[1][i]):
                return None
            a, b = endpoints(v)
            hull[0][i] = a if hull[0][i] is None else min(hull[0][i], a)
            hull[1][i] = b if hull[1][i] is None else max(hull[1][i], b)
            return True

        status, pieces, _ = bisect_until(Z[0], Z[1], holds, budget, axes_of(e, zs))
        total += pieces
        if status != "proven":
            return status, total, None
    return "proven", total, hull


def preimage(ctx):
    """``(status, Ω', detail)``: a box Ω' ⊇ T⁻¹(Z) inside X, from the closed-form T⁻¹ evaluated
    on pieces of Z (cached).  The checks stated on Ω use Ω', never the certificate's Ω."""
    if ctx.cache.get("preimage") is not None:
        return ctx.cache["preimage"]
    Z, X = ctx.box("Z"), ctx.given("X", True)
    if Z is None or X is None:
        ctx.cache["preimage"] = (NOT, None, "the certificate gives no Z, or X is not a box in the plant file")
        return ctx.cache["preimage"]
    if injective(ctx)[0] != "proven":
        ctx.cache["preimage"] = (NOT, None, "T is not proven injective on box_hull(X ⊕ E, tube): a preimage "
                                            "found there need not be the only state that T maps into Z")
        return ctx.cache["preimage"]
    try:
        got = t_inverse(ctx)
    except Exception as exc:  # noqa: BLE001
        got, why = None, f"the certificate's T^-1 could not be parsed: {exc}"
    else:
        why = None
    if got is None and why is not None:
        ctx.cache["preimage"] = (NOT, None, why)
        return ctx.cache["preimage"]
    if got is None:
        return _krawczyk_preimage(ctx, Z, X)
    inv, zs = got
    fns = [Enclosure([e], zs) for e in inv]

    def enclose(target, budget):
        return enclose_inverse(inv, zs, fns, Z, target, budget)

    # the certificate's Ω (the box the tool's sets were formed on) when T^-1(Z) is proven inside
    # it; else the hull of the enclosures inside X; else (a certificate that fails z_sound) the
    # hull inside X widened about its centre, for the claims stated on Ω all the same
    stated = ctx.box("Omega", ctx.cert.get("regions") or {})
    if stated is not None:
        status, pieces, _ = enclose(stated, BUDGET)
        if status == "proven":
            inside = box_inside(stated, X)
            ctx.cache["preimage"] = (CONFIRMED, stated, (
                f"T(T^-1(z)) ≡ z symbolically and T^-1(Z) ⊆ Ω ⊆ X for the certificate's Ω ({pieces_text(pieces)}); "
                "T injective on box_hull(X ⊕ E, tube) (proven here, as in fl_derivation): no other state there maps into Z")) if inside else \
                (REFUTED, stated, (f"T^-1 maps a vertex or the centre of Z outside X (proven); T^-1(Z) ⊆ Ω for the "
                                   f"certificate's Ω ({pieces_text(pieces)}), used for the claims stated on Ω"))
            if inside or _outside_x(ctx, enclose, X):
                return ctx.cache["preimage"]
    status, pieces, hull = enclose(X, BUDGET)
    if status == "proven":
        ctx.cache["preimage"] = (CONFIRMED, (hull[0], hull[1]), (
            f"T(T^-1(z)) ≡ z symbolically and T^-1(Z) ⊆ Ω' ⊆ X ({pieces_text(pieces)}, Ω' upper "
            f"[{', '.join(fmt(v) for v in hull[1])}]); T proven injective on box_hull(X ⊕ E, tube): no other point of "
            "that box maps into Z"))
        return ctx.cache["preimage"]
    ctx.cache["preimage"] = (NOT, None, f"T^-1(Z) ⊆ X not decided within {BUDGET} pieces")
    wide = ([(a + b) / 2 - WIDEN * (b - a) / 2 for a, b in zip(*X)], [(a + b) / 2 + WIDEN * (b - a) / 2 for a, b in zip(*X)])
    status, pieces, hull = enclose(wide, BUDGET)
    if status == "proven":
        out = _outside_x(ctx, enclose, X)
        ctx.cache["preimage"] = ((REFUTED if out else NOT), (hull[0], hull[1]), (
            f"{'T^-1 maps a vertex or the centre of Z outside X (proven)' if out else f'T^-1(Z) ⊆ X not decided within {BUDGET} pieces'}; "
            f"T^-1(Z) ⊆ Ω' (Ω' upper [{', '.join(fmt(v) for v in hull[1])}]), used for the claims stated on Ω"))
    return ctx.cache["preimage"]


def krawczyk_enclose(kw, Z, target, budget=BUDGET):
    """``(status, pieces, hull)``: every preimage of the box Z in the Krawczyk object's search box
    enclosed on pieces of Z, each inside ``target`` (:class:`Krawczyk`; the parts of a piece's
    box beyond ``target`` proven to map outside the piece)."""
    hull = [None, None]

    def holds(lo, hi):
        K = kw.piece(lo, hi)
        if K is None or not kw.inside(K, lo, hi, target):
            return None
        K = ([max(a, b) for a, b in zip(K[0], target[0])], [min(a, b) for a, b in zip(K[1], target[1])])
        hull[0] = K[0] if hull[0] is None else [min(a, b) for a, b in zip(hull[0], K[0])]
        hull[1] = K[1] if hull[1] is None else [max(a, b) for a, b in zip(hull[1], K[1])]
        return True

    status, pieces, _ = bisect_until(Z[0], Z[1], holds, budget)
    return status, pieces, hull


def _krawczyk_preimage(ctx, Z, X):
    """Ω' for a T without a closed-form inverse: the hull of Krawczyk enclosures on pieces of Z,
    each inside the injectivity box (so the preimages found are the only ones there)."""
    try:
        search = injectivity_box(ctx)
    except (TypeError, IndexError):
        ctx.cache["preimage"] = (NOT, None, "no injectivity box (the certificate gives no intersample tube or E)")
        return ctx.cache["preimage"]
    kw = Krawczyk(ctx, search)
    stated = ctx.box("Omega", ctx.cert.get("regions") or {})
    for target, name in ((stated, "= the certificate's Ω"), (X, "the hull of the preimage boxes")):
        if target is None:
            continue
        status, pieces, hull = krawczyk_enclose(kw, Z, target)
        if status == "proven":
            omega = stated if target is stated else (hull[0], hull[1])
            if box_inside(omega, X):
                ctx.cache["preimage"] = (CONFIRMED, omega, (
                    f"T^-1(Z) ⊆ Ω' ⊆ X, Ω' {name} (no closed-form T^-1: Krawczyk's test on {pieces_text(pieces)} "
                    "of Z, each preimage box inside box_hull(X ⊕ E, tube), where T is proven injective; "
                    "the parts of a box beyond Ω' proven to map outside its piece of Z)"))
                return ctx.cache["preimage"]
    ctx.cache["preimage"] = (NOT, None, f"no closed-form T^-1, and Krawczyk's test did not enclose T^-1(Z) inside X "
                                        f"within {BUDGET} pieces of Z")
    return ctx.cache["preimage"]


def _outside_x(ctx, enclose, X):
    """True when T^-1 at some point of Z (the centre of a face) lies outside X, proven."""
    if "outside_x" not in ctx.cache:
        ctx.cache["outside_x"] = False
        inv, zs = t_inverse(ctx)
        fns = [compile_expr(e, zs) for e in inv]
        Z = ctx.box("Z")
        centre = [(a + b) / 2 for a, b in zip(*Z)]
        for corner in itertools.product(*zip(*Z)):
            for point in (list(corner), centre):
                try:
                    vals = evaluate(fns, [exact(v) for v in point])
                except Undecided:
                    continue
                if any(v > exact(b) or v < exact(a) for v, a, b in zip(vals, X[0], X[1])):
                    ctx.cache["outside_x"] = True
                    return True
    return ctx.cache["outside_x"]


def z_sound(ctx):
    status, _, detail = preimage(ctx)
    return status, detail


def x0_sound(ctx):
    X0, Z, X = ctx.box("X0"), ctx.box("Z"), ctx.given("X", True)
    if X0 is None or Z is None or X is None:
        return NOT, "the certificate gives no X0 or Z, or X is not a box"
    if not box_inside(X0, X):
        return REFUTED, "X0 does not lie in X"
    fns = [compile_expr(t, ctx.der.states) for t in ctx.der.T]

    def holds(lo, hi):
        try:
            vals = evaluate(fns, balls_of(lo, hi))
        except Undecided:
            return None
        return True if all(within(v, a, b) for v, a, b in zip(vals, Z[0], Z[1])) else None

    status, pieces, _ = bisect_until(X0[0], X0[1], holds, BUDGET)
    if status != "proven":
        return NOT, f"T(X0) ⊆ Z not decided within {BUDGET} pieces"
    if ctx.sets.get("Z0") is not None:
        from .region import region_x0
        st, detail = region_x0(ctx, X0)
        return st, f"T(X0) ⊆ Z ({pieces_text(pieces)}, Arb balls) and X0 ⊆ X (exact); {detail}"
    return CONFIRMED, f"T(X0) ⊆ Z ({pieces_text(pieces)}, Arb balls) and X0 ⊆ X (exact)"


