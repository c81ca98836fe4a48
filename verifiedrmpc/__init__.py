"""verifiedrmpc: verified robust MPC of nonlinear plants through feedback linearization.

Python API: :func:`load_plant`, :func:`linearize`, :func:`enclose`; the set layer in
:mod:`verifiedrmpc.sets`; the reach layer in :mod:`verifiedrmpc.reach`; :func:`design` (the
offline design of Algorithm 1, a :class:`Design`), :class:`Controller` (its online step) and
:func:`simulate` (a closed-loop run on the true plant).
"""

from .errors import (DimensionError, DomainError, ExpressionError, IntervalError, LinearizationError,
                     NonTerminationError, PlantError, ReachError, SetError, SolverError, SpectralRadiusError,
                     VerifiedRMPCError)
from .intervals import IntervalFunction, bound_range, enclose, interval_function
from .plant import Plant, embedded_plants, load_plant
from .rmpc import Controller, Design, design
from .sim import simulate
from .symbolic import Linearization, linearize

__version__ = "0.1.0"

__all__ = [
    "load_plant", "linearize", "enclose", "embedded_plants", "interval_function", "bound_range",
    "design", "Design", "Controller", "simulate",
    "IntervalFunction", "Linearization", "Plant",
    "VerifiedRMPCError", "PlantError", "ExpressionError", "LinearizationError", "IntervalError", "DomainError",
    "DimensionError", "SetError", "SpectralRadiusError", "NonTerminationError", "SolverError", "ReachError",
]
