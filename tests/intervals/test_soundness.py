"""Decorated enclosures: every emitted function of every embedded plant, and lists of hard and
of domain-crossing expressions, on both backends, all three forms and both fast paths.

On each box an evaluation either returns an enclosure that contains the 200-bit value at every
sampled point (and no intermediate is non-real at a sampled point), or raises a justified
DomainError (``checks.Decorated``).  Example counts are stated on each test (hypothesis,
derandomized: the same boxes every run).
"""

import functools

import mpmath
import numpy as np
import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

import verifiedrmpc as vr
from verifiedrmpc.intervals import interval_function

from .checks import Decorated, check_contains, corners_and_points, high_precision

PLANTS = ["manipulator", "manipulator-paper", "example2d", "coupled-oscillators"]
SCALES = [0.0, 1e-15, 1e-9, 1e-4, 1e-2, 0.3, 1.0]


@functools.lru_cache(maxsize=None)
def _emitted(plant_name):
    """(label, expr, variables, region lower, region upper) for every emitted function."""
    plant = vr.load_plant(plant_name)
    lin = vr.linearize(plant)
    X = plant.sets["X"]
    E = plant.sets["E"]
    lo = np.array([float(a + e) for a, e in zip(X.lower, E.lower)])
    hi = np.array([float(a + e) for a, e in zip(X.upper, E.upper)])
    x = lin.states
    out = [("T", lin.T, x, lo, hi), ("M", lin.M, x, lo, hi), ("b", lin.b, x, lo, hi), ("R", lin.R, x, lo, hi)]
    out += [(f"hessian{i + 1}", H, x, lo, hi) for i, H in enumerate(lin.hessians)]
    vlo = np.concatenate([lo, -20.0 * np.ones(lin.m)])
    vhi = np.concatenate([hi, 20.0 * np.ones(lin.m)])
    out.append(("u", lin.u, tuple(x) + tuple(lin.v), vlo, vhi))
    if lin.T_inv is not None:
        zlo, zhi = interval_function(lin.T, x).enclose_batch(
            np.array([float(a) for a in X.lower]), np.array([float(a) for a in X.upper]))
        out.append(("T_inv", lin.T_inv, lin.z, np.asarray(zlo, float).ravel(), np.asarray(zhi, float).ravel()))
    return tuple(out)


CASES = [(p, i) for p in PLANTS for i in range(len(_emitted(p)))]
IDS = [f"{p}-{_emitted(p)[i][0]}" for p, i in CASES]


def _box(lo, hi, centre, scale):
    centre = np.asarray(centre[:lo.size])
    with np.errstate(over="ignore"):          # regions up to 1.7e308: c + half may overflow
        c = lo + (hi - lo) * centre
        half = 0.5 * scale * (hi - lo)
        return np.maximum(lo, c - half), np.minimum(hi, c + half)


box_strategy = st.tuples(
    st.lists(st.floats(0, 1), min_size=8, max_size=8),
    st.sampled_from(SCALES),
    st.lists(st.lists(st.floats(0, 1), min_size=8, max_size=8), min_size=4, max_size=4),
)


def _fast_paths(fn, lo, hi):
    """The fast backend's evaluations of one box: (name, path, callable)."""
    return [
        ("natural", "batch", lambda: fn.natural_batch(lo, hi)),
        ("centred", "batch", lambda: fn.centred_batch(lo, hi)),
        ("both", "batch", lambda: fn.enclose_batch(lo, hi)),
        ("one-box both", "box", lambda: fn.enclose_box(lo.tolist(), hi.tolist())),
        ("one-box natural", "box", lambda: fn.natural_box(lo.tolist(), hi.tolist())),
    ]


def check_fast(dec, fn, lo, hi, samples, context):
    """All fast evaluations under the decorated rule; within a path all raise or none does,
    and decorated_batch's mask agrees with the batch path."""
    outcome = {}
    for name, path, ev in _fast_paths(fn, lo, hi):
        outcome.setdefault(path, set()).add(dec.check(ev, lo, hi, samples, f"{context} fast {name}"))
    assert all(len(v) == 1 for v in outcome.values()), (context, outcome)
    _, _, defined = fn.decorated_batch(lo, hi)
    assert bool(defined) == (outcome["batch"] == {"enclosure"}), (context, outcome, defined)
    return outcome


def check_reference(dec, fn, lo, hi, samples, context):
    """The reference backend (both and natural forms) under the decorated rule."""
    outcome = set()
    for form in ("both", "natural"):
        outcome.add(dec.check(lambda: fn.reference_box(list(lo), list(hi), form=form), lo, hi, samples,
                              f"{context} mpmath {form}", backend="mpmath"))
    assert len(outcome) == 1, (context, outcome)
    return outcome


@pytest.mark.parametrize("plant, index", CASES, ids=IDS)
@settings(max_examples=30)
@given(box=box_strategy)
def test_fast_backend_plants(plant, index, box):
    """30 boxes per emitted function, 8 points each (4 corners + 4 interior), 3 forms, 2 paths."""
    label, expr, variables, rlo, rhi = _emitted(plant)[index]
    fn = interval_function(expr, variables)
    dec = _decorated(plant, index)
    lo, hi = _box(rlo, rhi, box[0], box[1])
    samples = dec.sample(corners_and_points(lo, hi, box[2]))
    check_fast(dec, fn, lo, hi, samples, f"{plant} {label}")


@pytest.mark.parametrize("plant, index", CASES, ids=IDS)
@settings(max_examples=6)
@given(box=box_strategy)
def test_reference_backend_plants(plant, index, box):
    """6 boxes per emitted function, 8 points each, natural and both forms."""
    label, expr, variables, rlo, rhi = _emitted(plant)[index]
    fn = interval_function(expr, variables)
    dec = _decorated(plant, index)
    lo, hi = _box(rlo, rhi, box[0], box[1])
    samples = dec.sample(corners_and_points(lo, hi, box[2]))
    check_reference(dec, fn, lo, hi, samples, f"{plant} {label}")


@functools.lru_cache(maxsize=None)
def _decorated(plant, index):
    _, expr, variables, _, _ = _emitted(plant)[index]
    return Decorated(expr, variables)


# ------------------------------------------------------------------------ hard expressions
x, y = sympy.symbols("x y", real=True)
PI = float(sympy.pi)

HARD = [
    ("sin at max", sympy.sin(x), (PI / 2 - 1e-7, -1), (PI / 2 + 1e-7, 1)),
    ("sin at min, big k", sympy.sin(x), (1000.5 * PI - 1e-6, -1), (1000.5 * PI + 1e-6, 1)),
    ("sin near pi", sympy.sin(x), (PI - 1e-12, -1), (PI + 1e-12, 1)),
    ("cos at 0", sympy.cos(x), (-1e-8, -1), (1e-8, 1)),
    ("cos near pi", sympy.cos(x), (PI - 1e-3, 0), (PI + 1e-3, 1)),
    ("cos wide", sympy.cos(x) * sympy.sin(y), (-10, -7), (10, 7)),
    ("sin large args", sympy.sin(x), (1e5, 0), (1e5 + 1, 1)),
    ("tan near pole", sympy.tan(x), (PI / 2 - 1e-3, 0), (PI / 2 - 1e-9, 1)),
    ("tan across pole", sympy.tan(x), (1.5, 0), (1.6, 1)),
    ("exp overflow edge", sympy.exp(x), (700, 0), (709.7, 1)),
    ("exp underflow", sympy.exp(x), (-760, 0), (-700, 1)),
    ("log near 1", sympy.log(x), (1 - 1e-10, 0), (1 + 1e-10, 1)),
    ("log tiny", sympy.log(x), (1e-300, 0), (1e-290, 1)),
    ("log at 0", sympy.log(x + y), (0, 0), (1, 1)),
    ("sqrt near 0", sympy.sqrt(x), (0, 0), (1e-300, 1)),
    ("sqrt of square", sympy.sqrt(x ** 2 + y ** 2), (-1, -1), (1, 1)),
    ("atan big", sympy.atan(x), (1e10, 0), (1e20, 1)),
    ("asin near 1", sympy.asin(x), (0.999999, 0), (1.0, 1)),
    ("acos near -1", sympy.acos(x), (-1.0, 0), (-0.999999, 1)),
    ("sinh big", sympy.sinh(x), (700, 0), (710, 1)),
    ("cosh across 0", sympy.cosh(x), (-1e-5, 0), (2, 1)),
    ("tanh big", sympy.tanh(x) - sympy.tanh(y), (15, 15), (25, 25)),
    ("dependency", x ** 2 - 2 * x * y + y ** 2, (-1, -1), (1, 1)),
    ("cube", (x - y) ** 3, (-2, -1), (1, 2)),
    ("odd power 7", x ** 7 + y ** 5, (-1.5, -1.2), (1.1, 0.7)),
    ("near pole", 1 / (x - 2), (1.9, 0), (1.999999, 1)),
    ("pythagoras", sympy.sin(x) ** 2 + sympy.cos(x) ** 2, (-4, 0), (4, 1)),
    ("cube root", x ** sympy.Rational(1, 3) + y ** sympy.Rational(-2, 3), (0, 0.1), (8, 27)),
    ("abs kink", sympy.Abs(x - sympy.Rational(1, 3)) * y, (-1, -1), (1, 1)),
    ("nested", sympy.exp(sympy.sin(x)) * sympy.log(2 + sympy.cos(y)), (-3, -3), (3, 3)),
    ("cancellation", sympy.pi * x - sympy.Rational(355, 113) * x, (1e6, 0), (1e6 + 1, 1)),
    ("rational tenth", x * sympy.Rational(1, 10) - x / 10, (3, 0), (3, 1)),
    ("tenth times three", sympy.Rational(1, 10) * x, (3, 0), (3, 1)),
    ("asinh big", sympy.asinh(x) - sympy.asinh(y), (-1e6, 1e300), (1e6, 1.7e308)),
    ("asinh tiny", sympy.asinh(x * y), (-1e-160, -1e-160), (1e-160, 1e-160)),
    ("atanh near 1", sympy.atanh(x) + sympy.atanh(y), (0.999999, -1 + 1e-12), (1 - 1e-16, -0.5)),
    ("atanh mid", sympy.atanh(x / 2 + y / 3), (-1, -1), (1, 1)),
    ("exp subnormal", sympy.exp(x) * sympy.sin(y) + sympy.exp(-y), (-745, 740), (-708, 745)),
    ("sinh subnormal", sympy.sinh(x) + sympy.tanh(y) + sympy.atan(x * y), (-1e-310, -1e-310), (1e-310, 1e-310)),
    ("float power", x ** sympy.Float(2.0) + y ** sympy.Float(0.5) + x ** sympy.Float(-3.0), (0.5, 0), (2, 3)),
]

# Expressions whose boxes cross the real domain of an intermediate (regions chosen so that
# hypothesis finds boxes inside, touching and crossing the boundary).
DOMAIN = [
    ("sqrt diff", sympy.sqrt(x - y), (-1, -1), (2, 1)),
    ("sqrt boundary", sympy.sqrt(x - 1) * y, (1, -1), (3, 1)),
    ("sqrt product", sympy.sqrt(x) * sympy.sqrt(y), (-1, -1), (1, 1)),
    ("abs of sqrt", sympy.Abs(sympy.sqrt(x)) + y, (-4, 0), (1, 1)),
    ("log sum", sympy.log(x + 2 * y), (-1, -1), (2, 2)),
    ("log product", sympy.log(1 + x * y), (-2, -2), (2, 2)),
    ("asin product", sympy.asin(x * y), (-1.5, -1.5), (1.5, 1.5)),
    ("acos diff", sympy.acos(x - y / 2), (-1, -1), (1.5, 1)),
    ("cos of acos", sympy.cos(2 * sympy.acos(x)) + y, (-2, 0), (2, 1)),
    ("atanh sum", sympy.atanh(x / 2 + y / 3), (-3, -3), (3, 3)),
    ("atanh of sin", sympy.atanh(sympy.sin(x)) * y, (-2, -1), (2, 1)),
    ("tan product", sympy.tan(x * y), (-2, -2), (2, 2)),
    ("cube root crossing", x ** sympy.Rational(1, 3) * y, (-1, -1), (8, 1)),
    ("negative fractional power", x ** sympy.Rational(-2, 3) + y, (-1, 0), (8, 1)),
    ("half power", x ** sympy.Rational(3, 2) - y ** sympy.Rational(-1, 2), (-1, -1), (4, 4)),
    ("general power", x ** y, (-1, -2), (3, 2)),
    ("general power shifted", (x + 2) ** y, (-3, -1), (1, 1.5)),
    ("reciprocal", 1 / (x - y), (-1, -1), (1, 1)),
    ("quotient", y / (x ** 2 - sympy.Rational(1, 4)), (-1, -1), (1, 1)),
    ("quotient in sum", x - y / (x - 1), (0, -1), (2, 1)),
    ("inverse square", (x - y) ** -2, (-1, -1), (1, 1)),
    ("sqrt one minus square", sympy.sqrt(1 - x ** 2) + y, (-1.2, 0), (1.2, 1)),
    ("sqrt of sin", sympy.sqrt(sympy.sin(x)) * y, (-1, -1), (4, 1)),
    ("float exponent half", x ** sympy.Float(0.5) + y ** sympy.Float(2.0), (-1, -2), (2, 1)),
    ("float exponent tenth", x ** sympy.Float(0.1) * y, (-1, -1), (2, 1)),
    ("constant outside", x + sympy.cos(2 * sympy.acos(2)), (-1, 0), (1, 1)),
    ("asinh of quotient", sympy.asinh(x / y), (-2, -1), (2, 1)),
]


@pytest.mark.parametrize("label, expr, region_lo, region_hi", HARD + DOMAIN, ids=[h[0] for h in HARD + DOMAIN])
@settings(max_examples=40)
@given(box=box_strategy)
def test_hard_and_domain_expressions_both_backends(label, expr, region_lo, region_hi, box):
    """40 boxes per expression, 8 points each: fast (3 forms, both paths), mpmath (2 forms) and
    vr.enclose, under the decorated rule."""
    variables = (x, y)
    fn = interval_function(expr, variables)
    rlo, rhi = np.array(region_lo, float), np.array(region_hi, float)
    lo, hi = _box(rlo, rhi, box[0], box[1])
    dec = _decorated_hard(label)
    samples = dec.sample(corners_and_points(lo, hi, box[2]))
    check_fast(dec, fn, lo, hi, samples, label)
    check_reference(dec, fn, lo, hi, samples, label)
    dec.check(lambda: vr.enclose(expr, variables, lo, hi), lo, hi, samples, f"{label} vr.enclose")


@functools.lru_cache(maxsize=None)
def _decorated_hard(label):
    expr = {h[0]: h[1] for h in HARD + DOMAIN}[label]
    return Decorated(expr, (x, y))


ALWAYS_DEFINED = {"sqrt boundary"}          # boxes touch x = 1: the argument x - 1 is [0, ...], exactly
NEVER_DEFINED = {"constant outside"}        # acos(2) is not real


def test_every_domain_case_meets_both_outcomes():
    """The domain regions are meant to be crossed: over 200 seeded boxes each, every DOMAIN case
    gets both enclosures and DomainErrors (but those that never or always leave the domain)."""
    rng = np.random.default_rng(0)
    for label, expr, rlo, rhi in DOMAIN:
        fn = interval_function(expr, (x, y))
        rlo, rhi = np.array(rlo, float), np.array(rhi, float)
        boxes = [_box(rlo, rhi, rng.random(2), float(rng.choice(SCALES))) for _ in range(200)]
        _, _, defined = fn.decorated_batch(np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes]))
        if label in NEVER_DEFINED:
            assert not defined.any(), label
        elif label in ALWAYS_DEFINED:
            assert defined.all(), label
        else:
            assert defined.any() and not defined.all(), (label, defined.mean())


def test_mpmath_issue_1181_input_is_enclosed():
    """mpmath/mpmath#1181: iv.exp at 53 bits misses exp(3893924827815215 / 2^50) from above."""
    point = 3893924827815215 / 2 ** 50
    fn = interval_function(sympy.exp(x), (x,))
    true = high_precision(sympy.exp(x), (x,))([point])
    check_contains(*fn.reference_box([point], [point]), true, "reference #1181")
    check_contains(*fn.natural_box([point], [point]), true, "fast #1181")
    raw = mpmath.iv.exp(mpmath.iv.mpf(point))     # the upstream behaviour, recorded, not relied on
    assert raw.b is not None


def test_checker_catches_an_unsound_enclosure():
    """The containment checker fails on a float result that is not rounded outward."""
    value = high_precision(sympy.Rational(1, 10) * x, (x,))([3.0])
    f = 0.1 * 3.0                         # 0.30000000000000004 > 3/10
    with pytest.raises(AssertionError, match="not in"):
        check_contains([f], [f], value, "naive float")


def _random_expression(rng, depth):
    """A random composition of the compiled operations over x, y (seeded)."""
    if depth == 0 or rng.random() < 0.25:
        return [x, y, sympy.Rational(int(rng.integers(-5, 6)), int(rng.integers(1, 4))), sympy.pi][rng.integers(4)]
    unary = [sympy.sin, sympy.cos, sympy.exp, sympy.log, sympy.sqrt, sympy.tan, sympy.sinh, sympy.cosh,
             sympy.tanh, sympy.asin, sympy.acos, sympy.atan, sympy.asinh, sympy.atanh, sympy.Abs,
             lambda e: e ** 2, lambda e: e ** 3, lambda e: 1 / e, lambda e: e ** sympy.Rational(1, 3),
             lambda e: e ** sympy.Rational(-3, 2), lambda e: e ** sympy.Float(2.0), lambda e: e ** sympy.Float(0.25)]
    binary = [lambda a, b: a + b, lambda a, b: a - b, lambda a, b: a * b, lambda a, b: a / b, lambda a, b: a ** b]
    if rng.random() < 0.55:
        return unary[rng.integers(len(unary))](_random_expression(rng, depth - 1))
    return binary[rng.integers(len(binary))](_random_expression(rng, depth - 1), _random_expression(rng, depth - 1))


def test_random_compositions_follow_the_decorated_rule():
    """60 seeded random expressions (depth 3) on 4 boxes each, some crossing domains, some
    with ends at 0, +-1 or 1e-300: every fast path and the reference backend either enclose the
    200-bit values at the sampled points or raise a justified DomainError."""
    rng = np.random.default_rng(2024)
    ends = [-1e3, -10, -2, -1, -0.5, -1e-300, 0, 1e-300, 0.5, 1, 2, 10, 1e3]
    done = 0
    while done < 60:
        expr = _random_expression(rng, 3)
        if not expr.free_symbols or expr.has(sympy.I, sympy.zoo, sympy.nan, sympy.oo):
            continue
        try:
            fn = interval_function(expr, (x, y))
        except vr.IntervalError:               # e.g. a constant SymPy cannot keep real
            continue
        done += 1
        dec = Decorated(expr, (x, y))
        for _ in range(4):
            a, b = sorted(rng.choice(ends, 2, replace=False))
            c, d = sorted(rng.choice(ends, 2, replace=False))
            if rng.random() < 0.5:
                m, w = rng.uniform(a, b), 10 ** rng.uniform(-8, 0)
                a, b = m - w, m + w
            lo, hi = np.array([a, c], float), np.array([b, d], float)
            samples = dec.sample(corners_and_points(lo, hi, [[0.3, 0.7], [0.5, 0.5]]))
            check_fast(dec, fn, lo, hi, samples, str(expr))
            check_reference(dec, fn, lo, hi, samples, str(expr))
