"""verifiedrmpc: verified robust MPC of nonlinear plants through feedback linearization.

Python API: :func:`load_plant`, :func:`linearize`, :func:`enclose`, the set layer in
:mod:`verifiedrmpc.sets`, and the regularity checks of a linearization in
:mod:`verifiedrmpc.reach.regularity`.
"""

from .errors import (DimensionError, DomainError, ExpressionError, IntervalError, LinearizationError,
                     NonTerminationError, PlantError, SetError, SolverError, SpectralRadiusError, VerifiedRMPCError)
from .intervals import IntervalFunction, bound_range, enclose, interval_function
from .plant import Plant, embedded_plants, load_plant
from .symbolic import Linearization, linearize

__version__ = "0.1.0"

__all__ = [
    "load_plant", "linearize", "enclose", "embedded_plants", "interval_function", "bound_range",
    "IntervalFunction", "Linearization", "Plant",
    "VerifiedRMPCError", "PlantError", "ExpressionError", "LinearizationError", "IntervalError", "DomainError", "DimensionError",
    "SetError", "SpectralRadiusError", "NonTerminationError", "SolverError",
]
