"""Directed rounding: the one place where floats are stepped outward.

All outward rounding in the package goes through these helpers.  They rest on IEEE 754
binary64 with round-to-nearest (the default, never changed here): the computed result of a
correctly rounded operation lies within half an ulp of the true value, so one ``nextafter``
step away from it bounds the true value on that side.
"""

import math
from fractions import Fraction

import mpmath
import numpy as np
from mpmath import libmp

__all__ = ["down", "up", "down_array", "up_array", "fraction_enclosure", "mpf_down", "mpf_up", "PI_LO", "PI_HI", "HALF_PI_HI"]

_INF = math.inf
down = lambda x: math.nextafter(x, -_INF)  # noqa: E731 - the hot path wants a plain callable
up = lambda x: math.nextafter(x, _INF)  # noqa: E731


def down_array(x):
    """One step toward -inf, elementwise (NumPy arrays or scalars)."""
    return np.nextafter(x, -_INF)


def up_array(x):
    """One step toward +inf, elementwise (NumPy arrays or scalars)."""
    return np.nextafter(x, _INF)


def fraction_enclosure(value):
    """Tightest float interval ``[lo, hi]`` containing an exact rational (Fraction or int)."""
    q = Fraction(value)
    try:
        f = float(q)                   # nearest double (Python rounds Fraction correctly)
    except OverflowError:
        f = _INF if q > 0 else -_INF
    if math.isinf(f):
        return (np.finfo(float).max, _INF) if q > 0 else (-_INF, -np.finfo(float).max)
    exact = Fraction(f)
    if exact == q:
        return f, f
    if exact < q:
        return f, up(f)
    return down(f), f


def mpf_down(x):
    """Largest double <= the mpmath number ``x`` (an ``mpf``)."""
    f = libmp.to_float(x._mpf_, rnd=libmp.round_floor)
    if math.isinf(f) and f > 0:
        return float(np.finfo(float).max)
    while mpmath.mpf(f) > x:
        f = down(f)
    return f


def mpf_up(x):
    """Smallest double >= the mpmath number ``x`` (an ``mpf``)."""
    f = libmp.to_float(x._mpf_, rnd=libmp.round_ceiling)
    if math.isinf(f) and f < 0:
        return -float(np.finfo(float).max)
    while mpmath.mpf(f) < x:
        f = up(f)
    return f


# pi is irrational: math.pi is the double nearest to it and lies below it.
PI_LO = math.pi
PI_HI = up(math.pi)
HALF_PI_HI = PI_HI / 2
