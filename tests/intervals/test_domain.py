"""Domains (decorations): every evaluation raises DomainError where an intermediate may leave its
real domain, names the sub-expression and the box, and never returns a silently wrong interval.

The first tests are the reproducers of issue 6 ("Intervals: sound on 2.6 M independent checks,
except where the real domain is left"), named after the bug they pin.
"""

import math

import numpy as np
import pytest
import sympy

import verifiedrmpc as vr
from verifiedrmpc.intervals import bound_range, interval_function

from .checks import Decorated, corners_and_points, high_precision

x, y = sympy.symbols("x y", real=True)
x1 = sympy.Symbol("x1", real=True)
MAXF = float(np.finfo(float).max)


def every_evaluation(fn, lo, hi):
    """Every way to evaluate ``fn`` on the box ``[lo, hi]``: (name, callable)."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    return [
        ("natural_batch", lambda: fn.natural_batch(lo, hi)),
        ("centred_batch", lambda: fn.centred_batch(lo, hi)),
        ("enclose_batch", lambda: fn.enclose_batch(lo, hi)),
        ("natural_box", lambda: fn.natural_box(list(lo), list(hi))),
        ("enclose_box", lambda: fn.enclose_box(list(lo), list(hi))),
        ("reference both", lambda: fn.reference_box(list(lo), list(hi))),
        ("reference natural", lambda: fn.reference_box(list(lo), list(hi), form="natural")),
        ("reference_batch", lambda: fn.reference_batch(lo[None], hi[None])),
        ("vr.enclose fast", lambda: vr.enclose(fn.expr, fn.variables, lo, hi)),
        ("vr.enclose mpmath", lambda: vr.enclose(fn.expr, fn.variables, lo, hi, backend="mpmath")),
        ("vr.enclose natural", lambda: vr.enclose(fn.expr, fn.variables, lo, hi, form="natural")),
        ("bound_range", lambda: bound_range(fn, lo, hi, tol=1e-3, budget=64)),
    ]


def assert_raises_everywhere(expr, variables, lo, hi, names):
    fn = interval_function(expr, variables)
    for how, ev in every_evaluation(fn, lo, hi):
        with pytest.raises(vr.DomainError) as info:
            ev()
        assert info.value.expression == names, (how, str(info.value))
        assert names in str(info.value), how
        assert isinstance(info.value, vr.IntervalError)
    return info.value


# ------------------------------------------------------------------ issue 6 reproducers
def test_cos_of_twice_acos_2_raises_instead_of_enclosing_minus_one_to_one():
    """x1 + cos(2*acos(2)) on [0, 0] enclosed to [-1, 1]; the true (real) value is 7."""
    expr = x1 + sympy.cos(2 * sympy.acos(2))
    assert float(expr.subs(x1, 0)) == pytest.approx(7.0)          # SymPy's value is real
    err = assert_raises_everywhere(expr, (x1,), [0.0], [0.0], "acos(2)")
    assert err.operation == "acos" and err.argument == (2.0, 2.0)
    assert err.box == ([0.0], [0.0])


def test_abs_of_sqrt_on_a_box_reaching_negative_numbers_raises():
    """Abs(sqrt(x)) on [-4, 1] gave [0, 1]; the true value at -4 is 2."""
    err = assert_raises_everywhere(sympy.Abs(sympy.sqrt(x)), (x,), [-4.0], [1.0], "sqrt(x)")
    assert err.operation == "sqrt" and err.argument[0] <= -4.0


def test_sqrt_times_sqrt_on_the_square_raises():
    """sqrt(x)*sqrt(y) on [-1, 1]^2 missed -1 (at x = y = -1)."""
    assert_raises_everywhere(sympy.sqrt(x) * sympy.sqrt(y), (x, y), [-1.0, -1.0], [1.0, 1.0], "sqrt(x)")


def test_integer_valued_float_exponent_is_the_integer_power():
    """x**Float(2.0) on [-2, 1] gave [0, 1]; the true value at -2 is 4."""
    expr = x ** sympy.Float(2.0)
    fn = interval_function(expr, (x,))
    for how, ev in every_evaluation(fn, [-2.0], [1.0]):
        out = ev()
        lo, hi = float(np.ravel(out[0])[0]), float(np.ravel(out[1])[0])
        assert lo <= 0.0 and hi >= 4.0, (how, lo, hi)
        if "centred" not in how:         # the natural form of x**2 is tight: [0, 4]
            assert lo == 0.0 and hi <= 4.0 + 1e-12, (how, lo, hi)
    lo, hi = vr.enclose(x ** sympy.Float(-3.0), (x,), [-2.0], [-1.0])
    assert -1.0 - 1e-15 <= lo <= -1.0 and -0.125 <= hi <= -0.125 + 1e-15


def test_general_power_with_a_negative_base_raises():
    """x**y with a negative base gave [0, inf] (exp(y log x) covers x > 0 only)."""
    err = assert_raises_everywhere(x ** y, (x, y), [-1.0, 1.0], [1.0, 2.0], "x**y")
    assert err.operation == "log" and "exp(exponent*log(base))" in str(err)
    lo, hi = vr.enclose(x ** y, (x, y), [0.5, 1.0], [2.0, 2.0])
    assert lo <= 0.25 and hi >= 4.0


# ------------------------------------------------------------------------ the contract
def test_message_names_the_sub_expression_its_argument_and_the_box():
    with pytest.raises(vr.DomainError) as info:
        vr.enclose(sympy.sin(x1) + sympy.sqrt(x1 - 1), (x1,), [0.0], [2.0])
    msg = str(info.value)
    assert msg.startswith("sqrt(x1 - 1) may leave its real domain on the box")
    assert "needs an argument >= 0" in msg and "x1 - 1 encloses to [-1.0" in msg
    assert "lower=[0.0], upper=[2.0]" in msg
    assert info.value.expression == "sqrt(x1 - 1)" and info.value.box == ([0.0], [2.0])


@pytest.mark.parametrize("expr, lo, hi, name, operation", [
    (sympy.log(x - y), [0, 0], [1, 1], "log(x - y)", "log"),
    (1 / (x - y), [0, 0], [1, 1], "1/(x - y)", "recip"),
    (x / (y - 1), [0, 0], [1, 1], "x/(y - 1)", "div"),
    (sympy.tan(x + y), [0, 0], [1, 1], "tan(x + y)", "tan"),
    (sympy.asin(x + y), [0, 0], [1, 1], "asin(x + y)", "asin"),
    (sympy.acos(x - y), [0, 0], [2, 1], "acos(x - y)", "acos"),
    (sympy.atanh(x * y), [0, 0], [1, 1], "atanh(x*y)", "atanh"),
    (x ** sympy.Rational(1, 3), [-1, 0], [1, 1], "x**(1/3)", "powr"),
    (x ** sympy.Rational(-1, 3) * y, [0, 0], [1, 1], "y/x**(1/3)", "div"),
    (sympy.exp(x) ** sympy.Rational(-5, 2), [0, 0], [1, 1], None, None),
])
def test_each_operation_with_a_domain_raises_on_both_backends(expr, lo, hi, name, operation):
    fn = interval_function(expr, (x, y))
    if name is None:                       # defined: exp(x) > 0
        for how, ev in every_evaluation(fn, lo, hi):
            ev()
        return
    for backend in ("fast", "mpmath"):
        with pytest.raises(vr.DomainError) as info:
            fn.evaluate(np.array(lo, float), np.array(hi, float), backend=backend)
        assert info.value.expression == name and info.value.operation == operation, str(info.value)


def test_every_domain_error_of_the_reproducers_is_justified():
    """The checker of the soundness tests accepts these errors (names a sub-expression whose
    argument enclosure leaves its domain) and finds witness points where they exist."""
    cases = [(sympy.Abs(sympy.sqrt(x)) + y, [-4, 0], [1, 1]), (x ** y, [-1, 1], [1, 2]),
             (x + sympy.cos(2 * sympy.acos(2)) + 0 * y, [0, 0], [0, 0]), (1 / (x - y), [-1, -1], [1, 1])]
    for expr, lo, hi in cases:
        dec = Decorated(expr, (x, y))
        samples = dec.sample(corners_and_points(lo, hi, [[0.5, 0.5]]))
        fn = interval_function(expr, (x, y))
        for how, ev in every_evaluation(fn, lo, hi)[:7]:
            assert dec.check(ev, lo, hi, samples, how) == "domain"


def test_batch_names_the_first_box_that_leaves_the_domain():
    fn = interval_function(sympy.sqrt(x) + y, (x, y))
    lo = np.array([[0, 0], [1, 0], [-1, 0], [2, 0], [3, 0], [-2, 0]], float)
    hi = lo + 0.5
    for ev in (fn.natural_batch, fn.centred_batch, fn.enclose_batch, fn.reference_batch):
        with pytest.raises(vr.DomainError) as info:
            ev(lo, hi)
        assert info.value.box_index == 2 and "box 2 (of 6)" in str(info.value), str(info.value)
        assert info.value.box == ([-1.0, 0.0], [-0.5, 0.5])


def test_decorated_batch_reports_definedness_per_box_without_raising():
    fn = interval_function(sympy.sqrt(x) + sympy.log(y), (x, y))
    rng = np.random.default_rng(3)
    lo = rng.uniform(-1, 1, (300, 2))
    hi = lo + rng.uniform(0, 0.5, (300, 2))
    for form in ("natural", "centred", "both"):
        a, b, defined = fn.decorated_batch(lo, hi, form=form)
        expected = (lo[:, 0] >= 0) & (lo[:, 1] > 0)
        np.testing.assert_array_equal(defined, expected)
        assert np.all(np.isneginf(a[~defined])) and np.all(np.isposinf(b[~defined]))
        ok_lo, ok_hi = fn.evaluate(lo[defined], hi[defined], form=form)
        np.testing.assert_array_equal(a[defined], ok_lo)
        np.testing.assert_array_equal(b[defined], ok_hi)
    a, b, d = fn.decorated_batch(lo[:30], hi[:30], backend="mpmath")
    np.testing.assert_array_equal(d, expected[:30])
    assert np.all(a[d] <= b[d]) and np.all(np.isneginf(a[~d]))
    for k in range(40):                  # the one-box path agrees box by box
        try:
            fn.natural_box(list(lo[k]), list(hi[k]))
            raised = False
        except vr.DomainError:
            raised = True
        assert raised == (not defined[k])
    a, b, d = fn.decorated_batch([-1.0, 1.0], [1.0, 2.0])
    assert not d and a == -np.inf and b == np.inf


@pytest.mark.parametrize("expr, lo, hi", [
    (sympy.sqrt(x - 1) * y, [1, 0], [2, 1]),
    (sympy.sqrt(x * y), [0, 0], [1, 1]),
    (sympy.sqrt(-x * y), [-1, 0], [0, 1]),
    (sympy.sqrt(x / y), [0, 1], [1, 2]),
    (sympy.sqrt(sympy.sin(x)) + y, [0, 0], [1, 1]),
    (sympy.sqrt(sympy.exp(x) - 1) + y, [0, 0], [1, 1]),
    (sympy.sqrt(sympy.log(x)) + y, [1, 0], [2, 1]),
    (sympy.sqrt(sympy.tanh(x) + sympy.atan(y)), [0, 0], [1, 1]),
    (sympy.asin(x) + sympy.acos(y), [-1, -1], [1, 1]),
    (sympy.sqrt(sympy.acos(x)) + y, [0, 0], [1, 1]),
    (sympy.log(x ** 2 + 1) ** sympy.Rational(1, 3) + y, [-1, 0], [0, 1]),
])
def test_boxes_that_touch_a_domain_boundary_exactly_are_defined(expr, lo, hi):
    """Exact bounds are kept (x - 1 on [1, 2] is [0, 1], sin(0) = 0): no spurious DomainError."""
    fn = interval_function(expr, (x, y))
    value = high_precision(expr, (x, y))
    for how, ev in every_evaluation(fn, lo, hi):
        a, b = ev()[:2]
        for point in ([lo[0], lo[1]], [hi[0], hi[1]]):
            v = value(point)[0]
            assert float(np.ravel(a)[0]) <= v <= float(np.ravel(b)[0]), (how, point)


def test_an_undefined_derivative_only_removes_the_mean_value_form():
    """sqrt on [0, 1] is defined, its derivative is not: natural form, no error."""
    fn = interval_function(sympy.sqrt(x) + y, (x, y))
    lo, hi = np.array([0.0, 0.0]), np.array([1.0, 1.0])
    np.testing.assert_array_equal(fn.enclose_batch(lo, hi), fn.natural_batch(lo, hi))
    assert fn.enclose_box(list(lo), list(hi)) == fn.natural_box(list(lo), list(hi))
    c = fn.centred_batch(lo, hi)
    assert np.isneginf(c[0]) and np.isposinf(c[1])
    assert fn.reference_box(lo, hi, form="centred") == ([-np.inf], [np.inf])
    with pytest.raises(vr.DomainError, match="derivative of sqrt"):
        fn.jacobian_batch(lo, hi)
    g = fn.jacobian_batch([0.25, 0.0], [1.0, 1.0])
    assert g[0][0] <= 0.5 <= g[1][0] and g[0][0] <= 1.0 <= g[1][0]


def test_a_constant_outside_its_domain_compiles_and_raises_on_every_box():
    fn = interval_function(x + sympy.asin(3), (x,))
    for lo in (-5.0, 0.0, 7.0):
        for ev in (fn.natural_box, fn.enclose_box, fn.reference_box):
            with pytest.raises(vr.DomainError, match=r"^asin\(3\) may leave"):
                ev([lo], [lo + 1])


# ----------------------------------------------------------------- the mpmath backend
@pytest.mark.parametrize("expr, point, lo_at_least, hi_at_most", [
    (sympy.exp(sympy.exp(x)), 1e6, MAXF, math.inf),
    (sympy.tanh(sympy.exp(x)), 1e300, 1 - 1e-15, 1.0),
    (sympy.sinh(sympy.exp(x)) - sympy.cosh(x ** 7), 1e6, -math.inf, math.inf),
    (sympy.exp(-sympy.exp(x)), 1e6, 0.0, 5e-324),
    (sympy.sin(sympy.exp(x)) + sympy.cos(x ** 1000), 1e300, -2.0, 2.0),
    (sympy.atan(sympy.exp(x)) + sympy.asinh(sympy.exp(x)), 1e300, 710.0, math.inf),
])
def test_reference_backend_saturates_huge_magnitudes_quickly(expr, point, lo_at_least, hi_at_most):
    """exp(exp(x)) at 1e6 hung (> 60 s); tanh(exp(x)) at 1e300 raised OverflowError."""
    import time
    fn = interval_function(expr, (x,))
    t0 = time.perf_counter()
    lo, hi = fn.reference_box([point], [point])
    assert time.perf_counter() - t0 < 5.0
    assert lo[0] >= lo_at_least and hi[0] <= hi_at_most and lo[0] <= hi[0]
    flo, fhi = fn.natural_box([point], [point])
    assert max(lo[0], flo[0]) <= min(hi[0], fhi[0])            # the backends overlap
