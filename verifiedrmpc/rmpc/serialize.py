"""JSON forms of sets and of the offline design.

Every set is written as ``{"A": [[…]], "b": […]}`` (H-representation, ``A x <= b``), plus
``"lower"``/``"upper"`` for a box and ``"center"``/``"generators"`` (one generator per column) for a
zonotope.  A zonotope with too many generators for an exact H-representation gets the
H-representation of an order-reduced *outer* zonotope, marked ``"H_outer": true``.  Floats are
Python floats, which :mod:`json` writes with ``repr``: they read back to the same doubles.
"""

from fractions import Fraction

import numpy as np

from ..errors import DimensionError
from ..sets import Box, HPolytope, Zonotope

__all__ = ["set_to_json", "set_from_json", "jsonable"]

#: Largest generator count whose exact H-representation is written (C(p, n-1) facets).
MAX_H_GENERATORS = 14


def jsonable(value):
    """Recursively turn NumPy values, tuples and sets into JSON-ready Python objects."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (Box, Zonotope, HPolytope)):
        return set_to_json(value)
    if isinstance(value, float) and not np.isfinite(value):
        return None if np.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def set_to_json(S):
    """The JSON form of a Box, Zonotope or HPolytope (module docstring); ``None`` stays None."""
    if S is None:
        return None
    if isinstance(S, Box):
        H = S.to_hpolytope()
        return {"A": H.A.tolist(), "b": H.b.tolist(), "lower": S.lower.tolist(), "upper": S.upper.tolist()}
    if isinstance(S, Zonotope):
        out = {"center": S.center.tolist(), "generators": S.generators.tolist()}
        Zh = S if S.order_count <= MAX_H_GENERATORS else S.reduce_order(max(1.0, MAX_H_GENERATORS / S.dim))
        H = Zh.to_hpolytope()
        out.update({"A": H.A.tolist(), "b": H.b.tolist()})
        if Zh is not S:
            out["H_outer"] = True
        return out
    if isinstance(S, HPolytope):
        out = {"A": S.A.tolist(), "b": S.b.tolist()}
        vertices = getattr(S, "exact_vertices", None)
        if vertices is not None:
            # the exact vertex set of these rows (a start region): rationals as "p/q" strings
            out["vertices"] = [[str(v) for v in w] for w in vertices]
        return out
    raise DimensionError(f"set_to_json: expected a Box, Zonotope or HPolytope, found {type(S).__name__}")


def set_from_json(d):
    """Inverse of :func:`set_to_json` (a box or zonotope comes back as such)."""
    if d is None:
        return None
    if "lower" in d and "upper" in d:
        return Box(d["lower"], d["upper"])
    if "center" in d and "generators" in d:
        G = np.asarray(d["generators"], dtype=float)
        return Zonotope(d["center"], G.reshape(len(d["center"]), -1))
    P = HPolytope(d["A"], d["b"])
    if "vertices" in d:
        P.exact_vertices = [tuple(Fraction(v) for v in w) for w in d["vertices"]]
    return P
