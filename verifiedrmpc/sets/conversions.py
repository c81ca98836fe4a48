"""Conversions between the set types, one way: from a lower type to a higher one.

The set types import each other in one direction only: :mod:`.box` (no other type) ←
:mod:`.hpolytope` (boxes: bounding boxes, ``HPolytope.from_box``) ← :mod:`.zonotope` (boxes
and H-polytopes: ``Zonotope.from_box``, ``Zonotope.to_hpolytope``); a box's own conversion
methods reach the higher types through the registry of :mod:`.base`.  The generic functions
here sit above all three, for code that holds "some set" and needs one representation.
"""

from ..errors import DimensionError, SetError
from .box import Box
from .hpolytope import HPolytope
from .zonotope import Zonotope

__all__ = ["to_hpolytope", "to_hpolytope_inner", "to_zonotope", "check_set"]

SET_TYPES = (Box, Zonotope, HPolytope)


def check_set(S, name, dim=None):
    """``S`` if it is a set of the layer (of dimension ``dim`` if given), else a clear error."""
    if not isinstance(S, SET_TYPES):
        raise SetError(f"{name}: expected a Box, Zonotope or HPolytope, got {type(S).__name__}")
    if dim is not None and S.dim != dim:
        raise DimensionError(f"{name}: expected a set of dimension {dim}, got {S.dim}")
    return S


def to_hpolytope(S):
    """An H-polytope equal to ``S`` (H-polytope, box) or containing it (zonotope: see
    :meth:`Zonotope.to_hpolytope`)."""
    check_set(S, "to_hpolytope")
    if isinstance(S, Box):
        return HPolytope.from_box(S)
    return S.to_hpolytope()


def to_hpolytope_inner(S, margin=0.0):
    """An H-polytope equal to ``S`` (H-polytope, box) or contained in it (zonotope: see
    :meth:`Zonotope.to_hpolytope_inner`, whose slack ``margin`` sets)."""
    check_set(S, "to_hpolytope_inner")
    if isinstance(S, Box):
        return HPolytope.from_box(S)
    return S.to_hpolytope_inner(margin)


def to_zonotope(S):
    """A zonotope equal to ``S`` (zonotope) or containing it (box: :meth:`Zonotope.from_box`)."""
    check_set(S, "to_zonotope")
    if isinstance(S, Box):
        return Zonotope.from_box(S)
    if isinstance(S, Zonotope):
        return S
    raise SetError("to_zonotope: expected a Box or Zonotope, got an HPolytope (not a zonotope in general)")
