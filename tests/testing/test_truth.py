"""The reference side of the suite: 200-bit values with honest error bars, domain conditions,
the justification of a DomainError, and DOP853 simulations whose error estimate covers the
true error (checked against closed forms)."""

from types import SimpleNamespace

import mpmath
import numpy as np
import pytest
import sympy

from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.testing.truth import (DomainConditions, HighPrecision, Reference, Simulator, domain_error_reason,
                                        outside)

x, y = sympy.symbols("x y", real=True)


def test_reference_values_and_their_error_bars():
    """sin(1) + pi/7: the reference is within its error bar of a 400-bit value, and the bar is
    far below an ulp."""
    ref = HighPrecision(sympy.sin(x) + sympy.pi / 7, (x,)).values([1.0])[0]
    with mpmath.workprec(400):
        true = mpmath.sin(1) + mpmath.pi / 7
        assert abs(ref.value - true) <= ref.error
        assert ref.error < mpmath.mpf(2) ** -180


def test_values_at_a_sum_are_exact_and_undefined_values_are_none():
    ref = HighPrecision(x, (x,)).values([1.0], offset=[2.0 ** -100])[0]
    with mpmath.workprec(256):
        assert ref.value == 1 + mpmath.mpf(2) ** -100 and ref.value != 1
    values = HighPrecision(sympy.Matrix([sympy.sqrt(x), 1 / x, sympy.log(x), x + 1]), (x,)).values([0.0])
    assert values[1] is None and values[2] is None and values[3].value == 1
    assert values[0].value == 0
    assert HighPrecision(sympy.sqrt(x), (x,)).values([-1.0])[0] is None


def test_outside_reports_a_miss_of_one_ulp():
    """3/10 against the naive float product 0.1 * 3 (one ulp above 0.3): a clear miss."""
    ref = HighPrecision(sympy.Rational(3, 10) * x, (x,)).values([1.0])[0]
    naive = 0.1 * 3.0
    assert outside(ref, naive, naive) == f"{ref.text()} < lower bound {naive!r}"
    assert outside(ref, 0.3, naive) is None              # float(0.3) < 3/10 < 0.1 * 3
    assert outside(ref, np.nextafter(0.3, 0), 0.3) == f"{ref.text()} > upper bound 0.3"
    assert outside(Reference(mpmath.mpf(1), mpmath.mpf("1e-30")), 1.0, 1.0) is None


def test_domain_conditions_of_intermediates_and_derivatives():
    expr = sympy.Matrix([sympy.sqrt(x) + sympy.log(y), sympy.asin(x) / (y - 1), sympy.tan(x)])
    dc = DomainConditions(expr, (x, y))
    kinds = {(c.text, c.kind, c.derivative) for c in dc.conditions}
    assert ("sqrt(x)", "nonneg", False) in kinds
    assert ("log(y)", "pos", False) in kinds
    assert ("asin(x)", "unit", False) in kinds
    assert ("1/(y - 1)", "nonzero", False) in kinds
    assert ("tan(x)", "tan", False) in kinds
    assert ("1/sqrt(x)", "pos", True) in kinds                      # d sqrt(x)/dx = 1/(2 sqrt(x))
    assert [c.text for c in dc.violations([-0.5, 2.0])] == ["sqrt(x)"]
    assert sorted(c.text for c in dc.violations([0.5, 1.0])) == ["1/(y - 1)"]
    assert sorted(c.text for c in dc.violations([2.0, -1.0])) == ["asin(x)", "log(y)"]
    assert not dc.violations([0.0, 2.0])                           # sqrt(0) is defined ...
    assert [c.text for c in dc.violations([0.0, 2.0], derivatives=True)] == ["1/sqrt(x)"]   # ... its slope is not


def _err(expression=None):
    return SimpleNamespace(expression=expression)


def test_domain_error_with_a_witness_point():
    dc = DomainConditions(sympy.sqrt(x) + y, (x, y))
    why = domain_error_reason(_err("sqrt(x)"), dc, [-1.0, 0.0], [1.0, 1.0], "fast", "natural",
                              points=[np.array([-1.0, 0.0])])
    assert why.startswith("witness: sqrt(x) needs an argument >= 0, and x = -1.0 at [-1.0, 0.0]")


def test_domain_error_from_the_argument_enclosure():
    """sqrt((x - 1)^2) is defined everywhere, but the natural enclosure of x^2 - 2x + 1 on
    [0, 2] reaches below 0: a DomainError there is justified (by overestimation)."""
    dc = DomainConditions(sympy.sqrt(x ** 2 - 2 * x + 1), (x,))
    why = domain_error_reason(_err(), dc, [0.0], [2.0], "fast", "natural", points=[np.array([1.5])])
    assert why is not None and "is enclosed in" in why and why.startswith("sqrt(x**2 - 2*x + 1) needs an argument >= 0")


def test_unjustified_domain_errors():
    dc = DomainConditions(sympy.sqrt(x) + sympy.log(y), (x, y))
    inside = [np.array([1.5, 1.5])]
    assert domain_error_reason(_err(), dc, [1.0, 1.0], [2.0, 2.0], "fast", "both", points=inside) is None
    # the error names log(y), which is defined on the box; sqrt(x) is not, but was not named
    assert domain_error_reason(_err("log(y)"), dc, [-1.0, 1.0], [1.0, 2.0], "fast", "natural",
                               points=[np.array([-1.0, 1.0])]) is None
    # nothing with a domain at all
    no_domain = DomainConditions(x * y, (x, y))
    assert domain_error_reason(_err(), no_domain, [-1.0, -1.0], [1.0, 1.0], "fast", "both") is None


def test_the_mean_value_form_may_refuse_where_only_the_slope_is_undefined():
    """sqrt(x) on [0, 1]: defined, but 1/sqrt(x) is not at 0 — justified for the forms that use
    the gradient, not for the natural form."""
    dc = DomainConditions(sympy.sqrt(x), (x,))
    assert domain_error_reason(_err(), dc, [0.0], [1.0], "fast", "natural", points=[np.array([0.0])]) is None
    assert domain_error_reason(_err(), dc, [0.0], [1.0], "fast", "both", points=[np.array([0.0])]).startswith(
        "witness: 1/sqrt(x) needs an argument > 0")


LINEAR = '''
name = "linear"
description = "x' = -x + u, and a pendulum-free oscillator y'' = -y"
states = ["x1", "x2", "x3"]
inputs = ["u"]

[dynamics]
f = ["-x1", "x3", "-x2"]
G = [["1"], ["0"], ["1"]]
output = ["x1"]

[sets]
X = { lower = [-1, -1, -1], upper = [1, 1, 1] }
U = { lower = [-1], upper = [1] }
E = { lower = [-0.01, -0.01, -0.01], upper = [0.01, 0.01, 0.01] }
W = "auto"

[controller]
tau = "1/2"
N = 5
'''


@pytest.mark.parametrize("x0, u", [([0.3, 1.0, 0.0], 0.7), ([-1.0, -0.2, 0.9], -1.0)])
def test_simulation_error_estimate_covers_the_true_error(x0, u):
    """Closed forms at 100 bits: x1 = e^-t x1(0) + (1 - e^-t) u; (x2, x3) rotates about (u, 0)."""
    sim = Simulator(plant_from_text(LINEAR, source="linear.toml"))
    run = sim.period(x0, [u], dense=5)

    def exact(t):
        with mpmath.workprec(100):
            t = mpmath.mpf(t)
            a, b = mpmath.mpf(x0[1]) - u, mpmath.mpf(x0[2])
            return [mpmath.exp(-t) * x0[0] + (1 - mpmath.exp(-t)) * u,
                    u + a * mpmath.cos(t) + b * mpmath.sin(t), -a * mpmath.sin(t) + b * mpmath.cos(t)]
    true_end = exact(0.5)
    for i in range(3):
        assert abs(run.x[i] - true_end[i]) <= run.error[i], (i, run.x[i], true_end[i], run.error[i])
        assert run.error[i] < 1e-8
    for t, xb, eb in zip(np.linspace(0, 0.5, 7)[1:-1], run.between, run.between_error):
        true = exact(t)
        assert all(abs(xb[i] - true[i]) <= eb[i] for i in range(3)), (t, xb, true)
