"""Compiled one-box programs: the one-box operations of :mod:`.fast`, compiled with Numba.

The online controller evaluates small programs (the vector field, the Taylor polynomial of the
flow, ``M``, the Hessians) thousands of times per second on one box each; interpreted in Python,
most of that time is spent on the interpreter.  This module runs the *same* programs with the
*same* operations, transcribed statement for statement from the one-box operations of
:mod:`.fast` (``s_*`` and the fused ``f_*``) and from the mean-value reduction of
:mod:`.evaluator`, and compiled by Numba (no ``fastmath``: IEEE 754 binary64, round to nearest,
no contraction of ``a * b + c`` into a fused multiply-add).  Every bound is therefore the very
double the Python operation returns: the test-suite checks bit-for-bit equality against the
Python programs on random boxes of every embedded plant, and the soundness tests of the
evaluators run through this path.  The transcendental functions are the C library's, as
``math``'s are (the same assumption, see :mod:`.fast`).

Only the usual case is compiled.  Whenever the Python program would do something other than
return a result -- an operation may leave its domain (it raises :class:`~.fast.OutsideDomain`,
or the derivative of the mean-value form is undefined), a product of ``0`` and an infinity, a
box with an infinite side -- the kernel reports it and the caller runs the Python program, which
then does exactly what it always does.  Operations outside :data:`KERNEL_OPS` (``log``, ``tan``,
the inverse and hyperbolic functions, ``powr``, ``abs``, ``sign``) are not compiled: a program
that uses one runs in Python.

The kernel is used when Numba can be imported and the environment variable
``VERIFIEDRMPC_KERNEL`` is not ``0``; the compiled machine code is cached on disk by Numba.
"""

import math
import os

import numpy as np

from . import fast
from .rounding import INF, MAXF, PI_LO

try:                                   # pragma: no cover - exercised by the installation
    import numba
except ImportError:                    # pragma: no cover
    numba = None

__all__ = ["ENABLED", "KERNEL_OPS", "OK", "FALLBACK", "pack_natural", "pack_mean_value", "run_natural",
           "run_mean_value", "natural_program", "mean_value_program"]

#: Whether compiled programs are used (Numba importable, ``VERIFIEDRMPC_KERNEL`` not ``0``).
ENABLED = numba is not None and os.environ.get("VERIFIEDRMPC_KERNEL", "1") != "0"

OK = 0
FALLBACK = 1                           # the Python program must run (domain, 0 * inf, infinite side)

KERNEL_OPS = {"add": 0, "sub": 1, "mul": 2, "div": 3, "neg": 4, "recip": 5, "sqr": 6, "powi": 7,
              "sqrt": 8, "exp": 9, "sin": 10, "cos": 11}

NINF = -INF
_RD = fast._RD
_RU = fast._RU
ABS_MARGIN = fast.ABS_MARGIN
TRIG_ARG_LIMIT = fast.TRIG_ARG_LIMIT
FUZZ = fast.FUZZ
_HALF_PI = fast._HALF_PI


def _jit(fn):
    return numba.njit(cache=True, fastmath=False, nogil=True)(fn) if numba is not None else fn


# ---------------------------------------------------------------------------- operations
# Each returns (lo, hi, ok); ok False: the Python operation would raise or go through NaN.

if numba is not None:
    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def _bits(typingctx, x):
        """The IEEE 754 bit pattern of a double, as an int64 (an LLVM bitcast)."""
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(_types.int64))
        return _types.int64(_types.float64), codegen

    @_intrinsic
    def _double(typingctx, x):
        """The double with the bit pattern ``x`` (an LLVM bitcast)."""
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(_types.float64))
        return _types.float64(_types.int64), codegen
else:                                  # pragma: no cover - the kernel is off without Numba
    def _bits(x):
        return int(np.float64(x).view(np.int64))

    def _double(b):
        return float(np.int64(b).view(np.float64))


@_jit
def _up(x):
    """``nextafter(x, +inf)`` by the bit pattern (the doubles of one sign are ordered as their
    patterns): the same double as ``math.nextafter``, checked by the test-suite."""
    if x != x or x == INF:
        return x
    if x == 0.0:
        return 5e-324
    b = _bits(x)
    return _double(b + 1 if x > 0.0 else b - 1)


@_jit
def _dn(x):
    """``nextafter(x, -inf)`` by the bit pattern."""
    if x != x or x == NINF:
        return x
    if x == 0.0:
        return -5e-324
    b = _bits(x)
    return _double(b - 1 if x > 0.0 else b + 1)


@_jit
def k_add(al, ah, bl, bh):
    lo = al + bl
    hi = ah + bh
    if lo != 0.0 and al != 0.0 and bl != 0.0:
        lo = _dn(lo)
    if hi != 0.0 and ah != 0.0 and bh != 0.0:
        hi = _up(hi)
    return lo, hi


@_jit
def k_sub(al, ah, bl, bh):
    lo = al - bh
    hi = ah - bl
    if lo != 0.0 and al != 0.0 and bh != 0.0:
        lo = _dn(lo)
    if hi != 0.0 and ah != 0.0 and bl != 0.0:
        hi = _up(hi)
    return lo, hi


@_jit
def k_mul(al, ah, bl, bh):
    """fast._mul; ok False where it would go through _mul_nan (0 * inf)."""
    if al >= 0.0:
        if bl >= 0.0:
            lo = al * bl
            hi = ah * bh
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return (_dn(lo) if lo > 0.0 else 0.0), _up(hi), True
        if bh <= 0.0:
            lo = ah * bl
            hi = al * bh
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return _dn(lo), (_up(hi) if hi < 0.0 else 0.0), True
        lo = ah * bl
        hi = ah * bh
    elif ah <= 0.0:
        if bl >= 0.0:
            lo = al * bh
            hi = ah * bl
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return _dn(lo), (_up(hi) if hi < 0.0 else 0.0), True
        if bh <= 0.0:
            lo = ah * bh
            hi = al * bl
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return (_dn(lo) if lo > 0.0 else 0.0), _up(hi), True
        lo = al * bh
        hi = al * bl
    elif bl >= 0.0:
        lo = al * bh
        hi = ah * bh
    elif bh <= 0.0:
        lo = ah * bl
        hi = al * bl
    else:
        lo = al * bh
        t = ah * bl
        if t < lo:
            lo = t
        hi = al * bl
        t = ah * bh
        if t > hi:
            hi = t
    if lo != lo or hi != hi:
        return 0.0, 0.0, False
    return _dn(lo), _up(hi), True


@_jit
def k_div_nonzero(al, ah, bl, bh):
    """fast._div (a divisor without 0)."""
    if bl > 0.0:
        if al >= 0.0:
            lo = al / bh
            return (_dn(lo) if lo > 0.0 else 0.0), _up(ah / bl)
        if ah <= 0.0:
            hi = ah / bh
            return _dn(al / bl), (_up(hi) if hi < 0.0 else 0.0)
        return _dn(al / bl), _up(ah / bl)
    if al >= 0.0:
        hi = al / bl
        return _dn(ah / bh), (_up(hi) if hi < 0.0 else 0.0)
    if ah <= 0.0:
        lo = ah / bl
        return (_dn(lo) if lo > 0.0 else 0.0), _up(al / bh)
    return _dn(ah / bh), _up(al / bh)


@_jit
def k_recip(al, ah):
    """fast.s_recip; ok False where it raises."""
    if al <= 0.0 <= ah:
        return 0.0, 0.0, False
    lo = 1.0 / ah
    hi = 1.0 / al
    if al > 0.0:
        return (_dn(lo) if lo > 0.0 else 0.0), _up(hi), True
    return _dn(lo), (_up(hi) if hi < 0.0 else 0.0), True


@_jit
def k_sqr(al, ah):
    if al >= 0.0:
        lo = _dn(al * al)
        return (lo if lo > 0.0 else 0.0), _up(ah * ah)
    if ah <= 0.0:
        lo = _dn(ah * ah)
        return (lo if lo > 0.0 else 0.0), _up(al * al)
    m = ah if ah > -al else -al
    return 0.0, _up(m * m)


@_jit
def _pow_up(x, n):
    result = 1.0
    while True:
        if n & 1:
            result = _up(result * x)
        n >>= 1
        if n == 0:
            return result
        x = _up(x * x)


@_jit
def _pow_dn(x, n):
    result = 1.0
    while True:
        if n & 1:
            result = _dn(result * x)
            if result < 0.0:
                result = 0.0
        n >>= 1
        if n == 0:
            return result
        x = _dn(x * x)
        if x < 0.0:
            x = 0.0


@_jit
def k_powi(al, ah, n):
    if n % 2 == 0:
        if al >= 0.0:
            return _pow_dn(al, n), _pow_up(ah, n)
        if ah <= 0.0:
            return _pow_dn(-ah, n), _pow_up(-al, n)
        return 0.0, _pow_up(ah if ah > -al else -al, n)
    lo = _pow_dn(al, n) if al >= 0.0 else -_pow_up(-al, n)
    hi = _pow_up(ah, n) if ah >= 0.0 else -_pow_dn(-ah, n)
    return lo, hi


@_jit
def k_sqrt(al, ah):
    """fast.s_sqrt for al >= 0 (the caller checks)."""
    lo = _dn(math.sqrt(al))
    return (lo if lo > 0.0 else 0.0), _up(math.sqrt(ah))


@_jit
def _exp_lo(x):
    if x == 0.0:
        return 1.0
    y = math.exp(x)
    if y == INF:                       # math.exp raises OverflowError there
        return MAXF
    lo = _dn((y * _RD) - ABS_MARGIN)
    return lo if lo > 0.0 else 0.0


@_jit
def _exp_hi(x):
    if x == 0.0:
        return 1.0
    y = math.exp(x)
    if y == INF:
        return INF
    return _up((y * _RU) + ABS_MARGIN)


@_jit
def _odd(k):
    return k % 2.0 != 0.0


@_jit
def k_sin(al, ah):
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0
    y1 = math.sin(al)
    y2 = math.sin(ah)
    if y1 <= y2:
        lo = _dn((y1 * _RD if y1 >= 0.0 else y1 * _RU) - ABS_MARGIN) if al != 0.0 else 0.0
        hi = _up((y2 * _RU if y2 >= 0.0 else y2 * _RD) + ABS_MARGIN) if ah != 0.0 else 0.0
    else:
        lo = _dn((y2 * _RD if y2 >= 0.0 else y2 * _RU) - ABS_MARGIN) if ah != 0.0 else 0.0
        hi = _up((y1 * _RU if y1 >= 0.0 else y1 * _RD) + ABS_MARGIN) if al != 0.0 else 0.0
    k_lo = np.ceil((al - _HALF_PI) / PI_LO - FUZZ)
    k_hi = np.floor((ah - _HALF_PI) / PI_LO + FUZZ)
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0
        if not _odd(k_lo):
            return (lo if lo > -1.0 else -1.0), 1.0
        return -1.0, (hi if hi < 1.0 else 1.0)
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0)


@_jit
def k_cos(al, ah):
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0
    y1 = math.cos(al)
    y2 = math.cos(ah)
    if y1 > y2:
        y1, y2 = y2, y1
    lo = _dn((y1 * _RD if y1 >= 0.0 else y1 * _RU) - ABS_MARGIN)
    hi = _up((y2 * _RU if y2 >= 0.0 else y2 * _RD) + ABS_MARGIN)
    k_lo = np.ceil(al / PI_LO - FUZZ)
    k_hi = np.floor(ah / PI_LO + FUZZ)
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0
        if not _odd(k_lo):
            return (lo if lo > -1.0 else -1.0), 1.0
        return -1.0, (hi if hi < 1.0 else 1.0)
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0)


@_jit
def _trig_centre(y, cl, ch):
    """The centre part of fast.f_sin / f_cos: one libm value y at cl, Lipschitz bound 1."""
    w = ch - cl
    if w != 0.0:
        w = _up(w)
    if y >= 0.0:
        return _dn(y * _RD - ABS_MARGIN - w), _up(y * _RU + ABS_MARGIN + w)
    return _dn(y * _RU - ABS_MARGIN - w), _up(y * _RD + ABS_MARGIN + w)


@_jit
def box_step(op, param, al, ah, bl, bh):
    """One one-box operation (fast.BOX_OPS): (lo, hi, ok)."""
    if op == 0:
        lo, hi = k_add(al, ah, bl, bh)
        return lo, hi, True
    if op == 1:
        lo, hi = k_sub(al, ah, bl, bh)
        return lo, hi, True
    if op == 2:
        return k_mul(al, ah, bl, bh)
    if op == 3:
        if bl <= 0.0 <= bh:
            return 0.0, 0.0, False
        lo, hi = k_div_nonzero(al, ah, bl, bh)
        return lo, hi, True
    if op == 4:
        return -ah, -al, True
    if op == 5:
        return k_recip(al, ah)
    if op == 6:
        lo, hi = k_sqr(al, ah)
        return lo, hi, True
    if op == 7:
        lo, hi = k_powi(al, ah, param)
        return lo, hi, True
    if op == 8:
        if al < 0.0:
            return 0.0, 0.0, False
        lo, hi = k_sqrt(al, ah)
        return lo, hi, True
    if op == 9:
        return _exp_lo(al), _exp_hi(ah), True
    if op == 10:
        lo, hi = k_sin(al, ah)
        return lo, hi, True
    lo, hi = k_cos(al, ah)
    return lo, hi, True


@_jit
def fused_step(op, param, al, ah, acl, ach, bl, bh, bcl, bch):
    """One fused operation (fast.FUSED_OPS): (lo, hi, clo, chi, ok)."""
    if op == 0:                                        # f_add: the centre part always stepped
        lo, hi = k_add(al, ah, bl, bh)
        return lo, hi, _dn(acl + bcl), _up(ach + bch), True
    if op == 1:
        lo, hi = k_sub(al, ah, bl, bh)
        return lo, hi, _dn(acl - bch), _up(ach - bcl), True
    if op == 4:
        return -ah, -al, -ach, -acl, True
    if op == 2:                                        # f_mul
        lo, hi, ok = k_mul(al, ah, bl, bh)
        if not ok:
            return 0.0, 0.0, 0.0, 0.0, False
        if acl >= 0.0 and bcl >= 0.0:
            cl = acl * bcl
            cl = _dn(cl) if cl > 0.0 else 0.0
            ch = _up(ach * bch)
        elif ach <= 0.0 and bch <= 0.0:
            cl = ach * bch
            cl = _dn(cl) if cl > 0.0 else 0.0
            ch = _up(acl * bcl)
        elif acl >= 0.0 and bch <= 0.0:
            cl = _dn(ach * bcl)
            ch = acl * bch
            ch = _up(ch) if ch < 0.0 else 0.0
        elif ach <= 0.0 and bcl >= 0.0:
            cl = _dn(acl * bch)
            ch = ach * bcl
            ch = _up(ch) if ch < 0.0 else 0.0
        else:
            cl, ch, ok = k_mul(acl, ach, bcl, bch)
            return lo, hi, cl, ch, ok
        if cl != cl or ch != ch:
            return 0.0, 0.0, 0.0, 0.0, False
        return lo, hi, cl, ch, True
    if op == 6:                                        # f_sqr
        lo, hi = k_sqr(al, ah)
        cl, ch = k_sqr(acl, ach)
        return lo, hi, cl, ch, True
    if op == 10 or op == 11:                           # f_sin, f_cos
        if -TRIG_ARG_LIMIT <= acl and ach <= TRIG_ARG_LIMIT:
            y = math.sin(acl) if op == 10 else math.cos(acl)
            cl, ch = _trig_centre(y, acl, ach)
        else:
            cl = -1.0
            ch = 1.0
        if op == 10:
            lo, hi = k_sin(al, ah)
        else:
            lo, hi = k_cos(al, ah)
        return lo, hi, cl, ch, True
    if op == 3:                                        # f_div
        if bl <= 0.0 <= bh:
            return 0.0, 0.0, 0.0, 0.0, False
        lo, hi = k_div_nonzero(al, ah, bl, bh)
        if bcl < bl:
            bcl = bl
        if bch > bh:
            bch = bh
        cl, ch = k_div_nonzero(acl, ach, bcl, bch)
        return lo, hi, cl, ch, True
    if op == 8:                                        # f_sqrt
        if al < 0.0:
            return 0.0, 0.0, 0.0, 0.0, False
        if acl < al:
            acl = al
        if ach > ah:
            ach = ah
        lo = _dn(math.sqrt(al))
        c = _dn(math.sqrt(acl))
        return (lo if lo > 0.0 else 0.0), _up(math.sqrt(ah)), (c if c > 0.0 else 0.0), _up(math.sqrt(ach)), True
    if op == 9:
        return _exp_lo(al), _exp_hi(ah), _exp_lo(acl), _exp_hi(ach), True
    if op == 5:                                        # recip: fast._fuse with a domain
        lo, hi, ok = k_recip(al, ah)
        if not ok:
            return 0.0, 0.0, 0.0, 0.0, False
        cl, ch, ok = k_recip(acl if acl > al else al, ach if ach < ah else ah)
        return lo, hi, cl, ch, ok
    # op == 7, powi: fast._fuse without a domain
    lo, hi = k_powi(al, ah, param)
    cl, ch = k_powi(acl, ach, param)
    return lo, hi, cl, ch, True


# ------------------------------------------------------------------------------ programs
@_jit
def run_natural(code, tlo, thi, outputs, lo, hi):
    """evaluator._BoxProgram.run: (status, out_lo, out_hi)."""
    RL = tlo.copy()
    RH = thi.copy()
    n = lo.shape[0]
    for j in range(n):
        RL[j] = lo[j]
        RH[j] = hi[j]
    p = outputs.shape[0]
    out_lo = np.empty(p)
    out_hi = np.empty(p)
    for s in range(code.shape[0]):
        op = code[s, 0]
        out = code[s, 1]
        a = code[s, 2]
        b = code[s, 3]
        rl, rh, ok = box_step(op, code[s, 4], RL[a], RH[a], RL[b], RH[b])
        if not ok:
            return FALLBACK, out_lo, out_hi
        RL[out] = rl
        RH[out] = rh
    for i in range(p):
        out_lo[i] = RL[outputs[i]]
        out_hi[i] = RH[outputs[i]]
    return OK, out_lo, out_hi


@_jit
def run_mean_value(code, n_fused, tmpl, outputs, plan, cover, terms, term_k, lo, hi):
    """evaluator._MeanValueBox.run (natural ∩ mean-value form): (status, out_lo, out_hi)."""
    RL = tmpl[0].copy()
    RH = tmpl[1].copy()
    CL = tmpl[2].copy()
    CH = tmpl[3].copy()
    n = lo.shape[0]
    rad = np.empty(n)
    p = outputs.shape[0]
    out_lo = np.empty(p)
    out_hi = np.empty(p)
    for j in range(n):
        l = lo[j]
        h = hi[j]
        c = l + 0.5 * (h - l)
        if c - c != 0.0 or c != c:        # an infinite side: the Python program takes the natural form
            return FALLBACK, out_lo, out_hi
        d = c - l
        e = h - c
        RL[j] = l
        RH[j] = h
        CL[j] = c
        CH[j] = c
        rad[j] = d if d > e else e
    for s in range(code.shape[0]):
        op = code[s, 0]
        out = code[s, 1]
        a = code[s, 2]
        b = code[s, 3]
        if s < n_fused:
            rl, rh, cl, ch, ok = fused_step(op, code[s, 4], RL[a], RH[a], CL[a], CH[a], RL[b], RH[b], CL[b], CH[b])
            if not ok:
                return FALLBACK, out_lo, out_hi
            CL[out] = cl
            CH[out] = ch
        else:
            rl, rh, ok = box_step(op, code[s, 4], RL[a], RH[a], RL[b], RH[b])
            if not ok:
                return FALLBACK, out_lo, out_hi
        RL[out] = rl
        RH[out] = rh
    for i in range(p):
        out_lo[i] = RL[outputs[i]]
        out_hi[i] = RH[outputs[i]]
    for q in range(plan.shape[0]):
        i = plan[q, 0]
        r = plan[q, 1]
        S = 0.0
        for t in range(plan[q, 2], plan[q, 3]):
            kind = terms[t, 0]
            d = rad[terms[t, 1]]
            if kind == 3:                                  # constant partial
                S += term_k[t] * d
                continue
            g = terms[t, 2]
            m = RH[g]
            if -RL[g] > m:
                m = -RL[g]
            if kind == 0:
                S += m * d
            elif kind == 1:
                S += m * d * term_k[t]
            else:
                g2 = terms[t, 3]
                e = RH[g2]
                if -RL[g2] > e:
                    e = -RL[g2]
                S += _up(_up(m * e) * d) * term_k[t]
        if S != 0.0:
            S = _up(S * cover[q, 0] + cover[q, 1])
            cl = _dn(CL[r] - S)
            ch = _up(CH[r] + S)
        else:
            cl = CL[r]
            ch = CH[r]
        if cl > RL[r]:
            out_lo[i] = cl
        if ch < RH[r]:
            out_hi[i] = ch
    return OK, out_lo, out_hi


# ------------------------------------------------------------------------------- packing
def _code_rows(tape, steps):
    """``(k, 5)`` int64 rows ``(opcode, out, a, b, param)``, or None if an op is not compiled."""
    n = tape.n_vars
    rows = []
    for _, out, a, b in steps:
        op, _, _, param = tape.code[out - n]
        code = KERNEL_OPS.get(op)
        if code is None:
            return None
        rows.append((code, out, a, b, int(param) if op == "powi" else 0))
    return np.array(rows, dtype=np.int64).reshape(-1, 5)


def pack_natural(tape, template, steps):
    """Arrays of a one-box natural program (see evaluator._BoxProgram), or None."""
    if not ENABLED:
        return None
    code = _code_rows(tape, steps)
    if code is None:
        return None
    tlo = np.full(tape.n_registers, np.nan)
    thi = np.full(tape.n_registers, np.nan)
    for r, v in enumerate(template):
        if v is not None:
            tlo[r], thi[r] = v[0], v[1]
    return code, tlo, thi, np.array(tape.outputs, dtype=np.int64)


def pack_mean_value(tape, template, steps, n_fused, plan):
    """Arrays of a one-box mean-value program (see evaluator._MeanValueBox), or None."""
    if not ENABLED:
        return None
    code = _code_rows(tape, steps)
    if code is None:
        return None
    tmpl = np.full((4, tape.n_registers), np.nan)
    for r, v in enumerate(template):
        if v is not None:
            tmpl[:, r] = v[:4]
    rows, covers, terms, ks = [], [], [], []
    for i, r, cover, unit, scaled, prod, const in plan:
        start = len(terms)
        for j, g in unit:
            terms.append((0, j, g, 0))
            ks.append(1.0)
        for j, k, g in scaled:
            terms.append((1, j, g, 0))
            ks.append(k)
        for j, k, a, b in prod:
            terms.append((2, j, a, b))
            ks.append(k)
        for j, m in const:
            terms.append((3, j, 0, 0))
            ks.append(m)
        rows.append((i, r, start, len(terms)))
        covers.append(cover)
    return (code, int(n_fused), tmpl, np.array(tape.outputs, dtype=np.int64),
            np.array(rows, dtype=np.int64).reshape(-1, 4), np.array(covers, dtype=float).reshape(-1, 2),
            np.array(terms, dtype=np.int64).reshape(-1, 4), np.array(ks, dtype=float))


def natural_program(packed, lo, hi):
    """Run a packed natural program on float lists: ``(lo, hi)`` lists, or None (run the Python one)."""
    status, a, b = run_natural(*packed, np.array(lo, dtype=float), np.array(hi, dtype=float))
    if status != OK:
        return None
    return a.tolist(), b.tolist()


def mean_value_program(packed, lo, hi):
    """Run a packed mean-value program on float lists: ``(lo, hi)`` lists, or None."""
    status, a, b = run_mean_value(*packed, np.array(lo, dtype=float), np.array(hi, dtype=float))
    if status != OK:
        return None
    return a.tolist(), b.tolist()


@_jit
def run_natural_rows(code, tlo, thi, outputs, lo, hi):
    """:func:`run_natural` on every row of ``lo``, ``hi``: (status per row, out_lo, out_hi)."""
    k = lo.shape[0]
    p = outputs.shape[0]
    status = np.empty(k, dtype=np.int64)
    out_lo = np.empty((k, p))
    out_hi = np.empty((k, p))
    for s in range(k):
        st, a, b = run_natural(code, tlo, thi, outputs, lo[s], hi[s])
        status[s] = st
        out_lo[s] = a
        out_hi[s] = b
    return status, out_lo, out_hi


@_jit
def run_mean_value_rows(code, n_fused, tmpl, outputs, plan, cover, terms, term_k, lo, hi):
    """:func:`run_mean_value` on every row of ``lo``, ``hi``: (status per row, out_lo, out_hi)."""
    k = lo.shape[0]
    p = outputs.shape[0]
    status = np.empty(k, dtype=np.int64)
    out_lo = np.empty((k, p))
    out_hi = np.empty((k, p))
    for s in range(k):
        st, a, b = run_mean_value(code, n_fused, tmpl, outputs, plan, cover, terms, term_k, lo[s], hi[s])
        status[s] = st
        out_lo[s] = a
        out_hi[s] = b
    return status, out_lo, out_hi


def program_rows(packed, lo, hi):
    """A packed program (natural or mean-value) on the rows of 2-D float arrays: ``(status,
    out_lo, out_hi)``; rows whose status is not :data:`OK` must be run by the Python program."""
    lo = np.ascontiguousarray(lo, dtype=float)
    hi = np.ascontiguousarray(hi, dtype=float)
    if len(packed) == 4:
        return run_natural_rows(*packed, lo, hi)
    return run_mean_value_rows(*packed, lo, hi)
