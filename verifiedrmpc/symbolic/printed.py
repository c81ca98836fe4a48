"""Comparison of printed formulas (a plant file's ``[printed]`` table) with the derivation.

The derivation is the source of truth; this module only says, entry by entry, whether a
printed formula is the same function, and gives a numeric witness where it is not.
"""

import random

import sympy

from ..errors import LinearizationError
from .linearization import is_identically_zero, region_samples, simplify_bounded

__all__ = ["compare_printed"]


def compare_printed(plant, lin, seed=0):
    """Compare ``plant.printed`` with ``lin``; returns a list of dicts.

    Each dict: ``quantity`` (``"T[4]"``, ``"R[1,1]"``: positions count from 1; vectors ``T``,
    ``b``, ``u`` have one index, the matrix ``R`` two), ``status``
    (``agrees | differs | undecided``), ``printed``, ``derived``, ``difference`` (strings), and
    for ``differs`` a ``witness``: a point of X (and v) with both values to 15 digits.
    """
    derived = {"T": lin.T, "b": lin.b, "R": lin.R, "u": lin.u}
    placeholder = {sympy.Symbol(f"v{i + 1}", real=True): lin.v[i] for i in range(lin.m)}
    symbols = list(lin.states) + list(lin.v)
    out = []
    for key in ("T", "b", "R", "u"):
        if key not in plant.printed:
            continue
        P = plant.printed[key].subs(placeholder)
        D = derived[key]
        for idx in range(P.rows * P.cols):
            r, c = divmod(idx, P.cols)
            label = f"{key}[{r + 1},{c + 1}]" if key == "R" else f"{key}[{r + 1}]"
            diff = simplify_bounded(P[r, c] - D[r, c])
            entry = {"quantity": label, "printed": str(P[r, c]), "derived": str(D[r, c]),
                     "difference": str(diff)}
            try:
                same = is_identically_zero(diff, symbols)
                entry["status"] = "agrees" if same else "differs"
            except LinearizationError:
                entry["status"] = "undecided"
            if entry["status"] == "differs":
                entry["witness"] = _witness(P[r, c], D[r, c], plant, lin, seed, with_v=key == "u")
            out.append(entry)
    return out


def _witness(printed, derived, plant, lin, seed, with_v):
    """A point of X (v in [-1, 1]) where the two differ most among a few seeded samples
    (:func:`~verifiedrmpc.symbolic.linearization.region_samples`)."""
    rng = random.Random(seed)
    best = None
    for point in region_samples(plant, count=8, seed=seed):
        subs = dict(zip(lin.states, point))
        subs.update({v: sympy.Rational(rng.randint(-1000, 1000), 1000) for v in lin.v})
        p_val = printed.evalf(15, subs=subs)
        d_val = derived.evalf(15, subs=subs)
        gap = abs(p_val - d_val)
        if best is None or gap > best[0]:
            best = (gap, subs, p_val, d_val)
    _, subs, p_val, d_val = best
    shown = {k: v for k, v in subs.items() if with_v or k not in lin.v}
    return {"point": {str(k): str(sympy.N(v, 6)) for k, v in shown.items()},
            "printed_value": str(p_val), "derived_value": str(d_val)}
