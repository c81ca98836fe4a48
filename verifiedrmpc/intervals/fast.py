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
The scalar operations are written once, in :mod:`.scalar` (run interpreted here, compiled by
:mod:`.kernel`); this module adapts them to the evaluators' calling conventions:

``BOX_OPS``: ``(a, b) -> (lo, hi)`` on tuples ``a = (lo, hi, ...)`` (``b`` unused by unary
operations; parameters are bound by :func:`box_op`), raising :class:`OutsideDomain` where the
scalar operation says that its domain may be left; ``FUSED_OPS``: ``(a, b) -> (lo, hi, clo,
chi)`` on tuples holding the box value and the centre value; ``BATCH_OPS`` (from :mod:`.batch`):
``(al, ah[, bl, bh | param]) -> (lo, hi)`` on NumPy arrays (one entry per box).
"""

import numpy as np

from . import scalar
from .batch import ARITY, BATCH_OPS, batch_op
from .batch import b_mul as _b_mul
from .domains import DOMAIN_OPS, NEEDS, OutsideDomain
from .rounding import PI_HI, PI_LO, fraction_enclosure
from .scalar import (ABS_MARGIN, FUZZ, REL_MARGIN, TRIG_ARG_LIMIT, centre_in_box, fused_add, fused_cos, fused_div,
                     fused_exp, fused_mul, fused_sin, fused_sqr, fused_sqrt, fused_sub, mul_centre)

__all__ = ["OutsideDomain", "BATCH_OPS", "BOX_OPS", "FUSED_OPS", "ARITY", "DOMAIN_OPS", "box_op",
           "fused_op", "batch_op", "const_enclosure", "REL_MARGIN", "ABS_MARGIN", "TRIG_ARG_LIMIT", "FUZZ", "NEEDS"]


# ======================================================================== floats (one box)
# Adapters of the scalar operations to tuples: the online controller and the reach layer call
# them one box at a time, the evaluators through BOX_OPS and FUSED_OPS.

def _mul_nan(al, ah, bl, bh):
    """The rare products with 0 * inf, through the batch product's conventions (a NaN product
    is skipped by fmin / fmax; all four NaN: ``[0, 0] · [-inf, inf] = 0``)."""
    with np.errstate(invalid="ignore"):
        lo, hi = _b_mul(np.float64(al), np.float64(ah), np.float64(bl), np.float64(bh))
    return float(lo), float(hi)


def _binary(op):
    """The box form of a binary scalar operation that is defined everywhere."""
    def box(a, b):
        lo, hi, _ = op(a[0], a[1], b[0], b[1])
        return lo, hi
    box.__name__ = box.__qualname__ = "s_" + op.__name__
    box.__doc__ = f"Box form of :func:`.scalar.{op.__name__}`."
    return box


def _unary(op, need=None):
    """The box form of a unary scalar operation; ``need``: raise OutsideDomain(NEEDS[need]) where
    the operation's ok is False."""
    if need is None:
        def box(a, b=None):
            lo, hi, _ = op(a[0], a[1])
            return lo, hi
    else:
        requirement = NEEDS[need]

        def box(a, b=None):
            lo, hi, ok = op(a[0], a[1])
            if ok:
                return lo, hi
            raise OutsideDomain(requirement)
    box.__name__ = box.__qualname__ = "s_" + op.__name__
    box.__doc__ = f"Box form of :func:`.scalar.{op.__name__}`."
    return box


s_add = _binary(scalar.add)
s_sub = _binary(scalar.sub)
s_neg = _unary(scalar.neg)


def s_mul(a, b):
    """Box form of :func:`.scalar.mul` (a ``0 · inf`` through :func:`_mul_nan`)."""
    al = a[0]
    ah = a[1]
    bl = b[0]
    bh = b[1]
    lo, hi, ok = scalar.mul(al, ah, bl, bh)
    if ok:
        return lo, hi
    return _mul_nan(al, ah, bl, bh)


def s_div(a, b):
    """Box form of :func:`.scalar.div` (OutsideDomain for a divisor that may be 0)."""
    lo, hi, ok = scalar.div(a[0], a[1], b[0], b[1])
    if ok:
        return lo, hi
    raise OutsideDomain(NEEDS["div"], 1)


s_recip = _unary(scalar.recip, "recip")
s_sqr = _unary(scalar.sqr)
s_sqrt = _unary(scalar.sqrt, "sqrt")
s_log = _unary(scalar.log, "log")
s_sin = _unary(scalar.sin)
s_cos = _unary(scalar.cos)
s_tan = _unary(scalar.tan, "tan")
s_sinh = _unary(scalar.sinh)
s_tanh = _unary(scalar.tanh)
s_atan = _unary(scalar.atan)
s_asinh = _unary(scalar.asinh)
s_asin = _unary(scalar.asin, "asin")
s_acos = _unary(scalar.acos, "acos")
s_atanh = _unary(scalar.atanh, "atanh")
s_cosh = _unary(scalar.cosh)
s_abs = _unary(scalar.magnitude)
s_sign = _unary(scalar.sign)


def s_exp(a, b=None):
    """Box form of :func:`.scalar.exp_lo` / :func:`.scalar.exp_hi`."""
    return scalar.exp_lo(a[0]), scalar.exp_hi(a[1])


def _powr_s(al, ah, r, cl, ch):
    """``x**r = exp(r log x)`` for a non-integer rational ``r`` enclosed by ``[cl, ch]``; ``x >= 0``
    (``x > 0`` when ``r < 0``), ``log 0 = -inf`` so that ``0**r = 0`` for ``r > 0``."""
    if al < 0.0 if r > 0 else al <= 0.0:
        raise OutsideDomain(NEEDS["powr+" if r > 0 else "powr-"])
    ll = -np.inf if al == 0.0 else scalar.log_lo(al)
    lh = -np.inf if ah == 0.0 else scalar.log_hi(ah)
    ml, mh = s_mul((cl, ch), (ll, lh))
    return scalar.exp_lo(ml), scalar.exp_hi(mh)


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
            lo, hi, _ = scalar.powi(a[0], a[1], n)
            return lo, hi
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

def _fused_binary(op):
    """The tuple form of a fused binary scalar operation that is defined everywhere."""
    def fused(a, b):
        lo, hi, cl, ch, _ = op(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3])
        return lo, hi, cl, ch
    fused.__name__ = fused.__qualname__ = "f_" + op.__name__[6:]
    fused.__doc__ = f"Tuple form of :func:`.scalar.{op.__name__}`."
    return fused


def _fused_unary(op, need=None):
    """The tuple form of a fused unary scalar operation; ``need``: raise OutsideDomain(NEEDS[need])
    where its ok is False."""
    requirement = NEEDS[need] if need is not None else None

    def fused(a, b=None):
        lo, hi, cl, ch, ok = op(a[0], a[1], a[2], a[3])
        if ok:
            return lo, hi, cl, ch
        raise OutsideDomain(requirement)
    fused.__name__ = fused.__qualname__ = "f_" + op.__name__[6:]
    fused.__doc__ = f"Tuple form of :func:`.scalar.{op.__name__}`."
    return fused


f_add = _fused_binary(fused_add)
f_sub = _fused_binary(fused_sub)
f_sqr = _fused_unary(fused_sqr)
f_sin = _fused_unary(fused_sin)
f_cos = _fused_unary(fused_cos)
f_exp = _fused_unary(fused_exp)
f_sqrt = _fused_unary(fused_sqrt, "sqrt")


def f_neg(a, b=None):
    """``-a`` on the box and at the centre (exact)."""
    return -a[1], -a[0], -a[3], -a[2]


def f_mul(a, b):
    """Tuple form of :func:`.scalar.fused_mul` (a ``0 · inf`` in either part through
    :func:`_mul_nan`)."""
    lo, hi, cl, ch, ok = fused_mul(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3])
    if ok:
        return lo, hi, cl, ch
    cl, ch, ok = mul_centre(a[2], a[3], b[2], b[3])
    if not ok:
        cl, ch = _mul_nan(a[2], a[3], b[2], b[3])
    return s_mul(a, b) + (cl, ch)


def f_div(a, b):
    """Tuple form of :func:`.scalar.fused_div` (OutsideDomain for a divisor that may be 0)."""
    lo, hi, cl, ch, ok = fused_div(a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3])
    if ok:
        return lo, hi, cl, ch
    raise OutsideDomain(NEEDS["div"], 1)


def _fuse(op, domain, binary):
    """Fused version of a one-box operation: box part, then centre part.

    For an operation with a domain, the centre operands are first intersected with the box
    operands (both enclose the centre value, :func:`.scalar.centre_in_box`), so the centre part
    cannot leave a domain the box part has been checked against.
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
    """:func:`.scalar.centre_in_box` on a tuple ``(lo, hi, clo, chi)``."""
    return centre_in_box(a[0], a[1], a[2], a[3])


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
