"""Arb ball arithmetic for SymPy expressions (python-flint), and boxes bisected to a budget.

Arb (F. Johansson, "Arb: efficient arbitrary-precision midpoint-radius interval arithmetic",
IEEE Trans. Computers 66, 2017) encloses every operation rigorously, elementary functions
included, with no assumption on the platform's libm.  An expression is compiled once into nested
closures over balls; a ball that is not finite (division by a ball containing 0, ``sqrt`` or
``log`` of a ball reaching below 0) makes the enclosure undecided on that box, never wrong.
Rational constants are exact balls (``p / q`` at the working precision); floats are exact.
"""

import math
from fractions import Fraction

import sympy
from flint import arb, ctx

ctx.prec = 128

_UNARY = {
    sympy.sin: arb.sin, sympy.cos: arb.cos, sympy.tan: arb.tan, sympy.exp: arb.exp, sympy.log: arb.log,
    sympy.atan: arb.atan, sympy.asin: arb.asin, sympy.acos: arb.acos, sympy.sinh: arb.sinh,
    sympy.cosh: arb.cosh, sympy.tanh: arb.tanh, sympy.Abs: lambda x: abs(x),
}


def as_expr(e):
    """A SymPy expression as it is (an integer becomes one); text is refused: nothing here parses
    strings (certificate strings go through the plant parser's whitelist)."""
    if isinstance(e, sympy.Basic):
        return e
    if isinstance(e, int):
        return sympy.Integer(e)
    raise TypeError(f"expected a SymPy expression, found {type(e).__name__}")


class Undecided(ValueError):
    """An expression the ball arithmetic cannot enclose on a box (a non-finite ball)."""


def exact(q):
    """The ball of a rational, a float or an integer (exact for floats and integers)."""
    q = Fraction(q)
    return arb(q.numerator) / arb(q.denominator) if q.denominator != 1 else arb(q.numerator)


def endpoints(ball):
    """Exact rationals ``lo <= hi`` enclosing a finite ball."""
    def frac(point):
        m, e = point.man_exp()
        return Fraction(int(m)) * (Fraction(2) ** int(e))
    return frac(ball.lower()), frac(ball.upper())


def constant_bounds(expr):
    """Exact rationals ``lo <= value <= hi`` of a constant SymPy expression (from its Arb ball)."""
    ball = compile_expr(expr, [])([])
    if not ball.is_finite():
        raise Undecided(f"no finite ball for the constant {expr}")
    return endpoints(ball)


def interval(lo, hi):
    """A ball containing ``[lo, hi]`` (floats or rationals): the exact midpoint with a radius
    rounded up to a float."""
    lo, hi = Fraction(lo), Fraction(hi)
    if lo == hi:
        return exact(lo)
    rad = (hi - lo) / 2
    r = float(rad)
    if Fraction(r) < rad:
        r = math.nextafter(r, math.inf)
    return exact((lo + hi) / 2) + arb(0, r)


def _const(value):
    if value == sympy.pi:
        return arb.pi()
    if value == sympy.E:
        return arb(1).exp()
    if isinstance(value, (sympy.Integer, sympy.Rational)):
        return exact(Fraction(int(value.p), int(value.q)))
    if isinstance(value, sympy.Float):
        return exact(Fraction(str(value)))
    raise Undecided(f"no exact ball for the constant {value}")


def compile_expr(expr, symbols):
    """A function ``f(balls) -> ball`` enclosing ``expr`` for balls of ``symbols`` (in order)."""
    index = {s: i for i, s in enumerate(symbols)}

    def build(e):
        if e.is_Symbol:
            i = index[e]
            return lambda xs: xs[i]
        if e.is_Atom:
            c = _const(e)
            return lambda xs: c
        return build_tree(e)

    def build_tree(e):
        if e.is_Add:
            parts = [build(a) for a in e.args]
            return lambda xs: _sum(p(xs) for p in parts)
        if e.is_Mul:
            parts = [build(a) for a in e.args]
            return lambda xs: _prod(p(xs) for p in parts)
        if e.is_Pow:
            base, ex = e.args
            b = build(base)
            if ex.is_Integer:
                k = int(ex)
                if k >= 0:
                    return lambda xs: ipow(b(xs), k)
                return lambda xs: 1 / ipow(b(xs), -k)
            if ex == sympy.Rational(1, 2):
                return lambda xs: b(xs).sqrt()
            if ex == sympy.Rational(-1, 2):
                return lambda xs: 1 / b(xs).sqrt()
            p = build(ex)
            return lambda xs: (p(xs) * b(xs).log()).exp()
        if e.func in _UNARY and len(e.args) == 1:
            fn, a = _UNARY[e.func], build(e.args[0])
            return lambda xs: fn(a(xs))
        raise Undecided(f"no ball rule for {e.func.__name__}")

    return build(as_expr(expr))


def ipow(x, k):
    """``x^k`` for an integer ``k >= 0``, from the endpoints: an odd power is increasing, so
    ``[lo^k, hi^k]``; an even power is ``[min|x|^k, max|x|^k]``.  (A midpoint-radius product
    ``x · x`` of a ball about 0 reaches below 0, Arb's ``abs`` does not tighten a ball that
    contains 0, and Arb's ``**`` of such a ball is not finite.)"""
    if k <= 1 or not x.is_finite():
        return arb(1) if k == 0 else x
    lo, hi = (x.abs_lower(), x.abs_upper()) if k % 2 == 0 else (x.lower(), x.upper())
    return interval(endpoints(lo ** k)[0], endpoints(hi ** k)[1])


def _sum(values):
    total = arb(0)
    for v in values:
        total = total + v
    return total


def _prod(values):
    total = arb(1)
    for v in values:
        total = total * v
    return total


def evaluate(fns, balls):
    """Balls of compiled expressions; raises :class:`Undecided` on a non-finite ball."""
    out = [f(balls) for f in fns]
    if not all(v.is_finite() for v in out):
        raise Undecided("an enclosure is not finite on this box")
    return out


#: where a piece is cut (a fraction of its width): off the middle, so that a point where a bound
#: is attained (often 0, the centre of a symmetric box) falls inside one piece at every level
#: instead of on the boundary of two, which would double the pieces to refine at each cut
CUT = Fraction(65, 128)


def _cut(lo, hi, axes, root):
    """The piece's two halves by the one cutting rule (the widest coordinate relative to the
    root box, cut at ``CUT``), or None when no coordinate of ``axes`` has width left."""
    widths = [((Fraction(hi[i]) - Fraction(lo[i])) / root[i], i) for i in axes if root[i] > 0]
    rel, axis = max(widths) if widths else (0, None)
    if not rel > 0:
        return None
    cut = Fraction(lo[axis]) + (Fraction(hi[axis]) - Fraction(lo[axis])) * CUT
    left_hi, right_lo = list(hi), list(lo)
    left_hi[axis], right_lo[axis] = cut, cut
    return (lo, left_hi), (right_lo, hi)


def _replay(lower, upper, holds, bits, axes, root):
    """The recorded subdivision ``bits`` (preorder: 1 cut, 0 leaf) verified: every leaf decided
    by ``holds``; the leaves cover the box by construction.  ``(status, pieces, piece)`` as
    :func:`bisect_until`, or None when the record does not verify (a leaf undecided, a cut
    that the rule cannot make, bits left over or missing)."""
    stack, i = [(list(lower), list(upper))], 0
    while stack:
        lo, hi = stack.pop()
        if i >= len(bits):
            return None
        bit, i = bits[i], i + 1
        if bit:
            halves = _cut(lo, hi, axes, root)
            if halves is None:
                return None
            stack += [halves[1], halves[0]]
            continue
        verdict = holds(lo, hi)
        if verdict is False:
            return "refuted", i, (lo, hi)
        if verdict is not True:
            return None
    return ("proven", i, None) if i == len(bits) else None


def bisect_until(lower, upper, holds, budget, axes=None):
    """Bisect the box until ``holds(lo, hi)`` is True on every piece.

    ``holds`` returns True (proven), False (refuted: a proven counterexample, the search stops)
    or None (undecided: the piece is split).  Returns ``(status, pieces, piece)``: ``"proven"``,
    ``"refuted"`` (with the refuting piece) or ``"undecided"`` (with the first piece left when the
    budget of evaluated pieces ran out).  ``axes`` restricts the cuts to the coordinates listed.

    Within a re-check (:mod:`.evidence`) a subdivision the certificate recorded is replayed
    first, and the subdivision of a proof is recorded.
    """
    from .evidence import current, pack_bits, unpack_bits

    axes = list(range(len(lower))) if axes is None else list(axes)
    # widths relative to the root box: a coordinate of range 20 (an input) and one of range 0.4 (an
    # angle) are cut in turn, not the wide one alone
    root = [Fraction(b) - Fraction(a) for a, b in zip(lower, upper)]
    ev = current()
    if ev is not None:
        stored = ev.take("trees")
        try:
            got = _replay(lower, upper, holds, unpack_bits(stored), axes, root) if stored else None
        except (ValueError, TypeError):
            got = None
        if got is not None:
            ev.record("trees", stored if got[0] == "proven" else None, True)
            return got
    stack, pieces, bits = [(list(lower), list(upper))], 0, []
    result = None
    while stack:
        lo, hi = stack.pop()
        pieces += 1
        verdict = holds(lo, hi)
        if verdict is True:
            bits.append(0)
            continue
        if verdict is False:
            result = ("refuted", pieces, (lo, hi))
            break
        halves = _cut(lo, hi, axes, root)
        if pieces + len(stack) + 2 > budget or halves is None:
            result = ("undecided", pieces, (lo, hi))
            break
        bits.append(1)
        stack += [halves[1], halves[0]]
    if result is None:
        result = ("proven", pieces, None)
    if ev is not None:
        ev.record("trees", pack_bits(bits) if result[0] == "proven" else None, False)
    return result


def compile_many(exprs, symbols):
    """A function ``f(balls) -> [ball, …]`` enclosing every expression of ``exprs``, their common
    subexpressions (SymPy's ``cse``) evaluated once: the gradient and Hessian entries of one
    expression share most of their terms."""
    exprs = [as_expr(e) for e in exprs]
    if not exprs:
        return lambda xs: []
    replacements, reduced = sympy.cse(exprs)
    names = list(symbols)
    steps = []
    for sym, e in replacements:
        steps.append(compile_expr(e, names))
        names = names + [sym]
    outs = [compile_expr(e, names) for e in reduced]

    def run(xs):
        vals = list(xs)
        for step in steps:
            vals.append(step(vals))
        return [f(vals) for f in outs]
    return run


def _finite_or(first, second):
    """``first ∩ second`` where they overlap and the result is finite, else ``first``."""
    if not second.is_finite() or not first.overlaps(second):
        return first
    both = first.intersection(second)
    return both if both.is_finite() else first


class Enclosure:
    """Expressions enclosed on boxes by the natural ball extension intersected with the
    mean-value form ``f(c) + ∇f(box) · (box − c)`` (R. E. Moore, *Interval Analysis*, 1966,
    ch. 6): the mean-value form's overestimation shrinks quadratically with the box, so far
    fewer pieces decide a tight bound."""

    def __init__(self, exprs, symbols):
        self.symbols = list(symbols)
        self.exprs = [as_expr(e) for e in exprs]
        self.k, self.n = len(self.exprs), len(self.symbols)
        self.values = compile_many(self.exprs, self.symbols)
        self.gradients = compile_many([sympy.diff(e, x) for e in self.exprs for x in self.symbols], self.symbols)

    @staticmethod
    def _split(lo, hi):
        balls = [interval(a, b) for a, b in zip(lo, hi)]
        c = [(Fraction(a) + Fraction(b)) / 2 for a, b in zip(lo, hi)]
        dev = [interval(Fraction(a) - ci, Fraction(b) - ci) for a, b, ci in zip(lo, hi, c)]
        return balls, [exact(v) for v in c], dev

    def _forms(self, lo, hi):
        """The natural ∩ mean-value enclosures and what they were formed from."""
        balls, cb, dev = self._split(lo, hi)
        nat = self.values(balls)
        if not all(v.is_finite() for v in nat):
            raise Undecided("an enclosure is not finite on this box")
        fc, grads = self.values(cb), self.gradients(balls)
        out = []
        for k in range(self.k):
            val = fc[k]
            for i in range(self.n):
                val = val + grads[k * self.n + i] * dev[i]
            out.append(_finite_or(nat[k], val))
        return out, balls, cb, dev, fc, grads

    def __call__(self, lo, hi):
        return self._forms(lo, hi)[0]


class SecondOrder(Enclosure):
    """``f(c) + ∇_s f(c)·d_s + ½ d_sᵀ ∇²_s f(box) d_s + ∇_t f(box)·d_t`` (``d = box − c``; ``s`` the
    coordinates listed in ``second``, all by default, ``t`` the others) intersected with the
    natural and the mean-value forms.  Its overestimation shrinks with the cube of the box's
    width in ``s`` where the mean-value form's shrinks with the square (a Taylor form of order 2,
    Moore 1966, ch. 6); the coordinates in ``t`` (the mean value theorem in ``t`` first, then
    Taylor's formula in ``s`` at the centre of ``t``) spare the Hessian entries, the costly part."""

    def __init__(self, exprs, symbols, second=None):
        super().__init__(exprs, symbols)
        self.s = list(range(self.n)) if second is None else list(second)
        # the symmetric Hessian in s, its upper triangle, per expression
        self.pairs = [(a, b) for ai, a in enumerate(self.s) for b in self.s[ai:]]
        self.hessians = compile_many([sympy.diff(e, self.symbols[a], self.symbols[b])
                                      for e in self.exprs for a, b in self.pairs], self.symbols)

    def __call__(self, lo, hi):
        first, balls, cb, dev, fc, g_b = self._forms(lo, hi)
        g_c = self.gradients(cb) if len(self.s) else g_b
        H = self.hessians(balls)
        in_s = set(self.s)
        out = []
        for k in range(self.k):
            val = fc[k]
            for i in range(self.n):
                val = val + (g_c if i in in_s else g_b)[k * self.n + i] * dev[i]
            quad = exact(0)
            for p, (a, b) in enumerate(self.pairs):
                term = H[k * len(self.pairs) + p] * dev[a] * dev[b]
                quad = quad + (term if a == b else 2 * term)
            out.append(_finite_or(first[k], val + quad / 2))
        return out
