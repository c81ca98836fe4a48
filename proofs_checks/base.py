"""What every claim module shares: the result format and the context the claims read.

A claim result is ``{"id", "status", "kind", "detail", "witness"}`` with ``status`` in
``pass | fail | inconclusive | not_applicable`` and ``kind`` in ``rigorous | empirical``.
*fail* carries a witness anyone can re-check where one exists; *inconclusive* is a status of its
own and never counts as *pass*.
"""

from dataclasses import dataclass, field

__all__ = ["claim", "Context", "STATUSES", "KINDS"]

STATUSES = ("pass", "fail", "inconclusive", "not_applicable")
KINDS = ("rigorous", "empirical")


def claim(id_, status, kind, detail, witness=None, **extra):
    """A claim result (module docstring)."""
    if status not in STATUSES:
        raise ValueError(f"claim {id_}: status must be one of {STATUSES}, found {status!r}")
    if kind not in KINDS:
        raise ValueError(f"claim {id_}: kind must be one of {KINDS}, found {kind!r}")
    out = {"id": id_, "status": status, "kind": kind, "detail": detail, "witness": witness}
    out.update(extra)
    return out


@dataclass
class Context:
    """What the claims read: the plant, its linearization, the design (whose stored sets the
    rigorous claims re-verify), a model compiled with the chosen backend, and the campaign
    (``None`` when no campaign ran)."""

    plant: object
    lin: object
    design: object
    model: object
    backend: str
    campaign: object = None
    cache: dict = field(default_factory=dict)

    def missing(self, *names):
        """The names among ``names`` whose set the design did not compute."""
        return [n for n in names if self.design.sets.get(n) is None]
