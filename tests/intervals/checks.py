"""The checkers shared by the interval tests, with counts of the checks made.

``high_precision(expr, variables)`` evaluates SymPy at 200 bits (mpmath) at exact double
points; ``check_contains`` asserts ``lo <= value <= hi`` exactly (mpf comparisons, no tolerance).

The decorated rule (:class:`Decorated`): an evaluation on a box either returns an enclosure --
and then no intermediate of the SymPy expression may be non-real at any sampled point of the box
(checked at 200 bits) and every sampled value must lie in it -- or raises ``DomainError``, which
must be justified: the error names a sub-expression of the expression whose domain condition
its argument's enclosure (recomputed on its own, same backend) violates, and where a sampled
point has a non-real intermediate at 200 bits, that point is counted as a witness.
"""

import math
from fractions import Fraction

import mpmath
import numpy as np
import sympy

import verifiedrmpc as vr
from verifiedrmpc.intervals import interval_function

COUNT = {"checks": 0, "decorated": 0, "domain_errors": 0, "witnessed": 0}
UNKNOWN = "unknown"                              # a 200-bit value mpmath could not compute
HP_PREC = 200
TRIG_ARG_LIMIT = 2.0 ** 20


def _entries(expr):
    if isinstance(expr, sympy.MatrixBase):
        return list(expr)
    if isinstance(expr, (list, tuple)):
        return [e for row in expr for e in (row if isinstance(row, (list, tuple)) else [row])]
    return [expr]


def _real(v):
    """v as a real mpf, or None (complex with a nonzero imaginary part, or not a number)."""
    if isinstance(v, mpmath.mpc):
        if v.imag != 0:
            return None
        v = v.real
    try:
        return mpmath.mpf(v)
    except (TypeError, ValueError):
        return None


def high_precision(expr, variables):
    """A callable: point (sequence of floats) -> list of mpf values at 200 bits (flat, row-major).

    An entry is None where SymPy's value is not a real number (complex, or an exception).
    """
    fns = [sympy.lambdify(variables, e, "mpmath") for e in _entries(expr)]

    def value(point):
        with mpmath.workprec(HP_PREC):
            args = [mpmath.mpf(float(p)) for p in point]
            out = []
            for fn in fns:
                try:
                    v = _real(fn(*args))
                except (ZeroDivisionError, ValueError):
                    v = None
                except OverflowError:          # mpmath cannot say (an exponent beyond its range)
                    v = UNKNOWN
                out.append(v)
            return out
    return value


def check_contains(lo, hi, values, context=""):
    """Assert every value is a real number in [lo, hi]; counts one check per entry."""
    lo = np.asarray(lo, dtype=float).ravel()
    hi = np.asarray(hi, dtype=float).ravel()
    assert lo.size == len(values), (lo.size, len(values))
    for i, v in enumerate(values):
        if v is UNKNOWN:
            continue
        assert v is not None and mpmath.isfinite(v), \
            f"{context}: entry {i}: an enclosure [{lo[i]!r}, {hi[i]!r}] was returned where the value is {v}"
        COUNT["checks"] += 1
        ok = mpmath.mpf(float(lo[i])) <= v <= mpmath.mpf(float(hi[i]))
        assert ok, f"{context}: entry {i}: {mpmath.nstr(v, 30)} not in [{lo[i]!r}, {hi[i]!r}]"


def corners_and_points(lo, hi, fractions):
    """A few corners of the box plus points at the given fractions (each in [0, 1]^n)."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    pts = [lo.copy(), hi.copy()]
    n = lo.size
    alt = lo.copy()
    alt[::2] = hi[::2]
    pts.append(alt)
    alt2 = hi.copy()
    alt2[::2] = lo[::2]
    pts.append(alt2)
    for f in fractions:
        p = lo + (hi - lo) * np.asarray(f[:n], dtype=float)
        pts.append(np.clip(p, lo, hi))
    return pts


# ----------------------------------------------------------------------- domain conditions
# kinds: nonneg (>= 0), pos (> 0), nonzero, unit ([-1, 1]), open_unit ((-1, 1)), tan (no pole)
OP_KINDS = {"sqrt": {"nonneg", "pos"}, "recip": {"nonzero", "pos"}, "div": {"nonzero", "pos"},
            "log": {"pos"}, "powr": {"nonneg", "pos"}, "asin": {"unit"}, "acos": {"unit"},
            "atanh": {"open_unit"}, "tan": {"tan"}}


def _exponent(e):
    """A Pow exponent as an exact Fraction, or None when it is not a number."""
    if e.is_Rational:
        return Fraction(int(e.p), int(e.q))
    if isinstance(e, sympy.Float):
        p, q = sympy.Rational(e).as_numer_denom()
        return Fraction(int(p), int(q))
    return None


def _pow_conditions(base, exp, in_product=False):
    """Conditions of ``base**exp`` (``in_product``: as a factor of a product, i.e. a divisor).

    A negative power is evaluated as a positive power that must not be 0 (its enclosure may
    reach 0 by underflow although the base's does not), and a fractional one needs a base >= 0
    (> 0 when it is evaluated directly with its negative exponent).
    """
    q = _exponent(exp)
    if q is None:
        return [("pos", base)]                  # exp(e log b)
    out = []
    if q < 0:
        out.append(("nonzero", base ** -exp))
    if q.denominator != 1:
        out.append(("nonneg", base) if q > 0 or in_product else ("pos", base))
    return out


def node_conditions(node):
    """Domain conditions of one SymPy node: a list of (kind, argument)."""
    out = []
    if node.is_Pow:
        out += _pow_conditions(node.base, node.exp)
    elif node.is_Mul:
        for f in node.args:
            if f.is_Pow and f.exp.is_negative:
                out += [c for c in _pow_conditions(f.base, f.exp, in_product=True) if c[0] == "nonzero"]
    elif isinstance(node, sympy.log):
        out.append(("pos", node.args[0]))
    elif isinstance(node, (sympy.asin, sympy.acos)):
        out.append(("unit", node.args[0]))
    elif isinstance(node, sympy.atanh):
        out.append(("open_unit", node.args[0]))
    elif isinstance(node, sympy.tan):
        out.append(("tan", node.args[0]))
    return out


def point_violates(kind, v):
    """Is the 200-bit value v of an argument outside the domain (None: not real)?"""
    if v is None:
        return True
    if kind == "nonneg":
        return v < 0
    if kind == "pos":
        return v <= 0
    if kind == "nonzero":
        return v == 0
    if kind == "unit":
        return v < -1 or v > 1
    if kind == "open_unit":
        return v <= -1 or v >= 1
    return False                                # a double is never a pole of tan


def enclosure_violates(kind, lo, hi):
    """Does the enclosure [lo, hi] of an argument reach outside the domain?"""
    if kind == "nonneg":
        return lo < 0
    if kind == "pos":
        return lo <= 0
    if kind == "nonzero":
        return lo <= 0 <= hi
    if kind == "unit":
        return lo < -1 or hi > 1
    if kind == "open_unit":
        return lo <= -1 or hi >= 1
    if kind == "tan":
        if not (abs(lo) <= TRIG_ARG_LIMIT and abs(hi) <= TRIG_ARG_LIMIT):
            return True
        with mpmath.workprec(120):
            slack = mpmath.mpf("4e-8")
            k = mpmath.ceil((mpmath.mpf(lo) - slack - mpmath.pi / 2) / mpmath.pi)
            return mpmath.pi / 2 + k * mpmath.pi <= mpmath.mpf(hi) + slack
    raise AssertionError(kind)


class Decorated:
    """The decorated-enclosure rule for one expression over ``variables`` (module docstring)."""

    def __init__(self, expr, variables):
        self.expr = expr
        self.variables = tuple(variables)
        self.value = high_precision(expr, variables)
        self.conditions = []                    # (node, kind, argument, callable at 200 bits)
        seen = set()
        for entry in _entries(expr):
            for node in sympy.preorder_traversal(entry):
                if node in seen or not isinstance(node, sympy.Basic):
                    continue
                seen.add(node)
                for kind, arg in node_conditions(node):
                    self.conditions.append((node, kind, arg, sympy.lambdify(self.variables, arg, "mpmath")))
        self.by_text = {}
        for c in self.conditions:
            self.by_text.setdefault(str(c[0]), []).append(c)

    def violations(self, point):
        """Texts of the nodes with a domain condition violated at ``point`` (200 bits)."""
        if not self.conditions:
            return []
        out = []
        with mpmath.workprec(HP_PREC):
            args = [mpmath.mpf(float(p)) for p in point]
            for node, kind, arg, fn in self.conditions:
                try:
                    v = _real(fn(*args))
                except (ZeroDivisionError, ValueError):
                    v = None
                except OverflowError:
                    continue
                if point_violates(kind, v):
                    out.append(str(node))
        return out

    def sample(self, points):
        """Per point: (point, 200-bit values, violated conditions); compute once, check many."""
        return [(p, self.value(p), self.violations(p)) for p in points]

    def check(self, evaluate, lo, hi, samples, context, backend="fast"):
        """Run ``evaluate()`` (-> (lo, hi), flat or shaped) and apply the decorated rule.

        ``samples`` from :meth:`sample`.  Returns "enclosure" or "domain".
        """
        try:
            a, b = evaluate()
        except vr.DomainError as err:
            self.justify(err, lo, hi, samples, context, backend)
            return "domain"
        for point, values, bad in samples:
            assert not bad, (f"{context}: an enclosure was returned on [{list(lo)}, {list(hi)}] although "
                             f"{bad[0]} is not real at the point {list(point)}")
            check_contains(a, b, values, context)
            COUNT["decorated"] += 1
        return "enclosure"

    def justify(self, err, lo, hi, samples, context, backend="fast"):
        """Assert that a DomainError is justified (module docstring); counts it."""
        assert err.expression in self.by_text, \
            f"{context}: DomainError names {err.expression!r}, which is not a sub-expression with a domain: {err}"
        kinds = OP_KINDS[err.operation]
        candidates = [c for c in self.by_text[err.expression] if c[1] in kinds]
        assert candidates, f"{context}: {err.operation} does not match the domain of {err.expression}: {err}"
        assert any(enclosure_violates(c[1], *err.argument) for c in candidates), \
            f"{context}: the argument enclosure {err.argument} in the error is inside the domain: {err}"
        ok = False
        for node, kind, arg, _ in candidates:
            fn = interval_function(arg, self.variables)
            alo, ahi = fn.evaluate(np.asarray(lo, float), np.asarray(hi, float), backend=backend, form="natural")
            if enclosure_violates(kind, float(alo), float(ahi)):
                ok = True
                break
        assert ok, (f"{context}: the argument of {err.expression}, enclosed on its own ({backend}), stays in the "
                    f"domain: {err}")
        COUNT["domain_errors"] += 1
        COUNT["decorated"] += 1
        if any(bad for _, _, bad in samples):
            COUNT["witnessed"] += 1


def decorated_summary():
    c = COUNT
    return (f"decorated enclosure checks (enclosure contains the 200-bit value, or DomainError justified): "
            f"{c['decorated']} ({c['decorated'] - c['domain_errors']} containment, {c['domain_errors']} "
            f"DomainErrors justified, {c['witnessed']} of them with a sampled witness point)")


def finite(x):
    return math.isfinite(float(x))
