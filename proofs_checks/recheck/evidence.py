"""The evidence a re-check leaves in the certificate, and its replay.

A re-check searches twice: for subdivisions (which pieces a bound has to be cut into before it
is decided) and for the bases of support LPs (which rows carry the dual multipliers).  Neither
search is trusted — a subdivision is sound because its leaves cover the box and each leaf is
decided, a basis because its multipliers are solved exactly and checked — so their outcome can
be recorded once and *replayed*: the checker then only verifies.  ``certify`` records the
evidence of the re-check it runs into the certificate (``recheck.evidence``); a later
``verifiedrmpc recheck`` replays it and searches only where a recorded item does not verify
(a tampered or missing item costs time, never soundness).

Format, per claim id: ``{"trees": [...], "bases": [...]}`` in the order the claim's check asks
for them.  A tree is the preorder of the bisection, one bit per piece (1: cut, 0: a leaf that
was decided), packed into bytes and written in base64 as ``"<bits>:<base64>"``; a support LP's
item is the list of row indices whose exact multipliers bounded the support (the basis), or,
where no basis gave exact nonnegative multipliers, the float multipliers as ``[row, value]``
pairs (their residual is bounded exactly on the polytope).  ``null`` marks a search that did
not end in a proof (nothing to replay).
"""

import base64
import contextlib

__all__ = ["Evidence", "current", "claim", "pack_bits", "unpack_bits"]


def pack_bits(bits):
    """``"<n>:<base64>"`` for a list of 0/1."""
    data = bytearray((len(bits) + 7) // 8)
    for i, b in enumerate(bits):
        if b:
            data[i // 8] |= 0x80 >> (i % 8)
    return f"{len(bits)}:{base64.b64encode(bytes(data)).decode('ascii')}"


def unpack_bits(text):
    """The list of 0/1 of :func:`pack_bits`; raises ``ValueError`` on a malformed string."""
    n, _, b64 = str(text).partition(":")
    n = int(n)
    data = base64.b64decode(b64.encode("ascii"), validate=True)
    if n < 0 or len(data) != (n + 7) // 8:
        raise ValueError("the bit count does not match the data")
    return [(data[i // 8] >> (7 - i % 8)) & 1 for i in range(n)]


class Evidence:
    """Recorded items of one claim (``stored``: the certificate's, to replay) and the items this
    run produced (``recorded``: what the certificate will carry)."""

    def __init__(self, stored=None):
        stored = stored if isinstance(stored, dict) else {}
        self._stored = {k: list(stored.get(k) or []) for k in ("trees", "bases")}
        self._next = {"trees": 0, "bases": 0}
        self.recorded = {"trees": [], "bases": []}
        self.replayed = {"trees": 0, "bases": 0}
        self.searched = {"trees": 0, "bases": 0}

    def take(self, kind):
        """The next stored item of ``kind`` (None when there is none)."""
        i = self._next[kind]
        self._next[kind] += 1
        items = self._stored[kind]
        return items[i] if i < len(items) else None

    def record(self, kind, item, replayed):
        self.recorded[kind].append(item)
        (self.replayed if replayed else self.searched)[kind] += 1

    def text(self):
        """What was verified from the certificate's evidence and what was searched again."""
        r, s = self.replayed, self.searched
        if not any(r.values()) and not any(s.values()):
            return ""
        return (f"evidence: {r['trees']} subdivisions and {r['bases']} LP bases replayed, "
                f"{s['trees']} and {s['bases']} searched")


_CURRENT = [None]


def current():
    """The :class:`Evidence` of the claim being checked, or None outside a re-check."""
    return _CURRENT[0]


@contextlib.contextmanager
def claim(evidence):
    """Make ``evidence`` the current one while a claim is checked."""
    before = _CURRENT[0]
    _CURRENT[0] = evidence
    try:
        yield evidence
    finally:
        _CURRENT[0] = before
