"""The fast backend's batch operations: NumPy arrays of interval ends, one entry per box.

The same operations as the one-box ones of :mod:`.scalar` (see :mod:`.fast` for what their rigor
rests on), vectorized: every result rounded outward elementwise with :mod:`.rounding`, exact
bounds kept by the same rules, a domain checked on every box (:class:`~.domains.OutsideDomain`
with the mask of the boxes concerned).  Each takes ``(al, ah[, bl, bh | param])`` and returns
``(lo, hi)``.
"""

import numpy as np

from .rounding import (HALF_PI_HI, INF, PI_HI, PI_LO, down_array, fraction_enclosure, sum_down_array, sum_up_array,
                       up_array)
from .domains import NEEDS, OutsideDomain
from .scalar import ABS_MARGIN, FUZZ, HALF_PI as _HALF_PI, RD as _RD, RU as _RU, TRIG_ARG_LIMIT

__all__ = ["BATCH_OPS", "ARITY", "batch_op"]

NINF = -INF
_dn = down_array
_upa = up_array


def _raise_if(bad, requirement, operand=0):
    if np.any(bad):
        raise OutsideDomain(requirement, operand, np.asarray(bad))


def _wdn(y):
    """Lower end of a transcendental value widened by the margins of :mod:`.scalar`."""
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

