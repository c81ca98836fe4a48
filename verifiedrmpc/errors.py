"""Exceptions of verifiedrmpc: every error the package raises on purpose is defined here.

Each class subclasses a built-in so that callers may catch either; messages say what was
expected and what was found.
"""

__all__ = [
    "VerifiedRMPCError",
    "PlantError",
    "ExpressionError",
    "LinearizationError",
    "IntervalError",
    "DomainError",
    "DimensionError",
    "SetError",
    "SpectralRadiusError",
    "NonTerminationError",
    "SolverError",
    "ReachError",
    "CampaignError",
    "CampaignInterrupted",
]


class VerifiedRMPCError(Exception):
    """Base class of the package's own errors."""


class PlantError(VerifiedRMPCError, ValueError):
    """A plant file (or embedded plant) is malformed.

    The message starts with the file and the key, e.g. ``plant.toml: sets.X.lower[2]: ...``
    (positions count from 1, as everywhere in the package's messages and printed output).
    """

    def __init__(self, source, key, message):
        self.source = str(source)
        self.key = key
        self.reason = message
        where = f"{self.source}: {key}: " if key else f"{self.source}: "
        super().__init__(where + message)


class ExpressionError(VerifiedRMPCError, ValueError):
    """An expression of a plant file is not accepted by the whitelist parser.

    The plant loader turns it into a :class:`PlantError` naming the file and the key.
    """


class LinearizationError(VerifiedRMPCError, ValueError):
    """The plant cannot be feedback linearized as the method requires.

    ``source`` is the plant file (or embedded plant) when known; the message then starts with
    it, as a :class:`PlantError`'s does (``plant.toml: relative degrees (1,) sum to 1 < n = 2
    ...``).  ``reason`` is the message without the file.
    """

    def __init__(self, message, source=None):
        self.source = None if source is None else str(source)
        self.reason = message
        super().__init__(message if source is None else f"{self.source}: {message}")


class IntervalError(VerifiedRMPCError, ValueError):
    """An expression cannot be compiled into an interval evaluator."""


class DomainError(IntervalError):
    """An intermediate of an expression may leave its real domain on the given box.

    IEEE 1788 set semantics would silently drop the part of the box where, e.g., ``sqrt`` gets
    a negative argument; a certificate may rest only on enclosures that are defined on the whole
    box, so the evaluators raise this instead.  ``expression`` is the offending sub-expression
    (text), ``box`` the ``(lower, upper)`` corners where it happened (lists of floats, or
    ``None`` when not known).  The evaluators also set ``operation`` (the partial operation,
    e.g. ``"sqrt"``), ``argument`` (the enclosure of its argument) and ``box_index`` (the first
    offending box of a batch) where they know them.
    """

    def __init__(self, message, expression=None, box=None):
        self.expression = expression
        self.box = box
        super().__init__(message)


class DimensionError(VerifiedRMPCError, ValueError):
    """An array or set has the wrong shape ("expected 4 rows, got 3")."""


class SetError(VerifiedRMPCError, ValueError):
    """A set operation is undefined for its inputs (unbounded, empty, mismatched)."""


class SpectralRadiusError(SetError):
    """A closed-loop matrix is not Schur stable enough for an invariant-set iteration."""


class NonTerminationError(VerifiedRMPCError, RuntimeError):
    """An iterative set computation did not terminate within its bound."""


class SolverError(VerifiedRMPCError, RuntimeError):
    """A numerical solver failed in a way that leaves no usable result."""


class ReachError(VerifiedRMPCError, RuntimeError):
    """A validated integration or reach-set enclosure could not be established (e.g. no
    a-priori enclosure within the smallest sub-step); the message names the box and the step."""


class CampaignError(VerifiedRMPCError, RuntimeError):
    """A campaign could not complete: a run raised, a worker process died, or the Dask cluster
    failed.  No statistics are returned.  ``failed_run`` is the :class:`RunSpec` of the run that
    failed (``None`` when not known); ``completed_runs`` the summaries of the runs finished
    before the failure, sorted by index (for diagnosis only: they are not a campaign)."""

    def __init__(self, message, failed_run=None, completed_runs=()):
        self.failed_run = failed_run
        self.completed_runs = list(completed_runs)
        super().__init__(message)


class CampaignInterrupted(KeyboardInterrupt):
    """The campaign was interrupted (Ctrl-C): the pending runs were cancelled, the worker
    processes stopped, and no statistics are returned.  A :class:`KeyboardInterrupt`, so it is
    not swallowed by ``except Exception``.  ``completed_runs`` as in :class:`CampaignError`."""

    def __init__(self, message, completed_runs=()):
        self.completed_runs = list(completed_runs)
        super().__init__(message)
