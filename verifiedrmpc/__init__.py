"""verifiedrmpc: verified robust MPC of nonlinear plants through feedback linearization.

Python API (DESIGN §5): :func:`load_plant`, :func:`linearize`, :func:`enclose`, and the set
layer in :mod:`verifiedrmpc.sets`.
"""

from .errors import (DimensionError, DomainError, IntervalError, LinearizationError, NonTerminationError,
                     PlantError, SetError, SolverError, SpectralRadiusError, VerifiedRMPCError)
from .intervals import IntervalFunction, bound_range, enclose, interval_function
from .plant import Plant, embedded_plants, load_plant
from .symbolic import Linearization, linearize

__version__ = "0.1.0"

__all__ = [
    "load_plant", "linearize", "enclose", "embedded_plants", "interval_function", "bound_range",
    "IntervalFunction", "Linearization", "Plant",
    "VerifiedRMPCError", "PlantError", "LinearizationError", "IntervalError", "DomainError", "DimensionError",
    "SetError", "SpectralRadiusError", "NonTerminationError", "SolverError",
]
