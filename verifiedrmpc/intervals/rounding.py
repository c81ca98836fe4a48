"""Directed rounding: the one place where floats are stepped outward.

All outward rounding of the interval layer goes through these helpers.  They rest on IEEE 754
binary64 with round-to-nearest (the default, never changed here): the computed result of a
correctly rounded operation lies within half an ulp of the true value, so one ``nextafter``
step away from it bounds the true value on that side.

``step`` is that primitive itself (``math.nextafter``, a C function, behind an object of its
own): ``step(x, -INF)`` is the largest double below ``x``, ``step(x, INF)`` the smallest above.
The scalar interval operations (:mod:`.scalar`), which run once per instruction of a program,
call it directly instead of :func:`down` / :func:`up` (a Python-level call each); in compiled
code :mod:`.jit` replaces it by a bit-pattern step that gives the same double (the doubles of
one sign are ordered as their bit patterns; the test-suite compares both on every kind of
double).  The batch operations use :func:`down_array` / :func:`up_array`.

Exact sums.  A sum or difference of two doubles is exact when an operand is ``0``, and when it
rounds to ``0`` (with gradual underflow, ``a + b`` rounds to zero only when ``a = -b``); such a
bound needs no step: :func:`sum_down` / :func:`sum_up` and their array versions keep it.  This
matters for domain decisions: ``sqrt(x - 1)`` on ``x in [1, 2]`` must see the argument
``[0, 1]``, not ``[-5e-324, 1]``, and ``acos(1 - x**2)`` the argument ``[..., 1]``.
"""

import functools
import math
from fractions import Fraction

import mpmath
import numpy as np
from mpmath import libmp

__all__ = ["INF", "MAXF", "step", "down", "up", "down_array", "up_array", "sum_down", "sum_up",
           "sum_down_array", "sum_up_array", "fraction_enclosure", "fraction_magnitude_up",
           "mpf_down", "mpf_up", "PI_LO", "PI_HI", "HALF_PI_HI"]

INF = math.inf
MAXF = float(np.finfo(float).max)
step = functools.partial(math.nextafter)   # an object of its own: compiled code overloads it
down = lambda x: step(x, -INF)  # noqa: E731 - a plain callable for the non-hot uses
up = lambda x: step(x, INF)  # noqa: E731
_np_step = np.nextafter


def down_array(x):
    """One step toward -inf, elementwise (NumPy arrays or scalars)."""
    return _np_step(x, -INF)


def up_array(x):
    """One step toward +inf, elementwise (NumPy arrays or scalars)."""
    return _np_step(x, INF)


def sum_down(s, a, b):
    """Lower bound of the sum or difference ``s`` computed from the doubles ``a``, ``b``."""
    return step(s, -INF) if s and a and b else s


def sum_up(s, a, b):
    """Upper bound of the sum or difference ``s`` computed from the doubles ``a``, ``b``."""
    return step(s, INF) if s and a and b else s


def sum_down_array(s, a, b):
    """:func:`sum_down` elementwise."""
    return np.where((s == 0) | (a == 0) | (b == 0), s, _np_step(s, -INF))


def sum_up_array(s, a, b):
    """:func:`sum_up` elementwise."""
    return np.where((s == 0) | (a == 0) | (b == 0), s, _np_step(s, INF))


def fraction_enclosure(value):
    """Tightest float interval ``[lo, hi]`` containing an exact rational (Fraction or int)."""
    q = Fraction(value)
    try:
        f = float(q)                   # nearest double (Python rounds Fraction correctly)
    except OverflowError:
        f = INF if q > 0 else -INF
    if math.isinf(f):
        return (MAXF, INF) if q > 0 else (-INF, -MAXF)
    exact = Fraction(f)
    if exact == q:
        return f, f
    if exact < q:
        return f, up(f)
    return down(f), f


def fraction_magnitude_up(value):
    """Smallest double ``>= |value|`` for an exact rational."""
    lo, hi = fraction_enclosure(abs(Fraction(value)))
    return hi


def mpf_down(x):
    """Largest double <= the mpmath number ``x`` (an ``mpf``)."""
    f = libmp.to_float(x._mpf_, rnd=libmp.round_floor)
    if math.isinf(f) and f > 0:
        return MAXF
    while mpmath.mpf(f) > x:
        f = down(f)
    return f


def mpf_up(x):
    """Smallest double >= the mpmath number ``x`` (an ``mpf``)."""
    f = libmp.to_float(x._mpf_, rnd=libmp.round_ceiling)
    if math.isinf(f) and f < 0:
        return -MAXF
    while mpmath.mpf(f) < x:
        f = up(f)
    return f


# pi is irrational: math.pi is the double nearest to it and lies below it.
PI_LO = math.pi
PI_HI = up(math.pi)
HALF_PI_HI = PI_HI / 2
