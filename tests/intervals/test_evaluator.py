"""Evaluator behaviour: shrinking to points, backend agreement, the public API, subdivision,
Jacobian programs."""

import functools

import numpy as np
import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

import verifiedrmpc as vr
from verifiedrmpc.intervals import FORMS, bound_range, compile_tape, interval_function
from verifiedrmpc.intervals.derivatives import forward_tape, reverse_tape

from .checks import Decorated, check_contains, high_precision
from .test_soundness import DOMAIN, HARD

x, y, z = sympy.symbols("x y z", real=True)


@pytest.fixture(scope="module")
def manipulator():
    lin = vr.linearize(vr.load_plant("manipulator"))
    return lin


def test_enclosures_shrink_to_the_point_value(manipulator):
    """Width of the enclosure of b(x) on boxes of half-width h: O(h), and a few ulps at h = 0."""
    fn = interval_function(manipulator.b, manipulator.states)
    c = np.array([0.3, -0.2, 1.1, -0.7])
    value = float(high_precision(manipulator.b, manipulator.states)(c)[0])
    widths = []
    for h in [1e-1, 1e-3, 1e-5, 1e-7, 1e-9, 0.0]:
        lo, hi = fn.enclose_batch(c - h, c + h)
        widths.append(float(hi.ravel()[0] - lo.ravel()[0]))
        if h:
            assert widths[-1] <= 40 * h, (h, widths[-1])        # Lipschitz bound of b on X is < 20
    assert all(a >= b for a, b in zip(widths, widths[1:]))
    assert widths[-1] <= 64 * np.spacing(abs(value)) + 1e-15


@settings(max_examples=60)
@given(c=st.lists(st.floats(-0.7, 0.7), min_size=4, max_size=4),
       w=st.sampled_from([0.0, 1e-12, 1e-6, 1e-3, 0.1]))
def test_fast_and_reference_enclosures_agree(manipulator, c, w):
    """60 boxes: both backends' enclosures of M overlap, and their widths agree to 1e-6 relative
    plus 2^-40 absolute (the fast backend widens libm values by 2^-48)."""
    fn = interval_function(manipulator.M, manipulator.states)
    lo = np.array(c) - w
    hi = np.array(c) + w
    a, b = fn.enclose_batch(lo, hi)
    ra, rb = fn.reference_batch(lo, hi)
    assert np.all(np.maximum(a, ra) <= np.minimum(b, rb))
    np.testing.assert_allclose(b - a, rb - ra, rtol=1e-6, atol=2.0 ** -40)


def test_public_enclose_shapes_and_backends(manipulator):
    lo = [-0.1, -0.1, -0.1, -0.1]
    hi = [0.1, 0.1, 0.1, 0.1]
    for backend in ("fast", "mpmath"):
        a, b = vr.enclose(manipulator.M, manipulator.states, lo, hi, backend=backend)
        assert a.shape == b.shape == (4, 4)
        assert np.all(a <= b)
        s_lo, s_hi = vr.enclose(sympy.sin(x) * y, (x, y), [0, 1], [1, 2], backend=backend)
        assert s_lo.shape == ()
        assert s_lo <= 0 and s_hi >= np.sin(1) * 2
    with pytest.raises(vr.IntervalError, match="unknown backend"):
        vr.enclose(x, (x,), [0], [1], backend="gpu")
    with pytest.raises(vr.IntervalError, match="unknown backend"):
        vr.enclose(x, (x,), [0], [1], backend="gpu", tol=1e-3)
    with pytest.raises(vr.DimensionError, match="dimension 2"):
        vr.enclose(x + y, (x, y), [0, 1, 2], [1, 2, 3])
    with pytest.raises(vr.IntervalError, match="lower <= upper"):
        vr.enclose(x, (x,), [1], [0])
    with pytest.raises(vr.IntervalError, match="point at infinity"):
        vr.enclose(x - y, (x, y), [-np.inf, -np.inf], [-np.inf, 0.0])


def test_compile_errors_are_clear():
    with pytest.raises(vr.IntervalError, match="depends on z"):
        compile_tape(x + z, (x, y))
    with pytest.raises(vr.IntervalError, match="cannot compile"):
        compile_tape(sympy.gamma(x), (x,))


def test_constant_rationals_and_pi_are_enclosed_not_rounded():
    a, b = vr.enclose(sympy.Rational(1, 10) + 0 * x, (x,), [0], [0])
    assert a < 0.1 < b or (a <= 0.1 <= b and a < b)
    p_lo, p_hi = vr.enclose(sympy.pi + 0 * x, (x,), [0], [0], backend="fast")
    assert p_lo <= np.pi < p_hi


def test_subdivision_tightens_and_stays_sound():
    """Bisection drives the overestimation of a dependency-heavy expression below tol."""
    expr = x ** 2 - 2 * x * y + y ** 2 + sympy.sin(3 * x) * sympy.cos(2 * y)
    fn = interval_function(expr, (x, y))
    lo = np.array([-1.0, -1.0])
    hi = np.array([1.0, 1.0])
    a0, b0 = fn.enclose_batch(lo, hi)
    a, b, info = bound_range(fn, lo, hi, tol=1e-3, budget=20000)
    assert info["converged"] and info["gap"] <= 1e-3
    assert a0 <= a and b <= b0 and (b - a) < (b0 - a0)
    grid = np.linspace(-1, 1, 201)
    X, Y = np.meshgrid(grid, grid)
    vals = X ** 2 - 2 * X * Y + Y ** 2 + np.sin(3 * X) * np.cos(2 * Y)
    assert a <= vals.min() and vals.max() <= b
    assert vals.min() - a <= 2e-3 and b - vals.max() <= 2e-3
    value = high_precision(expr, (x, y))
    check_contains(a, b, value([1.0, -1.0]), "subdivision corner")


def test_subdivision_respects_the_budget():
    fn = interval_function(sympy.sin(x * y) * sympy.exp(x - y), (x, y))
    a, b, info = bound_range(fn, [-3, -3], [3, 3], tol=0.0, budget=64)
    assert not info["converged"] and info["pieces"] <= 64 + 64
    assert a <= b


@pytest.mark.parametrize("expr", [[x, y], (x * y, x - y), [[x, y], [x * y, sympy.sin(x)]],
                                  sympy.Matrix([[x, y]]), [sympy.Integer(2), x]])
def test_enclose_accepts_any_sequence_of_expressions(expr):
    """enclose([x, y], ...) raised TypeError: unhashable type: 'list'."""
    lo, hi = vr.enclose(expr, [x, y], [0.0, 1.0], [1.0, 2.0])
    shape = np.shape(np.array(expr, dtype=object)) if not isinstance(expr, sympy.MatrixBase) else expr.shape
    assert lo.shape == hi.shape == tuple(shape)
    flat = list(sympy.Matrix(expr)) if not isinstance(expr, sympy.MatrixBase) else list(expr)
    value = high_precision(sympy.Matrix(flat), (x, y))
    check_contains(lo, hi, value([0.5, 1.5]), "sequence")
    with pytest.raises(vr.IntervalError, match="rows of equal length"):
        vr.enclose([[x, y], [x]], [x, y], [0.0, 1.0], [1.0, 2.0])


def test_unknown_forms_are_rejected_everywhere():
    """enclose(..., form="bogus") silently used the natural form."""
    fn = interval_function(x * y, (x, y))
    lo, hi = np.array([0.0, 1.0]), np.array([1.0, 2.0])
    calls = [lambda: vr.enclose(x * y, (x, y), lo, hi, form="bogus"),
             lambda: vr.enclose(x * y, (x, y), lo, hi, backend="mpmath", form="bogus"),
             lambda: vr.enclose(x * y, (x, y), lo, hi, form="bogus", tol=1e-3),
             lambda: fn.evaluate(lo, hi, form="bogus"), lambda: fn.evaluate(lo, hi, backend="mpmath", form="bogus"),
             lambda: fn.reference_box(lo, hi, form="bogus"), lambda: fn.reference_batch(lo, hi, form="bogus"),
             lambda: fn.decorated_batch(lo, hi, form="bogus")]
    for call in calls:
        with pytest.raises(vr.IntervalError, match="unknown form 'bogus': expected one of both, natural, centred"):
            call()
    for call in (lambda: fn.evaluate(lo, hi, backend="gpu"), lambda: bound_range(fn, lo, hi, backend="gpu"),
                 lambda: fn.jacobian_batch(lo, hi, backend="gpu")):
        with pytest.raises(vr.IntervalError, match="unknown backend 'gpu'"):
            call()
    with pytest.raises(vr.IntervalError, match="bisection uses both forms"):
        vr.enclose(x * y, (x, y), lo, hi, form="natural", budget=16)
    assert FORMS == ("both", "natural", "centred")
    for form in FORMS:                        # and the known ones differ where they should
        vr.enclose(x * y, (x, y), lo, hi, form=form)


def test_one_box_calls_check_the_dimension():
    fn = interval_function(x * y, (x, y))
    for call in (fn.natural_box, fn.enclose_box):
        with pytest.raises(vr.DimensionError, match="dimension 2"):
            call([0.0], [1.0])
        with pytest.raises(vr.DimensionError, match="dimension 2"):
            call([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])


def test_unbounded_boxes_keep_the_natural_form_and_stay_sound():
    """The mean-value form needs its centre inside the box: on [5, inf] it must not use 0."""
    fn = interval_function(sympy.exp(-x) * (1 + x ** 2) / (1 + x ** 2), (x,))
    for lo, hi in ([5.0, np.inf], [-np.inf, -5.0]):
        a, b = fn.enclose_batch([lo], [hi])
        a1, b1 = fn.enclose_box([lo], [hi])
        ra, rb = fn.reference_box([lo], [hi])
        edge = lo if np.isfinite(lo) else hi
        true = np.exp(-edge)
        for A_, B_ in ((a, b), (a1[0], b1[0]), (ra[0], rb[0])):
            assert A_ <= true <= B_
    with pytest.raises(vr.IntervalError, match="bounded box"):
        bound_range(fn, [0.0], [np.inf])


@pytest.mark.parametrize("label, expr, region_lo, region_hi", HARD + DOMAIN, ids=[h[0] for h in HARD + DOMAIN])
@settings(max_examples=15)
@given(fr=st.lists(st.floats(0, 1), min_size=4, max_size=4), scale=st.sampled_from([0.0, 1e-6, 0.01, 0.5]))
def test_jacobian_encloses_the_symbolic_derivative(label, expr, region_lo, region_hi, fr, scale):
    """15 boxes per hard or domain expression: the Jacobian enclosure on a box (both backends)
    contains the 200-bit value of sympy's derivative at a point of the box -- or raises a
    DomainError that the decorated checker of the derivative justifies."""
    fn = interval_function(expr, (x, y))
    assert fn.has_mean_value_form, fn.derivative_error      # no sign() in these lists
    rlo, rhi = np.array(region_lo, float), np.array(region_hi, float)
    c = rlo + (rhi - rlo) * np.array(fr[:2])
    half = 0.5 * scale * (rhi - rlo)
    lo, hi = np.maximum(rlo, c - half), np.minimum(rhi, c + half)
    dec = _derivative_checker(label)
    samples = dec.sample([lo + (hi - lo) * np.array(fr[2:])])
    for backend in ("fast", "mpmath"):
        try:
            g = fn.jacobian_batch(lo, hi, backend=backend)
        except vr.DomainError as err:
            # the function itself, or only one of its derivatives, may be undefined on the box
            if "derivative of" in str(err):
                fn.evaluate(lo, hi, backend=backend, form="natural")      # the function is defined
            else:
                Decorated(expr, (x, y)).justify(err, lo, hi, samples, f"{label} jacobian {backend}", backend)
            continue
        assert g[0].shape == (2,)
        for point, values, bad in samples:
            assert not bad, (label, backend, point, bad)
            check_contains(g[0], g[1], values, f"{label} jacobian {backend}")


@functools.lru_cache(maxsize=None)
def _derivative_checker(label):
    expr = {h[0]: h[1] for h in HARD + DOMAIN}[label]
    return Decorated(sympy.Matrix([sympy.diff(expr, x), sympy.diff(expr, y)]), (x, y))


def test_without_a_derivative_the_mean_value_form_is_absent_and_says_why():
    """test_evaluator used to pass silently when there was no gradient: now the reason is asserted."""
    fn = interval_function(sympy.sign(x) * y + x, (x, y))
    assert not fn.has_mean_value_form and fn.derivative_mode is None
    assert "sign() of a varying argument has no derivative" in fn.derivative_error
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 1.0])
    np.testing.assert_array_equal(fn.enclose_batch(lo, hi), fn.natural_batch(lo, hi))
    assert fn.enclose_box(list(lo), list(hi)) == fn.natural_box(list(lo), list(hi))
    with pytest.raises(vr.IntervalError, match="no Jacobian: sign"):
        fn.jacobian_batch(lo, hi)


@pytest.mark.parametrize("label, expr, region_lo, region_hi", HARD[:12] + DOMAIN[:6], ids=[h[0] for h in HARD[:12] + DOMAIN[:6]])
def test_forward_and_reverse_mode_give_the_same_partial_derivatives(label, expr, region_lo, region_hi):
    """Both derivative programs of a tape describe the same Jacobian: on 20 boxes their
    enclosures overlap and contain the 200-bit derivative at the box centre."""
    tape = compile_tape(expr, (x, y))
    forward, reverse = forward_tape(tape), reverse_tape(tape)
    assert forward.mode == "forward" and reverse.mode == "reverse"
    assert [p is None for p in forward.partials] == [p is None for p in reverse.partials]
    shorter = "forward" if forward.n_derivative_instructions < reverse.n_derivative_instructions else "reverse"
    assert interval_function(expr, (x, y)).derivative_mode == shorter
    fns = [vr.IntervalFunction(expr, (x, y), derivative_mode=m) for m in ("forward", "reverse")]
    assert [f.derivative_mode for f in fns] == ["forward", "reverse"]
    value = high_precision(sympy.Matrix([sympy.diff(expr, x), sympy.diff(expr, y)]), (x, y))
    rng = np.random.default_rng(1)
    rlo, rhi = np.array(region_lo, float), np.array(region_hi, float)
    for _ in range(20):
        c = rlo + (rhi - rlo) * rng.random(2)
        h = 0.01 * (rhi - rlo) * rng.random(2)
        lo, hi = np.maximum(rlo, c - h), np.minimum(rhi, c + h)
        try:
            (fl, fh), (rl, rh) = [f.jacobian_batch(lo, hi) for f in fns]
        except vr.DomainError:
            continue
        assert np.all(np.maximum(fl, rl) <= np.minimum(fh, rh)), label
        vals = value(0.5 * (lo + hi))
        if all(v is not None for v in vals):
            check_contains(fl, fh, vals, f"{label} forward")
            check_contains(rl, rh, vals, f"{label} reverse")
        for f in fns:                         # and the mean-value forms built on them are sound
            a, b = f.enclose_batch(lo, hi)
            check_contains(a, b, high_precision(expr, (x, y))(0.5 * (lo + hi)), f"{label} {f.derivative_mode}")


def test_zero_times_the_whole_line_is_zero_not_nan():
    from verifiedrmpc.intervals import batch, fast
    with np.errstate(invalid="ignore"):             # as the evaluator runs it
        lo, hi = batch.b_mul(np.array([0.0]), np.array([0.0]), np.array([-np.inf]), np.array([np.inf]))
    assert lo[0] <= 0.0 <= hi[0] and not np.isnan(lo[0]) and not np.isnan(hi[0])
    slo, shi = fast.s_mul((0.0, 0.0), (-np.inf, np.inf))
    assert slo <= 0.0 <= shi and slo == slo and shi == shi
    for z in ((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, -0.0, 0.0)):
        out = fast.f_mul(z, (1.0, np.inf, 2.0, np.inf))
        assert all(v == v for v in out) and out[0] <= 0.0 <= out[1] and out[2] <= 0.0 <= out[3], out
