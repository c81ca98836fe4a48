"""Domains of the interval operations: the exception an operation raises where its argument may
leave its real domain, and what each operation needs (IEEE 1788 decorations reduced to "defined
on the whole box or not", see :mod:`.fast`)."""

__all__ = ["OutsideDomain", "NEEDS", "DOMAIN_OPS"]


class OutsideDomain(Exception):
    """An operation's argument enclosure may leave its real domain.

    ``requirement`` says what the operation needs (``"an argument >= 0"``), ``operand`` which
    operand is meant (0, or 1 for a divisor), ``mask`` the boxes concerned in a batch (a boolean
    array, or ``None`` on one box).
    """

    def __init__(self, requirement, operand=0, mask=None):
        super().__init__(requirement)
        self.requirement = requirement
        self.operand = operand
        self.mask = mask


NEEDS = {
    "sqrt": "an argument >= 0", "log": "an argument > 0", "div": "a divisor that cannot be 0",
    "recip": "an argument that cannot be 0",
    "tan": "an argument that cannot reach a pole pi/2 + k*pi (and |argument| <= 2^20)",
    "asin": "an argument in [-1, 1]", "acos": "an argument in [-1, 1]",
    "atanh": "an argument in (-1, 1)", "powr+": "a base >= 0", "powr-": "a base > 0",
}
DOMAIN_OPS = frozenset(("sqrt", "log", "div", "recip", "tan", "asin", "acos", "atanh", "powr"))
