"""Reference interval backend: ``mpmath.iv`` arithmetic, with sound transcendental functions.

``mpmath.iv`` rounds ``+ - * /`` outward correctly, but its ``exp``/``log`` can return an
interval that misses the true value (upstream issue mpmath/mpmath#1181) and it lacks ``atan
sinh cosh tanh asin acos asinh atanh``.  Here every transcendental function is evaluated at its
interval's endpoints with mpmath's point functions at ``prec + GUARD_BITS`` bits, widened by a
relative ``2^-(prec + GUARD_BITS - SLACK_BITS)`` (assumption: mpmath's point functions are
accurate to ``2^-(p - 8)`` at precision ``p``; the slack is 2^12 times that), rounded outward to
``prec`` bits, and combined by monotonicity and the rigorous positions of extrema (``iv.pi``).
At the exact points where the value is known (``f(0) = 0`` for the odd functions, ``exp(0) =
1``, ``log(1) = acos(1) = 0``) that value is used.  Square roots use mpmath's exactly rounded
``mpf_sqrt`` with directed rounding.

Magnitudes are capped at the double range after every operation, as in the fast backend: a
lower end above ``MAXF`` becomes ``MAXF``, an upper end above it ``+inf`` (and symmetrically),
which only widens the interval; the transcendental functions saturate beyond ``|x| > 1000``
(``exp(1000) > MAXF``) without calling mpmath, so huge arguments neither hang nor overflow.

Domains are those of :mod:`.fast`: an operation whose argument interval may leave its real
domain raises :class:`.fast.OutsideDomain` (``tan`` when ``iv.pi`` cannot exclude a pole).

The interval type is ``mpmath``'s ``ivmpf`` from a private :class:`MPIntervalContext`, so the
global ``mpmath.iv`` precision is never touched.  Results are turned into float arrays with
:func:`.rounding.mpf_down` / :func:`.rounding.mpf_up`.
"""

from fractions import Fraction

import mpmath
from mpmath import libmp
from mpmath.ctx_iv import MPIntervalContext

from .domains import NEEDS, OutsideDomain
from .rounding import MAXF

__all__ = ["IV", "REFERENCE_PREC", "REF_OPS", "ref_const", "ref_interval", "ref_op", "lower", "upper",
           "SATURATION"]

REFERENCE_PREC = 53
GUARD_BITS = 40
SLACK_BITS = 20
SATURATION = 1000                  # |x| beyond which exp, sinh, cosh, tanh saturate

IV = MPIntervalContext()
IV.prec = REFERENCE_PREC

_F, _C, _N = libmp.round_floor, libmp.round_ceiling, libmp.round_nearest
_mpf = mpmath.mp.make_mpf
_ZERO = libmp.fzero
_ONE_RAW = libmp.fone
_MAXF_RAW = libmp.from_float(MAXF)
_NEG_MAXF_RAW = libmp.mpf_neg(_MAXF_RAW)
_SAT_RAW = libmp.from_int(SATURATION)
_NEG_SAT_RAW = libmp.from_int(-SATURATION)


def ref_interval(lo, hi):
    """An ``ivmpf`` ``[lo, hi]`` from floats or mpf (exact: 53-bit values)."""
    return IV.mpf([lo, hi])


def ref_const(value):
    """Enclosure of a tape constant (a Fraction or ``"pi"``)."""
    if value == "pi":
        return IV.pi
    q = Fraction(value)
    return IV.mpf(q.numerator) / IV.mpf(q.denominator)


def lower(a):
    """Lower endpoint of an ``ivmpf`` as an exact ``mpf``."""
    return _mpf(a._mpi_[0])


def upper(a):
    """Upper endpoint of an ``ivmpf`` as an exact ``mpf``."""
    return _mpf(a._mpi_[1])


_lo = lower
_hi = upper


def _mk(lo_raw, hi_raw):
    return _cap_raw(lo_raw, hi_raw)


def _beyond(raw):
    """|raw| > MAXF for a finite raw mpf (53-bit values: exponent + bitcount > 1024)."""
    return raw[1] != 0 and raw[2] + raw[3] > 1024


def _cap_raw(lo, hi):
    if _beyond(lo):
        lo = _MAXF_RAW if lo[0] == 0 else libmp.fninf
    if _beyond(hi):
        hi = libmp.finf if hi[0] == 0 else _NEG_MAXF_RAW
    return IV.mpf([_mpf(lo), _mpf(hi)])


def _cap(a):
    lo, hi = a._mpi_
    if _beyond(lo) or _beyond(hi):
        return _cap_raw(lo, hi)
    return a


def _point(fn, x_raw):
    """Point value of ``fn`` at ``x_raw``, widened outward; returns (lo_raw, hi_raw) at REFERENCE_PREC."""
    p = REFERENCE_PREC + GUARD_BITS
    y = fn(x_raw, p, _N)
    if y in (libmp.finf, libmp.fninf, libmp.fnan):
        return y, y
    delta = libmp.mpf_shift(libmp.mpf_abs(y), -(p - SLACK_BITS))
    delta = libmp.mpf_add(delta, libmp.from_man_exp(1, -4000), p, _C)
    lo = libmp.mpf_sub(y, delta, REFERENCE_PREC, _F)
    hi = libmp.mpf_add(y, delta, REFERENCE_PREC, _C)
    return lo, hi


def _clamped(x_raw):
    """x clamped to [-SATURATION, SATURATION], and -1/0/+1 for below/inside/above."""
    if libmp.mpf_gt(x_raw, _SAT_RAW):
        return _SAT_RAW, 1
    if libmp.mpf_lt(x_raw, _NEG_SAT_RAW):
        return _NEG_SAT_RAW, -1
    return x_raw, 0


def _monotone(fn, increasing=True, lo_clip=None, hi_clip=None, odd=True, saturate=None):
    """A monotone function; ``odd``: f(0) = 0 exactly; ``saturate``: (value below, value above)
    returned as raw bounds for an end beyond +-SATURATION (None: evaluate as is)."""
    def end(x_raw, side):
        if odd and x_raw == _ZERO:
            return _ZERO
        if saturate is not None:
            xc, where = _clamped(x_raw)
            if where:
                # beyond the clamp: f(x) lies between f(+-SATURATION) and the limit
                limit = saturate[0] if where < 0 else saturate[1]
                if (where > 0) == (side == 1):
                    return limit
                x_raw = xc
        return _point(fn, x_raw)[side]

    def op(a):
        lo_raw, hi_raw = a._mpi_
        if increasing:
            lo, hi = end(lo_raw, 0), end(hi_raw, 1)
        else:
            lo, hi = end(hi_raw, 0), end(lo_raw, 1)
        lo = _mpf(lo)
        hi = _mpf(hi)
        if lo_clip is not None:
            lo = max(lo, lo_clip())
        if hi_clip is not None:
            hi = min(hi, hi_clip())
        return _cap_raw(lo._mpf_, hi._mpf_)
    return op


def _finite(a):
    return mpmath.isfinite(_lo(a)) and mpmath.isfinite(_hi(a))


def _crit_range(a, offset_halves):
    """Integer range [k_lo, k_hi] such that offset + k*pi may lie in a (rigorous, via iv.pi)."""
    off = IV.pi * offset_halves / 2
    t_lo = (IV.mpf(_lo(a)) - off) / IV.pi
    t_hi = (IV.mpf(_hi(a)) - off) / IV.pi
    return int(mpmath.ceil(_lo(t_lo))), int(mpmath.floor(_hi(t_hi)))


def _periodic(fn, offset_halves, odd):
    """sin (extrema at pi/2 + k pi) and cos (at k pi); maxima at even k for both."""
    def ends(x_raw):
        if odd and x_raw == _ZERO:
            return _ZERO, _ZERO
        return _point(fn, x_raw)

    def op(a):
        if not _finite(a) or _hi(a) - _lo(a) >= 6:
            return IV.mpf([-1, 1])
        l1, h1 = ends(a._mpi_[0])
        l2, h2 = ends(a._mpi_[1])
        lo = min(_mpf(l1), _mpf(l2))
        hi = max(_mpf(h1), _mpf(h2))
        k_lo, k_hi = _crit_range(a, offset_halves)
        if k_hi >= k_lo:
            if k_hi > k_lo:
                return IV.mpf([-1, 1])
            if k_lo % 2 == 0:
                hi = mpmath.mpf(1)
            else:
                lo = mpmath.mpf(-1)
        return IV.mpf([max(lo, -1), min(hi, 1)])
    return op


def _tan(a):
    if not _finite(a):
        raise OutsideDomain(NEEDS["tan"])
    k_lo, k_hi = _crit_range(a, 1)
    if k_hi >= k_lo:
        raise OutsideDomain(NEEDS["tan"])
    lo_raw, hi_raw = a._mpi_
    lo = _ZERO if lo_raw == _ZERO else _point(libmp.mpf_tan, lo_raw)[0]
    hi = _ZERO if hi_raw == _ZERO else _point(libmp.mpf_tan, hi_raw)[1]
    return _mk(lo, hi)


def _mag(a):
    lo, hi = _lo(a), _hi(a)
    if lo >= 0:
        return a
    if hi <= 0:
        return -a
    return IV.mpf([0, max(-lo, hi)])


def _is_zero(a):
    return a._mpi_[0] == _ZERO and a._mpi_[1] == _ZERO


def _mul(a, b):
    # 0 * [-inf, inf] is 0 (every real times 0), which mpmath.iv widens to the whole line
    if _is_zero(a) or _is_zero(b):
        return IV.mpf(0)
    return _cap(a * b)


def _add(a, b):
    return _cap(a + b)


def _sub(a, b):
    return _cap(a - b)


def _sqr(a):
    m = _mag(a)
    return _cap(m * m)


def _powi(a, n):
    def pow_nonneg(m):
        result = IV.mpf(1)
        base = m
        k = n
        while k:
            if k & 1:
                result = _cap(result * base)
            k >>= 1
            if k:
                base = _cap(base * base)
        return result
    if n % 2 == 0:
        return pow_nonneg(_mag(a))
    # odd: monotone; evaluate the endpoints as point intervals
    def signed(x):
        xi = IV.mpf(x)
        return pow_nonneg(xi) if x >= 0 else -pow_nonneg(-xi)
    return IV.mpf([_lo(signed(_lo(a))), _hi(signed(_hi(a)))])


def _sqrt(a):
    lo, hi = a._mpi_
    if libmp.mpf_lt(lo, _ZERO):
        raise OutsideDomain(NEEDS["sqrt"])
    r_lo = libmp.mpf_sqrt(lo, REFERENCE_PREC, _F)
    r_hi = libmp.mpf_sqrt(hi, REFERENCE_PREC, _C) if hi != libmp.finf else libmp.finf
    return _mk(r_lo, r_hi)


def _exp_end(x_raw, side):
    if x_raw == _ZERO:
        return _ONE_RAW
    if x_raw == libmp.fninf:
        return _ZERO
    if x_raw == libmp.finf:
        return libmp.finf if side else _MAXF_RAW
    xc, where = _clamped(x_raw)
    if where > 0:                       # exp(x) > exp(1000) > MAXF
        return libmp.finf if side else _MAXF_RAW
    if where < 0:                       # 0 < exp(x) < exp(-1000) < smallest subnormal
        return _point(libmp.mpf_exp, _NEG_SAT_RAW)[1] if side else _ZERO
    return _point(libmp.mpf_exp, x_raw)[side]


def _exp(a):
    lo_raw, hi_raw = a._mpi_
    lo = _exp_end(lo_raw, 0)
    if libmp.mpf_lt(lo, _ZERO):
        lo = _ZERO
    return _mk(lo, _exp_end(hi_raw, 1))


def _log(a):
    lo_raw, hi_raw = a._mpi_
    if not libmp.mpf_gt(lo_raw, _ZERO):
        raise OutsideDomain(NEEDS["log"])
    lo = _ZERO if lo_raw == _ONE_RAW else _point(libmp.mpf_log, lo_raw)[0]
    hi = _ZERO if hi_raw == _ONE_RAW else (libmp.finf if hi_raw == libmp.finf else _point(libmp.mpf_log, hi_raw)[1])
    return _mk(lo, hi)


def _cosh(a):
    m = _mag(a)
    lo_raw, hi_raw = m._mpi_
    lo = _MAXF_RAW if _clamped(lo_raw)[1] else _point(libmp.mpf_cosh, lo_raw)[0]
    hi = libmp.finf if _clamped(hi_raw)[1] else _point(libmp.mpf_cosh, hi_raw)[1]
    lo = _mpf(lo)
    return _cap_raw(max(lo, mpmath.mpf(1))._mpf_, hi)


def _unit_domain(a, requirement, closed=True):
    lo, hi = _lo(a), _hi(a)
    if (lo < -1 or hi > 1) if closed else (lo <= -1 or hi >= 1):
        raise OutsideDomain(requirement)


def _asin(a):
    _unit_domain(a, NEEDS["asin"])
    return _asin_mono(a)


def _acos(a):
    _unit_domain(a, NEEDS["acos"])
    lo_raw, hi_raw = a._mpi_
    lo = _ZERO if hi_raw == _ONE_RAW else _point(libmp.mpf_acos, hi_raw)[0]
    hi = _point(libmp.mpf_acos, lo_raw)[1]
    lo = max(_mpf(lo), mpmath.mpf(0))
    return IV.mpf([lo, min(_mpf(hi), _hi(IV.pi))])


def _atanh(a):
    _unit_domain(a, NEEDS["atanh"], closed=False)
    return _atanh_mono(a)


def _div(a, b):
    if _lo(b) <= 0 <= _hi(b):
        raise OutsideDomain(NEEDS["div"], 1)
    if _is_zero(a):
        return IV.mpf(0)
    return _cap(a / b)


def _recip(a):
    if _lo(a) <= 0 <= _hi(a):
        raise OutsideDomain(NEEDS["recip"])
    return _cap(IV.mpf(1) / a)


def _powr(a, r):
    lo = _lo(a)
    if lo < 0 if r > 0 else lo <= 0:
        raise OutsideDomain(NEEDS["powr+" if r > 0 else "powr-"])
    if _is_zero(a):
        return IV.mpf(0)
    if lo == 0:
        # x**r on [0, hi] for r > 0: increasing from 0
        top = _exp(_mul(ref_const(r), _log(IV.mpf([_hi(a), _hi(a)]))))
        return IV.mpf([0, _hi(top)])
    return _exp(_mul(ref_const(r), _log(a)))


def _sign(a):
    return IV.mpf([mpmath.sign(_lo(a)), mpmath.sign(_hi(a))])


def _half_pi():
    return _hi(IV.pi / 2)


_asin_mono = _monotone(libmp.mpf_asin, lo_clip=lambda: -_half_pi(), hi_clip=_half_pi)
_atanh_mono = _monotone(libmp.mpf_atanh)

REF_OPS = {
    "add": _add, "sub": _sub, "mul": _mul,
    "div": _div, "neg": lambda a: -a, "recip": _recip, "sqr": _sqr, "powi": _powi,
    "powr": _powr, "sqrt": _sqrt, "exp": _exp, "log": _log,
    "sin": _periodic(libmp.mpf_sin, 1, True), "cos": _periodic(libmp.mpf_cos, 0, False), "tan": _tan,
    "sinh": _monotone(libmp.mpf_sinh, saturate=(libmp.fninf, libmp.finf)),
    "cosh": _cosh,
    "tanh": _monotone(libmp.mpf_tanh, lo_clip=lambda: mpmath.mpf(-1), hi_clip=lambda: mpmath.mpf(1),
                      saturate=(libmp.from_int(-1), _ONE_RAW)),
    "asin": _asin, "acos": _acos,
    "atan": _monotone(libmp.mpf_atan, lo_clip=lambda: -_half_pi(), hi_clip=_half_pi),
    "asinh": _monotone(libmp.mpf_asinh), "atanh": _atanh,
    "abs": _mag, "sign": _sign,
}


def ref_op(op, param=None):
    """The reference operation ``op`` as ``f(a)`` or ``f(a, b)`` on ``ivmpf`` (parameter bound)."""
    fn = REF_OPS[op]
    if op in ("powi", "powr"):
        return lambda a: fn(a, param)
    return fn
