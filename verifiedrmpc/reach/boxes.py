"""Outward-rounded arithmetic on boxes held as pairs of float lists ``(lo, hi)``.

The reach layer works on one box at a time in its hot path, so boxes are plain Python lists
here (NumPy's per-call overhead dominates for four coordinates).  Every operation rounds
outward through :mod:`verifiedrmpc.intervals.rounding`; none of them validates its input.  The
scalar interval operations on such boxes' coordinates are those of
:mod:`verifiedrmpc.intervals.scalar` (the box arithmetic here steps every bound, as
:func:`~verifiedrmpc.intervals.scalar.mul_stepped` and
:func:`~verifiedrmpc.intervals.scalar.add_stepped` do).
"""

import math

from ..errors import DimensionError, SetError
from ..intervals.rounding import down, up

__all__ = ["as_box", "box_add", "box_sub", "box_hull", "box_intersect", "box_contains",
           "box_scale_time", "box_mid", "box_rad", "box_width", "box_inflate", "point_box"]


def as_box(box, n=None, name="box"):
    """``(lo, hi)`` float lists from a :class:`~verifiedrmpc.sets.Box` or a pair of sequences."""
    if hasattr(box, "lower") and hasattr(box, "upper"):
        lo, hi = box.lower, box.upper
    else:
        try:
            lo, hi = box
        except (TypeError, ValueError):
            raise DimensionError(f"{name}: expected a Box or a pair (lower, upper), found {type(box).__name__}") from None
    lo = [float(v) for v in lo]
    hi = [float(v) for v in hi]
    if len(lo) != len(hi) or (n is not None and len(lo) != n):
        raise DimensionError(f"{name}: expected {n if n is not None else len(lo)} coordinates, "
                             f"found {len(lo)} lower and {len(hi)} upper")
    for i, (a, b) in enumerate(zip(lo, hi)):
        if not a <= b:
            raise SetError(f"{name}: expected lower[{i}] <= upper[{i}], found {a!r} > {b!r}")
    return lo, hi


def point_box(x):
    x = [float(v) for v in x]
    return x, list(x)


def box_add(alo, ahi, blo, bhi):
    return [down(a + b) for a, b in zip(alo, blo)], [up(a + b) for a, b in zip(ahi, bhi)]


def box_sub(alo, ahi, blo, bhi):
    """``A - B`` elementwise (``[alo - bhi, ahi - blo]``)."""
    return [down(a - b) for a, b in zip(alo, bhi)], [up(a - b) for a, b in zip(ahi, blo)]


def box_hull(alo, ahi, blo, bhi):
    return [min(a, b) for a, b in zip(alo, blo)], [max(a, b) for a, b in zip(ahi, bhi)]


def box_intersect(alo, ahi, blo, bhi):
    """Intersection, or ``None`` when the boxes are disjoint."""
    lo = [max(a, b) for a, b in zip(alo, blo)]
    hi = [min(a, b) for a, b in zip(ahi, bhi)]
    if any(a > b for a, b in zip(lo, hi)):
        return None
    return lo, hi


def box_contains(outer_lo, outer_hi, lo, hi):
    return all(a <= b for a, b in zip(outer_lo, lo)) and all(a >= b for a, b in zip(outer_hi, hi))


def box_scale_time(h_hi, flo, fhi):
    """Enclosure of ``{t f : t in [0, h], f in [flo, fhi]}`` for ``0 <= h <= h_hi``."""
    lo = [min(0.0, down(h_hi * a)) for a in flo]
    hi = [max(0.0, up(h_hi * b)) for b in fhi]
    return lo, hi


def box_mid(lo, hi):
    """A float point inside the box (its rounded midpoint, clipped)."""
    return [min(max(a + 0.5 * (b - a), a), b) if math.isfinite(a + 0.5 * (b - a)) else 0.5 * a + 0.5 * b
            for a, b in zip(lo, hi)]


def box_rad(lo, hi):
    return [up(0.5 * (b - a)) for a, b in zip(lo, hi)]


def box_width(lo, hi):
    return [b - a for a, b in zip(lo, hi)]


def box_inflate(lo, hi, rel, absolute):
    """Widen each side by ``rel * width + absolute[i]`` (outward)."""
    out_lo, out_hi = [], []
    for a, b, e in zip(lo, hi, absolute):
        d = rel * (b - a) + e
        out_lo.append(down(a - d))
        out_hi.append(up(b + d))
    return out_lo, out_hi
