"""The scalar interval operations, written once: interpreted from Python, compiled into Numba code.

Every operation takes the ends of its operand intervals as doubles and returns ``(lo, hi, ok)``
(the fused ones ``(lo, hi, clo, chi, ok)``).  ``ok`` False means that the operation gives no
enclosure here: its argument may leave its domain, or (products only) a product of ``0`` and an
infinity occurred, which the one-box operations of :mod:`.fast` resolve with the conventions of
the batch product.  The adapters of :mod:`.fast` raise :class:`.domains.OutsideDomain` where
``ok`` is False for a domain; the compiled programs of :mod:`.kernel` hand the box over to the
interpreted program.  Both therefore compute every bound by the same statements (see
:mod:`.jit` for the compiled outward step).

The rounding argument is the one stated in :mod:`.fast` ("What its rigor rests on"): a correctly
rounded ``+ - * / sqrt`` stepped one ulp outward with :data:`.rounding.step`, exact bounds
kept (a sum with a zero operand or result, a zero product or quotient of known sign, a lower
bound 0 of a square or a square root); libm values of transcendental functions widened by
:data:`REL_MARGIN` and :data:`ABS_MARGIN` and stepped; extrema and poles of ``sin``, ``cos``,
``tan`` located with the fuzz :data:`FUZZ`.  Every constant the operations read is defined
here, once (compiled code freezes it; the cache of :mod:`.jit` is keyed by this file).

A few operations follow a looser convention, that of the reach layer's box arithmetic, and are
named for it (:func:`mul_stepped`, :func:`add_stepped`, :func:`exp_upper`): every bound stepped,
none kept exact.  They are sound by the same argument and kept apart so that the reach layer's
bounds stay the doubles they have always been.
"""

import math

from .jit import compiled_twin, jitable
from .rounding import HALF_PI_HI, INF, PI_HI, PI_LO, step

__all__ = ["REL_MARGIN", "ABS_MARGIN", "TRIG_ARG_LIMIT", "FUZZ", "RD", "RU",
           "HALF_PI", "widen_lo", "widen_hi", "add", "sub", "neg", "mul", "mul_centre", "div", "div_nonzero",
           "recip", "sqr", "powi", "sqrt", "exp_lo", "exp_hi", "log_lo", "log_hi", "log", "sin", "cos", "tan", "sinh",
           "cosh", "tanh", "asin", "acos", "atan", "asinh", "atanh", "magnitude", "sign", "sin_centre",
           "cos_centre", "centre_in_box", "fused_add", "fused_sub", "fused_mul", "fused_div", "fused_sqr",
           "fused_sqrt", "fused_exp", "fused_sin", "fused_cos", "fused_recip", "fused_powi", "mul_stepped",
           "add_stepped", "sub_stepped", "exp_upper"]

NINF = -INF
REL_MARGIN = 2.0 ** -48          # relative widening of transcendental values (4x the assumed 2^-50)
ABS_MARGIN = 2.0 ** -1070        # absolute widening (4x the assumed 2^-1072 = 4 subnormal ulps)
TRIG_ARG_LIMIT = 2.0 ** 20
FUZZ = 1e-8                      # in units of pi, for "may contain an extremum/pole"
RD = 1.0 - REL_MARGIN            # exact doubles
RU = 1.0 + REL_MARGIN
HALF_PI = math.pi / 2
_TINY = 5e-324


# ------------------------------------------------------------------------------ rounding
@jitable
def widen_lo(y):
    """A lower bound of the true value of a libm result ``y`` (the module's margins, stepped)."""
    return step((y * RD if y >= 0.0 else y * RU) - ABS_MARGIN, NINF)


@jitable
def widen_hi(y):
    """An upper bound of the true value of a libm result ``y``."""
    return step((y * RU if y >= 0.0 else y * RD) + ABS_MARGIN, INF)


# ------------------------------------------------------------------------ + - * / and powers
@jitable
def add(al, ah, bl, bh):
    """``[al, ah] + [bl, bh]``; a bound is exact (not stepped) when it or an operand is 0."""
    lo = al + bl
    hi = ah + bh
    if lo != 0.0 and al != 0.0 and bl != 0.0:
        lo = step(lo, NINF)
    if hi != 0.0 and ah != 0.0 and bh != 0.0:
        hi = step(hi, INF)
    return lo, hi, True


@jitable
def sub(al, ah, bl, bh):
    """``[al, ah] - [bl, bh] = [al - bh, ah - bl]``, exact bounds as in :func:`add`."""
    lo = al - bh
    hi = ah - bl
    if lo != 0.0 and al != 0.0 and bh != 0.0:
        lo = step(lo, NINF)
    if hi != 0.0 and ah != 0.0 and bl != 0.0:
        hi = step(hi, INF)
    return lo, hi, True


@jitable
def neg(al, ah):
    """``-[al, ah]`` (exact)."""
    return -ah, -al, True


@jitable
def mul(al, ah, bl, bh):
    """``[al, ah] · [bl, bh]`` by sign cases, rounded outward; a zero bound of a product of known
    sign is exact.  ok False for a NaN (``0 · inf``)."""
    if al >= 0.0:
        if bl >= 0.0:                       # both >= 0: product >= 0
            lo = al * bl
            hi = ah * bh
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return (step(lo, NINF) if lo > 0.0 else 0.0), step(hi, INF), True
        if bh <= 0.0:                       # a >= 0, b <= 0: product <= 0
            lo = ah * bl
            hi = al * bh
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return step(lo, NINF), (step(hi, INF) if hi < 0.0 else 0.0), True
        lo = ah * bl
        hi = ah * bh
    elif ah <= 0.0:
        if bl >= 0.0:                       # a <= 0, b >= 0: product <= 0
            lo = al * bh
            hi = ah * bl
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return step(lo, NINF), (step(hi, INF) if hi < 0.0 else 0.0), True
        if bh <= 0.0:                       # both <= 0: product >= 0
            lo = ah * bh
            hi = al * bl
            if lo != lo or hi != hi:
                return 0.0, 0.0, False
            return (step(lo, NINF) if lo > 0.0 else 0.0), step(hi, INF), True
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
        return 0.0, 0.0, False
    return step(lo, NINF), step(hi, INF), True


@jitable(inline=True)
def mul_centre(al, ah, bl, bh):
    """The product of two centre values (tiny intervals, most often of one sign each): the
    same-sign cases first, then the opposite-sign ones, else :func:`mul`; the same rounding."""
    if al >= 0.0 and bl >= 0.0:
        cl = al * bl
        cl = step(cl, NINF) if cl > 0.0 else 0.0
        ch = step(ah * bh, INF)
    elif ah <= 0.0 and bh <= 0.0:
        cl = ah * bh
        cl = step(cl, NINF) if cl > 0.0 else 0.0
        ch = step(al * bl, INF)
    elif al >= 0.0 and bh <= 0.0:
        cl = step(ah * bl, NINF)
        ch = al * bh
        ch = step(ch, INF) if ch < 0.0 else 0.0
    elif ah <= 0.0 and bl >= 0.0:
        cl = step(al * bh, NINF)
        ch = ah * bl
        ch = step(ch, INF) if ch < 0.0 else 0.0
    else:
        return mul(al, ah, bl, bh)
    if cl != cl or ch != ch:
        return 0.0, 0.0, False
    return cl, ch, True


@jitable
def div_nonzero(al, ah, bl, bh):
    """``[al, ah] / [bl, bh]`` for a divisor without 0, by sign cases (exact zeros as :func:`mul`)."""
    if bl > 0.0:
        if al >= 0.0:                       # quotient >= 0
            lo = al / bh
            return (step(lo, NINF) if lo > 0.0 else 0.0), step(ah / bl, INF), True
        if ah <= 0.0:                       # quotient <= 0
            hi = ah / bh
            return step(al / bl, NINF), (step(hi, INF) if hi < 0.0 else 0.0), True
        return step(al / bl, NINF), step(ah / bl, INF), True
    if al >= 0.0:                           # b < 0: quotient <= 0
        hi = al / bl
        return step(ah / bh, NINF), (step(hi, INF) if hi < 0.0 else 0.0), True
    if ah <= 0.0:                           # quotient >= 0
        lo = ah / bl
        return (step(lo, NINF) if lo > 0.0 else 0.0), step(al / bh, INF), True
    return step(ah / bh, NINF), step(al / bh, INF), True


@jitable
def div(al, ah, bl, bh):
    """``[al, ah] / [bl, bh]``; ok False for a divisor that may be 0."""
    if bl <= 0.0 <= bh:
        return 0.0, 0.0, False
    return div_nonzero(al, ah, bl, bh)


@jitable
def recip(al, ah):
    """``1 / [al, ah]``: decreasing on each sign, ``1/inf = 0`` a bound of known sign; ok False
    for an argument that may be 0."""
    if al <= 0.0 <= ah:
        return 0.0, 0.0, False
    lo = 1.0 / ah
    hi = 1.0 / al
    if al > 0.0:
        return (step(lo, NINF) if lo > 0.0 else 0.0), step(hi, INF), True
    return step(lo, NINF), (step(hi, INF) if hi < 0.0 else 0.0), True


@jitable
def sqr(al, ah):
    """``{x² : x ∈ [al, ah]}``, lower bound clipped at 0."""
    if al >= 0.0:
        lo = step(al * al, NINF)
        return (lo if lo > 0.0 else 0.0), step(ah * ah, INF), True
    if ah <= 0.0:
        lo = step(ah * ah, NINF)
        return (lo if lo > 0.0 else 0.0), step(al * al, INF), True
    m = ah if ah > -al else -al
    return 0.0, step(m * m, INF), True


@jitable
def _pow_up(x, n):
    """Upper bound of ``x**n`` for ``x >= 0``: repeated squaring, each product rounded up."""
    result = 1.0
    while True:
        if n & 1:
            result = step(result * x, INF)
        n >>= 1
        if n == 0:
            return result
        x = step(x * x, INF)


@jitable
def _pow_dn(x, n):
    """Lower bound of ``x**n`` for ``x >= 0`` (each product rounded down, clipped at 0)."""
    result = 1.0
    while True:
        if n & 1:
            result = step(result * x, NINF)
            if result < 0.0:
                result = 0.0
        n >>= 1
        if n == 0:
            return result
        x = step(x * x, NINF)
        if x < 0.0:
            x = 0.0


@jitable
def powi(al, ah, n):
    """``[al, ah]**n`` for an integer ``n >= 1`` by repeated multiplication (never ``pow``)."""
    if n % 2 == 0:
        if al >= 0.0:
            return _pow_dn(al, n), _pow_up(ah, n), True
        if ah <= 0.0:
            return _pow_dn(-ah, n), _pow_up(-al, n), True
        return 0.0, _pow_up(ah if ah > -al else -al, n), True
    lo = _pow_dn(al, n) if al >= 0.0 else -_pow_up(-al, n)
    hi = _pow_up(ah, n) if ah >= 0.0 else -_pow_dn(-ah, n)
    return lo, hi, True


@jitable
def sqrt(al, ah):
    """``sqrt([al, ah])``, lower bound clipped at 0; ok False for ``al < 0``."""
    if al < 0.0:
        return 0.0, 0.0, False
    lo = step(math.sqrt(al), NINF)
    return (lo if lo > 0.0 else 0.0), step(math.sqrt(ah), INF), True


# ------------------------------------------------------------------- transcendental functions
def _libm_exp(x):
    """``math.exp`` as compiled code calls it in place of :func:`_exp`."""
    return math.exp(x)                 # compiled: inf beyond the double range, no exception


def _libm_sinh(x):
    """``math.sinh`` as compiled code calls it in place of :func:`_sinh`."""
    return math.sinh(x)


def _libm_cosh(x):
    """``math.cosh`` as compiled code calls it in place of :func:`_cosh`."""
    return math.cosh(x)


@compiled_twin(_libm_exp)
def _exp(x):
    """libm's ``exp``; ``inf`` beyond the double range (where CPython raises OverflowError and
    compiled code returns inf)."""
    try:
        return math.exp(x)
    except OverflowError:
        return INF


@jitable
def exp_lo(x):
    """Lower bound of ``e^x`` (``e^0 = 1`` exactly; ``MAXF`` beyond the double range)."""
    if x == 0.0:
        return 1.0
    lo = step((_exp(x) * RD) - ABS_MARGIN, NINF)
    return lo if lo > 0.0 else 0.0


@jitable
def exp_hi(x):
    """Upper bound of ``e^x``."""
    if x == 0.0:
        return 1.0
    return step((_exp(x) * RU) + ABS_MARGIN, INF)


@jitable
def log_lo(x):
    """Lower bound of ``log x`` for ``x > 0`` (``log 1 = 0`` exactly)."""
    return 0.0 if x == 1.0 else widen_lo(math.log(x))


@jitable
def log_hi(x):
    """Upper bound of ``log x`` for ``x > 0``."""
    return 0.0 if x == 1.0 else widen_hi(math.log(x))


@jitable
def log(al, ah):
    """``log([al, ah])``, increasing; ok False for ``al <= 0``."""
    if al <= 0.0:
        return 0.0, 0.0, False
    return log_lo(al), log_hi(ah), True


@jitable
def _with_extrema(lo, hi, k_lo, k_hi):
    """End values of sin / cos clipped to [-1, 1], widened to an extremum that the interval may
    contain: critical points ``k_lo .. k_hi`` (several: both; one: a maximum at even ``k``)."""
    if k_hi >= k_lo:
        if k_hi > k_lo:
            return -1.0, 1.0, True
        if k_lo % 2 == 0:
            return (lo if lo > -1.0 else -1.0), 1.0, True
        return -1.0, (hi if hi < 1.0 else 1.0), True
    return (lo if lo > -1.0 else -1.0), (hi if hi < 1.0 else 1.0), True


@jitable
def sin(al, ah):
    """``sin([al, ah])``: end values (``sin 0 = 0`` exactly) and the extrema at ``pi/2 + k pi``
    that the interval may contain; ``[-1, 1]`` beyond ``|x| <= 2^20`` or for a width >= 6."""
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0, True
    y1 = math.sin(al)
    y2 = math.sin(ah)
    if y1 <= y2:
        lo = widen_lo(y1) if al != 0.0 else 0.0
        hi = widen_hi(y2) if ah != 0.0 else 0.0
    else:
        lo = widen_lo(y2) if ah != 0.0 else 0.0
        hi = widen_hi(y1) if al != 0.0 else 0.0
    k_lo = math.ceil((al - HALF_PI) / PI_LO - FUZZ)
    k_hi = math.floor((ah - HALF_PI) / PI_LO + FUZZ)
    return _with_extrema(lo, hi, k_lo, k_hi)


@jitable
def cos(al, ah):
    """``cos([al, ah])``: end values and the extrema at ``k pi``, as :func:`sin`."""
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT and ah - al < 6.0):
        return -1.0, 1.0, True
    y1 = math.cos(al)
    y2 = math.cos(ah)
    if y1 > y2:
        y1, y2 = y2, y1
    lo = widen_lo(y1)
    hi = widen_hi(y2)
    k_lo = math.ceil(al / PI_LO - FUZZ)
    k_hi = math.floor(ah / PI_LO + FUZZ)
    return _with_extrema(lo, hi, k_lo, k_hi)


@jitable(inline=True)
def _trig_centre(y, cl, ch):
    """A centre value of sin / cos from one libm value ``y`` at ``cl`` and the Lipschitz bound 1
    over ``[cl, ch]`` (not clipped to [-1, 1]: a centre value needs no more)."""
    w = ch - cl
    if w != 0.0:
        w = step(w, INF)
    if y >= 0.0:
        return step(y * RD - ABS_MARGIN - w, NINF), step(y * RU + ABS_MARGIN + w, INF), True
    return step(y * RU - ABS_MARGIN - w, NINF), step(y * RD + ABS_MARGIN + w, INF), True


@jitable(inline=True)
def sin_centre(cl, ch):
    """``sin`` on a centre interval (:func:`_trig_centre`; ``[-1, 1]`` beyond ``2^20``)."""
    if -TRIG_ARG_LIMIT <= cl and ch <= TRIG_ARG_LIMIT:
        return _trig_centre(math.sin(cl), cl, ch)
    return -1.0, 1.0, True


@jitable(inline=True)
def cos_centre(cl, ch):
    """``cos`` on a centre interval."""
    if -TRIG_ARG_LIMIT <= cl and ch <= TRIG_ARG_LIMIT:
        return _trig_centre(math.cos(cl), cl, ch)
    return -1.0, 1.0, True


@jitable
def tan(al, ah):
    """``tan([al, ah])``, increasing between poles; ok False where a pole ``pi/2 + k pi`` may lie
    in the interval or ``|x| > 2^20``."""
    if not (-TRIG_ARG_LIMIT <= al and ah <= TRIG_ARG_LIMIT) or \
            math.floor((ah - HALF_PI) / PI_LO + FUZZ) >= math.ceil((al - HALF_PI) / PI_LO - FUZZ):
        return 0.0, 0.0, False
    return (widen_lo(math.tan(al)) if al != 0.0 else 0.0), (widen_hi(math.tan(ah)) if ah != 0.0 else 0.0), True


@jitable
def _increasing(y1, y2, al, ah, lo_clip, hi_clip):
    """An increasing function with ``f(0) = 0`` from its libm values ``y1, y2`` at the ends,
    widened, clipped to ``[lo_clip, hi_clip]``."""
    lo = widen_lo(y1) if al != 0.0 else 0.0
    hi = widen_hi(y2) if ah != 0.0 else 0.0
    return (lo if lo > lo_clip else lo_clip), (hi if hi < hi_clip else hi_clip), True


@compiled_twin(_libm_sinh)
def _sinh(x):
    """libm's ``sinh``; ``±inf`` beyond the double range (as :func:`_exp`)."""
    try:
        return math.sinh(x)
    except OverflowError:
        return math.copysign(INF, x)


@compiled_twin(_libm_cosh)
def _cosh(x):
    """libm's ``cosh``; ``inf`` beyond the double range."""
    try:
        return math.cosh(x)
    except OverflowError:
        return INF


@jitable
def sinh(al, ah):
    """``sinh``, increasing, ``sinh 0 = 0`` (:func:`_increasing`, no clip)."""
    return _increasing(_sinh(al), _sinh(ah), al, ah, NINF, INF)


@jitable
def tanh(al, ah):
    """``tanh``, increasing, clipped to ``[-1, 1]``."""
    return _increasing(math.tanh(al), math.tanh(ah), al, ah, -1.0, 1.0)


@jitable
def atan(al, ah):
    """``atan``, increasing, clipped to ``[-pi/2, pi/2]`` (outward ends of pi/2)."""
    return _increasing(math.atan(al), math.atan(ah), al, ah, -HALF_PI_HI, HALF_PI_HI)


@jitable
def asinh(al, ah):
    """``asinh``, increasing (no clip)."""
    return _increasing(math.asinh(al), math.asinh(ah), al, ah, NINF, INF)


@jitable
def asin(al, ah):
    """``asin``, increasing; ok False outside ``[-1, 1]``."""
    if al < -1.0 or ah > 1.0:
        return 0.0, 0.0, False
    return _increasing(math.asin(al), math.asin(ah), al, ah, -HALF_PI_HI, HALF_PI_HI)


@jitable
def atanh(al, ah):
    """``atanh``, increasing; ok False outside ``(-1, 1)``."""
    if al <= -1.0 or ah >= 1.0:
        return 0.0, 0.0, False
    return _increasing(math.atanh(al), math.atanh(ah), al, ah, NINF, INF)


@jitable
def acos(al, ah):
    """``acos``, decreasing, ``acos 1 = 0`` exactly; ok False outside ``[-1, 1]``."""
    if al < -1.0 or ah > 1.0:
        return 0.0, 0.0, False
    lo = 0.0 if ah == 1.0 else widen_lo(math.acos(ah))
    hi = widen_hi(math.acos(al))
    return (lo if lo > 0.0 else 0.0), (hi if hi < PI_HI else PI_HI), True


@jitable
def magnitude(al, ah):
    """``|[al, ah]|`` (exact)."""
    if al >= 0.0:
        return al, ah, True
    if ah <= 0.0:
        return -ah, -al, True
    return 0.0, (ah if ah > -al else -al), True


@jitable
def cosh(al, ah):
    """``cosh``: even, increasing in ``|x|``, at least 1."""
    ml, mh, _ = magnitude(al, ah)
    lo = widen_lo(_cosh(ml))
    return (lo if lo > 1.0 else 1.0), widen_hi(_cosh(mh)), True


@jitable
def _sign(x):
    """The sign of a double (exact): 1, -1 or 0."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jitable
def sign(al, ah):
    """``sign`` at both ends (nondecreasing)."""
    return _sign(al), _sign(ah), True


# ------------------------------------------------------------------ fused: box and centre
# The mean-value form needs f at the box's centre besides f on the box: a fused operation takes
# both for each operand (lo, hi, clo, chi) and returns both.  Where the operation has a domain,
# the centre operand is first intersected with the box operand (both enclose the centre value),
# so that the centre part cannot leave a domain the box part has been checked against.

@jitable
def centre_in_box(lo, hi, cl, ch):
    """The centre interval intersected with the box interval (both enclose the centre value)."""
    return (cl if cl > lo else lo), (ch if ch < hi else hi)


@jitable(inline=True)
def fused_add(al, ah, acl, ach, bl, bh, bcl, bch):
    """:func:`add` on the box; the centre part always stepped (its exactness decides nothing)."""
    lo, hi, _ = add(al, ah, bl, bh)
    cl, ch, _ = add_stepped(acl, ach, bcl, bch)
    return lo, hi, cl, ch, True


@jitable(inline=True)
def fused_sub(al, ah, acl, ach, bl, bh, bcl, bch):
    """:func:`sub` on the box, the centre part always stepped."""
    lo, hi, _ = sub(al, ah, bl, bh)
    cl, ch, _ = sub_stepped(acl, ach, bcl, bch)
    return lo, hi, cl, ch, True


@jitable(inline=True)
def fused_mul(al, ah, acl, ach, bl, bh, bcl, bch):
    """:func:`mul` on the box, :func:`mul_centre` at the centre; ok False for a NaN in either."""
    lo, hi, ok = mul(al, ah, bl, bh)
    cl, ch, c_ok = mul_centre(acl, ach, bcl, bch)
    return lo, hi, cl, ch, ok and c_ok


@jitable(inline=True)
def fused_div(al, ah, acl, ach, bl, bh, bcl, bch):
    """:func:`div` on the box; at the centre the divisor is intersected with the box divisor."""
    if bl <= 0.0 <= bh:
        return 0.0, 0.0, 0.0, 0.0, False
    lo, hi, _ = div_nonzero(al, ah, bl, bh)
    if bcl < bl:
        bcl = bl
    if bch > bh:
        bch = bh
    cl, ch, _ = div_nonzero(acl, ach, bcl, bch)
    return lo, hi, cl, ch, True


@jitable(inline=True)
def fused_sqr(al, ah, cl, ch):
    """:func:`sqr` on the box and at the centre."""
    lo, hi, _ = sqr(al, ah)
    c_lo, c_hi, _ = sqr(cl, ch)
    return lo, hi, c_lo, c_hi, True


@jitable(inline=True)
def fused_sqrt(al, ah, cl, ch):
    """:func:`sqrt` on the box and on the centre intersected with it; ok False for ``al < 0``."""
    if al < 0.0:
        return 0.0, 0.0, 0.0, 0.0, False
    if cl < al:
        cl = al
    if ch > ah:
        ch = ah
    lo, hi, _ = sqrt(al, ah)
    c_lo, c_hi, _ = sqrt(cl, ch)
    return lo, hi, c_lo, c_hi, True


@jitable(inline=True)
def fused_exp(al, ah, cl, ch):
    """``exp`` on the box and at the centre (:func:`exp_lo`, :func:`exp_hi`)."""
    return exp_lo(al), exp_hi(ah), exp_lo(cl), exp_hi(ch), True


@jitable(inline=True)
def fused_sin(al, ah, cl, ch):
    """:func:`sin` on the box, :func:`sin_centre` (Lipschitz, one libm value) at the centre."""
    lo, hi, _ = sin(al, ah)
    c_lo, c_hi, _ = sin_centre(cl, ch)
    return lo, hi, c_lo, c_hi, True


@jitable(inline=True)
def fused_cos(al, ah, cl, ch):
    """:func:`cos` on the box, :func:`cos_centre` (Lipschitz, one libm value) at the centre."""
    lo, hi, _ = cos(al, ah)
    c_lo, c_hi, _ = cos_centre(cl, ch)
    return lo, hi, c_lo, c_hi, True


@jitable(inline=True)
def fused_recip(al, ah, cl, ch):
    """:func:`recip` on the box and on the centre intersected with it."""
    lo, hi, ok = recip(al, ah)
    if not ok:
        return 0.0, 0.0, 0.0, 0.0, False
    cl, ch = centre_in_box(al, ah, cl, ch)
    c_lo, c_hi, ok = recip(cl, ch)
    return lo, hi, c_lo, c_hi, ok


@jitable(inline=True)
def fused_powi(al, ah, cl, ch, n):
    """:func:`powi` on the box and at the centre (no domain)."""
    lo, hi, _ = powi(al, ah, n)
    c_lo, c_hi, _ = powi(cl, ch, n)
    return lo, hi, c_lo, c_hi, True


# ------------------------------------------------------- the reach layer's box arithmetic
@jitable
def mul_stepped(al, ah, bl, bh):
    """``[al, ah] · [bl, bh]`` from the least and greatest of the four products, both stepped
    outward.  A NaN product (``0 · inf``) is passed over as Python's ``min`` / ``max`` pass it
    (a comparison with NaN is false) and gives the whole line where it is the first product;
    ok False whenever one occurs (compiled code hands such a box over)."""
    p1 = al * bl
    p2 = al * bh
    p3 = ah * bl
    p4 = ah * bh
    lo = p1
    if p2 < lo:
        lo = p2
    if p3 < lo:
        lo = p3
    if p4 < lo:
        lo = p4
    hi = p1
    if p2 > hi:
        hi = p2
    if p3 > hi:
        hi = p3
    if p4 > hi:
        hi = p4
    if lo != lo or hi != hi:
        return NINF, INF, False
    return step(lo, NINF), step(hi, INF), (p2 == p2 and p3 == p3 and p4 == p4)


@jitable
def add_stepped(al, ah, bl, bh):
    """``[al, ah] + [bl, bh]`` with both bounds stepped outward."""
    return step(al + bl, NINF), step(ah + bh, INF), True


@jitable
def sub_stepped(al, ah, bl, bh):
    """``[al, ah] - [bl, bh]`` with both bounds stepped outward."""
    return step(al - bh, NINF), step(ah - bl, INF), True


@jitable
def exp_upper(x):
    """An upper bound of ``e^x``: libm's value widened by :data:`REL_MARGIN` (relative), stepped,
    plus the least subnormal, stepped (``inf`` beyond the double range)."""
    y = _exp(x)
    if y == INF:
        return INF
    return step(step(y * RU, INF) + _TINY, INF)
