"""The certified start region of the tube scheme: a polytope ``Z0`` in z, not a box in x.

**Why not a box.**  The most constrained QP at ``k = 0`` (λ = 0, ``Z ⊖ S``, the fixed table box
``V₀`` at ``j = 0``, the tightened table boxes after it, ``P_f``) has a convex feasible set ``F``
in the estimate ``ẑ_0`` (a projection of a polytope).  A box ``X0`` of states reaches ``F`` only
through the box hull of ``T(X0 ⊕ E) ⊕ [−r̄, r̄]``, which touches ``F`` in one coordinate and wastes
the rest; the region here follows ``F``'s shape.

**The construction** (one function each below):

* ``Z0 = {z : D z <= b}`` with fixed row directions ``D`` (the coordinate axes and the pairwise
  diagonals ``e_i ± q_ij e_j``, ``q_ij`` a dyadic near the ratio of Z's half-widths, so every
  entry of D is exact and small) and offsets ``b`` rounded to a dyadic grid (:func:`directions`).
  With :data:`ADAPTED_DIRECTIONS` (the default) the rows are instead adapted to F's facets by
  cutting planes, each rounded to a few-bit dyadic (:mod:`.region_shape`, a float proposal; the
  fixed rows are the fallback of a round whose adapted rows give no certified region).
  Its vertex set is enumerated **exactly** in rational arithmetic (pycddlib in fraction mode).
* ``P = {z : D z <= b + e}`` with ``e_k`` an upper bound of the support of ``Ẽ_max ⊕ [−r̄, r̄]``
  in the direction ``d_k``; then ``Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄] ⊆ P`` row by row (the support of a
  Minkowski sum is the sum of the supports).
* At every exact vertex ``w`` of ``P`` a plan is found (float LP) and checked **rigorously on
  the box** ``[w]`` of doubles enclosing ``w`` (outward-rounded nominal, every row with the upper
  end of its enclosure).  ``F`` is convex and holds every box, so it holds ``conv ∪ [w] ⊇ P``:
  every estimate ``ẑ_0 = mid T(x̂_0)`` of a start with ``T(x_0) ∈ Z0`` has a feasible plan.
* ``X0_reach``, the box the initial input boxes are computed from, is a rigorous hull of the
  preimage of Z0's box hull (as Ω is of Z): every start of ``𝒳0`` lies in it.
* The offsets are chosen for volume: the supports ``s_k`` of ``F`` along ``d_k`` (one LP each),
  ``P(α) = {D z <= α s}`` for the largest ``α`` with every vertex feasible (bisection, float
  LPs), then each row's offset raised in turn while the vertices stay feasible (a float
  construction; only the final rigorous check certifies).  The initial input boxes depend on
  ``X0_reach`` and ``F`` on them: rounds alternate (:func:`region_and_plans`).

The certified region is ``𝒳0 = {x ∈ X : T(x) ∈ Z0}``; membership is :func:`membership`.
"""

import itertools
import functools
import math
from fractions import Fraction

import numpy as np
import scipy.optimize

from ..errors import ReachError, VerifiedRMPCError
from ..reach.model import set_box
from ..sets import Box, HPolytope, rigor
from .initial import initial_input_boxes, reach_sequence
from .regions import image_hull, preimage_hull, set_contains_box
from .terminal import check_result
from .zsearch import box_lists

__all__ = ["directions", "exact_vertices", "float_vertices", "error_offsets", "Region", "choose_offsets",
           "certify_region", "membership", "polytope_volume", "region_score", "region_and_plans", "largest_box_inside",
           "verify_region", "stage_region", "interval_dot_upper", "region_box", "region_initial_feasibility"]

#: bits of the dyadic grid the offsets of Z0 are rounded down to (relative to Z's scale)
OFFSET_BITS = 24
#: mantissa bits of the diagonal ratios q_ij
RATIO_BITS = 3
#: bisection steps of the uniform scale α, and of each row's offset in the ascent
ALPHA_STEPS = 14
ROW_STEPS = 5
#: rounds of the ascent over all rows
ASCENT_ROUNDS = 2
#: the final offsets are pulled in by this fraction of each row's offset before the rigorous check
FINAL_SHRINK = 2.0 ** -12


def _dyadic(x, bits):
    """``x > 0`` rounded to ``bits`` significant bits (exact in binary)."""
    m, e = math.frexp(x)
    return math.ldexp(round(math.ldexp(m, bits)), e - bits)


def directions(z_half):
    """The row directions D of Z0 (module docstring): ``±e_i`` and ``±e_i ± q_ij e_j`` (i < j),
    ``q_ij`` the ratio ``z_half_i / z_half_j`` to ``RATIO_BITS`` bits."""
    n = len(z_half)
    rows = []
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        rows += [e, -e]
    for i, j in itertools.combinations(range(n), 2):
        q = _dyadic(float(z_half[i]) / float(z_half[j]), RATIO_BITS)
        for sj in (1.0, -1.0):
            d = np.zeros(n)
            d[i], d[j] = 1.0, sj * q
            rows += [d, -d]
    return np.array(rows)


def _cdd_vertices(A, b, number_type):
    import cdd
    if number_type == "fraction":
        rows = [[Fraction(float(bi))] + [-Fraction(float(a)) for a in Ai] for Ai, bi in zip(A, b)]
    else:
        rows = [[float(bi)] + [-float(a) for a in Ai] for Ai, bi in zip(A, b)]
    mat = cdd.Matrix(rows, number_type=number_type)
    mat.rep_type = cdd.RepType.INEQUALITY
    gen = cdd.Polyhedron(mat).get_generators()
    out = []
    for row in gen:
        if row[0] == 0:
            raise VerifiedRMPCError("the start region's polytope is unbounded")
        out.append(tuple(row[1:]))
    return out


def exact_vertices(A, b):
    """The vertex set of ``{z : A z <= b}`` (A, b doubles, read as the rationals they are) in exact
    rational arithmetic, as tuples of Fractions (pycddlib, fraction mode)."""
    return [tuple(Fraction(v) for v in w) for w in _cdd_vertices(A, b, "fraction")]


def float_vertices(A, b):
    """The vertices of ``{z : A z <= b}`` in floating point (for the search only)."""
    return np.array(_cdd_vertices(A, b, "float"), dtype=float)


def error_offsets(D, E_tilde, r_bar):
    """``e_k >= h_{Ẽ_max ⊕ [−r̄, r̄]}(d_k)``, rounded up: the support of the zonotope (outward) plus
    ``|d_k|ᵀ r̄``."""
    h = np.asarray(E_tilde.support_upper(D), dtype=float)
    rb = rigor.matvec_enclosure(np.abs(D), np.asarray(r_bar, dtype=float))[1]
    return rigor.add_up(h, rb)


def polytope_volume(vertices):
    """Float volume of the convex hull of the vertices (0 for a flat set)."""
    from scipy.spatial import ConvexHull, QhullError
    V = np.asarray(vertices, dtype=float)
    if len(V) <= V.shape[1]:
        return 0.0
    try:
        return float(ConvexHull(V).volume)
    except (QhullError, ValueError):
        return 0.0


class _Feasibility:
    """Float feasibility of points of F (the most constrained k = 0 QP), cached by point."""

    def __init__(self, problem):
        self.problem = problem
        self.cache = {}
        self.last_bad = None

    def point(self, z):
        key = tuple(np.round(np.asarray(z, dtype=float), 15))
        if key not in self.cache:
            self.cache[key] = self.problem.plan_at(z) is not None
            if not self.cache[key]:
                self.last_bad = np.asarray(z, dtype=float)
        return self.cache[key]

    def all(self, points):
        """Every point feasible?  The points nearest the last infeasible one are tried first (a
        search's trials fail where the last one failed), so a failing trial costs few LPs."""
        if self.last_bad is not None and len(points) > 1:
            pts = np.asarray(points, dtype=float)
            points = pts[np.argsort(np.abs(pts - self.last_bad).sum(axis=1), kind="stable")]
        return all(self.point(z) for z in points)


def supports(problem, D):
    """``max d_kᵀ z`` over F for every row of D (float LPs; ``inf`` where unbounded)."""
    Gv, Gz, h = problem.rows()
    hm = h - problem.mu * (1.0 + np.abs(h))
    P = Gv.shape[1]
    A_ub = np.hstack([Gv, Gz])
    out = []
    for d in D:
        c = np.concatenate([np.zeros(P), -np.asarray(d, dtype=float)])
        res = scipy.optimize.linprog(c, A_ub=A_ub, b_ub=hm, bounds=[(None, None)] * A_ub.shape[1], method="highs")
        out.append(-res.fun if res.status == 0 else (np.inf if res.status == 3 else -np.inf))
    return np.array(out)


def _grid(b, scale):
    """Offsets rounded down to the dyadic grid of ``scale · 2^-OFFSET_BITS``."""
    step = math.ldexp(1.0, math.frexp(scale)[1] - OFFSET_BITS)
    return np.floor(np.asarray(b, dtype=float) / step) * step


def choose_offsets(problem, D, e, cap, scale, start=None):
    """Offsets ``b`` of Z0 (module docstring, a float construction): the largest uniform scale of
    F's supports whose ``P = {D z <= b + e}`` has every vertex feasible, then each row raised in
    turn; ``cap`` bounds each row (Z0 inside the box the initial input boxes were formed on).
    ``start``: offsets known feasible for a smaller F (the previous round's), ascended from when
    they beat the uniform scale.  Returns ``b`` or None when not even a small region is feasible."""
    feas = _Feasibility(problem)
    s = supports(problem, D)
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        return None
    top = np.minimum(s - e, cap)
    if np.any(top <= 0):
        return None

    def ok(b):
        if np.any(b <= 0):
            return False
        try:
            return feas.all(float_vertices(D, b + e))
        except (VerifiedRMPCError, RuntimeError):
            return False

    lo, hi = 0.0, 1.0
    if ok(_grid(top, scale)):
        lo = 1.0
    else:
        for _ in range(ALPHA_STEPS):
            mid = 0.5 * (lo + hi)
            if ok(_grid(mid * top, scale)):
                lo = mid
            else:
                hi = mid
    b = _grid(lo * top, scale) if lo > 0.0 else None
    if start is not None:
        warm = _grid(np.minimum(start, top), scale)
        if ok(warm) and (b is None or polytope_volume(float_vertices(D, warm)) > polytope_volume(float_vertices(D, b))):
            b = warm
    if b is None:
        return None
    for _ in range(ASCENT_ROUNDS):
        grown = False
        for k in range(len(b)):
            if b[k] >= top[k]:
                continue
            a, c = b[k], top[k]
            trial = b.copy()
            trial[k] = c
            if ok(_grid(trial, scale)):
                b = _grid(trial, scale)
                grown = True
                continue
            for _ in range(ROW_STEPS):
                mid = 0.5 * (a + c)
                trial[k] = mid
                if ok(_grid(trial, scale)):
                    a = mid
                else:
                    c = mid
            if a > b[k]:
                trial[k] = a
                b = _grid(trial, scale)
                grown = True
        if not grown:
            break
    return b


class Region:
    """A certified start region: ``Z0 = {z : D z <= b}`` with its exact vertices, the polytope
    ``P = {D z <= c}`` (``c >= b + e``) whose exact vertices carry the verified plans, and the box
    ``X0_reach`` containing ``{x ∈ X : T(x) ∈ Z0}``."""

    def __init__(self, D, b, c, vertices, plans, X0_reach, boxes):
        self.D = np.asarray(D, dtype=float)
        self.b = np.asarray(b, dtype=float)
        self.c = np.asarray(c, dtype=float)
        self.vertices = vertices            # exact vertices of Z0 (tuples of Fractions)
        self.plans = plans                  # [{"vertex": exact strings, "box": [lo, hi], "plan": (N, m)}]
        self.X0_reach = X0_reach
        self.boxes = boxes                  # the initial input boxes the plans were checked with

    @functools.cached_property
    def volume(self):
        """Float volume of Z0 (its vertices are fixed once the region is built)."""
        return polytope_volume([[float(v) for v in w] for w in self.vertices])

    def to_json(self):
        return {"A": self.D.tolist(), "b": self.b.tolist(),
                "vertices": [[str(v) for v in w] for w in self.vertices]}


def _box_of(w):
    """The smallest box of doubles containing the rational point ``w``."""
    lo, hi = [], []
    for v in w:
        f = float(v)
        q = Fraction(f)
        lo.append(f if q <= v else float(np.nextafter(f, -np.inf)))
        hi.append(f if q >= v else float(np.nextafter(f, np.inf)))
    return lo, hi


def certify_region(problem, D, b, e):
    """The rigorous part: round ``c = b + e`` up, enumerate P's vertices exactly, and at each find
    a plan (LP at the box's midpoint) verified on the box of doubles around the vertex.  Returns
    ``(plans, None)`` or ``(None, why)`` at the first vertex without one."""
    c = rigor.add_up(np.asarray(b, dtype=float), np.asarray(e, dtype=float))
    plans = []
    for w in exact_vertices(D, c):
        lo, hi = _box_of(w)
        mid = 0.5 * (np.asarray(lo) + np.asarray(hi))
        plan = problem.plan_at(mid)
        if plan is None:
            return None, f"no plan at the vertex {[float(v) for v in w]} of P"
        chk = problem.check_box(lo, hi, plan)
        if not chk.ok:
            return None, (f"the plan at the vertex {[float(v) for v in w]} of P fails the rigorous check at "
                          f"{chk.worst} (slack {chk.min_slack:.3g})")
        plans.append({"vertex": [str(v) for v in w], "box": [lo, hi], "plan": plan.tolist()})
    return (plans, c), None


def membership(model, D, b, X_spec, x):
    """Is ``x`` a certified start, ``x ∈ X`` and ``T(x) ∈ Z0 = {D z <= b}``?  Decided with an
    outward-rounded enclosure of ``T(x)``: ``("certified" | "not certified" | "undecided",
    margin, row)`` — ``margin`` the smallest ``b_k − d_kᵀ T(x)`` over the rows (its lower bound
    when certified, its upper bound when a row is proven violated; a float estimate otherwise),
    ``row`` the row that decides (``"X"`` when x lies outside X)."""
    x = [float(v) for v in x]
    if not all(math.isfinite(v) for v in x):
        return "undecided", float("nan"), None
    in_x = set_contains_box(X_spec, x, x)[0]
    if in_x == "fail":
        return "not certified", float("nan"), "X"
    try:
        tlo, thi = model.T.natural(x, x)
    except (VerifiedRMPCError, ReachError):
        return "undecided", float("nan"), None
    tlo, thi = np.asarray(tlo, dtype=float), np.asarray(thi, dtype=float)
    D = np.asarray(D, dtype=float)
    # rigorous bounds of d_k^T T(x) over the enclosure, then of the slack b_k − d_k^T T(x)
    up = interval_dot_upper(D, tlo, thi)
    down = -interval_dot_upper(-D, tlo, thi)
    slack_lo = rigor.sub_down(np.asarray(b, dtype=float), up)
    slack_hi = rigor.sub_up(np.asarray(b, dtype=float), down)
    k = int(np.argmin(slack_lo))
    if np.any(slack_hi < 0):
        r = int(np.argmin(slack_hi))
        return "not certified", float(slack_hi[r]), r
    if np.all(slack_lo >= 0) and in_x == "pass":
        return "certified", float(slack_lo[k]), k
    return "undecided", float(slack_lo[k]), (k if in_x == "pass" else "X")


def interval_dot_upper(D, lo, hi):
    """Rigorous upper bounds of ``d_kᵀ t`` over the box ``[lo, hi]`` (each product rounded up,
    then an upper bound of the exact sum)."""
    pick = np.where(D >= 0, hi[None, :], lo[None, :])
    return rigor.sum_enclosure(rigor.mul_upper(D, pick), axis=1)[1]


#: rounds of the alternation between the region and its initial input boxes
REGION_ROUNDS = 3
#: the box the next round's initial input boxes are formed on: this factor times the last
#: region's box hull (capped by Z)
REGION_GROWTH = 1.15
#: attempts of the rigorous check, each after pulling the offsets in by a further factor
CERTIFY_ATTEMPTS = 4
#: the rows of Z0 adapted to F in each round (:func:`.region_shape.adapted_directions`) instead
#: of the fixed :func:`directions`
ADAPTED_DIRECTIONS = True


def region_box(vertices):
    """The box hull of exact vertices, rounded outward to doubles."""
    lo = [min(_box_of(w)[0][i] for w in vertices) for i in range(len(vertices[0]))]
    hi = [max(_box_of(w)[1][i] for w in vertices) for i in range(len(vertices[0]))]
    return lo, hi


def _axis_caps(D, Zlo, Zhi):
    """Row caps that keep Z0 inside the box ``[Zlo, Zhi]``: on the axis rows ``±e_i`` the box's
    face (rounded down onto the grid later), inf on the others."""
    cap = np.full(len(D), np.inf)
    for k, d in enumerate(D):
        nz = np.flatnonzero(d)
        if len(nz) == 1:
            i = nz[0]
            cap[k] = Zhi[i] if d[i] > 0 else -Zlo[i]
    return cap


#: the rounds stop when the next round's X0_reach differs from this one's by at most this
#: fraction of its width in every coordinate (its initial input boxes, so F, hardly change)
REACH_SETTLED = 0.05


def _settled(reach, nxt):
    width = np.asarray(reach[1], dtype=float) - np.asarray(reach[0], dtype=float)
    diff = np.maximum(np.abs(np.asarray(nxt[0], dtype=float) - np.asarray(reach[0], dtype=float)),
                      np.abs(np.asarray(nxt[1], dtype=float) - np.asarray(reach[1], dtype=float)))
    return bool(np.all(diff <= REACH_SETTLED * width))


def region_and_plans(model, problem_for, omega, Z, E_tilde, r_bar, V_global, steps, preimage, progress=None):
    """The certified start region (module docstring): rounds of (initial input boxes on
    ``X0_reach``; offsets of Z0 for the most constrained QP with those boxes; the rigorous check;
    the next ``X0_reach`` around the region found), the largest region kept.

    ``problem_for(V_steps)`` builds the tube scheme's :class:`~.initial.InitialProblem`;
    ``preimage(box)`` returns a rigorous box containing ``{x ∈ X : T(x) ∈ box}`` or None.
    Returns ``(Region or None, info)``."""
    Zlo, Zhi = [float(v) for v in Z[0]], [float(v) for v in Z[1]]
    z_half = np.minimum(-np.asarray(Zlo), np.asarray(Zhi))
    fixed = directions(z_half)
    scale = float(np.max(z_half))
    best, rounds = None, []
    zbox = (Zlo, Zhi)
    reach = (list(map(float, omega.lower)), list(map(float, omega.upper)))
    for r in range(REGION_ROUNDS):
        boxes = initial_input_boxes(model, reach, omega, V_global, steps)
        problem = problem_for(boxes or None)
        entry = {"round": r, "initial_input_boxes": len(boxes), "X0_reach": [list(reach[0]), list(reach[1])]}
        rounds.append(entry)
        out = None
        for D, search in _row_candidates(problem, fixed, z_half, E_tilde, r_bar, entry):
            e = error_offsets(D, E_tilde, r_bar)
            cap = _axis_caps(D, *zbox)
            start = None if best is None or not np.array_equal(best.D, D) else best.b
            b = choose_offsets(search, D, e, cap, scale, start)
            entry["rows"] = len(D)
            if b is None:
                entry["result"] = "no feasible region"
                continue
            for attempt in range(CERTIFY_ATTEMPTS):      # the original problem decides, never `search`
                shrunk = _grid(b * (1.0 - FINAL_SHRINK * 4 ** attempt), scale)
                out, why = certify_region(problem, D, shrunk, e)
                if out is not None:
                    b = shrunk
                    break
            if out is not None:
                entry.pop("result", None)
                break
            entry["result"] = why
        if out is None:
            break
        plans, c = out
        vertices = exact_vertices(D, b)
        region = Region(D, b, c, vertices, plans, reach, boxes)
        entry["volume"] = region.volume
        entry["vertices"] = len(vertices)
        entry["plans"] = len(plans)
        if progress is not None:
            progress(r)
        if best is None or region.volume > best.volume:
            best = region
        # the next round: initial input boxes formed on the preimage of a box around this region
        hull = region_box(vertices)
        nz = ([max(a * REGION_GROWTH, z) for a, z in zip(hull[0], Zlo)],
              [min(b_ * REGION_GROWTH, z) for b_, z in zip(hull[1], Zhi)])
        nxt = preimage(nz)
        if nxt is None:
            break
        if _settled(reach, nxt):
            entry["next"] = "settled: the next X0_reach is within REACH_SETTLED of this one"
            break
        zbox, reach = nz, nxt
    return best, {"rounds": rounds, "directions": len(fixed) if best is None else len(best.D),
                  "adapted_directions": ADAPTED_DIRECTIONS}


def _row_candidates(problem, fixed, z_half, E_tilde, r_bar, entry):
    """The row sets a round tries, in order, each with the float oracle its offsets are searched
    with: with :data:`ADAPTED_DIRECTIONS` the rows adapted to F (:func:`.region_shape.
    adapted_directions`, searched with the warm :class:`.region_shape.WarmFeasibility`), then, if
    those give no certified region, the fixed :func:`directions` (searched with ``problem``
    itself); without it the fixed rows alone.  ``entry`` receives the adapted rows' record."""
    if ADAPTED_DIRECTIONS:
        from .region_shape import WarmFeasibility, adapted_directions
        info = {}
        try:
            D = adapted_directions(problem, z_half, lambda rows: error_offsets(rows, E_tilde, r_bar), info=info)
        except (VerifiedRMPCError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            entry["adapted"] = {"error": str(exc)}
        else:
            entry["adapted"] = {k: info.get(k) for k in ("rows", "stop", "max_gauge", "gauge_lps")}
            if not np.array_equal(D, fixed):
                yield D, WarmFeasibility(problem)
                entry["adapted"]["fell_back"] = "the adapted rows gave no certified region: " + \
                    str(entry.get("result"))
    yield fixed, problem


def largest_box_inside(model, region, X_spec, budget=64):
    """A box ``X0`` with ``T(X0) ⊆ Z0`` verified (the image hull's row supports below the offsets)
    and ``X0 ⊆ X``: the largest multiple of ``X0_reach``'s half-widths about 0, then each axis
    widened in turn (bisection).  None when no box is verified."""
    lo_r, hi_r = np.asarray(region.X0_reach[0]), np.asarray(region.X0_reach[1])
    shape = np.minimum(-lo_r, hi_r)

    def ok(a):
        lo, hi = list(-a), list(a)
        if set_contains_box(X_spec, lo, hi)[0] != "pass":
            return False
        try:
            tlo, thi = image_hull(model, lo, hi, budget)
        except VerifiedRMPCError:
            return False
        up = interval_dot_upper(region.D, np.asarray(tlo), np.asarray(thi))
        return bool(np.all(up <= region.b))

    # the shape: the box of largest volume whose mean-value image bound |T(x)| <= |M|max |x| has
    # every row support below Z0's offsets (a float construction; only ok() below decides)
    from .initial import _jacobian_bound
    try:
        Mabs = _jacobian_bound(model, region.X0_reach)
        G = np.abs(region.D) @ Mabs
        cons = {"type": "ineq", "fun": lambda y: region.b - G @ np.exp(y), "jac": lambda y: -G * np.exp(y)[None, :]}
        res = scipy.optimize.minimize(lambda y: -np.sum(y), np.log(np.maximum(shape, 1e-300)) - 3.0,
                                      jac=lambda y: -np.ones_like(y), constraints=[cons],
                                      bounds=[(None, float(np.log(v))) for v in np.maximum(shape, 1e-300)],
                                      method="SLSQP")
        if res.success and np.all(np.isfinite(res.x)):
            shape = np.minimum(np.exp(res.x) * 4.0, shape)
    except (VerifiedRMPCError, ValueError, np.linalg.LinAlgError):
        pass
    a_lo, a_hi = 0.0, 1.0
    for _ in range(ALPHA_STEPS):
        mid = 0.5 * (a_lo + a_hi)
        if ok(mid * shape):
            a_lo = mid
        else:
            a_hi = mid
    if a_lo == 0.0:
        return None
    a = a_lo * shape
    shape = np.minimum(-lo_r, hi_r)
    for i in range(len(a)):
        lo_i, hi_i = a[i], shape[i]
        for _ in range(ROW_STEPS):
            mid = 0.5 * (lo_i + hi_i)
            trial = a.copy()
            trial[i] = mid
            if ok(trial):
                lo_i = mid
            else:
                hi_i = mid
        a[i] = lo_i
    return (list(-a), list(a))


def verify_region(model, region, Z, X0, X_spec, preimage):
    """The design's ``x0_sound`` with a region: Z0's exact vertices inside Z, ``X0_reach``
    containing the rigorous preimage hull of Z0's box hull (so ``{x ∈ X : T(x) ∈ Z0} ⊆
    X0_reach``), and the box X0 inside X with ``T(X0) ⊆ Z0``."""
    Zlo, Zhi = [Fraction(float(v)) for v in Z[0]], [Fraction(float(v)) for v in Z[1]]
    for w in region.vertices:
        if any(v < a or v > b for v, a, b in zip(w, Zlo, Zhi)):
            return check_result("fail", f"the vertex {[float(v) for v in w]} of Z0 lies outside Z")
    hull = preimage(region_box(region.vertices))
    if hull is None or any(a < c for a, c in zip(hull[0], region.X0_reach[0])) or \
            any(b > c for b, c in zip(hull[1], region.X0_reach[1])):
        return check_result("inconclusive", "the preimage of Z0's box hull is not proven inside X0_reach")
    if X0 is None:
        return check_result("inconclusive", "no box X0 with T(X0) ⊆ Z0 was verified")
    if set_contains_box(X_spec, *X0)[0] != "pass":
        return check_result("fail", "X0 is not inside X")
    tlo, thi = image_hull(model, *X0)
    if not np.all(interval_dot_upper(region.D, np.asarray(tlo), np.asarray(thi)) <= region.b):
        return check_result("inconclusive", "T(X0) ⊆ Z0 is not proven")
    return check_result("pass", f"Z0 ⊆ Z ({len(region.vertices)} exact vertices); {{x ∈ X : T(x) ∈ Z0}} ⊆ X0_reach "
                                "(the preimage hull of Z0's box hull); X0 ⊆ X and T(X0) ⊆ Z0")


def stage_region(s, problem_for):
    """The tube scheme's certified start region (:mod:`.region`): Z0 with its exact vertices, the
    verified plans at the vertices of P ⊇ Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄], X0_reach ⊇ {x ∈ X : T(x) ∈ Z0}
    with the initial input boxes formed on it, and the largest box X0 with T(X0) ⊆ Z0."""
    s.say("the start region Z0 and initial feasibility")
    model = s.model
    inj = s.sets.get("injectivity_box")
    search = s.search_box if inj is None else box_lists(inj)
    closed = s.closed_form and list(search[0]) == list(s.search_box[0]) and list(search[1]) == list(s.search_box[1])

    def preimage(box):
        try:
            hull, _ = preimage_hull(model, box, search, closed_form=closed)
        except VerifiedRMPCError:
            return None
        return None if hull is None else box_lists(hull)

    region, rinfo = region_and_plans(model, problem_for, s.omega, s.Z,
                                     s.sets["E_tilde_max"], s.r_bar, s.V, s.data.N, preimage)
    s.info["region_search"] = rinfo
    if region is None:
        why = rinfo["rounds"][-1].get("result", "no region") if rinfo["rounds"] else "no region"
        s.checks["x0_sound"] = check_result("fail", f"no start region Z0 with verified plans was found: {why}")
        s.checks["initial_feasibility"] = check_result("fail", "the most constrained QP at k = 0 is infeasible near "
                                                               "the equilibrium")
        s.refuse(f"initial feasibility: {why}")
        return
    Z0 = HPolytope(region.D, region.b)
    Z0.exact_vertices = region.vertices
    s.sets["Z0"] = Z0
    s.sets["X0_hull"] = Box(*region.X0_reach)
    s.vertex_plans = region.plans
    s.controller["region"] = {"P_b": [float(v) for v in region.c]}
    reach = list(itertools.islice(reach_sequence(model, region.X0_reach, s.omega), len(region.boxes)))
    s.controller["initial_input_boxes"] = {"X0_reach": [list(region.X0_reach[0]), list(region.X0_reach[1])],
                                           "boxes": [[list(lo), list(hi)] for lo, hi in region.boxes],
                                           "reach": [[list(lo), list(hi)] for lo, hi in reach]}
    X0 = largest_box_inside(model, region, s.X_spec)
    s.checks["x0_sound"] = verify_region(model, region, s.Z, X0, s.X_spec, preimage)
    s.sets["X0"] = None if X0 is None else Box(*X0)
    if X0 is not None:
        half = np.minimum(-np.asarray(X0[0]), np.asarray(X0[1]))
        X_lo, X_hi = set_box(s.plant.sets["X"], "sets.X")
        s.info["x0_estimate"] = float(np.mean(np.log(np.maximum(half, 1e-300) /
                                                     np.minimum(-np.asarray(X_lo), np.asarray(X_hi)))))
    s.info["region_volume_z"] = region.volume
    s.checks["initial_feasibility"] = check_result(
        "pass", f"verified plans on the boxes around all {len(region.plans)} exact vertices of P ⊇ Z0 ⊕ Ẽ_max ⊕ "
                "[-r_bar, r_bar] (the k = 0 QP: λ = 0, Z ⊖ S, the table box at j = 0, the tightened tables, P_f, "
                "the solve margin)")
    if s.checks["x0_sound"]["status"] != "pass":
        s.refuse(f"X0: {s.checks['x0_sound']['detail']}")




def region_initial_feasibility(problem, Z0, plans, P_b, E_tilde, r_bar):
    """The claim ``initial_feasibility`` with a start region, from the stored data alone:
    ``P_b >= b + e`` (e recomputed from Ẽ_max and r̄), every exact vertex of ``{A z <= P_b}``
    inside the box of a stored plan, and every stored plan verified on its box against the rows
    formed again.  Returns ``(status, detail, witness)``."""
    A, b = np.asarray(Z0.A, dtype=float), np.asarray(Z0.b, dtype=float)
    c = np.asarray(P_b, dtype=float)
    e = error_offsets(A, E_tilde, r_bar)
    if c.shape != b.shape or not np.all(c >= rigor.add_up(b, e)):      # fails on NaN too
        return "inconclusive", "P's offsets are not proven to contain Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄]", None
    boxes = [(np.asarray(p["box"][0], dtype=float), np.asarray(p["box"][1], dtype=float)) for p in plans]
    worst = np.inf
    for p, (lo, hi) in zip(plans, boxes):
        plan = np.asarray(p["plan"], dtype=float)
        if plan.shape != (problem.plan_length, problem.B.shape[1]):
            return "inconclusive", f"a stored plan has shape {plan.shape}", None
        chk = problem.check_box(lo, hi, plan)
        if not chk.ok:
            return "inconclusive", f"the stored plan on the box at {lo.tolist()} fails the rigorous check at {chk.worst}", None
        worst = min(worst, chk.min_slack)
    fl = [(list(map(Fraction, lo)), list(map(Fraction, hi))) for lo, hi in boxes]
    vertices = exact_vertices(A, c)
    for w in vertices:
        if not any(all(a <= v <= h for v, a, h in zip(w, lo, hi)) for lo, hi in fl):
            return "inconclusive", f"the vertex {[float(v) for v in w]} of P has no verified plan", \
                {"vertex": [str(v) for v in w]}
    return "pass", (f"verified plans on boxes around all {len(vertices)} exact vertices of P = {{A z <= P_b}} ⊇ "
                    f"Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄] (smallest slack {worst:.3g}); by convexity every estimate of a start "
                    "in the region has a feasible plan"), None


def covers(model, sets, X_spec, x):
    """Is ``x`` a start the certificate covers?  ``(status, margin, where)`` with status
    ``"certified start"``, ``"not certified"`` or ``"undecided"``: with a start region, the
    rigorous :func:`membership` of ``𝒳0``; else ``x ∈ X0`` (the box, exactly).  ``margin`` is the
    closest row's slack (see :func:`membership`; for the box, the smallest distance to a face)."""
    x = [float(v) for v in x]
    if len(x) != model.n:
        raise VerifiedRMPCError(f"covers: expected a state of {model.n} coordinates, found {len(x)}")
    Z0 = sets.get("Z0")
    if Z0 is not None:
        status, margin, row = membership(model, Z0.A, Z0.b, X_spec, x)
        return ("certified start" if status == "certified" else status), margin, row
    X0 = sets.get("X0")
    if X0 is None or not all(math.isfinite(v) for v in x):
        return "undecided", float("nan"), None
    slack = [min(v - float(a), float(b) - v) for v, a, b in zip(x, X0.lower, X0.upper)]
    i = int(np.argmin(slack))
    return ("certified start" if slack[i] >= 0 else "not certified"), float(slack[i]), i


#: samples of :func:`region_score` (a 95 % interval of about ±1 % of g for a region filling a
#: tenth of its hull)
REGION_SCORE_SAMPLES = 2000


def region_score(model, sets, X_spec, samples=REGION_SCORE_SAMPLES, seed=0):
    """``(1/n) log(vol 𝒳0 / vol X)``: the log geometric mean of the region's volume-equivalent
    half-widths relative to X's, the scale on which a box X0 scores ``mean log(X0 / X)``.

    vol 𝒳0 is estimated by Monte Carlo (``samples`` uniform points of ``X0_hull``, seeded) with
    the rigorous :func:`membership` (undecided points count as outside).  A float score that ranks
    designs (``tune``'s finalists); it certifies nothing.  ``-inf`` without a region or when no
    sample is certified."""
    from ..reach.model import set_box
    Z0, hull = sets.get("Z0"), sets.get("X0_hull")
    if Z0 is None or hull is None:
        return -math.inf
    lo, hi = np.asarray(hull.lower, dtype=float), np.asarray(hull.upper, dtype=float)
    rng = np.random.default_rng(seed)
    hits = sum(membership(model, Z0.A, Z0.b, X_spec, lo + (hi - lo) * rng.random(lo.size))[0] == "certified"
               for _ in range(samples))
    if hits == 0:
        return -math.inf
    X_lo, X_hi = (np.asarray(v, dtype=float) for v in set_box(X_spec, "sets.X"))
    return float((math.log(hits / samples) + np.sum(np.log(hi - lo)) - np.sum(np.log(X_hi - X_lo))) / lo.size)
