"""Code emission: SymPy scalars and matrices to a straight-line *tape* of interval operations.

A tape is data, not source code: a list of instructions ``(op, out, a, b)`` over registers,
in topological order, with common subexpressions shared.  Registers ``0 .. n-1`` hold the
variables.  Constants are exact (rationals, ``pi``) and each backend encloses them outwardly
itself.  All backends (:mod:`.fast`, :mod:`.reference`) run the same tape.

Operations: ``const add sub mul div neg recip sqr powi sqrt powr exp log sin cos tan sinh cosh
tanh asin acos atan asinh atanh abs sign``.  ``b`` is the second operand's register for binary
operations, an ``int`` exponent for ``powi``, a ``Fraction`` for ``powr`` and ``const``.

Powers: an integer exponent (also an integer-valued Float, ``x**2.0``) is ``sqr``/``powi``
(with ``recip`` when negative), real everywhere except at ``0**-k``; a half-integer one goes
through ``sqrt``; any other rational (a non-integer Float is its exact binary rational) is
``powr``, defined for a base ``>= 0`` (``> 0`` for a negative exponent); a non-constant
exponent is ``exp(e * log(b))``, defined for ``b > 0`` only.

``labels[r]`` is the SymPy sub-expression whose evaluation produced register ``r`` (the
evaluators name it in a :class:`verifiedrmpc.errors.DomainError`); :func:`describe` turns it
into text.
"""

from dataclasses import dataclass
from fractions import Fraction

import sympy

from ..errors import IntervalError

__all__ = ["Tape", "InstructionList", "compile_tape", "describe", "UNARY_FUNCTIONS", "MAX_TAPE_LENGTH"]

UNARY_FUNCTIONS = {
    sympy.exp: "exp", sympy.log: "log", sympy.sin: "sin", sympy.cos: "cos", sympy.tan: "tan",
    sympy.sinh: "sinh", sympy.cosh: "cosh", sympy.tanh: "tanh", sympy.asin: "asin",
    sympy.acos: "acos", sympy.atan: "atan", sympy.asinh: "asinh", sympy.atanh: "atanh",
    sympy.Abs: "abs", sympy.sign: "sign",
}

MAX_TAPE_LENGTH = 200_000


@dataclass(frozen=True)
class Tape:
    """A compiled straight-line program; ``outputs`` are registers in row-major order of ``shape``.

    ``labels`` has one entry per register: the SymPy sub-expression (or a text) it computes.
    """

    n_vars: int
    code: tuple
    n_registers: int
    outputs: tuple
    shape: tuple
    labels: tuple = ()

    def __len__(self):
        return len(self.code)


def describe(label):
    """Text of a register label (a SymPy expression, a text, ``("derivative of", label)`` or ``None``)."""
    if label is None:
        return "an intermediate"
    if isinstance(label, tuple):
        return f"{label[0]} {describe(label[1])}"
    return str(label)


class InstructionList:
    """A growing list of instructions that reuses identical ones (common subexpressions)."""

    def __init__(self, code, memo, next_register, labels):
        self.code = code
        self.memo = memo
        self.next = next_register
        self.labels = labels
        self.label = None              # label given to the instructions emitted now

    def emit(self, op, a=-1, b=-1):
        key = (op, a, b)
        if key in self.memo:
            return self.memo[key]
        out = self.next
        self.next += 1
        self.code.append((op, out, a, b))
        self.labels.append(self.label)
        self.memo[key] = out
        if len(self.code) > MAX_TAPE_LENGTH:
            raise IntervalError(f"expression too large to compile: more than {MAX_TAPE_LENGTH} operations")
        return out

    def const(self, value):
        return self.emit("const", -1, value)


class _Emitter(InstructionList):
    def __init__(self, variables):
        super().__init__([], {}, len(variables), list(variables))
        self.index = {v: i for i, v in enumerate(variables)}

    def node(self, e, label=None):
        """Register of ``e``; its instructions are labelled ``label`` (default ``e``)."""
        key = ("expr", e)
        if key in self.memo:
            return self.memo[key]
        outer = self.label
        self.label = e if label is None else label
        try:
            reg = self._node(e)
        finally:
            self.label = outer
        self.memo[key] = reg
        return reg

    def _node(self, e):
        if e.is_Symbol:
            if e not in self.index:
                raise IntervalError(f"expression depends on {e}, which is not among the variables "
                                    f"{sorted(map(str, self.index))}")
            return self.index[e]
        if e.is_Rational:
            return self.const(Fraction(int(e.p), int(e.q)))
        if e is sympy.pi:
            return self.const("pi")
        if e is sympy.E:
            return self.emit("exp", self.const(Fraction(1)))
        if isinstance(e, sympy.Float):
            return self.const(_float_fraction(e))
        if e.is_Add:
            args = list(e.args)
            # constants first (SymPy order), then fold left
            acc = self.node(args[0])
            for t in args[1:]:
                acc = self._add_term(acc, t)
            return acc
        if e.is_Mul:
            coeff, rest = e.as_coeff_Mul()
            factors = list(sympy.Mul.make_args(rest))
            acc = self.node(factors[0])
            for fct in factors[1:]:
                acc = self._mul_factor(acc, fct)
            if coeff == -1:
                return self.emit("neg", acc)
            if coeff != 1:
                return self.emit("mul", self.node(coeff), acc)
            return acc
        if e.is_Pow:
            return self._pow(e.base, e.exp)
        for cls, name in UNARY_FUNCTIONS.items():
            if isinstance(e, cls):
                if len(e.args) != 1:
                    break
                return self.emit(name, self.node(e.args[0]))
        raise IntervalError(f"cannot compile {e} ({type(e).__name__}) into an interval evaluator")

    def _add_term(self, acc, t):
        # a + (-1)*y  ->  a - y
        coeff, rest = t.as_coeff_Mul()
        if coeff.is_negative and coeff.is_Rational:
            pos = -t                           # when a new expression, labelled as the term it came from
            return self.emit("sub", acc, self.node(pos, label=None if pos in t.args else t))
        return self.emit("add", acc, self.node(t))

    def _mul_factor(self, acc, fct):
        if fct.is_Pow and fct.exp.is_Rational and fct.exp.is_negative:
            positive = fct.base ** (-fct.exp)
            return self.emit("div", acc, self.node(positive, label=None if positive == fct.base else fct))
        return self.emit("mul", acc, self.node(fct))

    def _pow(self, base, exponent):
        if isinstance(exponent, sympy.Float):
            q = _float_fraction(exponent)
            exponent = sympy.Integer(q.numerator) if q.denominator == 1 else sympy.Rational(q.numerator, q.denominator)
        if exponent.is_Integer:
            k = int(exponent)
            if k == 0:
                return self.const(Fraction(1))
            b = self.node(base)
            mag = abs(k)
            r = b if mag == 1 else (self.emit("sqr", b) if mag == 2 else self.emit("powi", b, mag))
            return self.emit("recip", r) if k < 0 else r
        if exponent.is_Rational:
            p, q = int(exponent.p), int(exponent.q)
            b = self.node(base)
            if q == 2:
                r = self.emit("sqrt", b)
                mag = abs(p)
                if mag == 2:
                    r = self.emit("sqr", r)
                elif mag > 1:
                    r = self.emit("powi", r, mag)
                return self.emit("recip", r) if p < 0 else r
            return self.emit("powr", b, Fraction(p, q))
        # general power b**e = exp(e log b), defined for b > 0; its log carries this label
        log_b = self.emit("log", self.node(base))
        return self.emit("exp", self.emit("mul", self.node(exponent), log_b))


def _float_fraction(e):
    """The exact binary rational of a SymPy Float."""
    p, q = sympy.Rational(e).as_numer_denom()
    return Fraction(int(p), int(q))


def compile_tape(expr, variables):
    """Compile a SymPy scalar, Matrix or sequence over ``variables`` (Symbols) into a Tape.

    A sequence of scalars gives shape ``(k,)``; a sequence of equal-length sequences is a matrix.
    """
    variables = tuple(variables)
    if len(set(variables)) != len(variables):
        raise IntervalError("variables must be distinct symbols")
    if not all(isinstance(v, sympy.Symbol) for v in variables):
        raise IntervalError("variables must be SymPy symbols, found "
                            + ", ".join(sorted({type(v).__name__ for v in variables if not isinstance(v, sympy.Symbol)})))
    shape, entries = _entries(expr)
    em = _Emitter(variables)
    outputs = tuple(em.node(e) for e in entries)
    return Tape(n_vars=len(variables), code=tuple(em.code), n_registers=em.next, outputs=outputs,
                shape=shape, labels=tuple(em.labels))


def _entries(expr):
    """(shape, flat row-major entries) of a scalar, a Matrix or a (nested) sequence."""
    if isinstance(expr, sympy.MatrixBase):
        return tuple(expr.shape), [_as_basic(e) for e in expr]
    if isinstance(expr, sympy.Basic):
        return (), [expr]
    if hasattr(expr, "__len__") and not isinstance(expr, (str, bytes)):
        items = list(expr)
        if items and all(hasattr(r, "__len__") and not isinstance(r, (str, bytes, sympy.Basic)) for r in items):
            rows = [list(r) for r in items]
            if len({len(r) for r in rows}) != 1:
                raise IntervalError(f"expected rows of equal length, found lengths {sorted({len(r) for r in rows})}")
            return (len(rows), len(rows[0])), [_as_basic(e) for r in rows for e in r]
        return (len(items),), [_as_basic(e) for e in items]
    return (), [_as_basic(expr)]


def _as_basic(e):
    if isinstance(e, sympy.Basic):
        if isinstance(e, sympy.MatrixBase):
            raise IntervalError("expected scalar entries, found a nested Matrix")
        return e
    if isinstance(e, (int, Fraction)) and not isinstance(e, bool):
        return sympy.Rational(e)
    if isinstance(e, float):
        return sympy.Float(e)
    raise IntervalError(f"expected a SymPy expression or Matrix, found {type(e).__name__}")
