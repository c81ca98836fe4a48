"""The programs an :class:`~.evaluator.IntervalFunction` runs: a tape's instructions, constants
folded, bound to the operations of one backend.

* :class:`BoxProgram` -- the natural form on one box (the one-box operations of :mod:`.fast`,
  or the compiled program of :mod:`.kernel`, which gives the same doubles);
* :class:`MeanValueBoxProgram` -- natural and mean-value forms on one box in one fused pass;
* :class:`BatchProgram` -- a tape on ``k`` boxes at once (the batch operations of :mod:`.batch`);
* :class:`ReferenceProgram` -- a tape on the reference backend (``mpmath.iv``, :mod:`.reference`).

An operation that may leave its domain raises :class:`~.domains.OutsideDomain`; the programs turn
it into :class:`verifiedrmpc.errors.DomainError` naming the sub-expression.
"""

import numpy as np
import sympy

from ..errors import DimensionError, DomainError
from . import fast, kernel
from .domains import OutsideDomain
from .reference import IV, lower, ref_const, ref_op, upper
from .rounding import INF, fraction_magnitude_up, mpf_down, mpf_up, step
from .tape import describe

__all__ = ["BoxProgram", "MeanValueBoxProgram", "BatchProgram", "ReferenceProgram"]

NINF = -INF
_OP_TEXT = {"div": "division", "recip": "the reciprocal 1/x", "powr": "the fractional power",
            "log": "log", "sqrt": "sqrt", "tan": "tan", "asin": "asin", "acos": "acos", "atanh": "atanh"}


def _binary(op):
    return fast.ARITY.get(op) == 2


def _fold(tape, make, const, apply, needed_extra=()):
    """Fold the constant instructions of ``tape``; return (values, steps).

    ``make(op, param)`` gives an operation, ``const(value)`` a constant's value, ``apply(fn,
    x, y)`` applies an operation to folded values.  An instruction on constants that leaves its
    domain is not folded: it stays a step, so that it raises (with its label) when run.
    Steps are ``(fn, out, a, b, binary)``; ``values`` holds the constants the steps and outputs
    read.
    """
    values = {}
    steps = []
    for op, out, a, b in tape.code:
        if op == "const":
            values[out] = const(b)
            continue
        binary = _binary(op)
        fn = make(op, None if binary else b)
        if a in values and (not binary or b in values):
            try:
                values[out] = apply(fn, values[a], values[b] if binary else None)
                continue
            except OutsideDomain:
                pass
        steps.append((fn, out, a, b if binary else a, binary))
    needed = {s[2] for s in steps} | {s[3] for s in steps} | set(tape.outputs) | set(needed_extra)
    return {r: v for r, v in values.items() if r in needed}, steps


def _apply_box(fn, x, y):
    return fn(x, y)


def _apply_batch(fn, x, y):
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        return fn(*x, *y) if y is not None else fn(*x)


def _apply_ref(fn, x, y):
    return fn(x, y) if y is not None else fn(x)


def _split(tape, steps, n_primal):
    """(primal steps, derivative steps): the steps of the first ``n_primal`` instructions, the rest."""
    if n_primal is None:
        return tuple(steps), ()
    primal_regs = {out for _, out, _, _ in tape.code[:n_primal]}
    return (tuple(s for s in steps if s[1] in primal_regs), tuple(s for s in steps if s[1] not in primal_regs))


def _domain_error(tape, out, exc, argument, lo, hi, index=None, count=None):
    """The DomainError for instruction ``out`` that raised ``exc``."""
    instr = {o: (op, a, b) for op, o, a, b in tape.code}[out]
    op, a, b = instr
    operand = b if exc.operand == 1 else a
    label = tape.labels[out] if tape.labels else None
    text = describe(label)
    arg = describe(tape.labels[operand] if tape.labels else None)
    hint = ""
    if op == "log" and isinstance(label, sympy.Pow) and not label.exp.is_number:
        hint = " (a power with a non-constant exponent is exp(exponent*log(base)), real for base > 0 only)"
    lo = [float(v) for v in lo]
    hi = [float(v) for v in hi]
    where = f"box lower={lo}, upper={hi}"
    if index is not None and count > 1:
        where = f"box {index} (of {count}): lower={lo}, upper={hi}"
    msg = (f"{text} may leave its real domain on the box: {_OP_TEXT.get(op, op)} needs "
           f"{exc.requirement}{hint}, and {arg} encloses to [{argument[0]!r}, {argument[1]!r}] ({where})")
    err = DomainError(msg, expression=text, box=(lo, hi))
    err.operation = op
    err.argument = (float(argument[0]), float(argument[1]))
    err.box_index = index
    return err


class _OneBox:
    """:meth:`run`: the program compiled (:mod:`.kernel`, the same doubles) when there is one and
    it returns, else interpreted (``run_python``)."""

    compiled = None                       # kernel.natural_program or kernel.mean_value_program

    def run(self, lo, hi):
        n = self.n
        if len(lo) != n or len(hi) != n:
            raise DimensionError(f"expected a box of dimension {n}, got {len(lo)} and {len(hi)} coordinates")
        if self.kernel is not None:
            out = self.compiled(self.kernel, lo, hi)
            if out is not None:
                return out
        return self.run_python(lo, hi)


class BoxProgram(_OneBox):
    """A tape on one box: registers are tuples ``(lo, hi)``; ``R[out] = fn(R[a], R[b])``."""

    compiled = staticmethod(kernel.natural_program)

    def __init__(self, tape):
        self.tape = tape
        values, steps = _fold(tape, fast.box_op, fast.const_enclosure, _apply_box)
        self.template = [None] * tape.n_registers
        for r, v in values.items():
            self.template[r] = v
        self.steps = tuple((fn, out, a, b) for fn, out, a, b, _ in steps)
        self.n = tape.n_vars
        self.outputs = tape.outputs
        self.kernel = kernel.pack_natural(tape, self.template, self.steps)

    def run_python(self, lo, hi):
        """The program interpreted (what :meth:`run` does without the compiled kernel)."""
        n = self.n
        R = self.template.copy()
        for j in range(n):
            R[j] = (lo[j], hi[j])
        try:
            for fn, out, a, b in self.steps:
                R[out] = fn(R[a], R[b])
        except OutsideDomain as exc:
            x = R[b] if exc.operand == 1 else R[a]
            raise _domain_error(self.tape, out, exc, (x[0], x[1]), lo, hi) from None
        return [R[r][0] for r in self.outputs], [R[r][1] for r in self.outputs]


class MeanValueBoxProgram(_OneBox):
    """Natural and mean-value forms on one box in one pass.

    The primal instructions run fused (box and centre values, :data:`.fast.FUSED_OPS`), then
    the derivative instructions on the box; per output, the mean-value form is
    ``f(c) + [-S, S]`` with ``S`` an upper bound of ``sum_j |k_j| |g_j(X)| r_j``.
    """

    compiled = staticmethod(kernel.mean_value_program)

    def __init__(self, derivs, natural):
        tape = derivs.tape
        self.tape = tape
        self.natural = natural
        self.n = n = tape.n_vars
        p = len(tape.outputs)
        partials = derivs.partials
        # A partial k * r whose r is a product computed for it alone needs only |r| = |a| |b|:
        # the reduction takes the product of magnitudes and the instruction is dropped.
        uses = {}
        for op, out, a, b in tape.code:
            if op != "const":
                for x in ((a, b) if _binary(op) else (a,)):
                    uses[x] = uses.get(x, 0) + 1
        for r in tape.outputs:
            uses[r] = uses.get(r, 0) + 1
        for v in partials:
            if isinstance(v, tuple):
                uses[v[1]] = uses.get(v[1], 0) + 1
        partial_regs = {v[1] for v in partials if isinstance(v, tuple)}
        products = {}
        for op, out, a, b in tape.code[derivs.n_primal:]:
            if op == "mul" and out in partial_regs and uses.get(out) == 1:
                products[out] = (a, b)
        extra = [x for v in partials if isinstance(v, tuple)
                 for x in (products[v[1]] if v[1] in products else (v[1],))]
        values, steps = _fold(tape, fast.box_op, fast.const_enclosure, _apply_box, needed_extra=extra)
        primal_regs = {out for _, out, _, _ in tape.code[:derivs.n_primal]}
        self.template = [None] * tape.n_registers
        for r, v in values.items():
            self.template[r] = (v[0], v[1], v[0], v[1])
        primal, deriv = [], []
        for fn, out, a, b, binary in steps:
            if out in primal_regs:
                op, _, _, param = tape.code[out - n]
                primal.append((fast.fused_op(op, None if binary else param), out, a, b))
            elif out not in products:
                deriv.append((fn, out, a, b))
        self.steps = tuple(primal) + tuple(deriv)
        self.derivative_registers = frozenset(out for _, out, _, _ in deriv)
        # per output with partials: (index, register, rounding cover, unit terms (j, g),
        # scaled terms (j, |k|, g), product terms (j, |k|, a, b), constant terms (j, |c|));
        # outputs without partials keep the natural value
        plan = []
        for i in range(p):
            unit, scaled, prod, const = [], [], [], []
            kmax = 1.0
            for j in range(n):
                v = partials[i * n + j]
                if v is None:
                    continue                   # structurally zero partial derivative
                if isinstance(v, tuple):
                    k = fraction_magnitude_up(v[0])
                    kmax = max(kmax, k)
                    if v[1] in products:
                        prod.append((j, k) + products[v[1]])
                    elif k == 1.0:
                        unit.append((j, v[1]))
                    else:
                        scaled.append((j, k, v[1]))
                else:
                    const.append((j, fraction_magnitude_up(v)))
                    kmax = max(kmax, const[-1][1])
            t = len(unit) + len(scaled) + len(prod) + len(const)
            if t:
                # per term at most 3 roundings to nearest (the radius, times rad, times k; the
                # products of product terms are stepped up), then t - 1 additions, all of
                # non-negative numbers: the computed sum is at least the true one times
                # (1 - u)^(t + 2) (u = 2^-53), less what underflows (< 2^-1074 per rounding,
                # times at most kmax after it); ``cover`` also covers its own multiplication
                cover = (1.0 + (t + 6) * 2.0 ** -52, t * 4 * (kmax + 1.0) * 2.0 ** -1074)
                plan.append((i, tape.outputs[i], cover, tuple(unit), tuple(scaled), tuple(prod), tuple(const)))
        self.plan = tuple(plan)
        self.outputs = tape.outputs
        self.kernel = kernel.pack_mean_value(tape, self.template, self.steps, len(primal), self.plan)

    def run_python(self, lo, hi):
        """The program interpreted (what :meth:`run` does without the compiled kernel)."""
        n = self.n
        R = self.template.copy()
        for j in range(n):
            l = lo[j]
            h = hi[j]
            c = l + 0.5 * (h - l)          # in [l, h] for finite l <= h
            if c - c:                      # an infinite side (NaN): no centre, natural form only
                return self.natural.run(lo, hi)
            d = c - l                      # the radius about c (rounded to nearest; see the cover)
            e = h - c
            R[j] = (l, h, c, c, d if d > e else e)
        try:
            for fn, out, a, b in self.steps:          # the primal (fused) steps, then the derivative
                R[out] = fn(R[a], R[b])
        except OutsideDomain as exc:
            if out in self.derivative_registers:       # the derivative is not defined on the whole box
                return [R[r][0] for r in self.outputs], [R[r][1] for r in self.outputs]
            x = R[b] if exc.operand == 1 else R[a]
            raise _domain_error(self.tape, out, exc, (x[0], x[1]), lo, hi) from None
        out_lo = [R[r][0] for r in self.outputs]
        out_hi = [R[r][1] for r in self.outputs]
        _step = step
        for i, r, cover, unit, scaled, prod, const in self.plan:
            # S = sum_j |k_j| |g_j(X)| rad_j, rad_j = max(c_j - lo_j, hi_j - c_j), summed in
            # round-to-nearest and then scaled up by ``cover`` (see __init__)
            S = 0.0
            for j, g in unit:
                d = R[j][4]
                x = R[g]
                m = x[1]
                if -x[0] > m:
                    m = -x[0]
                S += m * d
            if scaled:
                for j, k, g in scaled:
                    d = R[j][4]
                    x = R[g]
                    m = x[1]
                    if -x[0] > m:
                        m = -x[0]
                    S += m * d * k
            if prod:
                for j, k, a, b in prod:
                    d = R[j][4]
                    x = R[a]
                    m = x[1]
                    if -x[0] > m:
                        m = -x[0]
                    x = R[b]
                    e = x[1]
                    if -x[0] > e:
                        e = -x[0]
                    # stepped: an underflow of |a| |b| must not be amplified by rad and k unseen
                    S += _step(_step(m * e, INF) * d, INF) * k
            if const:
                for j, m in const:
                    d = R[j][4]
                    S += m * d
            x = R[r]
            if S:
                S = _step(S * cover[0] + cover[1], INF)
                cl = _step(x[2] - S, NINF)
                ch = _step(x[3] + S, INF)
            else:
                cl = x[2]
                ch = x[3]
            if cl > x[0]:                  # NaN (0 * inf in S) keeps the natural bound
                out_lo[i] = cl
            if ch < x[1]:
                out_hi[i] = ch
        return out_lo, out_hi


class BatchProgram:
    """A tape on a batch of boxes: registers are NumPy arrays (lower and upper lists)."""

    def __init__(self, tape, needed_extra=(), split=None):
        self.tape = tape
        values, steps = _fold(tape, fast.batch_op, fast.const_enclosure, _apply_batch, needed_extra)
        self.values = values
        self.n = tape.n_vars
        self.outputs = tape.outputs
        self.primal, self.deriv = _split(tape, steps, split)

    def registers(self, lo, hi):
        L = [None] * self.tape.n_registers
        H = [None] * self.tape.n_registers
        for i in range(self.n):
            L[i] = lo[:, i]
            H[i] = hi[:, i]
        for r, (cl, ch) in self.values.items():
            L[r] = cl
            H[r] = ch
        return L, H

    def run(self, L, H, lo, hi, steps=None):
        """Run ``steps`` (default: the primal ones); raise DomainError naming the first box."""
        steps = self.primal if steps is None else steps
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            try:
                for fn, out, a, b, binary in steps:
                    if binary:
                        L[out], H[out] = fn(L[a], H[a], L[b], H[b])
                    else:
                        L[out], H[out] = fn(L[a], H[a])
            except OutsideDomain as exc:
                k = lo.shape[0]
                bad = np.broadcast_to(exc.mask, (k,))
                i = int(np.argmax(bad))
                x = b if exc.operand == 1 else a
                arg = (_at(L[x], i), _at(H[x], i))
                raise _domain_error(self.tape, out, exc, arg, lo[i], hi[i], index=i, count=k) from None

    def run_masked(self, L, H, k, steps=None):
        """Run ``steps`` on the boxes where they are defined; returns their indices.

        The register arrays are filtered in place to the surviving boxes.
        """
        steps = self.primal if steps is None else steps
        alive = np.arange(k)
        i = 0
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            while i < len(steps):
                fn, out, a, b, binary = steps[i]
                try:
                    if binary:
                        L[out], H[out] = fn(L[a], H[a], L[b], H[b])
                    else:
                        L[out], H[out] = fn(L[a], H[a])
                except OutsideDomain as exc:
                    keep = ~np.broadcast_to(exc.mask, (alive.size,))
                    for r in range(len(L)):
                        v = L[r]
                        if isinstance(v, np.ndarray) and v.ndim == 1:
                            L[r] = v[keep]
                            H[r] = H[r][keep]
                    alive = alive[keep]
                    if not alive.size:
                        return alive
                    continue                   # the same step, on the surviving boxes
                i += 1
        return alive

    def outputs_of(self, L, H, k):
        out_lo = np.empty((k, len(self.outputs)))
        out_hi = np.empty((k, len(self.outputs)))
        for j, r in enumerate(self.outputs):
            out_lo[:, j] = L[r]
            out_hi[:, j] = H[r]
        return out_lo, out_hi


def _at(v, i):
    v = np.asarray(v, dtype=float)
    return float(v) if v.ndim == 0 else float(v[i])


class ReferenceProgram:
    """A tape on one box with the reference backend (``ivmpf`` registers)."""

    def __init__(self, tape, needed_extra=(), split=None):
        self.tape = tape
        values, steps = _fold(tape, ref_op, ref_const, _apply_ref, needed_extra)
        self.values = values
        self.n = tape.n_vars
        self.outputs = tape.outputs
        self.primal, self.deriv = _split(tape, steps, split)

    def registers(self, lo, hi):
        V = [None] * self.tape.n_registers
        for i in range(self.n):
            V[i] = IV.mpf([lo[i], hi[i]])
        for r, c in self.values.items():
            V[r] = c
        return V

    def run(self, V, lo, hi, steps=None, raising=True, index=None, count=None):
        """Run the steps; on a domain violation raise DomainError (``raising``) or return False."""
        steps = self.primal if steps is None else steps
        try:
            for fn, out, a, b, binary in steps:
                V[out] = fn(V[a], V[b]) if binary else fn(V[a])
        except OutsideDomain as exc:
            if not raising:
                return False
            x = V[b] if exc.operand == 1 else V[a]
            arg = (mpf_down(lower(x)), mpf_up(upper(x)))
            raise _domain_error(self.tape, out, exc, arg, lo, hi, index=index, count=count) from None
        return True
