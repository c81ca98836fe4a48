"""Reference values for the soundness property suite: SymPy expressions at 200 bits with an
error bar, the domain conditions of their intermediates, whether a ``DomainError`` is
justified, SciPy DOP853 simulations at two tolerances, and exact membership in plant sets (the float box
inside an exact box; ``A x <= b`` decided with rationals).

Nothing here uses the library's interval evaluators except :func:`domain_error_reason`, which
re-encloses the *argument* of an intermediate on its own to see whether it leaves its domain.
A reference value comes with an error bar and counts *in favour* of the claim it is compared
with: a check reports a violation only on a clear miss (sampling can only refute).
"""

import math
from dataclasses import dataclass
from fractions import Fraction

import mpmath
import numpy as np
import sympy
from scipy.integrate import solve_ivp

from ..errors import SetError
from .tolerances import (CHECK_PREC, HP_ERROR_FACTOR, HP_ERROR_REL, HP_PREC, SIM_ATOL, SIM_ATOL_CHECK,
                         SIM_ERROR_FACTOR, SIM_ERROR_REL, SIM_RTOL, SIM_RTOL_CHECK)

__all__ = ["Reference", "HighPrecision", "DomainConditions", "domain_error_reason", "Simulator",
           "SimulationError", "entries", "mpf_of", "outside", "inner_box", "h_contains"]

#: Kinds of domain condition: the argument must be >= 0, > 0, != 0, in [-1, 1], or off a tan pole.
KINDS = ("nonneg", "pos", "nonzero", "unit", "tan")
#: |argument| beyond which the fast backend gives up on tan (it cannot locate the poles).
TRIG_ARG_LIMIT = 2.0 ** 20
#: Nesting depth of re-enclosed arguments when a DomainError is traced to an inner one.
MAX_JUSTIFICATION_DEPTH = 8


def entries(expr):
    """The entries of a SymPy scalar or matrix, row-major."""
    if isinstance(expr, sympy.MatrixBase):
        return list(expr)
    if isinstance(expr, sympy.Basic):
        return [expr]
    if isinstance(expr, (int, float)) and not isinstance(expr, bool):   # never text: nothing is parsed
        return [sympy.Float(expr) if isinstance(expr, float) else sympy.Integer(expr)]
    raise TypeError(f"entries: expected a SymPy expression, matrix or number, found {type(expr).__name__}")


def mpf_of(x):
    """The double ``x`` as an exact mpf."""
    return mpmath.mpf(float(x))


def _real(v):
    """``v`` as a finite real mpf, or None (complex with nonzero imaginary part, inf, nan)."""
    if isinstance(v, mpmath.mpc):
        if v.imag != 0:
            return None
        v = v.real
    try:
        v = mpmath.mpf(v)
    except (TypeError, ValueError):
        return None
    return v if mpmath.isfinite(v) else None


@dataclass(frozen=True)
class Reference:
    """A reference value ``value ± error`` (mpf); the true value lies in that interval."""

    value: object
    error: object

    def below(self, bound):
        """True when the value is surely below the float ``bound`` (a clear miss of ``>= bound``)."""
        return self.value + self.error < mpf_of(bound)

    def above(self, bound):
        return self.value - self.error > mpf_of(bound)

    def text(self, digits=20):
        return mpmath.nstr(self.value, digits)


def outside(ref, lo, hi):
    """How a reference misses ``[lo, hi]`` (text), or None when it does not clearly miss."""
    with mpmath.workprec(CHECK_PREC):
        if ref.below(lo):
            return f"{ref.text()} < lower bound {float(lo)!r}"
        if ref.above(hi):
            return f"{ref.text()} > upper bound {float(hi)!r}"
    return None


class HighPrecision:
    """``expr`` over ``variables`` evaluated by mpmath at :data:`HP_PREC` bits at exact double
    points, with an error bar from a second evaluation at :data:`CHECK_PREC` bits.

    ``values(point)`` returns one :class:`Reference` per entry (row-major), or None where the
    entry is not a real number there (complex, infinite, a division by zero).  ``values(x,
    offset=e)`` evaluates at ``x + e`` summed at the working precision (exact for doubles whose
    exponents differ by less than 140).
    """

    def __init__(self, expr, variables):
        self.entries = entries(expr)
        self.variables = tuple(variables)
        self._all = sympy.lambdify(self.variables, self.entries, "mpmath", cse=True)
        self._each = None

    def _raw(self, point, prec, offset=None):
        with mpmath.workprec(prec):
            args = [mpf_of(p) for p in point]
            if offset is not None:
                args = [a + mpf_of(o) for a, o in zip(args, offset)]
            try:
                return [_real(v) for v in self._all(*args)]
            except (ZeroDivisionError, ValueError, OverflowError, TypeError):
                pass
            if self._each is None:
                self._each = [sympy.lambdify(self.variables, e, "mpmath") for e in self.entries]
            out = []
            for fn in self._each:
                try:
                    out.append(_real(fn(*args)))
                except (ZeroDivisionError, ValueError, OverflowError, TypeError):
                    out.append(None)
            return out

    def values(self, point, offset=None):
        """References at ``point`` (doubles), or at ``point + offset`` summed in mpmath."""
        a = self._raw(point, HP_PREC, offset)
        b = self._raw(point, CHECK_PREC, offset)
        out = []
        with mpmath.workprec(CHECK_PREC):
            for va, vb in zip(a, b):
                if va is None or vb is None:
                    out.append(None)
                    continue
                err = HP_ERROR_FACTOR * abs(va - vb) + HP_ERROR_REL * abs(vb) + mpmath.mpf(2) ** -1000
                out.append(Reference(vb, err))
        return out


# ------------------------------------------------------------------------ domain conditions
def _exponent(e):
    if e.is_Rational:
        return sympy.Rational(e)
    if e.is_Float:
        return sympy.Rational(e)
    return None


def node_conditions(node):
    """Domain conditions of one SymPy node: a list of ``(kind, argument)``."""
    if node.is_Pow:
        q = _exponent(node.exp)
        if q is None:
            return [("pos", node.base)] if not node.base.is_positive else []
        if q.q == 1:
            return [("nonzero", node.base)] if q < 0 else []
        return [("nonneg", node.base)] if q > 0 else [("pos", node.base)]
    if isinstance(node, sympy.log):
        return [("pos", node.args[0])]
    if isinstance(node, (sympy.asin, sympy.acos)):
        return [("unit", node.args[0])]
    if isinstance(node, (sympy.tan, sympy.sec)):          # the same poles pi/2 + k pi
        return [("tan", node.args[0])]
    return []


def point_violates(kind, v):
    """Is the 200-bit value ``v`` of an argument outside the domain (None: not real)?"""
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
    return False                 # tan: a double argument is never a pole


def enclosure_violates(kind, lo, hi):
    """Does the enclosure ``[lo, hi]`` of an argument reach outside the domain?"""
    if kind == "nonneg":
        return lo < 0
    if kind == "pos":
        return lo <= 0
    if kind == "nonzero":
        return lo <= 0 <= hi
    if kind == "unit":
        return lo < -1 or hi > 1
    if not (abs(lo) <= TRIG_ARG_LIMIT and abs(hi) <= TRIG_ARG_LIMIT):
        return True
    with mpmath.workprec(120):
        slack = mpmath.mpf("4e-8")
        k = mpmath.ceil((mpf_of(lo) - slack - mpmath.pi / 2) / mpmath.pi)
        return mpmath.pi / 2 + k * mpmath.pi <= mpf_of(hi) + slack


_KIND_TEXT = {"nonneg": "an argument >= 0", "pos": "an argument > 0", "nonzero": "a nonzero argument",
              "unit": "an argument in [-1, 1]", "tan": "an argument away from the poles pi/2 + k pi"}


@dataclass(frozen=True)
class Condition:
    text: str          # the node, as SymPy prints it
    kind: str
    argument: object   # SymPy expression
    derivative: bool   # from the gradient (mean-value form), not from the function itself


class DomainConditions:
    """The domain conditions of every intermediate of ``expr`` (and, with ``derivatives``, of its
    gradient, which the mean-value form evaluates on the whole box)."""

    def __init__(self, expr, variables, derivatives=True):
        self.variables = tuple(variables)
        self.conditions = []
        seen = set()
        primal = entries(expr)
        groups = [(primal, False)]
        if derivatives:
            grads = [sympy.diff(e, v) for e in primal for v in self.variables]
            groups.append(([g for g in grads if g != 0], True))
        for group, is_derivative in groups:
            for entry in group:
                for node in sympy.preorder_traversal(entry):
                    if not isinstance(node, sympy.Basic) or (node, is_derivative) in seen:
                        continue
                    seen.add((node, is_derivative))
                    for kind, arg in node_conditions(node):
                        if arg.free_symbols:
                            self.conditions.append(Condition(str(node), kind, arg, is_derivative))
        self._fns = {}

    def primal(self):
        return [c for c in self.conditions if not c.derivative]

    def _value(self, cond, point):
        fn = self._fns.get(cond.argument)
        if fn is None:
            fn = self._fns[cond.argument] = sympy.lambdify(self.variables, cond.argument, "mpmath")
        with mpmath.workprec(HP_PREC):
            try:
                return _real(fn(*[mpf_of(p) for p in point]))
            except (ZeroDivisionError, ValueError, OverflowError, TypeError):
                return None

    def violations(self, point, derivatives=False):
        """The conditions violated at ``point`` (200 bits): a list of :class:`Condition`."""
        return [c for c in self.conditions
                if (derivatives or not c.derivative) and point_violates(c.kind, self._value(c, point))]

    def describe(self, cond, point):
        v = self._value(cond, point)
        shown = "not a real number" if v is None else mpmath.nstr(v, 17)
        return f"{cond.text} needs {_KIND_TEXT[cond.kind]}, and {cond.argument} = {shown} at {list(map(float, point))}"


def domain_error_reason(err, conditions, lo, hi, backend, form, points=(), depth=0):
    """Why the ``DomainError`` ``err`` raised on the box ``[lo, hi]`` is justified (text), or None.

    Justified means: an intermediate of the expression (of its gradient too, for the forms that
    use it) has an argument that leaves the intermediate's real domain on the box — at one of
    ``points`` (a 200-bit witness), or according to the argument's own enclosure on the box
    (natural form, the same backend; a DomainError there is traced the same way, inward).  When
    the error names a sub-expression (``err.expression``) that is one of the intermediates, only
    that one is considered.
    """
    from ..errors import DomainError
    from ..intervals import interval_function

    with_derivatives = form != "natural"
    pool = [c for c in conditions.conditions if with_derivatives or not c.derivative]
    named = [c for c in pool if isinstance(getattr(err, "expression", None), str) and c.text == err.expression]
    candidates = named or pool
    for c in candidates:
        for p in points:
            if point_violates(c.kind, conditions._value(c, p)):
                return "witness: " + conditions.describe(c, p)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    for c in candidates:
        fn = interval_function(c.argument, conditions.variables)
        try:
            alo, ahi = fn.evaluate(lo, hi, backend=backend, form="natural")
        except DomainError as inner:
            if depth >= MAX_JUSTIFICATION_DEPTH:
                continue
            sub = DomainConditions(c.argument, conditions.variables, derivatives=False)
            why = domain_error_reason(inner, sub, lo, hi, backend, "natural", points, depth + 1)
            if why is not None:
                return f"the argument of {c.text} is itself undefined there ({why})"
            continue
        alo, ahi = float(np.ravel(alo)[0]), float(np.ravel(ahi)[0])
        if enclosure_violates(c.kind, alo, ahi):
            return (f"{c.text} needs {_KIND_TEXT[c.kind]}, and its argument {c.argument} is enclosed in "
                    f"[{alo!r}, {ahi!r}] on the box")
    return None


# ------------------------------------------------------------------------- exact sets
def _enclosure(value):
    from ..reach.model import constant_enclosure
    return constant_enclosure(value)


def _inward(value, up):
    """The double nearest to the exact number ``value`` on the inside: the smallest double
    ``>= value`` (``up``) or the largest ``<= value``; decided by exact SymPy comparison, or the
    library's outward enclosure when SymPy cannot decide."""
    try:
        f = float(sympy.N(value, 40))
        for _ in range(4):
            r = sympy.Rational(f)
            ok = (r >= value) if up else (r <= value)
            if ok is sympy.true or ok is True:
                step = math.nextafter(f, -math.inf if up else math.inf)
                closer = (sympy.Rational(step) >= value) if up else (sympy.Rational(step) <= value)
                if closer is sympy.true or closer is True:
                    f = step
                    continue
                return f
            f = math.nextafter(f, math.inf if up else -math.inf)
    except (TypeError, ValueError):
        pass
    lo, hi = _enclosure(value)
    return hi if up else lo


def inner_box(spec, what="set"):
    """The float box inside an exact box spec (ends rounded inward); SetError if it is empty."""
    lo = np.array([_inward(v, True) for v in spec.lower])
    hi = np.array([_inward(v, False) for v in spec.upper])
    # a degenerate exact coordinate at an irrational value has no double inside it
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        raise SetError(f"{what}: coordinate {int(bad[0]) + 1} has no double inside the exact set "
                       f"[{spec.lower[bad[0]]}, {spec.upper[bad[0]]}]")
    return lo, hi


def h_contains(spec, x):
    """Exact test ``A x <= b`` for floats ``x`` (outward enclosures of irrational entries)."""
    xs = [Fraction(float(v)) for v in x]
    for row, b in zip(spec.A, spec.b):
        lhs = Fraction(0)
        for a, xj in zip(row, xs):
            a_lo, a_hi = _enclosure(a)
            lhs += max(Fraction(a_lo) * xj, Fraction(a_hi) * xj)
        if lhs > Fraction(_enclosure(b)[0]):
            return False
    return True


# --------------------------------------------------------------------------- simulation
class SimulationError(RuntimeError):
    """SciPy could not integrate the plant over the period (the sample is not used)."""


@dataclass(frozen=True)
class Period:
    """One simulated period: the end state and its error estimate (arrays), and the states
    between the samples with theirs (arrays ``(k, n)``)."""

    x: np.ndarray
    error: np.ndarray
    between: np.ndarray
    between_error: np.ndarray


class Simulator:
    """``x' = f(x) + G(x) u + d`` under a held ``u`` and ``d`` (NumPy functions from SymPy),
    integrated by SciPy's DOP853 at ``rtol = 1e-11`` and again at ``rtol = 1e-9``; the difference,
    times ten, plus a relative floor, is the error estimate of every state reported.
    """

    def __init__(self, plant):
        F = plant.f + plant.G * sympy.Matrix(plant.inputs)
        self._F = sympy.lambdify((list(plant.states), list(plant.inputs)), list(F), "numpy")
        self.n = plant.n
        self.tau = float(plant.tau)

    def period(self, x0, u, d=None, dense=0):
        x0 = np.asarray(x0, dtype=float)
        u = [float(v) for v in np.ravel(u)]
        d = np.zeros(self.n) if d is None else np.asarray(d, dtype=float)

        def field(t, x):
            return np.asarray(self._F(list(x), u), dtype=float).ravel() + d

        runs = []
        for rtol, atol in ((SIM_RTOL, SIM_ATOL), (SIM_RTOL_CHECK, SIM_ATOL_CHECK)):
            sol = solve_ivp(field, (0.0, self.tau), x0, method="DOP853", rtol=rtol, atol=atol,
                            dense_output=dense > 0)
            if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
                raise SimulationError(f"DOP853 failed from x0 = {x0.tolist()}, u = {u}: {sol.message}")
            runs.append(sol)
        xa, xb = runs[0].y[:, -1], runs[1].y[:, -1]
        err = SIM_ERROR_FACTOR * np.abs(xa - xb) + SIM_ERROR_REL * (1.0 + np.abs(xa))
        if dense:
            ts = np.linspace(0.0, self.tau, dense + 2)[1:-1]
            ya = runs[0].sol(ts).T
            yb = runs[1].sol(ts).T
            berr = SIM_ERROR_FACTOR * np.abs(ya - yb) + SIM_ERROR_REL * (1.0 + np.abs(ya)) + err
        else:
            ya = berr = np.zeros((0, self.n))
        return Period(x=xa, error=err, between=ya, between_error=berr)
