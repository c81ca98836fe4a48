"""Set layer: boxes, zonotopes, H-polytopes; support functions, sums, differences, maps, LPs with
verified bounds; robust invariant sets; pypolycontain interoperability.

Module order (each imports only the ones before it): ``tolerances``, ``rigor``, ``exact``,
``lp``, ``verify``, ``base``, ``box``, ``hpolytope``, ``zonotope``, ``conversions``,
``invariant``, ``interop``.
"""

from .base import ConvexSet
from .box import Box
from .conversions import to_hpolytope, to_hpolytope_inner, to_zonotope
from .hpolytope import HPolytope, convex_hull_vertices
from .interop import from_pypolycontain, to_pypolycontain
from .invariant import (RPIInfo, certify_rpi, interval_powers, max_rpi, min_rpi_outer, rpi_alpha,
                        spectral_radius)
from .lp import Frame, LPResult, VerifiedBound, lp_max, polyhedron_frame, verified_max, verified_radius
from .zonotope import Zonotope

__all__ = ["ConvexSet", "Box", "Zonotope", "HPolytope", "max_rpi", "min_rpi_outer", "certify_rpi",
           "RPIInfo", "rpi_alpha", "spectral_radius", "interval_powers", "lp_max", "verified_max",
           "verified_radius", "LPResult", "VerifiedBound", "Frame", "polyhedron_frame",
           "to_hpolytope", "to_hpolytope_inner", "to_zonotope", "convex_hull_vertices",
           "to_pypolycontain", "from_pypolycontain"]
