"""The tube scheme's start region, re-checked with this checker's own means.

A certificate with a region states ``Z0 = {z : A z <= b}`` (float rows, read as the rationals they
are) with its vertex set, the offsets ``P_b`` of ``P = {A z <= P_b}`` and one plan per vertex of
P.  Checked here, exactly:

* the vertex sets of Z0 and of P, enumerated in rational arithmetic by a walk on the vertex
  graph (every edge of a vertex leaves it along ``d`` with ``A_B d = −e_i`` for a basis B of its
  tight rows; a ratio test finds the next vertex; a polytope's graph is connected), started from
  a stored vertex that is shown to be one; the stored vertex set must be exactly that set;
* ``Z0 ⊆ Z`` (the vertices), ``T(X0) ⊆ Z0`` (Arb balls of T on pieces of X0 against every row),
  ``X0_reach ⊇ {x ∈ X : T(x) ∈ Z0}`` (the closed-form T⁻¹ enclosed on Z0's box hull inside
  X0_reach; T injective on a box containing X, so no other state of X maps there);
* ``P ⊇ Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄]`` row by row (``P_b ≥ b + h_{Ẽ_max}(a) + |a|ᵀ r̄``, exact
  zonotope supports), and each plan replayed exactly at its vertex of P (the exact rational
  point, not the box the tool checked): by convexity every estimate of a start in the region
  has a feasible plan.
"""

import itertools
from fractions import Fraction

from .balls import Enclosure, Undecided, bisect_until, compile_expr, evaluate, exact
from .context import BUDGET, CONFIRMED, NOT, REFUTED, balls_of, pieces_text
from .linear import dot, mat, vec, zonotope_support

__all__ = ["vertex_set", "region_x0", "region_points"]

#: a vertex graph with more vertices than this is not walked (the certificate is not confirmed)
MAX_VERTICES = 20000


def _solve(M, y):
    """The exact solution of the square system ``M x = y``, or None when M is singular."""
    n = len(M)
    R = [list(row) + [v] for row, v in zip(M, y)]
    for col in range(n):
        piv = next((r for r in range(col, n) if R[r][col] != 0), None)
        if piv is None:
            return None
        R[col], R[piv] = R[piv], R[col]
        for r in range(n):
            if r != col and R[r][col] != 0:
                f = R[r][col] / R[col][col]
                R[r] = [a - f * c for a, c in zip(R[r], R[col])]
    return [R[i][n] / R[i][i] for i in range(n)]


def _tight(H, h, w):
    """The rows tight at w, or None when w violates a row."""
    out = []
    for k, (row, b) in enumerate(zip(H, h)):
        s = b - dot(row, w)
        if s < 0:
            return None
        if s == 0:
            out.append(k)
    return out


def _rank(rows):
    M = [list(r) for r in rows]
    rank, cols = 0, len(M[0]) if M else 0
    for col in range(cols):
        piv = next((r for r in range(rank, len(M)) if M[r][col] != 0), None)
        if piv is None:
            continue
        M[rank], M[piv] = M[piv], M[rank]
        for r in range(len(M)):
            if r != rank and M[r][col] != 0:
                f = M[r][col] / M[rank][col]
                M[r] = [a - f * c for a, c in zip(M[r], M[rank])]
        rank += 1
    return rank


def is_vertex(H, h, w):
    tight = _tight(H, h, w)
    return tight is not None and _rank([H[k] for k in tight]) == len(w)


def vertex_set(H, h, start):
    """The exact vertex set of the bounded polytope ``{H z <= h}`` (rationals), walked from the
    vertex ``start`` (module docstring); None when the polytope is unbounded along an edge or has
    more than ``MAX_VERTICES`` vertices."""
    n = len(start)
    seen = {tuple(start)}
    todo = [tuple(start)]
    while todo:
        w = list(todo.pop())
        tight = _tight(H, h, w)
        for basis in itertools.combinations(tight, n):
            Hb = [H[k] for k in basis]
            for i in range(n):
                d = _solve(Hb, [Fraction(-1) if j == i else Fraction(0) for j in range(n)])
                if d is None:
                    break                                  # a singular basis: try the next
                step = None
                for row, b in zip(H, h):
                    rate = dot(row, d)
                    if rate > 0:
                        t = (b - dot(row, w)) / rate
                        step = t if step is None else min(step, t)
                if step is None:
                    return None                            # unbounded
                if step == 0:
                    continue                               # degenerate: another basis has this edge
                nxt = tuple(a + step * c for a, c in zip(w, d))
                if nxt not in seen:
                    if len(seen) >= MAX_VERTICES:
                        return None
                    seen.add(nxt)
                    todo.append(nxt)
    return seen


def _stored_vertices(rows, key):
    try:
        return [tuple(Fraction(str(v)) for v in w) for w in rows]
    except (ValueError, ZeroDivisionError, TypeError):
        raise ValueError(f"{key}: a vertex is not an exact rational") from None


def region_x0(ctx, X0):
    """The region's part of ``x0_sound`` (module docstring): ``(status, detail)``."""
    from .preimage import Krawczyk, enclose_inverse, injective, injectivity_box, krawczyk_enclose, t_inverse
    Z0 = ctx.sets["Z0"]
    H, h = mat(Z0["A"]), vec(Z0["b"])
    try:
        stored = _stored_vertices(Z0.get("vertices") or [], "sets.Z0.vertices")
    except ValueError as exc:
        return REFUTED, str(exc)
    if not stored or any(len(w) != ctx.n for w in stored):
        return NOT, "sets.Z0 gives no vertices of the plant's dimension"
    if not is_vertex(H, h, list(stored[0])):
        return REFUTED, "the first stored vertex of Z0 is not a vertex of its rows (exact)"
    verts = vertex_set(H, h, list(stored[0]))
    if verts is None:
        return NOT, "the vertex set of Z0's rows could not be walked (unbounded or too many vertices)"
    if verts != set(stored):
        return REFUTED, (f"the stored vertices of Z0 ({len(set(stored))}) are not the exact vertex set of its rows "
                         f"({len(verts)} vertices)")
    Z = ctx.box("Z")
    if Z is None or any(not (a <= v <= b) for w in verts for v, a, b in zip(w, Z[0], Z[1])):
        return REFUTED, "a vertex of Z0 lies outside Z (exact)"
    # T(X0) ⊆ Z0: every row's bound of a_kᵀ T(x) on pieces of X0
    fns = [compile_expr(t, ctx.der.states) for t in ctx.der.T]
    rows = [(row, exact(b)) for row, b in zip(H, h)]

    def holds(lo, hi):
        try:
            vals = evaluate(fns, balls_of(lo, hi))
        except Undecided:
            return None
        for row, b in rows:
            s = sum((exact(a) * v for a, v in zip(row, vals) if a != 0), exact(0))
            if not bool(s <= b):
                return None
        return True

    status, pieces, _ = bisect_until(X0[0], X0[1], holds, BUDGET)
    if status != "proven":
        return NOT, f"T(X0) ⊆ Z0 not decided within {BUDGET} pieces"
    reach = (ctx.ctrl.get("initial_input_boxes") or {}).get("X0_reach")
    if reach is None:
        return NOT, "the certificate gives no X0_reach"
    if injective(ctx)[0] != "proven":
        return NOT, "T is not proven injective on a box containing X: the region's preimage is not decided"
    got = t_inverse(ctx)
    hull = ([min(w[i] for w in verts) for i in range(ctx.n)], [max(w[i] for w in verts) for i in range(ctx.n)])
    target = (vec(reach[0]), vec(reach[1]))
    if got is None:                     # no closed form: Krawczyk's test in the injectivity box
        st, inv_pieces, _ = krawczyk_enclose(Krawczyk(ctx, injectivity_box(ctx)), hull, target)
    else:
        inv, zs = got
        st, inv_pieces, _ = enclose_inverse(inv, zs, [Enclosure([e], zs) for e in inv], hull, target, BUDGET)
    if st != "proven":
        return NOT, f"T^-1 of Z0's box hull not proven inside X0_reach within {BUDGET} pieces"
    return CONFIRMED, (f"Z0's {len(verts)} vertices are exactly the vertex set of its rows (a rational walk of its "
                       f"vertex graph) and lie in Z; T(X0) ⊆ Z0 ({pieces_text(pieces)}, Arb balls against every "
                       f"row); T^-1 of Z0's box hull lies in X0_reach ({pieces_text(inv_pieces)})")


def region_points(ctx):
    """``(plans, points, why)`` for ``initial_feasibility`` with a region: the stored plans ordered
    by the exact vertices of ``P = {A z <= P_b}`` (each plan's point the exact vertex), after
    ``P ⊇ Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄]`` is shown row by row; ``why`` names what fails (then the
    status, REFUTED or NOT, is its first item)."""
    from .invariance import zonotope_of
    Z0 = ctx.sets["Z0"]
    H, h = mat(Z0["A"]), vec(Z0["b"])
    region = ctx.ctrl.get("region") or {}
    if "P_b" not in region or len(region["P_b"]) != len(h):
        return None, None, (NOT, "the certificate gives no offsets P_b of the plans' polytope")
    c = vec(region["P_b"])
    Et = zonotope_of(ctx, "E_tilde_max")
    if Et is None:
        return None, None, (NOT, "the certificate gives no Ẽ_max zonotope")
    r_bar = vec(ctx.ctrl["r_bar"])
    for k, row in enumerate(H):
        need = h[k] + zonotope_support(row, *Et) + sum((abs(a) * r for a, r in zip(row, r_bar)), Fraction(0))
        if c[k] < need:
            return None, None, (REFUTED, f"P's row {k + 1} does not contain Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄]: P_b "
                                         f"{float(c[k]):.6g} below {float(need):.6g} (exact)")
    plans = ctx.ctrl.get("vertex_plans") or []
    by_vertex = {}
    for p in plans:
        try:
            by_vertex[_stored_vertices([p.get("vertex") or []], "controller.vertex_plans.vertex")[0]] = p
        except ValueError as exc:
            return None, None, (REFUTED, str(exc))
    for w, p in by_vertex.items():
        # the controller's k = 0 fallback combines the plans at their boxes' midpoints: each
        # stated box must hold its vertex (exactly), or the combination rests on other points
        box = p.get("box")
        if box is not None:
            try:
                lo, hi = vec(box[0]), vec(box[1])
            except (TypeError, ValueError, IndexError):
                return None, None, (NOT, "controller.vertex_plans.box: not a pair of vectors")
            if len(lo) != len(w) or len(hi) != len(w) or any(not (a <= v <= b) for a, v, b in zip(lo, w, hi)):
                return None, None, (NOT, f"controller.vertex_plans.box: the box of the plan at "
                                         f"{[float(v) for v in w]} does not contain its vertex")
    start = next(iter(by_vertex), None)
    if start is None or len(start) != ctx.n or not is_vertex(H, c, list(start)):
        return None, None, (NOT, "no stored plan sits at a vertex of P")
    verts = vertex_set(H, c, list(start))
    if verts is None:
        return None, None, (NOT, "the vertex set of P could not be walked (unbounded or too many vertices)")
    missing = [w for w in verts if w not in by_vertex]
    if missing:
        return None, None, (NOT, f"{len(missing)} of the {len(verts)} vertices of P carry no plan (first "
                                 f"{[float(v) for v in missing[0]]})")
    order = sorted(verts)
    return [by_vertex[w] for w in order], [list(w) for w in order], None
