"""The regions of the design: ``Z`` with ``T⁻¹(Z) ⊆ X``, ``Ω = T⁻¹(Z)``, ``X0`` with
``T(X0) ⊆ Z``, verified with outward-rounded enclosures (paper §IV, with its appendix's
numerical mapping replaced by interval methods).

* ``T⁻¹(Z) ⊆ X``: the hull of the preimage of the box Z within a box ``B`` on which T is
  injective is enclosed (closed-form ``T⁻¹`` where its branch is verified on B, else Krawczyk
  branch and bound, :func:`verifiedrmpc.reach.inverse_box`) and compared with X.  A refusal
  names the coordinate and a witness: a point ``z ∈ Z`` whose verified preimage leaves X.
* ``T(X0) ⊆ Z``: the interval enclosure of T over X0 (natural ∩ mean-value, bisected) inside Z.

Every set here is a box; a plant's H-polytope X is handled through its verified containment
test (:meth:`~verifiedrmpc.sets.HPolytope.contains_verified`).
"""

import itertools

import numpy as np

from ..errors import DomainError, ReachError
from ..intervals import bound_range
from ..intervals.rounding import fraction_enclosure
from ..reach.boxes import box_add
from ..reach.integrate import disturbance_radius, remainder_box, apriori_enclosure, krawczyk_image
from ..reach.inverse import newton_point, inverse_box
from ..reach.model import constant_enclosure
from ..sets import Box, HPolytope
from .tolerances import (DISPLACEMENT_DEPTH, IMAGE_BUDGET, PREIMAGE_TOL, WITNESS_GROWTH, WITNESS_RADIUS_REL,
                         WITNESS_TRIALS)

__all__ = ["set_contains_box", "violation_text", "preimage_hull", "verify_z", "verify_x0", "displacement_bound",
           "image_hull"]


def _inner_box(spec):
    lo = [constant_enclosure(v)[1] for v in spec.lower]
    hi = [constant_enclosure(v)[0] for v in spec.upper]
    return lo, hi


def set_contains_box(spec, lo, hi):
    """Rigorous ``box ⊆ S`` for a plant-file set (box or H-polytope): ``(status, worst)`` with
    status ``pass | fail | inconclusive`` and ``worst = (coordinate or row, amount)`` of the
    largest violation (``None`` on pass)."""
    if hasattr(spec, "lower"):
        ilo, ihi = _inner_box(spec)
        olo = [constant_enclosure(v)[0] for v in spec.lower]
        ohi = [constant_enclosure(v)[1] for v in spec.upper]
        worst = None
        status = "pass"
        for i in range(len(lo)):
            for amount, outer_violation in ((ilo[i] - lo[i], olo[i] - lo[i]), (hi[i] - ihi[i], hi[i] - ohi[i])):
                if amount > 0:
                    if worst is None or amount > worst[1]:
                        worst = (i, float(amount))
                    if outer_violation > 0:
                        status = "fail"
                    elif status == "pass":
                        status = "inconclusive"
        return status, worst
    A = np.array([[float(a) for a in row] for row in spec.A])
    b = np.array([constant_enclosure(v)[0] for v in spec.b])        # rounded inward
    status, detail = HPolytope(A, b).contains_verified(Box(lo, hi))
    return status, None if status == "pass" else (detail.get("row"), detail.get("margin_lower_bound"))


def violation_text(spec, worst):
    """The worst violation of :func:`set_contains_box` as text, counting from 1."""
    if worst is None or worst[0] is None:
        return "by an unknown amount"
    what = f"in x{worst[0] + 1}" if hasattr(spec, "lower") else f"in row {worst[0] + 1}"
    return f"{what} by {worst[1]:.3g}" if isinstance(worst[1], (int, float)) else what


def preimage_hull(model, Z, search, tol=PREIMAGE_TOL, closed_form=False, budget=IMAGE_BUDGET):
    """Box enclosing ``{x ∈ search : T(x) ∈ Z}`` (T injective on ``search``), or ``None`` with the
    reason: ``(Box or None, detail)``.

    ``closed_form=True`` asserts that the closed-form ``T⁻¹`` is the right branch on ``search``
    (:func:`verifiedrmpc.reach.regularity.inverse_branch_check` passed there): every preimage in
    ``search`` is then ``T⁻¹(z)``, enclosed over Z by bisection.  Otherwise Krawczyk branch and
    bound (:func:`verifiedrmpc.reach.inverse_box`) — also where the closed form cannot be enclosed
    on Z (an intermediate such as a square root's argument not proved in its domain: Z may hold
    points that are no image of ``search`` at all, or the enclosure is too loose), since the
    preimages in ``search`` are what the design uses either way."""
    if closed_form and model.T_inv is not None:
        try:
            lo, hi, _ = bound_range(model.T_inv.fn, np.asarray(Z[0], dtype=float), np.asarray(Z[1], dtype=float),
                                    tol=tol, budget=budget, backend=model.backend)
            return Box(lo.ravel(), hi.ravel()), ""
        except DomainError:
            pass
    out = inverse_box(model, Z, search, tol=tol)
    if out.box is None:
        return None, out.detail or "the preimage could not be enclosed"
    return out.box, ""


def _verified_preimage_point(model, z, search):
    """A tiny verified box holding the preimage of the point z (Krawczyk), or None."""
    x = newton_point(model, np.array(z, dtype=float), [0.5 * (a + b) for a, b in zip(*search)])
    if x is None:
        return None
    r = WITNESS_RADIUS_REL * (1.0 + np.abs(x))
    for _ in range(WITNESS_TRIALS):
        X = (list(x - r), list(x + r))
        K = krawczyk_image(model, *X, list(z), list(z), center=list(x))
        if K is None:
            return None
        if all(a < b for a, b in zip(X[0], K[0])) and all(a > b for a, b in zip(X[1], K[1])):
            return K
        r = WITNESS_GROWTH * r
    return None


def _witness_outside(model, Z, search, spec, coordinate):
    """A corner z of Z whose verified preimage leaves X in ``coordinate``, or None."""
    lo, hi = Z
    best = None
    for corner in itertools.product(*zip(lo, hi)):
        K = _verified_preimage_point(model, corner, search)
        if K is None:
            continue
        status, worst = set_contains_box(spec, K[0], K[1])
        if status == "fail" and worst is not None and (best is None or worst[1] > best[2]):
            best = (list(corner), K, worst[1])
    if best is None:
        return None
    z, K, amount = best
    return {"z": [float(v) for v in z], "x_lower": [float(v) for v in K[0]], "x_upper": [float(v) for v in K[1]],
            "violation": float(amount)}


def verify_z(model, Z, search, X_spec, closed_form=False, tol=PREIMAGE_TOL):
    """Rigorous ``T⁻¹(Z) ⊆ X`` (within ``search``): ``{status, detail, witness, omega}``
    (``closed_form`` as in :func:`preimage_hull`)."""
    omega, why = preimage_hull(model, Z, search, tol=tol, closed_form=closed_form)
    if omega is None:
        return {"status": "inconclusive", "detail": f"T^-1(Z) not enclosed: {why}", "witness": None, "omega": None}
    status, worst = set_contains_box(X_spec, list(omega.lower), list(omega.upper))
    if status == "pass":
        return {"status": "pass", "detail": "T^-1(Z) lies in X", "witness": None, "omega": omega}
    coordinate = worst[0] if worst is not None and worst[0] is not None else 0
    witness = _witness_outside(model, Z, search, X_spec, coordinate) if hasattr(X_spec, "lower") else None
    if witness is not None:
        return {"status": "fail", "omega": omega, "witness": witness,
                "detail": f"T^-1(Z) leaves X (its enclosure over Z: {violation_text(X_spec, worst)}): the "
                          f"verified preimage of the point z = {[round(v, 6) for v in witness['z']]} of Z lies "
                          f"outside X by {witness['violation']:.3g}"}
    return {"status": "inconclusive", "omega": omega, "witness": None,
            "detail": f"the enclosure of T^-1(Z) exceeds X ({violation_text(X_spec, worst)}), but no point of Z was "
                      "found whose preimage does"}


def image_hull(model, lo, hi, budget=IMAGE_BUDGET):
    """Rigorous box ⊇ ``T(box)`` (natural ∩ mean-value, bisected to ``budget`` pieces)."""
    tlo, thi, _ = bound_range(model.T.fn, np.asarray(lo, dtype=float), np.asarray(hi, dtype=float),
                              budget=budget, backend=model.backend)
    return tlo.ravel().tolist(), thi.ravel().tolist()


def verify_x0(model, X0, Z, budget=IMAGE_BUDGET):
    """Rigorous ``T(X0) ⊆ Z``: ``{status, detail, witness}`` (boxes as (lo, hi) float lists)."""
    tlo, thi = image_hull(model, X0[0], X0[1], budget)
    zlo, zhi = Z
    worst = None
    for i in range(len(zlo)):
        for amount in (zlo[i] - tlo[i], thi[i] - zhi[i]):
            if amount > 0 and (worst is None or amount > worst[1]):
                worst = (i, amount)
    if worst is None:
        return {"status": "pass", "detail": "T(X0) lies in Z", "witness": None}
    # a witness: a corner of X0 whose rigorous image lies outside Z
    for corner in itertools.product(*zip(X0[0], X0[1])):
        c = list(corner)
        clo, chi = model.T.natural(c, c)
        for i in range(len(zlo)):
            if clo[i] > zhi[i] or chi[i] < zlo[i]:
                return {"status": "fail", "witness": {"x": [float(v) for v in c], "z_lower": list(clo), "z_upper": list(chi)},
                        "detail": f"T(X0) leaves Z in z{i + 1}: T at the corner {[round(float(v), 6) for v in c]} of X0 is outside Z"}
    return {"status": "inconclusive", "witness": None,
            "detail": f"the enclosure of T(X0) exceeds Z in z{worst[0] + 1} by {worst[1]:.3g}; no corner of X0 maps outside Z"}


def displacement_bound(model, lo, hi, depth=0):
    """Box ⊇ ``{x(t) − x(0) : x(0) ∈ box, u ∈ U, t ∈ [0, τ]}`` from the validated Taylor form in
    time (the enclosure the W audit uses), bisecting the box when no a-priori enclosure is found:
    the intersample excursion of any set inside the box is at most this."""
    lo, hi = list(lo), list(hi)
    h_hi = fraction_enclosure(model.tau)[1]
    B = apriori_enclosure(model, lo, hi, model.U_lo, model.U_hi, h_hi)
    if B is None:
        if depth >= DISPLACEMENT_DEPTH:
            raise ReachError(f"displacement bound: no a-priori enclosure on {lo}..{hi}, tau = {model.tau}")
        j = max(range(len(lo)), key=lambda i: hi[i] - lo[i])
        cut = lo[j] + 0.5 * (hi[j] - lo[j])
        left_hi, right_lo = list(hi), list(lo)
        left_hi[j], right_lo[j] = cut, cut
        a = displacement_bound(model, lo, left_hi, depth + 1)
        b = displacement_bound(model, right_lo, hi, depth + 1)
        return [min(x, y) for x, y in zip(a[0], b[0])], [max(x, y) for x, y in zip(a[1], b[1])]
    dlo, dhi = model.displacement.both(lo + model.U_lo + [0.0], hi + model.U_hi + [h_hi])
    rlo, rhi = remainder_box(model, 0.0, h_hi, B[0], B[1], model.U_lo, model.U_hi)
    out = box_add(dlo, dhi, rlo, rhi)
    if model.D_lo is not None:
        r = disturbance_radius(model, h_hi, B[0], B[1], model.U_lo, model.U_hi)
        out = box_add(*out, [-r] * model.n, [r] * model.n)
    return out
