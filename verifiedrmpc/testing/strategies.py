"""Hypothesis strategies for tests of plants: sub-boxes of a box, points of a box, plant states,
estimation errors and inputs.

Every point a strategy here draws is a float64 array that lies in the *exact* set it is drawn
from: box sets are sampled in their float box rounded inward (``0.0227`` stands for the
rational 227/10000 and ``pi/3`` for the irrational, so the float upper end used is the largest
double not above it), and
H-polytope sets are sampled in their bounding box and kept only when an exact rational test
(outward enclosures of irrational data) shows ``A x <= b``.  Boxes drawn by :func:`boxes` include
points (width 0), one-ulp boxes, tiny and wide ones, and boxes touching the region's faces.

Examples
--------
>>> from hypothesis import given
>>> import verifiedrmpc as vr
>>> from verifiedrmpc.testing.strategies import boxes, plant_states
>>> plant = vr.load_plant("example2d")
>>> @given(box=boxes([-1.0, -1.0], [1.0, 1.0]), x=plant_states(plant))
... def test_something(box, x):
...     lo, hi = box                      # float arrays, lo <= hi, inside [-1, 1]^2
...     assert (lo <= hi).all() and len(x) == plant.n

See ``docs/testing.md`` for more.
"""

import math

import numpy as np
from hypothesis import strategies as st

from ..errors import DimensionError, SetError
from .truth import h_contains, inner_box

__all__ = ["boxes", "box_points", "plant_states", "estimation_errors", "inputs", "disturbances", "RELATIVE_WIDTHS",
           "REGIONS"]

#: Widths of a drawn box relative to the region, per coordinate; ``"ulp"`` is a one-ulp box.
RELATIVE_WIDTHS = (0.0, "ulp", 1e-12, 1e-6, 1e-3, 0.05, 0.3, 1.0)
#: State regions :func:`plant_states` draws from.
REGIONS = ("X", "X0", "X+E")


def _as_region(lower, upper, what="box"):
    """Float arrays of a finite box ``lower <= upper`` (the one check every strategy shares)."""
    lo = np.array(lower, dtype=float).ravel()
    hi = np.array(upper, dtype=float).ravel()
    if lo.shape != hi.shape:
        raise DimensionError(f"{what}: expected lower and upper of the same length, got {lo.size} and {hi.size}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise SetError(f"{what}: expected finite bounds, got lower {lo.tolist()}, upper {hi.tolist()}")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise SetError(f"{what}: expected lower <= upper, got lower[{i + 1}] = {float(lo[i])!r} > "
                       f"upper[{i + 1}] = {float(hi[i])!r}")
    return lo, hi


def _sub_box(lo, hi, place, widths):
    """The box of relative ``widths`` whose lower corner sits at the fractions ``place`` of the
    room left in ``[lo, hi]`` (0: on the lower face, 1: on the upper face)."""
    span = hi - lo
    out_lo, out_hi = lo.copy(), hi.copy()
    for j, (f, w) in enumerate(zip(place, widths)):
        if w == 1.0:
            continue                                          # the whole extent, exactly
        if w == "ulp":
            a = min(hi[j], lo[j] + f * span[j])
            if a < hi[j]:
                out_lo[j], out_hi[j] = a, math.nextafter(a, math.inf)
            else:
                out_lo[j], out_hi[j] = max(lo[j], math.nextafter(a, -math.inf)), a
            continue
        a = min(hi[j], lo[j] + f * (1.0 - float(w)) * span[j])
        out_lo[j], out_hi[j] = a, min(hi[j], a + float(w) * span[j])
    return out_lo, out_hi


def boxes(lower, upper, widths=RELATIVE_WIDTHS):
    """Sub-boxes ``(lo, hi)`` of the box ``[lower, upper]``: pairs of float arrays with
    ``lower <= lo <= hi <= upper``.

    Parameters
    ----------
    lower, upper : array_like of float
        The region; finite, ``lower <= upper`` (a degenerate coordinate is allowed).
    widths : sequence
        Relative widths to draw from, per coordinate or one for all coordinates (either, at
        random); numbers in ``[0, 1]`` and ``"ulp"`` (a one-ulp box).  The default includes points,
        one-ulp, tiny and whole-region boxes.  A box of relative width ``w`` is placed anywhere
        in the region, touching a face when the drawn place is 0 or 1 (it is never clipped, so
        wide boxes are as wide as drawn).

    Returns
    -------
    SearchStrategy of (ndarray, ndarray)

    Examples
    --------
    >>> from verifiedrmpc.testing.strategies import boxes
    >>> strategy = boxes([0.0, -1.0], [1.0, 1.0])
    >>> lo, hi = strategy.example()        # doctest: +SKIP
    """
    lo, hi = _as_region(lower, upper, "boxes")
    for w in widths:
        if not (w == "ulp" or (isinstance(w, (int, float)) and 0.0 <= w <= 1.0)):
            raise ValueError(f"boxes: expected relative widths in [0, 1] or 'ulp', got {w!r}")
    n = lo.size
    fraction = st.floats(0.0, 1.0)
    width = st.sampled_from(tuple(widths))
    per_box = st.tuples(st.lists(fraction, min_size=n, max_size=n), width).map(lambda t: (t[0], [t[1]] * n))
    per_axis = st.tuples(st.lists(fraction, min_size=n, max_size=n), st.lists(width, min_size=n, max_size=n))
    return st.one_of(per_box, per_axis).map(lambda t: _sub_box(lo, hi, t[0], t[1]))


def box_points(lower, upper):
    """Points of the box ``[lower, upper]`` (float arrays): vertices, points on faces, and
    interior points, in about equal shares.

    Examples
    --------
    >>> from verifiedrmpc.testing.strategies import box_points
    >>> strategy = box_points([-0.1, -0.1], [0.1, 0.1])   # e.g. array([ 0.1, -0.1])
    """
    lo, hi = _as_region(lower, upper, "box_points")
    n = lo.size
    bits = st.lists(st.booleans(), min_size=n, max_size=n)
    fractions = st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n)

    def vertex(b):
        return np.where(np.array(b, dtype=bool), hi, lo)

    def interior(f):
        return np.clip(lo + (hi - lo) * np.asarray(f, dtype=float), lo, hi)

    def on_face(t):
        f, axis, side = t
        x = interior(f)
        x[axis] = hi[axis] if side else lo[axis]
        return x

    faces = st.tuples(fractions, st.integers(0, max(n - 1, 0)), st.booleans()).map(on_face) if n else st.just(lo.copy())
    return st.one_of(bits.map(vertex), faces, fractions.map(interior))


# ---------------------------------------------------------------------------- plant sets
def _plant(plant):
    from ..plant import Plant, load_plant
    return plant if isinstance(plant, Plant) else load_plant(plant)


def _set_points(spec, what, with_zero=False):
    """Points of an exact plant set: a box's inner float box, or an H-polytope (filtered)."""
    if hasattr(spec, "lower"):
        lo, hi = inner_box(spec, what)
        return box_points(lo, hi)
    from ..reach.model import set_box
    lo, hi = set_box(spec, what)
    inside = box_points(lo, hi).filter(lambda x: h_contains(spec, x))
    if with_zero:
        return st.one_of(st.just(np.zeros(len(lo))), inside)
    return inside


def plant_states(plant, region="X"):
    """States of a plant in ``region``: ``"X"`` (default), ``"X0"`` (when the file sets it) or
    ``"X+E"`` (the estimates, ``X ⊕ E``; box sets only).  Float arrays of length ``n`` inside the
    exact set, vertices included.

    Parameters
    ----------
    plant : Plant or str
        A plant, or an embedded name or file for :func:`verifiedrmpc.load_plant`.
    region : {"X", "X0", "X+E"}

    Examples
    --------
    >>> import verifiedrmpc as vr
    >>> from verifiedrmpc.testing.strategies import plant_states
    >>> strategy = plant_states(vr.load_plant("manipulator"), region="X")
    """
    p = _plant(plant)
    if region not in REGIONS:
        raise ValueError(f"plant_states: expected region one of {', '.join(REGIONS)}, got {region!r}")
    if region == "X+E":
        X, E = p.sets["X"], p.sets["E"]
        if not (hasattr(X, "lower") and hasattr(E, "lower")):
            raise SetError("plant_states: region 'X+E' needs X and E as boxes (lower/upper)")
        xlo, xhi = inner_box(X, "sets.X")
        elo, ehi = inner_box(E, "sets.E")
        # inward rounding of the sums keeps the float box inside X ⊕ E
        lo = np.nextafter(xlo + elo, np.inf)
        hi = np.nextafter(xhi + ehi, -np.inf)
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            raise SetError(f"plant_states: coordinate {int(bad[0]) + 1} of X ⊕ E has no double inside it")
        return box_points(lo, hi)
    if region not in p.sets:
        raise SetError(f"plant_states: the plant {p.name!r} has no set {region} (sets: {', '.join(sorted(p.sets))})")
    return _set_points(p.sets[region], f"sets.{region}")


def estimation_errors(plant):
    """Points of the plant's error set E (float arrays of length ``n``): for a box E, its
    vertices, points on its faces and interior points; for an H-polytope E, the origin and
    points that pass the exact membership test.

    Examples
    --------
    >>> import verifiedrmpc as vr
    >>> from verifiedrmpc.testing.strategies import estimation_errors
    >>> strategy = estimation_errors(vr.load_plant("example2d"))   # e.g. array([0.0227, -0.0227])
    """
    p = _plant(plant)
    return _set_points(p.sets["E"], "sets.E", with_zero=True)


def inputs(plant):
    """Points of the plant's input set U (float arrays of length ``m``), vertices included.

    Examples
    --------
    >>> import verifiedrmpc as vr
    >>> from verifiedrmpc.testing.strategies import inputs
    >>> strategy = inputs(vr.load_plant("example2d"))               # e.g. array([2.75])
    """
    p = _plant(plant)
    return _set_points(p.sets["U"], "sets.U")


def disturbances(plant):
    """Points of the plant's disturbance set D (vertices included), or the zero vector when the
    plant has no D."""
    p = _plant(plant)
    if "D" not in p.sets:
        return st.just(np.zeros(p.n))
    return _set_points(p.sets["D"], "sets.D", with_zero=True)

