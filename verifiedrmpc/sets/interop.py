"""Interoperability with pypolycontain's ``H_polytope`` and ``zonotope`` objects, both ways.

Only pypolycontain's data classes are used (no operation that needs pydrake or Gurobi).  Its
import prints and warns about optional solvers; that is kept away from users here.
"""

import contextlib
import io
import warnings

import numpy as np

from ..errors import SetError
from .box import Box
from .hpolytope import HPolytope
from .zonotope import Zonotope

__all__ = ["to_pypolycontain", "from_pypolycontain", "pypolycontain_module"]

_MODULE = None


def pypolycontain_module():
    """Import pypolycontain once, silencing its import-time warnings and prints."""
    global _MODULE
    if _MODULE is None:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(io.StringIO()):
            warnings.simplefilter("ignore")
            import pypolycontain
        _MODULE = pypolycontain
    return _MODULE


def to_pypolycontain(S):
    """``H_polytope`` for an HPolytope or Box, ``zonotope`` for a Zonotope."""
    pp = pypolycontain_module()
    if isinstance(S, Box):
        S = HPolytope.from_box(S)
    if isinstance(S, HPolytope):
        return pp.H_polytope(np.array(S.A), np.array(S.b).reshape(-1, 1))
    if isinstance(S, Zonotope):
        return pp.zonotope(G=np.array(S.generators), x=np.array(S.center).reshape(-1, 1))
    raise SetError(f"to_pypolycontain: unsupported set {type(S).__name__}")


def from_pypolycontain(obj):
    """HPolytope from ``H_polytope``, Zonotope from ``zonotope``."""
    kind = getattr(obj, "type", None)
    if kind == "H_polytope":
        return HPolytope(np.asarray(obj.H, dtype=float), np.asarray(obj.h, dtype=float).reshape(-1))
    if kind == "zonotope":
        return Zonotope(np.asarray(obj.x, dtype=float).reshape(-1), np.asarray(obj.G, dtype=float))
    raise SetError(f"from_pypolycontain: expected an H_polytope or zonotope, got {type(obj).__name__}")
