"""The operations of the backends one by one: edge intervals, the subnormal margin, the libm
assumption, fused versus one-box operations, and the single source of outward rounding."""

import inspect
import io
import itertools
import math
import tokenize

import mpmath
import numpy as np
import pytest
import sympy

from verifiedrmpc.intervals import (batch, evaluator, fast, interval_function, kernel, programs, ranges, reference, rounding,
                                    scalar)
from verifiedrmpc.intervals import derivatives, tape

MAXF = float(np.finfo(float).max)
TINY = 5e-324
INF = math.inf

# interval ends: infinities, the double range's edges, subnormals, signed zeros, ordinary values
ENDS = [-INF, -MAXF, -1e300, -3.0, -1.0, -0.5, -1e-300, -TINY, -0.0, 0.0, TINY, 1e-300, 0.5, 1.0,
        1.5707963267948966, 3.0, 709.0, 1e300, MAXF, INF]
INTERVALS = [(a, b) for a, b in itertools.combinations_with_replacement(ENDS, 2)
             if a <= b and a < INF and b > -INF]
UNARY = [op for op in fast.BOX_OPS if fast.ARITY.get(op) != 2] + ["powi3", "powi4", "powr13", "powr-23"]
BINARY = [op for op in fast.BOX_OPS if fast.ARITY.get(op) == 2]
MP = {"exp": mpmath.exp, "log": mpmath.log, "sin": mpmath.sin, "cos": mpmath.cos, "tan": mpmath.tan,
      "sinh": mpmath.sinh, "cosh": mpmath.cosh, "tanh": mpmath.tanh, "asin": mpmath.asin,
      "acos": mpmath.acos, "atan": mpmath.atan, "asinh": mpmath.asinh, "atanh": mpmath.atanh,
      "sqrt": mpmath.sqrt, "abs": abs, "neg": lambda v: -v, "sqr": lambda v: v * v,
      "recip": lambda v: 1 / v, "sign": mpmath.sign, "powi3": lambda v: v ** 3, "powi4": lambda v: v ** 4,
      "powr13": lambda v: mpmath.cbrt(v), "powr-23": lambda v: mpmath.cbrt(v) ** -2,
      "add": lambda u, v: u + v, "sub": lambda u, v: u - v, "mul": lambda u, v: u * v, "div": lambda u, v: u / v}


def _ops(name):
    """(box op, batch op (al, ah[, bl, bh]), reference op) for a name of UNARY or BINARY."""
    if name.startswith("powi"):
        n = int(name[4:])
        return fast.box_op("powi", n), fast.batch_op("powi", n), reference.ref_op("powi", n)
    if name.startswith("powr"):
        from fractions import Fraction
        r = Fraction(int(name[4:-1]), 3)
        return fast.box_op("powr", r), fast.batch_op("powr", r), reference.ref_op("powr", r)
    return fast.BOX_OPS[name], fast.BATCH_OPS[name], reference.REF_OPS[name]


def _points(lo, hi):
    """Finite doubles of [lo, hi] (ends, and a few inside)."""
    pts = [v for v in (lo, hi) if math.isfinite(v)]
    a = max(lo, -1e300)
    b = min(hi, 1e300)
    if a < b:
        pts += [a + (b - a) * t for t in (0.25, 0.5, 0.75)]
    return [p for p in pts if lo <= p <= hi]


def _true(fn, *args):
    with mpmath.workprec(200):
        try:
            v = fn(*[mpmath.mpf(a) for a in args])
        except (ZeroDivisionError, ValueError):
            return None
        if isinstance(v, mpmath.mpc):
            return None if v.imag else v.real
        return v


def _contains(lo, hi, v):
    return mpmath.mpf(lo) <= v <= mpmath.mpf(hi)


@pytest.mark.parametrize("name", UNARY)
def test_unary_operations_on_edge_intervals(name):
    """Every unary operation on 200 edge intervals, in all three backends: OutsideDomain (the one-box
    and batch operations decide alike), or a NaN-free interval that contains the 200-bit value at
    finite points of the argument."""
    box, batch, ref = _ops(name)
    for a in INTERVALS:
        try:
            r = box(a)
        except fast.OutsideDomain:
            r = None
        try:
            with np.errstate(all="ignore"):       # as the evaluator runs them
                rb = batch(np.array([a[0]]), np.array([a[1]]))
            rb = (float(rb[0][0]), float(rb[1][0]))
        except fast.OutsideDomain:
            rb = None
        try:
            rr = ref(reference.ref_interval(*a))
            rr = (rounding.mpf_down(reference.lower(rr)), rounding.mpf_up(reference.upper(rr)))
        except fast.OutsideDomain:
            rr = None
        assert (r is None) == (rb is None), (name, a, r, rb)
        for res, which in ((r, "box"), (rb, "batch"), (rr, "mpmath")):
            if res is None:
                continue
            assert res[0] == res[0] and res[1] == res[1] and res[0] <= res[1], (name, which, a, res)
            for p in _points(*a):
                v = _true(MP[name], p)
                assert v is not None, (name, which, a, p, "an argument outside the domain was accepted")
                assert _contains(*res, v), (name, which, a, p, res, mpmath.nstr(v, 20))


@pytest.mark.parametrize("name", BINARY)
def test_binary_operations_on_edge_intervals(name):
    box, batch, ref = _ops(name)
    sample = INTERVALS[::7]
    for a, b in itertools.product(sample, sample):
        try:
            r = box(a, b)
        except fast.OutsideDomain:
            r = None
        try:
            with np.errstate(all="ignore"):
                rb = batch(np.array([a[0]]), np.array([a[1]]), np.array([b[0]]), np.array([b[1]]))
            rb = (float(rb[0][0]), float(rb[1][0]))
        except fast.OutsideDomain:
            rb = None
        assert (r is None) == (rb is None), (name, a, b)
        if name == "div":
            assert (r is None) == (b[0] <= 0 <= b[1])
        if r is None:
            continue
        for res in (r, rb):
            assert res[0] == res[0] and res[1] == res[1] and res[0] <= res[1], (name, a, b, res)
            for p, q in itertools.product(_points(*a)[:3], _points(*b)[:3]):
                v = _true(MP[name], p, q)
                assert v is not None and _contains(*res, v), (name, a, b, p, q, res)


def test_fused_operations_agree_with_the_one_box_operations_bit_for_bit():
    """The fused (box and centre) operations repeat the box code inline for speed: their box part
    must be the one-box operation's result exactly, and their centre part must enclose the
    operation on the centre interval."""
    rng = np.random.default_rng(7)
    ends = [e for e in ENDS if abs(e) < 1e300] + [float(v) for v in rng.normal(0, 3, 30)]
    ivs = [(a, b) for a, b in itertools.product(ends, ends) if a <= b]
    for op, fused in fast.FUSED_OPS.items():
        box = fast.BOX_OPS[op]
        binary = fast.ARITY.get(op) == 2
        for k in range(400):
            a = ivs[rng.integers(len(ivs))]
            b = ivs[rng.integers(len(ivs))]
            ca = a if rng.random() < 0.3 else (a[0] + 0.5 * (a[1] - a[0]),) * 2
            cb = b if rng.random() < 0.3 else (b[0] + 0.5 * (b[1] - b[0]),) * 2
            A, B = a + ca, b + cb
            try:
                want = box(a, b) if binary else box(a)
            except fast.OutsideDomain:
                with pytest.raises(fast.OutsideDomain):
                    fused(A, B)
                continue
            got = fused(A, B)
            assert got[:2] == want, (op, a, b, got, want)
            cen = box(ca, cb) if binary else box(ca)
            assert got[2] <= cen[1] and cen[0] <= got[3], (op, A, B, got, cen)     # overlap
            for p in _points(*ca)[:2]:
                v = _true(MP[op], p, *(_points(*cb)[:1] if binary else []))
                if v is not None:
                    assert _contains(got[2], got[3], v), (op, A, B, got)


# ------------------------------------------------------------------------ subnormal margin
SUBNORMAL_CASES = [
    ("exp", np.exp, math.exp, np.linspace(-744.0, -708.5, 41)),
    ("sin", np.sin, math.sin, np.array([1e-310, 3e-320, 5e-324, -2.5e-315])),
    ("sinh", np.sinh, math.sinh, np.array([1e-310, 3e-320, 5e-324, -2.5e-315])),
    ("tanh", np.tanh, math.tanh, np.array([1e-310, 3e-320, -2.5e-315])),
    ("atan", np.arctan, math.atan, np.array([1e-310, 3e-320, -2.5e-315])),
    ("asinh", np.arcsinh, math.asinh, np.array([1e-310, 3e-320, -2.5e-315])),
    ("atanh", np.arctanh, math.atanh, np.array([1e-310, 3e-320, -2.5e-315])),
    ("asin", np.arcsin, math.asin, np.array([1e-310, 3e-320, -2.5e-315])),
]


@pytest.mark.parametrize("name, np_fn, math_fn, points", SUBNORMAL_CASES, ids=[c[0] for c in SUBNORMAL_CASES])
def test_subnormal_results_get_the_stated_margin(name, np_fn, math_fn, points):
    """Subnormal results had a margin of two subnormal ulps, not the stated relative bound.

    Stated (fast.py, item 2): the libm error is at most 2^-50 |f| + 2^-1072 and each value is
    widened by y (1 -/+ 2^-48) -/+ 2^-1070 before the outward step.  Checked: the assumption at
    these points (both libms), and that both one-box and batch enclosures extend at least
    2^-48 |y| + 2^-1070 beyond the libm value on each side (16 subnormal ulps near 0).
    """
    sym = {"exp": sympy.exp, "sin": sympy.sin, "sinh": sympy.sinh, "tanh": sympy.tanh, "atan": sympy.atan,
           "asinh": sympy.asinh, "atanh": sympy.atanh, "asin": sympy.asin}[name]
    xs = sympy.Symbol("x", real=True)
    fn = interval_function(sym(xs) + 0 * xs, (xs,))
    assert fast.ABS_MARGIN == 2.0 ** -1070 and fast.REL_MARGIN == 2.0 ** -48
    for p in points:
        p = float(p)
        v = _true(MP[name], p)
        for y in (float(np_fn(p)), math_fn(p)):
            err = abs(mpmath.mpf(y) - v)
            assert err <= mpmath.mpf(2) ** -50 * abs(v) + mpmath.mpf(2) ** -1072, (name, p, y)
        # the widening, less one rounding of y * (1 -/+ 2^-48) (at most 2^-52 |y|)
        margin = mpmath.mpf(2) ** -48 * abs(v) + mpmath.mpf(2) ** -1070 - mpmath.mpf(2) ** -52 * abs(v)
        for (lo, hi), y in ((fn.natural_box([p], [p]), math_fn(p)),
                            (fn.natural_batch(np.array([p]), np.array([p])), float(np_fn(p)))):
            lo, hi = float(np.ravel(lo)[0]), float(np.ravel(hi)[0])
            assert _contains(lo, hi, v), (name, p, lo, hi)
            if p != 0:
                floor = 0 if name == "exp" else -INF           # exp's enclosure is clipped at 0
                assert mpmath.mpf(lo) <= max(mpmath.mpf(y) - margin, floor), (name, p, lo, y)
                assert mpmath.mpf(hi) >= mpmath.mpf(y) + margin, (name, p, hi, y)


# ---------------------------------------------------------------- one source for rounding
def test_outward_rounding_has_one_source():
    """fast.py and evaluator.py stepped floats with nextafter on their own: every module of the
    layer but rounding.py now takes the stepping primitive from rounding.py (no code names it);
    the scalar operations call it as rounding.step (compiled code: its bit-pattern twin)."""
    for module in (fast, batch, scalar, kernel, evaluator, programs, ranges, reference, derivatives, tape):
        names = {t.string for t in tokenize.generate_tokens(io.StringIO(inspect.getsource(module)).readline)
                 if t.type == tokenize.NAME}
        assert "nextafter" not in names, module.__name__
    assert rounding.step.func is math.nextafter and not rounding.step.args and not rounding.step.keywords
    assert scalar.step is rounding.step and programs.step is rounding.step


def test_exact_sums_are_not_stepped():
    assert rounding.sum_down(1.0, 0.0, 1.0) == 1.0 and rounding.sum_up(1.0, 1.0, 0.0) == 1.0
    assert rounding.sum_down(0.0, 1.0, -1.0) == 0.0
    assert rounding.sum_down(0.30000000000000004, 0.1, 0.2) < 0.30000000000000004
    np.testing.assert_array_equal(rounding.sum_up_array(np.array([1.0, 3.0]), np.array([0.0, 1.0]),
                                                        np.array([1.0, 2.0])), [1.0, np.nextafter(3.0, 4.0)])
