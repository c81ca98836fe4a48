"""The set interface, and the one helper through which every array argument passes.

Every set type (:class:`~.box.Box`, :class:`~.zonotope.Zonotope`,
:class:`~.hpolytope.HPolytope`) is immutable and provides

* ``dim`` and ``support(d)``: the support function ``h(d) = max_{x in S} d^T x`` for one
  direction ``(n,)`` or many ``(k, n)`` (float values, for constructions);
* ``support_upper(d)`` / ``support_lower(d)``: rigorous bounds of the same (outward
  rounding; the values a certificate or a constraint tightening may rely on);
  ``support_upper_interval(d_lo, d_hi)``: a rigorous bound over a box of directions;
* ``support_bounds_exact(a)``: rigorous bounds, as Fractions, for an exact rational direction
  (exact values for boxes and zonotopes), and ``radius_about(x0)``: rigorous per-coordinate
  distances from ``x0`` — what :mod:`.verify` needs to decide a containment;
* ``bounding_box()``, ``bounding_box_outer()``, ``contains(point_or_set)`` (float),
  ``contains_verified(point_or_set)`` (rigorous: pass | fail | inconclusive),
  ``minkowski_sum(other)``, ``pontryagin_difference(other)``, ``intersect(other)``,
  ``scale(factor)`` (``factor * S`` about the origin for every type), ``vertices()``,
  ``volume()``, ``is_empty()``, ``is_bounded()``;
* ``linear_map(M)``, ``to_hpolytope()`` (and for boxes ``to_zonotope()``).  The types import
  each other one way only (box <- hpolytope <- zonotope); a box's upward conversions reach the
  higher types through :func:`set_type` (see also :mod:`.conversions`).

From these the generic operations follow: ``H ⊖ S`` needs only ``S.support_upper``.
"""

import numpy as np

from ..errors import DimensionError

__all__ = ["ConvexSet", "as_matrix", "as_vector", "as_directions", "register_set_type", "set_type"]


def as_matrix(value, name, rows=None, cols=None):
    """A finite 2-D float array (a copy), with shape checks that read the same everywhere."""
    arr = np.array(value, dtype=float, copy=True)
    if arr.ndim == 1 and cols is not None and rows is None and arr.size == cols:
        arr = arr.reshape(1, cols)
    if arr.ndim != 2:
        raise DimensionError(f"{name}: expected a 2-D array, got {arr.ndim} dimensions")
    if rows is not None and arr.shape[0] != rows:
        raise DimensionError(f"{name}: expected {rows} rows, got {arr.shape[0]}")
    if cols is not None and arr.shape[1] != cols:
        raise DimensionError(f"{name}: expected {cols} columns, got {arr.shape[1]}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name}: entries must be finite")
    return arr


def as_vector(value, name, length=None):
    arr = np.array(value, dtype=float, copy=True).reshape(-1) if np.ndim(value) <= 1 else None
    if arr is None:
        raise DimensionError(f"{name}: expected a vector, got shape {np.shape(value)}")
    if length is not None and arr.size != length:
        raise DimensionError(f"{name}: expected {length} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name}: entries must be finite")
    return arr


def as_directions(d, n):
    """Directions as a (k, n) array and whether one direction was given."""
    arr = np.asarray(d, dtype=float)
    single = arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != n:
        raise DimensionError(f"directions: expected shape ({n},) or (k, {n}), got {np.shape(d)}")
    return arr, single


def frozen(arr):
    arr.setflags(write=False)
    return arr


#: The set types by name, filled as their modules load (``register_set_type``).  A lower type
#: reaches a higher one through this table, never through an import, so the modules import each
#: other one way only (box <- hpolytope <- zonotope) while ``Box.to_hpolytope()`` still works.
_SET_TYPES = {}


def register_set_type(cls):
    """Class decorator: make a set type reachable by name from the lower types."""
    _SET_TYPES[cls.__name__] = cls
    return cls


def set_type(name):
    """The registered set type ``name`` (every type is registered once ``verifiedrmpc.sets`` is
    imported, which importing any of its modules does)."""
    return _SET_TYPES[name]


class ConvexSet:
    """Abstract convex set (see the module docstring for the methods each subtype provides)."""

    dim: int

    def support(self, d):  # pragma: no cover - interface
        raise NotImplementedError

    def support_upper(self, d):  # pragma: no cover - interface
        raise NotImplementedError

    def support_lower(self, d):  # pragma: no cover - interface
        raise NotImplementedError

    def bounding_box(self):  # pragma: no cover - interface
        raise NotImplementedError

    def to_hpolytope(self):  # pragma: no cover - interface
        raise NotImplementedError

    def _check_dim(self, other, what):
        if other.dim != self.dim:
            raise DimensionError(f"{what}: expected a set of dimension {self.dim}, got {other.dim}")
