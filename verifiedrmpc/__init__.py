"""verifiedrmpc: verified robust MPC of nonlinear plants through feedback linearization.

Python API: :func:`load_plant`, :func:`linearize`, :func:`enclose`; the set layer in
:mod:`verifiedrmpc.sets`; the reach layer in :mod:`verifiedrmpc.reach`; :func:`design` (the
offline design of Algorithm 1, a :class:`Design`), :class:`Controller` (its online step),
:func:`simulate` (a closed-loop run on the true plant) and :func:`certify` (the certificate).

The names are imported on first use (the package itself loads only its errors), so that tools
that merely import it — the pytest plugin, the command line's ``--help`` — start quickly.
"""

import importlib

from .errors import (CampaignError, CampaignInterrupted, DimensionError, DomainError, ExpressionError, IntervalError,
                     LinearizationError, NonTerminationError, PlantError, ReachError, SetError, SolverError,
                     SpectralRadiusError, VerifiedRMPCError)

__version__ = "0.2.0"

_LAZY = {
    "load_plant": ".plant", "embedded_plants": ".plant", "Plant": ".plant",
    "linearize": ".symbolic", "Linearization": ".symbolic",
    "enclose": ".intervals", "interval_function": ".intervals", "bound_range": ".intervals",
    "IntervalFunction": ".intervals",
    "design": ".rmpc", "Design": ".rmpc", "Controller": ".rmpc",
    "simulate": ".sim",
}

__all__ = sorted(_LAZY) + [
    "certify", "VerifiedRMPCError", "PlantError", "ExpressionError", "LinearizationError", "IntervalError",
    "DomainError", "DimensionError", "SetError", "SpectralRadiusError", "NonTerminationError", "SolverError",
    "ReachError", "CampaignError", "CampaignInterrupted",
]


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'verifiedrmpc' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


def certify(plant, **kwargs):
    """The full certification of a plant (claims, campaign, certificate dict); see
    :func:`proofs_checks.certify` for the options."""
    from proofs_checks import certify as _certify
    return _certify(plant, **kwargs)
