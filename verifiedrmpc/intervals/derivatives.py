"""Derivative programs: the Jacobian of a tape by forward or reverse (adjoint) mode.

Each instruction's local derivatives are written with the chain rule in terms of the primal
registers, appended to a copy of the tape (common subexpressions shared with the primal, so the
derivative of ``sin`` reuses a ``cos`` the function already computes).  Symbolic differentiation
of nested expressions, by contrast, can grow exponentially.

Derivative values are kept symbolic while that is exact: ``None`` (a structural zero), a
``Fraction`` (an exact constant) or ``(k, r)``, the exact rational ``k`` times register ``r``.
So ``d(2 x^2)/dx`` is ``(4, x)``, and a sign or a constant factor never costs an instruction; the
evaluators apply ``k`` with outward rounding where they use the value.

Forward mode costs about ``n`` times the tape (``n`` variables), reverse mode about ``p`` times
(``p`` outputs); :func:`derivative_tape` builds both and keeps the shorter program (reverse for
a scalar of several variables, whose cost does not grow with ``n``; Griewank and Walther,
*Evaluating Derivatives*, SIAM 2008, ch. 3).

``abs`` differentiates to ``sign`` (a valid enclosure of the generalized gradient: ``abs`` is
Lipschitz and the mean-value inclusion holds with Clarke's gradient); ``sign`` of an argument
that depends on the variables has no derivative and raises :class:`IntervalError`.
"""

from dataclasses import dataclass
from fractions import Fraction

from ..errors import IntervalError
from .tape import InstructionList, Tape

__all__ = ["Derivatives", "derivative_tape", "forward_tape", "reverse_tape"]

_ONE = Fraction(1)
_BINARY = ("add", "sub", "mul", "div")


@dataclass(frozen=True)
class Derivatives:
    """A tape extended by its Jacobian.

    ``tape`` runs the primal instructions (``tape.code[:n_primal]``, the original tape) and then
    the derivative instructions; its outputs are the primal outputs.  ``partials`` has ``p * n``
    entries (row-major, ``d output_i / d x_j``), each ``None``, a ``Fraction`` or ``(k, r)``.
    """

    tape: Tape
    n_primal: int
    partials: tuple
    mode: str

    @property
    def n_derivative_instructions(self):
        return len(self.tape.code) - self.n_primal


class _Builder(InstructionList):
    """Appends instructions to a copy of a tape; symbolic values as in the module docstring."""

    def __init__(self, tape):
        super().__init__(list(tape.code), {(op, a, b): out for op, out, a, b in tape.code},
                         tape.n_registers, list(tape.labels) or [None] * tape.n_registers)
        self.constants = {out: b for op, out, a, b in tape.code if op == "const" and isinstance(b, Fraction)}

    def const(self, value):
        return self.emit("const", -1, Fraction(value))

    def value(self, r):
        """Register ``r`` as a symbolic value (its exact rational when it is one)."""
        c = self.constants.get(r)
        return c if c is not None else (_ONE, r)

    def reg(self, v):
        """A register holding the symbolic value ``v`` (emitting what it needs)."""
        if v is None:
            return self.const(0)
        if isinstance(v, Fraction):
            return self.const(v)
        k, r = v
        if k == 1:
            return r
        if k == -1:
            return self.emit("neg", r)
        return self.emit("mul", self.const(k), r)

    def mul(self, u, v):
        if u is None or v is None:
            return None
        if isinstance(u, Fraction) and isinstance(v, Fraction):
            return u * v or None
        if isinstance(u, Fraction):
            return (u * v[0], v[1]) if u else None
        if isinstance(v, Fraction):
            return (v * u[0], u[1]) if v else None
        return (u[0] * v[0], self.emit("mul", u[1], v[1]))

    def add(self, u, v):
        if u is None:
            return v
        if v is None:
            return u
        if isinstance(u, Fraction) and isinstance(v, Fraction):
            return (u + v) or None
        if isinstance(u, Fraction):
            u, v = v, u
        k, r = u
        if isinstance(v, Fraction):            # k r + c = k (r + c/k)
            return (k, self.emit("add", r, self.const(v / k)))
        k2, r2 = v
        if r2 == r:
            return ((k + k2), r) if k + k2 else None
        if k2 == k:
            return (k, self.emit("add", r, r2))
        if k2 == -k:
            return (k, self.emit("sub", r, r2))
        return (k, self.emit("add", r, self.emit("mul", self.const(k2 / k), r2)))


def _local_partials(bld, op, out, a, b, dep):
    """Symbolic ``(d out/d a, d out/d b)`` of one instruction (``None`` where not needed)."""
    v = bld.value
    if op == "add":
        return _ONE, _ONE
    if op == "sub":
        return _ONE, -_ONE
    if op == "mul":
        return (v(b) if dep[a] else None), (v(a) if dep[b] else None)
    if op == "div":
        q = bld.constants.get(b)
        da = (1 / q if q is not None else (_ONE, bld.emit("recip", b))) if dep[a] else None
        db = (-_ONE, bld.emit("div", out, b)) if dep[b] else None      # d(a/b)/db = -(a/b)/b
        return da, db
    if op == "neg":
        return -_ONE, None
    if op == "recip":
        return (-_ONE, bld.emit("sqr", out)), None
    if op == "sqr":
        return (Fraction(2), a), None
    if op == "powi":
        lower = a if b == 2 else (bld.emit("sqr", a) if b == 3 else bld.emit("powi", a, b - 1))
        return (Fraction(b), lower), None
    if op == "powr":
        return (Fraction(b), bld.emit("powr", a, b - 1)), None
    if op == "sqrt":
        return (Fraction(1, 2), bld.emit("recip", out)), None
    if op == "exp":
        return (_ONE, out), None
    if op == "log":
        return (_ONE, bld.emit("recip", a)), None
    if op == "sin":
        return (_ONE, bld.emit("cos", a)), None
    if op == "cos":
        return (-_ONE, bld.emit("sin", a)), None
    if op == "tan":
        return (_ONE, bld.emit("add", bld.const(1), bld.emit("sqr", out))), None
    if op == "sinh":
        return (_ONE, bld.emit("cosh", a)), None
    if op == "cosh":
        return (_ONE, bld.emit("sinh", a)), None
    if op == "tanh":
        return (_ONE, bld.emit("sub", bld.const(1), bld.emit("sqr", out))), None
    if op in ("asin", "acos"):
        root = bld.emit("sqrt", bld.emit("sub", bld.const(1), bld.emit("sqr", a)))
        return ((_ONE if op == "asin" else -_ONE), bld.emit("recip", root)), None
    if op == "atan":
        return (_ONE, bld.emit("recip", bld.emit("add", bld.const(1), bld.emit("sqr", a)))), None
    if op == "asinh":
        root = bld.emit("sqrt", bld.emit("add", bld.const(1), bld.emit("sqr", a)))
        return (_ONE, bld.emit("recip", root)), None
    if op == "atanh":
        return (_ONE, bld.emit("recip", bld.emit("sub", bld.const(1), bld.emit("sqr", a)))), None
    if op == "abs":
        return (_ONE, bld.emit("sign", a)), None
    if op == "sign":
        raise IntervalError("sign() of a varying argument has no derivative: no mean-value form")
    raise IntervalError(f"no derivative rule for {op!r}")


def _dependence(tape):
    """Per register: does it depend on the variables?"""
    dep = [False] * tape.n_registers
    for i in range(tape.n_vars):
        dep[i] = True
    for op, out, a, b in tape.code:
        if op != "const":
            dep[out] = dep[a] or (op in _BINARY and dep[b])
    return dep


def _partials_of(bld, cache, op, out, a, b, dep):
    key = out
    if key not in cache:
        outer = bld.label
        bld.label = ("derivative of", bld.labels[out])
        try:
            cache[key] = _local_partials(bld, op, out, a, b, dep)
        finally:
            bld.label = outer
    return cache[key]


def forward_tape(tape):
    """Jacobian by forward mode: tangents ``d r / d x_j`` for every register."""
    n = tape.n_vars
    bld = _Builder(tape)
    dep = _dependence(tape)
    tangent = {i: [(_ONE if j == i else None) for j in range(n)] for i in range(n)}
    cache = {}
    none = [None] * n
    for op, out, a, b in tape.code:
        if op == "const" or not dep[out]:
            continue
        ta = tangent.get(a, none)
        tb = tangent.get(b, none) if op in _BINARY else none
        da, db = _partials_of(bld, cache, op, out, a, b, dep)
        bld.label = ("derivative of", bld.labels[out])
        tangent[out] = [bld.add(bld.mul(ta[j], da), bld.mul(tb[j], db)) for j in range(n)]
        bld.label = None
    partials = tuple(t for r in tape.outputs for t in tangent.get(r, none))
    return _finish(bld, tape, partials, "forward")


def reverse_tape(tape):
    """Jacobian by reverse mode: one adjoint sweep per output."""
    n = tape.n_vars
    bld = _Builder(tape)
    dep = _dependence(tape)
    cache = {}
    partials = []
    for o in tape.outputs:
        if not dep[o]:
            partials.extend([None] * n)
            continue
        adjoint = {o: _ONE}
        for op, out, a, b in reversed(tape.code):
            w = adjoint.get(out)
            if w is None or op == "const":
                continue
            da, db = _partials_of(bld, cache, op, out, a, b, dep)
            bld.label = ("derivative of", bld.labels[out])
            if dep[a]:
                adjoint[a] = bld.add(adjoint.get(a), bld.mul(w, da))
            if op in _BINARY and dep[b]:
                adjoint[b] = bld.add(adjoint.get(b), bld.mul(w, db))
            bld.label = None
        partials.extend(adjoint.get(j) for j in range(n))
    return _finish(bld, tape, tuple(partials), "reverse")


def _finish(bld, tape, partials, mode):
    code = tuple(bld.code)
    full = Tape(n_vars=tape.n_vars, code=code, n_registers=bld.next, outputs=tape.outputs,
                shape=tape.shape, labels=tuple(bld.labels))
    return Derivatives(tape=full, n_primal=len(tape.code), partials=partials, mode=mode)


def derivative_tape(tape, mode="auto"):
    """The tape with its Jacobian; ``mode`` ``"forward"``, ``"reverse"`` or ``"auto"`` (shorter)."""
    if mode == "forward":
        return forward_tape(tape)
    if mode == "reverse":
        return reverse_tape(tape)
    if mode != "auto":
        raise IntervalError(f"unknown derivative mode {mode!r}: expected auto, forward or reverse")
    rev = reverse_tape(tape)
    fwd = forward_tape(tape)
    return fwd if fwd.n_derivative_instructions < rev.n_derivative_instructions else rev
