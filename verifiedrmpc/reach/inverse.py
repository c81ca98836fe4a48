"""Enclosures of ``T⁻¹`` of a z-space box where SymPy has no closed-form inverse.

For a small z-box ``Z_p``, interval Newton in Krawczyk's form proves that every ``z ∈ Z_p``
has exactly one preimage in a box ``X_p`` and encloses it: a float Newton iterate ``x̃`` for
the midpoint of ``Z_p``, a trial box ``X = x̃ ± r`` from the linearized spread, and the test
``K(X) ⊆ int X`` (:func:`.integrate.krawczyk_image`; R. Krawczyk, Computing 4, 1969;
A. Neumaier, *Interval Methods for Systems of Equations*, CUP 1990, §5.2).  A z-box too wide
for the test is bisected.  Each bound of the hull of ``T⁻¹(Z)`` is found by best-first branch
and bound over such pieces.

Soundness rests on ``T`` being injective on ``search`` (certified by the regularity checks,
e.g. a regular interval Jacobian on the whole convex box): every ``X_p`` is required to lie in
``search``, so the unique preimage found there is *the* preimage of ``z`` in ``search``.  A
piece whose ``X_p`` leaves ``search`` (or that cannot be verified within the budget) makes the
result inconclusive (``box`` None, ``converged`` False): this function never guesses.
"""

import heapq
from dataclasses import dataclass

import numpy as np

from ..sets import Box
from .boxes import as_box, box_contains, box_mid
from .integrate import krawczyk_image
from .tolerances import (INVERSE_BUDGET, INVERSE_TOL, KRAWCZYK_ABS_REL, KRAWCZYK_INFLATION, KRAWCZYK_TRIAL_FACTOR,
                         KRAWCZYK_TRIALS, NEWTON_STEP_REL, NEWTON_STEPS, POSITIVE_FLOOR)

__all__ = ["InverseEnclosure", "inverse_box", "inverse_piece", "newton_point"]

@dataclass(frozen=True)
class InverseEnclosure:
    """``box`` ⊇ ``T⁻¹(Z) ∩ search`` (``None`` when not established: see ``detail``),
    ``pieces`` used, ``converged`` (every bound met its tolerance), ``detail`` (text)."""

    box: object
    pieces: int
    converged: bool
    detail: str = ""


def newton_point(model, z, x0):
    """Float Newton iterate for ``T(x) = z`` from ``x0`` (a construction step only)."""
    n = model.n
    x = np.array(x0, dtype=float)
    for _ in range(NEWTON_STEPS):
        tlo, thi = model.T.natural(x.tolist(), x.tolist())
        r = 0.5 * (np.array(tlo) + np.array(thi)) - z
        mlo, mhi = model.M.natural(x.tolist(), x.tolist())
        J = 0.5 * (np.array(mlo) + np.array(mhi)).reshape(n, n)
        try:
            step = np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return None
        x = x - step
        if not np.all(np.isfinite(x)):
            return None
        if np.all(np.abs(step) <= NEWTON_STEP_REL * (1 + np.abs(x))):
            break
    return x


def inverse_piece(model, Zlo, Zhi, search, x0):
    """A verified box holding the unique preimage in ``search`` of every ``z ∈ Z_p``, or None."""
    n = model.n
    zc = np.array(box_mid(Zlo, Zhi))
    xt = newton_point(model, zc, x0)
    if xt is None:
        return None
    mlo, mhi = model.M.natural(xt.tolist(), xt.tolist())
    J = 0.5 * (np.array(mlo) + np.array(mhi)).reshape(n, n)
    try:
        C = np.linalg.inv(J)
    except np.linalg.LinAlgError:
        return None
    zr = 0.5 * (np.array(Zhi) - np.array(Zlo))
    r = np.abs(C) @ zr
    r = KRAWCZYK_TRIAL_FACTOR * r + KRAWCZYK_ABS_REL * (1.0 + np.abs(xt))
    for _ in range(KRAWCZYK_TRIALS):
        Xlo, Xhi = (xt - r).tolist(), (xt + r).tolist()
        K = krawczyk_image(model, Xlo, Xhi, Zlo, Zhi, center=xt.tolist())
        if K is None:
            return None
        Klo, Khi = K
        if all(a < b for a, b in zip(Xlo, Klo)) and all(a > b for a, b in zip(Xhi, Khi)):
            if not box_contains(search[0], search[1], Xlo, Xhi):
                return "outside"
            return Klo, Khi
        # epsilon-inflation of Krawczyk's image (S. M. Rump, "Verification methods for dense and
        # sparse systems of equations", 1994): inflating every coordinate alike would widen the
        # coordinates that were already right and spoil the contraction
        spread = np.maximum(np.abs(np.array(Klo) - xt), np.abs(np.array(Khi) - xt))
        r = KRAWCZYK_INFLATION * spread + KRAWCZYK_ABS_REL * (1.0 + np.abs(xt))
    return None


def _influence(model, z, x0, search):
    """Weights of the z coordinates: how much each widens the preimage (|C| summed over x,
    relative to the search box), from the Jacobian at a Newton point of ``z``."""
    n = model.n
    x = newton_point(model, np.array(z), x0)
    if x is None:
        return [1.0] * n
    mlo, mhi = model.M.natural(x.tolist(), x.tolist())
    J = 0.5 * (np.array(mlo) + np.array(mhi)).reshape(n, n)
    try:
        C = np.abs(np.linalg.inv(J))
    except np.linalg.LinAlgError:
        return [1.0] * n
    scale = np.maximum(np.array(search[1]) - np.array(search[0]), POSITIVE_FLOOR)
    return ((C / scale[:, None]).sum(axis=0) + POSITIVE_FLOOR).tolist()


def _coordinate_influence(model, X, coordinate):
    """Weights of the z coordinates for the width of ``x_coordinate`` in Krawczyk's image over
    the box X: ``|C_ij| + sum_l |G_il| |C_lj|`` with ``G = I - C M(X)`` (a heuristic that picks
    the coordinate to split; soundness does not depend on it)."""
    n = model.n
    mlo, mhi = model.M.natural(*X)
    Mlo = np.array(mlo).reshape(n, n)
    Mhi = np.array(mhi).reshape(n, n)
    try:
        C = np.linalg.inv(0.5 * (Mlo + Mhi))
    except np.linalg.LinAlgError:
        return [1.0] * n
    G = np.maximum(np.abs(np.eye(n) - C @ Mlo), np.abs(np.eye(n) - C @ Mhi))
    w = np.abs(C[coordinate]) + G[coordinate] @ np.abs(C)
    if not np.all(np.isfinite(w)):
        return [1.0] * n
    return (w + POSITIVE_FLOOR).tolist()


def _split_z(Zlo, Zhi, weight):
    j = max(range(len(Zlo)), key=lambda i: (Zhi[i] - Zlo[i]) * weight[i])
    cut = Zlo[j] + 0.5 * (Zhi[j] - Zlo[j])
    left_hi, right_lo = list(Zhi), list(Zlo)
    left_hi[j] = cut
    right_lo[j] = cut
    return (Zlo, left_hi), (right_lo, Zhi)


def _extreme(model, Z, search, coordinate, sign, tol, budget, x0):
    """Best-first bound of ``max sign * x_coordinate`` over ``T⁻¹(Z) ∩ search``:
    ``(bound, pieces, converged)`` or a string saying why none was established."""
    scale = max(search[1][coordinate] - search[0][coordinate], POSITIVE_FLOOR)
    heap = []
    counter = 0
    pending = [Z]
    pieces = 0
    while pending or heap:
        while pending:
            Zlo, Zhi = pending.pop()
            pieces += 1
            if pieces > budget:
                return f"no verified preimage bound within {budget} pieces"
            X = inverse_piece(model, Zlo, Zhi, search, x0)
            if X == "outside":
                # the verified box is too wide for the search box, or the preimage is outside it
                if all((b - a) <= tol * max(sb - sa, POSITIVE_FLOOR)
                       for a, b, sa, sb in zip(Zlo, Zhi, search[0], search[1])):
                    return "a verified preimage leaves the search box (T may not be injective there)"
                X = None
            if X is None:
                if max(b - a for a, b in zip(Zlo, Zhi)) == 0.0:
                    return "Krawczyk's test fails on a point of Z"
                pending.extend(_split_z(Zlo, Zhi, _influence(model, box_mid(Zlo, Zhi), x0, search)))
                continue
            counter += 1
            bound = X[1][coordinate] if sign > 0 else -X[0][coordinate]
            heapq.heappush(heap, (-bound, counter, (Zlo, Zhi), X))
        neg_bound, _, (Zlo, Zhi), X = heapq.heappop(heap)
        width = X[1][coordinate] - X[0][coordinate]
        if width <= tol * scale or pieces >= budget:
            return -neg_bound, pieces, width <= tol * scale
        x0 = box_mid(*X)
        pending.extend(_split_z(Zlo, Zhi, _coordinate_influence(model, X, coordinate)))
    return "the preimage is empty"


def inverse_box(model, Z, search, tol=INVERSE_TOL, budget=INVERSE_BUDGET):
    """The interval hull of ``T⁻¹(Z) ∩ search``, enclosed (see the module docstring).

    Parameters
    ----------
    model : CompiledPlant
    Z : Box or (lower, upper)
        The z-space box.
    search : Box or (lower, upper)
        An x-space box on which ``T`` is injective (the caller's responsibility: the
        regularity checks certify it).
    tol : float
        Each bound is refined until its piece is narrower than ``tol`` times the search box.
    budget : int
        Pieces per bound; beyond it the bound is still sound, ``converged`` False.
    """
    Zlo, Zhi = as_box(Z, model.n, "inverse_box Z")
    Slo, Shi = as_box(search, model.n, "inverse_box search")
    x0 = box_mid(Slo, Shi)
    lo, hi = [], []
    pieces = 0
    converged = True
    for i in range(model.n):
        for sign in (-1, 1):
            out = _extreme(model, (Zlo, Zhi), (Slo, Shi), i, sign, tol, budget, x0)
            if isinstance(out, str):
                return InverseEnclosure(box=None, pieces=pieces, converged=False,
                                        detail=f"x{i + 1} {'upper' if sign > 0 else 'lower'} bound: {out}")
            bound, used, ok = out
            pieces += used
            converged = converged and ok
            if sign > 0:
                hi.append(bound)
            else:
                lo.append(-bound)
    return InverseEnclosure(box=Box(lo, hi), pieces=pieces, converged=converged)
