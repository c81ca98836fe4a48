"""Fast interval backend: binary64 intervals, vectorized over boxes (NumPy) or on one box (floats).

What its rigor rests on
-----------------------
1. IEEE 754 binary64 arithmetic in round-to-nearest for ``+ - * /`` and ``sqrt`` (correctly
   rounded: the computed value is within half an ulp of the true one).  Every such result is
   stepped one ulp outward with :mod:`.rounding`, which bounds the true value; a bound that is
   exact is kept (a sum with a zero operand or a zero result, the zero product or quotient of
   same-signed operands, a lower bound 0 of a square or a square root).  Integer powers are repeated multiplications, each stepped outward
   (never ``pow``).
2. For the transcendental functions (``exp log sin cos tan sinh cosh tanh asin acos atan asinh
   atanh``) from NumPy (batch) and ``math`` (one box): the assumption that the computed value
   ``y`` of ``f(x)`` at a double ``x`` satisfies ``|y - f(x)| <= 2^-50 |f(x)| + 2^-1072``, i.e.
   4 ulp in the normal range and 4 subnormal ulps below it (glibc's tables of measured
   maximal errors list a few ulp at most for these, NumPy's SIMD kernels promise 4 ulp; a
   subnormal result cannot be accurate relatively, hence the absolute part), for
   ``|x| <= 2^20`` for the trigonometric ones (wider arguments give ``[-1, 1]``; ``tan``
   raises).  Each such value is widened to
   ``y (1 -/+ 2^-48) -/+ 2^-1070`` and then stepped outward: four times the assumed error, both
   the relative part (:data:`REL_MARGIN`) and the absolute one (:data:`ABS_MARGIN`, 16
   subnormal ulps).  At the exact points where the value is known without libm (``f(0) = 0``
   for the odd functions, ``exp(0) = 1``, ``log(1) = acos(1) = 0``) that value is used.  The
   test-suite checks the assumption against 200-bit mpmath values (hypothesis, including
   arguments next to extrema, asymptotes and in the subnormal range).
3. Constants are enclosed exactly: rationals by the two doubles around them, ``pi`` by
   ``[math.pi, nextafter(math.pi, inf)]``.
4. Monotonicity and the positions of extrema: ``sin`` has its extrema at ``pi/2 + k pi``,
   ``cos`` at ``k pi``, ``tan`` its poles at ``pi/2 + k pi``; whether an interval may contain
   one is decided with a fuzz of ``1e-8`` in units of ``pi`` (far larger than the rounding
   error of the float test for ``|x| <= 2^20``), and "may contain" counts as "contains".
5. The centre values of the mean-value form (the ``fused`` one-box operations, which evaluate
   an instruction on the box and at the box's centre in one call) use, for ``sin`` and ``cos``
   on their tiny centre intervals, the Lipschitz bound ``|sin' |, |cos' | <= 1`` around one
   widened libm value instead of the extremum search.

Domains (IEEE 1788 decorations, reduced to "defined on the whole box or not")
---------------------------------------------------------------------------
An enclosure is returned only when every operation is defined on the whole of its argument
enclosure; otherwise the operation raises :class:`OutsideDomain`, which the evaluator turns into
:class:`verifiedrmpc.errors.DomainError` naming the sub-expression.  Nothing is silently
dropped (no set semantics).  Domains: ``sqrt`` needs ``x >= 0``; ``log`` ``x > 0``;
division and ``1/x`` a divisor without ``0``; ``tan`` an argument that cannot reach a pole
(and ``|x| <= 2^20``); ``asin``, ``acos`` ``[-1, 1]``; ``atanh`` ``(-1, 1)``; ``x**(p/q)``
(``powr``) ``x >= 0``, or ``x > 0`` when ``p/q < 0``.  The check is on the computed argument
enclosure, so a box whose argument only touches a domain boundary through overestimation also
raises: "may leave the domain" is reported, never decided in favour of the caller.  Results
beyond the double range saturate (``[MAXF, inf]``); NaN never appears in a result.

Operation families
------------------
``BATCH_OPS``: ``(al, ah[, bl, bh | param]) -> (lo, hi)`` on NumPy arrays (one entry per box);
``BOX_OPS``: ``(a, b) -> (lo, hi)`` on tuples ``a = (lo, hi, ...)`` (``b`` unused by unary
operations; parameters are bound by :func:`box_op`); ``FUSED_OPS``: ``(a, b) -> (lo, hi, clo,
chi)`` on tuples holding the box value and the centre value.
"""

import math

import numpy as np

from .rounding import (HALF_PI_HI, INF, MAXF, PI_HI, PI_LO, down_array, fraction_enclosure, step,
                       sum_down_array, sum_up_array, up_array)

__all__ = ["OutsideDomain", "BATCH_OPS", "BOX_OPS", "FUSED_OPS", "ARITY", "DOMAIN_OPS", "box_op",
           "fused_op", "batch_op", "const_enclosure", "REL_MARGIN", "ABS_MARGIN", "TRIG_ARG_LIMIT"]

NINF = -INF
REL_MARGIN = 2.0 ** -48          # relative widening of transcendental values (4x the assumed 2^-50)
ABS_MARGIN = 2.0 ** -1070        # absolute widening (4x the assumed 2^-1072 = 4 subnormal ulps)
TRIG_ARG_LIMIT = 2.0 ** 20
FUZZ = 1e-8                      # in units of pi, for "may contain an extremum/pole"
_RD = 1.0 - REL_MARGIN           # exact doubles
_RU = 1.0 + REL_MARGIN
_HALF_PI = math.pi / 2


class OutsideDomain(Exception):
    """An operation's argument enclosure may leave its real domain.

    ``requirement`` says what the operation needs (``"an argument >= 0"``), ``operand`` which
    operand is meant (0, or 1 for a divisor), ``mask`` the boxes concerned in a batch (a boolean
    array, or ``None`` on one box).
    """

    def __init__(self, requirement, operand=0, mask=None):
        super().__init__(requirement)
        self.requirement = requirement
        self.operand = operand
        self.mask = mask


NEEDS = {
    "sqrt": "an argument >= 0", "log": "an argument > 0", "div": "a divisor that cannot be 0",
    "recip": "an argument that cannot be 0",
    "tan": "an argument that cannot reach a pole pi/2 + k*pi (and |argument| <= 2^20)",
    "asin": "an argument in [-1, 1]", "acos": "an argument in [-1, 1]",
    "atanh": "an argument in (-1, 1)", "powr+": "a base >= 0", "powr-": "a base > 0",
}
DOMAIN_OPS = frozenset(("sqrt", "log", "div", "recip", "tan", "asin", "acos", "atanh", "powr"))


# ============================================================================ NumPy (batch)
_dn = down_array
_upa = up_array


def _raise_if(bad, requirement, operand=0):
    if np.any(bad):
        raise OutsideDomain(requirement, operand, np.asarray(bad))


def _wdn(y):
    """Lower end of a transcendental value widened by the module's margins."""
    return _dn(np.where(y >= 0, y * _RD, y * _RU) - ABS_MARGIN)


def _wup(y):
    return _upa(np.where(y >= 0, y * _RU, y * _RD) + ABS_MARGIN)


def b_add(al, ah, bl, bh):
    return sum_down_array(al + bl, al, bl), sum_up_array(ah + bh, ah, bh)


def b_sub(al, ah, bl, bh):
    return sum_down_array(al - bh, al, bh), sum_up_array(ah - bl, ah, bl)


def _sign_known(al, ah, bl, bh):
    """Masks: the product (or quotient) is >= 0 / <= 0 on the whole box."""
    a0 = (al == 0) & (ah == 0)
    b0 = (bl == 0) & (bh == 0)
    nonneg = ((al >= 0) & (bl >= 0)) | ((ah <= 0) & (bh <= 0)) | a0 | b0
    nonpos = ((al >= 0) & (bh <= 0)) | ((ah <= 0) & (bl >= 0)) | a0 | b0
    return nonneg, nonpos


def _round_signed(lo, hi, nonneg, nonpos):
    lo = _dn(lo)
    hi = _upa(hi)
    return np.where(nonneg & (lo < 0), 0.0, lo), np.where(nonpos & (hi > 0), 0.0, hi)


def b_mul(al, ah, bl, bh):
    p1 = al * bl
    p2 = al * bh
    p3 = ah * bl
    p4 = ah * bh
    # fmin/fmax skip the NaN of 0*inf, which is the right convention for intervals; all four
    # are NaN only for [0, 0] * [-inf, inf], whose product is 0
    lo = np.fmin(np.fmin(p1, p2), np.fmin(p3, p4))
    hi = np.fmax(np.fmax(p1, p2), np.fmax(p3, p4))
    if np.isnan(lo).any():
        lo = np.where(np.isnan(lo), 0.0, lo)
        hi = np.where(np.isnan(hi), 0.0, hi)
    return _round_signed(lo, hi, *_sign_known(al, ah, bl, bh))


def b_div(al, ah, bl, bh):
    _raise_if((bl <= 0) & (bh >= 0), NEEDS["div"], 1)
    with np.errstate(invalid="ignore"):
        q1 = al / bl
        q2 = al / bh
        q3 = ah / bl
        q4 = ah / bh
    # inf/inf (NaN) is skipped by fmin/fmax; at most two of the four can be NaN
    lo = np.fmin(np.fmin(q1, q2), np.fmin(q3, q4))
    hi = np.fmax(np.fmax(q1, q2), np.fmax(q3, q4))
    return _round_signed(lo, hi, *_sign_known(al, ah, bl, bh))


def b_neg(al, ah):
    return -ah, -al


def b_recip(al, ah):
    try:
        return b_div(1.0, 1.0, al, ah)
    except OutsideDomain as exc:
        raise OutsideDomain(NEEDS["recip"], 0, exc.mask) from None


def _mag(al, ah):
    """Interval of |x|."""
    pos = al >= 0
    neg = ah <= 0
    mlo = np.where(pos, al, np.where(neg, -ah, 0.0))
    mhi = np.maximum(np.abs(al), np.abs(ah))
    return mlo, mhi


def b_sqr(al, ah):
    mlo, mhi = _mag(al, ah)
    return np.maximum(_dn(mlo * mlo), 0.0), _upa(mhi * mhi)


def _pow_up(x, n):
    """Upper bound of x**n for x >= 0 by repeated multiplication rounded up."""
    result = np.ones_like(x)
    base = x
    while True:
        if n & 1:
            result = _upa(result * base)
        n >>= 1
        if not n:
            return result
        base = _upa(base * base)


def _pow_dn(x, n):
    result = np.ones_like(x)
    base = x
    while True:
        if n & 1:
            result = np.maximum(_dn(result * base), 0.0)
        n >>= 1
        if not n:
            return result
        base = np.maximum(_dn(base * base), 0.0)


def b_powi(al, ah, n):
    al = np.asarray(al, dtype=float)
    ah = np.asarray(ah, dtype=float)
    if n % 2 == 0:
        mlo, mhi = _mag(al, ah)
        return _pow_dn(mlo, n), _pow_up(mhi, n)
    lo = np.where(al >= 0, _pow_dn(np.abs(al), n), -_pow_up(np.abs(al), n))
    hi = np.where(ah >= 0, _pow_up(np.abs(ah), n), -_pow_dn(np.abs(ah), n))
    return lo, hi


def b_sqrt(al, ah):
    _raise_if(al < 0, NEEDS["sqrt"])
    return np.maximum(_dn(np.sqrt(al)), 0.0), _upa(np.sqrt(ah))


def b_exp(al, ah):
    with np.errstate(over="ignore"):
        lo = np.where(al == 0, 1.0, np.maximum(_wdn(np.exp(al)), 0.0))
        hi = np.where(ah == 0, 1.0, _wup(np.exp(ah)))
    return lo, hi


def _log_ends(al, ah):
    """Widened log at the ends of a positive interval (log(1) = 0 exactly)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(al == 1, 0.0, _wdn(np.log(al)))
        hi = np.where(ah == 1, 0.0, _wup(np.log(ah)))
    return lo, hi


def b_log(al, ah):
    _raise_if(al <= 0, NEEDS["log"])
    return _log_ends(al, ah)


def _crit(lo, hi, offset):
    """Integer range [k_lo, k_hi] of critical points offset + k*pi that may lie in [lo, hi]."""
    with np.errstate(invalid="ignore"):
        k_lo = np.ceil((lo - offset) / PI_LO - FUZZ)
        k_hi = np.floor((hi - offset) / PI_LO + FUZZ)
    return k_lo, k_hi


def _in_trig_range(al, ah):
    return (np.abs(al) <= TRIG_ARG_LIMIT) & (np.abs(ah) <= TRIG_ARG_LIMIT)


def _ends(fn, al, ah, exact_zero):
    """Widened values at both ends; with exact_zero, f(0) = 0 is used at an end that is 0."""
    with np.errstate(invalid="ignore", over="ignore"):
        y1 = fn(al)
        y2 = fn(ah)
    l1, h1, l2, h2 = _wdn(y1), _wup(y1), _wdn(y2), _wup(y2)
    if exact_zero:
        z1 = al == 0
        z2 = ah == 0
        l1, h1 = np.where(z1, 0.0, l1), np.where(z1, 0.0, h1)
        l2, h2 = np.where(z2, 0.0, l2), np.where(z2, 0.0, h2)
    return l1, h1, l2, h2


def _periodic(al, ah, fn, offset, exact_zero):
    """sin (offset pi/2) and cos (offset 0): extrema at offset + k pi, maxima at even k."""
    l1, h1, l2, h2 = _ends(fn, np.where(_in_trig_range(al, ah), al, 0.0),
                           np.where(_in_trig_range(al, ah), ah, 0.0), exact_zero)
    lo = np.fmin(l1, l2)
    hi = np.fmax(h1, h2)
    k_lo, k_hi = _crit(al, ah, offset)
    has = k_hi >= k_lo
    both = (k_hi - k_lo) >= 1
    even = np.remainder(k_lo, 2.0) == 0
    has_max = has & (both | even)
    has_min = has & (both | ~even)
    wide = ~(_in_trig_range(al, ah) & (ah - al < 6.0))
    hi = np.where(has_max | wide, 1.0, np.minimum(hi, 1.0))
    lo = np.where(has_min | wide, -1.0, np.maximum(lo, -1.0))
    return lo, hi


def b_sin(al, ah):
    return _periodic(al, ah, np.sin, _HALF_PI, True)


def b_cos(al, ah):
    return _periodic(al, ah, np.cos, 0.0, False)


def b_tan(al, ah):
    k_lo, k_hi = _crit(al, ah, _HALF_PI)
    _raise_if((k_hi >= k_lo) | ~_in_trig_range(al, ah), NEEDS["tan"])
    l1, _, _, h2 = _ends(np.tan, al, ah, True)
    return l1, h2


def _monotone(fn, lo_clip=NINF, hi_clip=INF, exact_zero=True):
    def op(al, ah):
        l1, _, _, h2 = _ends(fn, al, ah, exact_zero)
        return np.maximum(l1, lo_clip), np.minimum(h2, hi_clip)
    return op


b_sinh = _monotone(np.sinh)
b_tanh = _monotone(np.tanh, -1.0, 1.0)
b_atan = _monotone(np.arctan, -HALF_PI_HI, HALF_PI_HI)
b_asinh = _monotone(np.arcsinh)
_b_atanh = _monotone(np.arctanh)
_b_asin = _monotone(np.arcsin, -HALF_PI_HI, HALF_PI_HI)


def b_atanh(al, ah):
    _raise_if((al <= -1) | (ah >= 1), NEEDS["atanh"])
    return _b_atanh(al, ah)


def b_cosh(al, ah):
    mlo, mhi = _mag(al, ah)
    with np.errstate(over="ignore"):
        return np.maximum(_wdn(np.cosh(mlo)), 1.0), _wup(np.cosh(mhi))


def b_asin(al, ah):
    _raise_if((al < -1) | (ah > 1), NEEDS["asin"])
    return _b_asin(al, ah)


def b_acos(al, ah):
    _raise_if((al < -1) | (ah > 1), NEEDS["acos"])
    lo = np.where(ah == 1, 0.0, np.maximum(_wdn(np.arccos(ah)), 0.0))
    hi = np.minimum(_wup(np.arccos(al)), PI_HI)
    return lo, hi


def b_abs(al, ah):
    return _mag(al, ah)


def b_sign(al, ah):
    return np.sign(al), np.sign(ah)


def b_powr(al, ah, r):
    """x**r = exp(r log x) for a non-integer rational r; x >= 0 (x > 0 when r < 0), 0**r = 0."""
    _raise_if(al < 0 if r > 0 else al <= 0, NEEDS["powr+" if r > 0 else "powr-"])
    with np.errstate(divide="ignore"):
        ll, lh = _log_ends(np.asarray(al, dtype=float), np.asarray(ah, dtype=float))
    ll = np.where(al == 0, NINF, ll)          # log 0 = -inf: exp(r * -inf) = 0 for r > 0
    lh = np.where(ah == 0, NINF, lh)
    cl, ch = fraction_enclosure(r)
    ml, mh = b_mul(cl, ch, ll, lh)
    return b_exp(ml, mh)


BATCH_OPS = {
    "add": b_add, "sub": b_sub, "mul": b_mul, "div": b_div, "neg": b_neg, "recip": b_recip,
    "sqr": b_sqr, "powi": b_powi, "powr": b_powr, "sqrt": b_sqrt, "exp": b_exp, "log": b_log,
    "sin": b_sin, "cos": b_cos, "tan": b_tan, "sinh": b_sinh, "cosh": b_cosh, "tanh": b_tanh,
    "asin": b_asin, "acos": b_acos, "atan": b_atan, "asinh": b_asinh, "atanh": b_atanh,
    "abs": b_abs, "sign": b_sign,
}

ARITY = {op: 2 for op in ("add", "sub", "mul", "div")}
ARITY.update({op: "param" for op in ("powi", "powr")})


def batch_op(op, param=None):
    """The batch operation ``op`` as ``(al, ah, bl, bh)`` or ``(al, ah)`` (parameter bound)."""
    fn = BATCH_OPS[op]
    if ARITY.get(op) == "param":
        return lambda al, ah: fn(al, ah, param)
    return fn


# ======================================================================== floats (one box)
# The same operations on Python floats and tuples, written out for latency: the online
# controller and the reach layer call them one box at a time.
_step = step
_sin = math.sin
_cos = math.cos
_exp = math.exp
_log = math.log
_sqrt = math.sqrt
_ceil = math.ceil
_floor = math.floor


def _wlo(y):
    return _step((y * _RD if y >= 0.0 else y * _RU) - ABS_MARGIN, NINF)


def _whi(y):
    return _step((y * _RU if y >= 0.0 else y * _RD) + ABS_MARGIN, INF)


def s_add(a, b):
    # exact (no step) when the result or an operand is 0: rounding.sum_down / sum_up, inline
    al = a[0]
    bl = b[0]
    ah = a[1]
    bh = b[1]
    lo = al + bl
    hi = ah + bh
    return (_step(lo, NINF) if lo and al and bl else lo), (_step(hi, INF) if hi and ah and bh else hi)


def s_sub(a, b):
    al = a[0]
    bh = b[1]
    ah = a[1]
    bl = b[0]
    lo = al - bh
    hi = ah - bl
    return (_step(lo, NINF) if lo and al and bh else lo), (_step(hi, INF) if hi and ah and bl else hi)


def s_neg(a, b=None):
    return -a[1], -a[0]


def _mul(al, ah, bl, bh):
    """[al, ah] * [bl, bh] by sign cases, rounded outward (exact zeros of known sign kept)."""
    if al >= 0.0:
        if bl >= 0.0:                       # both >= 0: product >= 0
            lo = al * bl
            hi = ah * bh
            if lo != lo or hi != hi:
                return _mul_nan(al, ah, bl, bh)
            return (_step(lo, NINF) if lo > 0.0 else 0.0), _step(hi, INF)
        if bh <= 0.0:                       # a >= 0, b <= 0: product <= 0
            lo = ah * bl
            hi = al * bh
            if lo != lo or hi != hi:
                return _mul_nan(al, ah, bl, bh)
            return _step(lo, NINF), (_step(hi, INF) if hi < 0.0 else 0.0)
        lo = ah * bl
        hi = ah * bh
    elif ah <= 0.0:
        if bl >= 0.0:                       # a <= 0, b >= 0: product <= 0
            lo = al * bh
            hi = ah * bl
            if lo != lo or hi != hi:
                return _mul_nan(al, ah, bl, bh)
            return _step(lo, NINF), (_step(hi, INF) if hi < 0.0 else 0.0)
        if bh <= 0.0:                       # both <= 0: product >= 0
            lo = ah * bh
            hi = al * bl
            if lo != lo or hi != hi:
                return _mul_nan(al, ah, bl, bh)
            return (_step(lo, NINF) if lo > 0.0 else 0.0), _step(hi, INF)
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
    if lo != lo or hi != hi:                # 0 * inf
        return _mul_nan(al, ah, bl, bh)
    return _step(lo, NINF), _step(hi, INF)


def _mul_nan(al, ah, bl, bh):
    """The rare products with 0 * inf, through the NumPy version's conventions."""
    with np.errstate(invalid="ignore"):
        lo, hi = b_mul(np.float64(al), np.float64(ah), np.float64(bl), np.float64(bh))
    return float(lo), float(hi)


def s_mul(a, b):
    return _mul(a[0], a[1], b[0], b[1])


def _div(al, ah, bl, bh):
    """[al, ah] / [bl, bh] for a divisor without 0, by sign cases."""
    if bl > 0.0:
        if al >= 0.0:                       # quotient >= 0
            lo = al / bh
            return (_step(lo, NINF) if lo > 0.0 else 0.0), _step(ah / bl, INF)
        if ah <= 0.0:                       # quotient <= 0
            hi = ah / bh
            return _step(al / bl, NINF), (_step(hi, INF) if hi < 0.0 else 0.0)
        return _step(al / bl, NINF), _step(ah / bl, INF)
    if al >= 0.0:                           # b < 0: quotient <= 0
        hi = al / bl
        return _step(ah / bh, NINF), (_step(hi, INF) if hi < 0.0 else 0.0)
    if ah <= 0.0:                           # quotient >= 0
        lo = ah / bl
        return (_step(lo, NINF) if lo > 0.0 else 0.0), _step(al / bh, INF)
    return _step(ah / bh, NINF), _step(al / bh, INF)


def s_div(a, b):
    bl = b[0]
    bh = b[1]
    if bl <= 0.0 <= bh:
        raise OutsideDomain(NEEDS["div"], 1)
    return _div(a[0], a[1], bl, bh)


def s_recip(a, b=None):
    al = a[0]
    ah = a[1]
    if al <= 0.0 <= ah:
        raise OutsideDomain(NEEDS["recip"])
    # 1/x is decreasing on each sign; 1/inf = 0 is a bound of known sign
    lo = 1.0 / ah
    hi = 1.0 / al
    if al > 0.0:
        return (_step(lo, NINF) if lo > 0.0 else 0.0), _step(hi, INF)
    return _step(lo, NINF), (_step(hi, INF) if hi < 0.0 else 0.0)


def s_sqr(a, b=None):
    al = a[0]
    ah = a[1]
    if al >= 0.0:
        lo = _step(al * al, NINF)
        return (lo if lo > 0.0 else 0.0), _step(ah * ah, INF)
    if ah <= 0.0:
        lo = _step(ah * ah, NINF)
        return (lo if lo > 0.0 else 0.0), _step(al * al, INF)
    m = ah if ah > -al else -al
    return 0.0, _step(m * m, INF)


def _pow_up_s(x, n):
    result = 1.0
    while True:
        if n & 1:
            result = _step(result * x, INF)
        n >>= 1
        if not n:
            return result
        x = _step(x * x, INF)


def _pow_dn_s(x, n):
    result = 1.0
    while True:
        if n & 1:
            result = _step(result * x, NINF)
            if result < 0.0:
                result = 0.0
        n >>= 1
        if not n:
            return result
        x = _step(x * x, NINF)
        if x < 0.0:
            x = 0.0


def _powi_s(al, ah, n):
    if n % 2 == 0:
        if al >= 0.0:
            return _pow_dn_s(al, n), _pow_up_s(ah, n)
        if ah <= 0.0:
            return _pow_dn_s(-ah, n), _pow_up_s(-al, n)
        return 0.0, _pow_up_s(ah if ah > -al else -al, n)
    lo = _pow_dn_s(al, n) if al >= 0.0 else -_pow_up_s(-al, n)
    hi = _pow_up_s(ah, n) if ah >= 0.0 else -_pow_dn_s(-ah, n)
    return lo, hi


def s_sqrt(a, b=None):
    al = a[0]
    if al < 0.0:
        raise OutsideDomain(NEEDS["sqrt"])
    lo = _step(_sqrt(al), NINF)
    return (lo if lo > 0.0 else 0.0), _step(_sqrt(a[1]), INF)


def _exp_lo(x):
    if not x:
        return 1.0
    try:
        lo = _step((_exp(x) * _RD) - ABS_MARGIN, NINF)
    except OverflowError:
        return MAXF
    return lo if lo > 0.0 else 0.0


def _exp_hi(x):
    if not x:
        return 1.0
    try:
        return _step((_exp(x) * _RU) + ABS_MARGIN, INF)
    except OverflowError:
        return INF


def s_exp(a, b=None):
    return _exp_lo(a[0]), _exp_hi(a[1])


def s_log(a, b=None):
    al = a[0]
    if al <= 0.0:
        raise OutsideDomain(NEEDS["log"])
    ah = a[1]
    return (0.0 if al == 1.0 else _wlo(_log(al))), (0.0 if ah == 1.0 else _whi(_log(ah)))


def s_sin(a, b=None):
    al = a[0]
    ah = a[1]
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0
    y1 = _sin(al)
    y2 = _sin(ah)
    if y1 <= y2:                 # sin(0) = 0 exactly: no widening at an end that is 0
        lo = _step((y1 * _RD if y1 >= 0.0 else y1 * _RU) - ABS_MARGIN, NINF) if al else 0.0
        hi = _step((y2 * _RU if y2 >= 0.0 else y2 * _RD) + ABS_MARGIN, INF) if ah else 0.0
    else:
        lo = _step((y2 * _RD if y2 >= 0.0 else y2 * _RU) - ABS_MARGIN, NINF) if ah else 0.0
        hi = _step((y1 * _RU if y1 >= 0.0 else y1 * _RD) + ABS_MARGIN, INF) if al else 0.0
    k_lo = _ceil((al - _HALF_PI) / PI_LO - FUZZ)
    k_hi = _floor((ah - _HALF_PI) / PI_LO + FUZZ)
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0
        if k_lo % 2 == 0:
            return (lo if lo > -1.0 else -1.0), 1.0
        return -1.0, (hi if hi < 1.0 else 1.0)
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0)


def s_cos(a, b=None):
    al = a[0]
    ah = a[1]
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0
    y1 = _cos(al)
    y2 = _cos(ah)
    if y1 > y2:
        y1, y2 = y2, y1
    lo = _step((y1 * _RD if y1 >= 0.0 else y1 * _RU) - ABS_MARGIN, NINF)
    hi = _step((y2 * _RU if y2 >= 0.0 else y2 * _RD) + ABS_MARGIN, INF)
    k_lo = _ceil(al / PI_LO - FUZZ)
    k_hi = _floor(ah / PI_LO + FUZZ)
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0
        if k_lo % 2 == 0:
            return (lo if lo > -1.0 else -1.0), 1.0
        return -1.0, (hi if hi < 1.0 else 1.0)
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0)


def s_tan(a, b=None):
    al = a[0]
    ah = a[1]
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT) or \
            _floor((ah - _HALF_PI) / PI_LO + FUZZ) >= _ceil((al - _HALF_PI) / PI_LO - FUZZ):
        raise OutsideDomain(NEEDS["tan"])
    return (_wlo(math.tan(al)) if al else 0.0), (_whi(math.tan(ah)) if ah else 0.0)


def _s_monotone(fn, lo_clip=NINF, hi_clip=INF, overflow=False):
    """An increasing function with f(0) = 0; ``overflow``: math raises OverflowError beyond MAXF."""
    def ends(al, ah):
        if overflow:
            try:
                y1 = fn(al)
            except OverflowError:
                y1 = math.copysign(INF, al)
            try:
                y2 = fn(ah)
            except OverflowError:
                y2 = math.copysign(INF, ah)
        else:
            y1 = fn(al)
            y2 = fn(ah)
        lo = _wlo(y1) if al else 0.0
        hi = _whi(y2) if ah else 0.0
        return (lo if lo > lo_clip else lo_clip), (hi if hi < hi_clip else hi_clip)

    def op(a, b=None):
        return ends(a[0], a[1])
    return op, ends


s_sinh, _ = _s_monotone(math.sinh, overflow=True)
s_tanh, _ = _s_monotone(math.tanh, -1.0, 1.0)
s_atan, _ = _s_monotone(math.atan, -HALF_PI_HI, HALF_PI_HI)
s_asinh, _ = _s_monotone(math.asinh)
_, _asin_ends = _s_monotone(math.asin, -HALF_PI_HI, HALF_PI_HI)
_, _atanh_ends = _s_monotone(math.atanh)


def s_asin(a, b=None):
    al = a[0]
    ah = a[1]
    if al < -1.0 or ah > 1.0:
        raise OutsideDomain(NEEDS["asin"])
    return _asin_ends(al, ah)


def s_acos(a, b=None):
    al = a[0]
    ah = a[1]
    if al < -1.0 or ah > 1.0:
        raise OutsideDomain(NEEDS["acos"])
    lo = 0.0 if ah == 1.0 else _wlo(math.acos(ah))
    hi = _whi(math.acos(al))
    return (lo if lo > 0.0 else 0.0), (hi if hi < PI_HI else PI_HI)


def s_atanh(a, b=None):
    al = a[0]
    ah = a[1]
    if al <= -1.0 or ah >= 1.0:
        raise OutsideDomain(NEEDS["atanh"])
    return _atanh_ends(al, ah)


def s_cosh(a, b=None):
    al = a[0]
    ah = a[1]
    if al >= 0.0:
        ml, mh = al, ah
    elif ah <= 0.0:
        ml, mh = -ah, -al
    else:
        ml, mh = 0.0, (ah if ah > -al else -al)
    try:
        lo = _wlo(math.cosh(ml))
    except OverflowError:
        lo = MAXF
    try:
        hi = _whi(math.cosh(mh))
    except OverflowError:
        hi = INF
    return (lo if lo > 1.0 else 1.0), hi


def s_abs(a, b=None):
    al = a[0]
    ah = a[1]
    if al >= 0.0:
        return al, ah
    if ah <= 0.0:
        return -ah, -al
    return 0.0, (ah if ah > -al else -al)


def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def s_sign(a, b=None):
    return _sign(a[0]), _sign(a[1])


def _powr_s(al, ah, r, cl, ch):
    if al < 0.0 if r > 0 else al <= 0.0:
        raise OutsideDomain(NEEDS["powr+" if r > 0 else "powr-"])
    ll = NINF if al == 0.0 else (0.0 if al == 1.0 else _wlo(_log(al)))
    lh = NINF if ah == 0.0 else (0.0 if ah == 1.0 else _whi(_log(ah)))
    ml, mh = _mul(cl, ch, ll, lh)
    return _exp_lo(ml), _exp_hi(mh)


BOX_OPS = {
    "add": s_add, "sub": s_sub, "mul": s_mul, "div": s_div, "neg": s_neg, "recip": s_recip,
    "sqr": s_sqr, "sqrt": s_sqrt, "exp": s_exp, "log": s_log, "sin": s_sin, "cos": s_cos,
    "tan": s_tan, "sinh": s_sinh, "cosh": s_cosh, "tanh": s_tanh, "asin": s_asin, "acos": s_acos,
    "atan": s_atan, "asinh": s_asinh, "atanh": s_atanh, "abs": s_abs, "sign": s_sign,
}


def box_op(op, param=None):
    """The one-box operation ``op`` as a callable ``(a, b) -> (lo, hi)``, parameter bound."""
    if op == "powi":
        n = param

        def powi(a, b=None):
            return _powi_s(a[0], a[1], n)
        return powi
    if op == "powr":
        r = param
        cl, ch = fraction_enclosure(r)

        def powr(a, b=None):
            return _powr_s(a[0], a[1], r, cl, ch)
        return powr
    return BOX_OPS[op]


# ------------------------------------------------------------------ fused: box and centre
# A fused operation takes tuples (lo, hi, clo, chi) -- the operand on the box and at the box's
# centre -- and returns the same for its result.  The centre part is what the mean-value form
# needs for f(c); the box part is the natural form, shared with the derivative program.

def f_add(a, b):
    # box part as s_add; the centre part is only ever stepped (its exactness decides nothing)
    al = a[0]
    bl = b[0]
    ah = a[1]
    bh = b[1]
    lo = al + bl
    hi = ah + bh
    return ((_step(lo, NINF) if lo and al and bl else lo), (_step(hi, INF) if hi and ah and bh else hi),
            _step(a[2] + b[2], NINF), _step(a[3] + b[3], INF))


def f_sub(a, b):
    al = a[0]
    bh = b[1]
    ah = a[1]
    bl = b[0]
    lo = al - bh
    hi = ah - bl
    return ((_step(lo, NINF) if lo and al and bh else lo), (_step(hi, INF) if hi and ah and bl else hi),
            _step(a[2] - b[3], NINF), _step(a[3] - b[2], INF))


def f_neg(a, b=None):
    return -a[1], -a[0], -a[3], -a[2]


def f_mul(a, b):
    # the box part: the sign cases of _mul, inline (NaN only from 0 * inf, handled at the end)
    al = a[0]
    ah = a[1]
    bl = b[0]
    bh = b[1]
    if al >= 0.0:
        if bl >= 0.0:
            lo = al * bl
            hi = ah * bh
            lo = _step(lo, NINF) if lo > 0.0 else 0.0
            hi = _step(hi, INF)
        elif bh <= 0.0:
            lo = _step(ah * bl, NINF)
            hi = al * bh
            hi = _step(hi, INF) if hi < 0.0 else 0.0
        else:
            lo = _step(ah * bl, NINF)
            hi = _step(ah * bh, INF)
    elif ah <= 0.0:
        if bl >= 0.0:
            lo = _step(al * bh, NINF)
            hi = ah * bl
            hi = _step(hi, INF) if hi < 0.0 else 0.0
        elif bh <= 0.0:
            lo = ah * bh
            lo = _step(lo, NINF) if lo > 0.0 else 0.0
            hi = _step(al * bl, INF)
        else:
            lo = _step(al * bh, NINF)
            hi = _step(al * bl, INF)
    elif bl >= 0.0:
        lo = _step(al * bh, NINF)
        hi = _step(ah * bh, INF)
    elif bh <= 0.0:
        lo = _step(ah * bl, NINF)
        hi = _step(al * bl, INF)
    else:
        lo, hi = _mul(al, ah, bl, bh)
    if lo != lo or hi != hi:
        lo, hi = _mul_nan(al, ah, bl, bh)
    # the centre part (tiny intervals, most often of one sign each)
    al = a[2]
    ah = a[3]
    bl = b[2]
    bh = b[3]
    if al >= 0.0 and bl >= 0.0:
        cl = al * bl
        cl = _step(cl, NINF) if cl > 0.0 else 0.0
        ch = _step(ah * bh, INF)
    elif ah <= 0.0 and bh <= 0.0:
        cl = ah * bh
        cl = _step(cl, NINF) if cl > 0.0 else 0.0
        ch = _step(al * bl, INF)
    elif al >= 0.0 and bh <= 0.0:
        cl = _step(ah * bl, NINF)
        ch = al * bh
        ch = _step(ch, INF) if ch < 0.0 else 0.0
    elif ah <= 0.0 and bl >= 0.0:
        cl = _step(al * bh, NINF)
        ch = ah * bl
        ch = _step(ch, INF) if ch < 0.0 else 0.0
    else:
        return lo, hi, *_mul(al, ah, bl, bh)
    if cl != cl or ch != ch:
        return lo, hi, *_mul_nan(al, ah, bl, bh)
    return lo, hi, cl, ch


def f_sqr(a, b=None):
    al = a[0]
    ah = a[1]
    cl = a[2]
    ch = a[3]
    if cl >= 0.0:
        c = _step(cl * cl, NINF)
        c = (c if c > 0.0 else 0.0), _step(ch * ch, INF)
    elif ch <= 0.0:
        c = _step(ch * ch, NINF)
        c = (c if c > 0.0 else 0.0), _step(cl * cl, INF)
    else:
        m = ch if ch > -cl else -cl
        c = 0.0, _step(m * m, INF)
    if al >= 0.0:
        lo = _step(al * al, NINF)
        return (lo if lo > 0.0 else 0.0), _step(ah * ah, INF), c[0], c[1]
    if ah <= 0.0:
        lo = _step(ah * ah, NINF)
        return (lo if lo > 0.0 else 0.0), _step(al * al, INF), c[0], c[1]
    m = ah if ah > -al else -al
    return 0.0, _step(m * m, INF), c[0], c[1]


def f_sin(a, b=None):
    # the centre part (Lipschitz, one libm value)
    cl = a[2]
    ch = a[3]
    if -TRIG_ARG_LIMIT <= cl and ch <= TRIG_ARG_LIMIT:
        y = _sin(cl)
        w = ch - cl
        if w:
            w = _step(w, INF)
        if y >= 0.0:                  # (not clipped to [-1, 1]: a centre value needs no more)
            cl = _step(y * _RD - ABS_MARGIN - w, NINF)
            ch = _step(y * _RU + ABS_MARGIN + w, INF)
        else:
            cl = _step(y * _RU - ABS_MARGIN - w, NINF)
            ch = _step(y * _RD + ABS_MARGIN + w, INF)
    else:
        cl = -1.0
        ch = 1.0
    # the box part: s_sin, inline (the test-suite checks that both agree bit for bit)
    al = a[0]
    ah = a[1]
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0, cl, ch
    y1 = _sin(al)
    y2 = _sin(ah)
    if y1 <= y2:
        lo = _step((y1 * _RD if y1 >= 0.0 else y1 * _RU) - ABS_MARGIN, NINF) if al else 0.0
        hi = _step((y2 * _RU if y2 >= 0.0 else y2 * _RD) + ABS_MARGIN, INF) if ah else 0.0
    else:
        lo = _step((y2 * _RD if y2 >= 0.0 else y2 * _RU) - ABS_MARGIN, NINF) if ah else 0.0
        hi = _step((y1 * _RU if y1 >= 0.0 else y1 * _RD) + ABS_MARGIN, INF) if al else 0.0
    k_lo = _ceil((al - _HALF_PI) / PI_LO - FUZZ)
    k_hi = _floor((ah - _HALF_PI) / PI_LO + FUZZ)
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0, cl, ch
        if k_lo % 2 == 0:
            return (lo if lo > -1.0 else -1.0), 1.0, cl, ch
        return -1.0, (hi if hi < 1.0 else 1.0), cl, ch
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0), cl, ch


def f_cos(a, b=None):
    cl = a[2]
    ch = a[3]
    if -TRIG_ARG_LIMIT <= cl and ch <= TRIG_ARG_LIMIT:
        y = _cos(cl)
        w = ch - cl
        if w:
            w = _step(w, INF)
        if y >= 0.0:                  # (not clipped to [-1, 1]: a centre value needs no more)
            cl = _step(y * _RD - ABS_MARGIN - w, NINF)
            ch = _step(y * _RU + ABS_MARGIN + w, INF)
        else:
            cl = _step(y * _RU - ABS_MARGIN - w, NINF)
            ch = _step(y * _RD + ABS_MARGIN + w, INF)
    else:
        cl = -1.0
        ch = 1.0
    # the box part: s_cos, inline
    al = a[0]
    ah = a[1]
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0, cl, ch
    y1 = _cos(al)
    y2 = _cos(ah)
    if y1 > y2:
        y1, y2 = y2, y1
    lo = _step((y1 * _RD if y1 >= 0.0 else y1 * _RU) - ABS_MARGIN, NINF)
    hi = _step((y2 * _RU if y2 >= 0.0 else y2 * _RD) + ABS_MARGIN, INF)
    k_lo = _ceil(al / PI_LO - FUZZ)
    k_hi = _floor(ah / PI_LO + FUZZ)
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0, cl, ch
        if k_lo % 2 == 0:
            return (lo if lo > -1.0 else -1.0), 1.0, cl, ch
        return -1.0, (hi if hi < 1.0 else 1.0), cl, ch
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0), cl, ch


def f_div(a, b):
    box = s_div(a, b)                 # raises for a divisor that may be 0
    bl = b[2]
    bh = b[3]
    if bl < b[0]:
        bl = b[0]
    if bh > b[1]:
        bh = b[1]
    return box + _div(a[2], a[3], bl, bh)


def f_sqrt(a, b=None):
    al = a[0]
    if al < 0.0:
        raise OutsideDomain(NEEDS["sqrt"])
    cl = a[2]
    if cl < al:
        cl = al
    ch = a[3]
    if ch > a[1]:
        ch = a[1]
    lo = _step(_sqrt(al), NINF)
    c = _step(_sqrt(cl), NINF)
    return ((lo if lo > 0.0 else 0.0), _step(_sqrt(a[1]), INF), (c if c > 0.0 else 0.0),
            _step(_sqrt(ch), INF))


def f_exp(a, b=None):
    return _exp_lo(a[0]), _exp_hi(a[1]), _exp_lo(a[2]), _exp_hi(a[3])


def _fuse(op, domain, binary):
    """Fused version of a one-box operation: box part, then centre part.

    For an operation with a domain, the centre operands are first intersected with the box
    operands (both enclose the centre value), so the centre part cannot leave a domain the box
    part has been checked against.
    """
    if binary and domain:
        def fused(a, b):
            return op(a, b) + op(_centre_in_box(a), _centre_in_box(b))
    elif binary:
        def fused(a, b):
            return op(a, b) + op((a[2], a[3]), (b[2], b[3]))
    elif domain:
        def fused(a, b=None):
            return op(a) + op(_centre_in_box(a))
    else:
        def fused(a, b=None):
            return op(a) + op((a[2], a[3]))
    return fused


def _centre_in_box(a):
    cl = a[2]
    ch = a[3]
    return (cl if cl > a[0] else a[0]), (ch if ch < a[1] else a[1])


FUSED_OPS = {op: _fuse(fn, op in DOMAIN_OPS, ARITY.get(op) == 2) for op, fn in BOX_OPS.items()}
FUSED_OPS.update({"add": f_add, "sub": f_sub, "neg": f_neg, "mul": f_mul, "sqr": f_sqr,
                  "sin": f_sin, "cos": f_cos, "exp": f_exp, "div": f_div, "sqrt": f_sqrt})


def fused_op(op, param=None):
    """The fused operation ``op`` as ``(a, b) -> (lo, hi, clo, chi)``, parameter bound."""
    if ARITY.get(op) == "param":
        return _fuse(box_op(op, param), op in DOMAIN_OPS, False)
    return FUSED_OPS[op]


def const_enclosure(value):
    """Float enclosure of a tape constant (a Fraction or ``"pi"``)."""
    if value == "pi":
        return PI_LO, PI_HI
    return fraction_enclosure(value)
