"""Row directions of the start region ``Z0`` that follow the shape of ``F`` (a float construction).

:mod:`.region` builds ``Z0 = {z : D z <= b}`` with every vertex of ``P = {D z <= b + e}`` feasible
for the most constrained ``k = 0`` QP; ``F`` is that QP's feasible set in ``z`` (convex, a
projection of a polytope, containing the origin).  :func:`.region.choose_offsets` starts from
``F``'s supports ``s`` along the rows, ``P(α) = {D z <= α (s − e) + e}`` for the largest feasible
``α``: with the fixed axis and diagonal rows of :func:`.region.directions` the corners of
``{D z <= s}`` stick far out of ``F`` (on the manipulator at E = 1°, 32 fixed rows, the certified
region holds about 0.38 of the starts whose estimates all lie in ``F``; 40 adapted rows: 0.89).
Here the rows are chosen so that ``{D z <= s}`` itself hardly leaves ``F``:

* **Cutting planes.**  From the box ``{±e_i z <= s}`` (the axis rows, always kept first: they
  carry the caps that keep ``Z0`` inside a box), repeatedly: enumerate the vertices of ``{D z <=
  s}`` (pycddlib, float), find the one farthest out of ``F`` — the largest **gauge** of ``F``
  about the origin, ``min {t : v ∈ t F}``, one LP per vertex (``Gv p + Gz v <= t h``, kept while
  the vertex stays) — and add the supporting hyperplane of ``F`` where the ray through it leaves
  ``F``, read off that LP's duals (``λ ≥ 0``, ``λᵀ Gv = 0``: ``(Gzᵀ λ)ᵀ z <= λᵀ h`` on ``F``), with
  its offset ``s`` the support of ``F`` along the rounded normal (one LP).  Stops when no vertex
  has a gauge above ``1 + tol``, at ``max_rows`` rows, or when the next row would give ``P``
  more than ``max_vertices`` vertices (counted for ``{D z <= s}`` and for ``α = 1/2``: a
  heuristic bound, the final P may have a few more).  A facet
  of ``F`` cut this way is found exactly (its normal, up to the rounding), so a polytope ``F``
  with few facets is recovered row by row.
* **Dyadic rows.**  Each normal is rounded to ``bits`` significant bits in the coordinates
  ``z / 2^k`` (``2^k`` the power of two nearest ``z_half``: the entries are relative to the
  coordinates' scales, not lost in a wide one) and the row scaled by a power of two so its largest
  entry lies in ``[1, 2)``: every entry is an integer of at most ``bits`` bits times a power of
  two, and P's exact rational vertex enumeration (:func:`.region.exact_vertices`) stays cheap.  A
  normal that rounds onto a row already kept is rounded again with up to ``EXTRA_BITS`` more bits.
* **Speed.**  Every LP here, and the float ``plan_at`` the offset search calls for each vertex
  (:class:`WarmFeasibility`), uses one HiGHS model kept between calls (the public ``highspy``
  package; ``z`` fixed by its column bounds, the last basis the warm start): on the manipulator
  about 0.4 ms a call against about 5 ms for a fresh ``linprog``.  Without ``highspy``, or when
  the kept model ends without an optimal, infeasible or unbounded status, a call is a fresh
  ``scipy.optimize.linprog`` (counted in ``fresh_solves``).

Nothing here is trusted: the offsets are chosen by :func:`.region.choose_offsets` and the region
is certified by :func:`.region.certify_region` with the original problem, as with the fixed
directions.  The construction is deterministic (no randomness; ties go to the first vertex in
pycddlib's order).
"""

import math

import numpy as np
import scipy.optimize

from ..errors import VerifiedRMPCError
from ..sets.lp import dense_lp
from . import region as _region

__all__ = ["WarmFeasibility", "FShape", "round_direction", "dyadic_bits", "adapted_directions",
           "DIRECTION_BITS", "EXTRA_BITS"]

#: significant bits of every entry of an adapted row (before the EXTRA_BITS retries)
DIRECTION_BITS = 6
#: a normal that rounds onto a row already kept is rounded again with 2, 4, … up to this many
#: more bits
EXTRA_BITS = 4
#: the cutting planes stop when no vertex of {D z <= s} has F's gauge above 1 + GAUGE_TOL
GAUGE_TOL = 0.01
#: default bound of the rows, per state dimension (the axis rows included)
MAX_ROWS_PER_DIM = 10
#: default bound of the vertex count of P (each vertex carries a stored, verified plan that the
#: independent re-check replays)
MAX_VERTICES = 300

try:                                                       # HiGHS's own Python package (public API)
    import highspy
except ImportError:                                        # then every LP is a fresh linprog
    highspy = None


class _WarmLP:
    """``min cᵀ x`` over ``A x <= r`` (columns within ``[lower, upper]``, free by default) as one
    HiGHS model kept between calls (``highspy.Highs``): ``solve`` changes the cost and fixes some
    columns, and HiGHS starts from the last basis.  Returns ``(status, x, row_duals)`` with
    SciPy's codes (0 optimal, 2 infeasible, 3 unbounded) and HiGHS's dual signs (``<= 0`` on
    active rows of a minimization).  Any other outcome of the kept model (an error, "unbounded or
    infeasible", a time or iteration limit), and every call when ``highspy`` is not installed,
    is decided by a fresh ``scipy.optimize.linprog`` (HiGHS too, same signs)."""

    def __init__(self, A, r, lower=None, upper=None):
        self.A = np.ascontiguousarray(A, dtype=float)
        self.r = np.asarray(r, dtype=float)
        n = self.A.shape[1]
        self.lower = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=float)
        self.upper = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=float)
        self.fresh_solves = 0                              # calls decided by linprog (a count)
        self._h = None
        self._hs = hs_module = highspy                     # the module the kept model was made with
        if hs_module is None:
            return
        hs = hs_module.Highs()
        hs.setOptionValue("output_flag", False)
        lp = dense_lp(hs_module, self.A, self.r, np.zeros(n), self.lower, self.upper)
        if hs.passModel(lp) != hs_module.HighsStatus.kError:
            self._h = hs

    def solve(self, cost, cols, values):
        """Solve with the cost ``cost`` (all columns) and the columns ``cols`` fixed at ``values``."""
        cost = np.asarray(cost, dtype=float)
        values = np.asarray(values, dtype=float)
        out = None if self._h is None else self._solve_kept(cost, cols, values)
        return self._solve_fresh(cost, cols, values) if out is None else out

    def _solve_kept(self, cost, cols, values):
        """The kept model's answer, or None when it gives none of optimal, infeasible, unbounded."""
        h = self._h
        n = len(cost)
        h.changeColsCost(n, np.arange(n, dtype=np.int32), cost)
        if len(cols):
            h.changeColsBounds(len(cols), np.asarray(cols, dtype=np.int32), values, values)
        run = h.run()
        status = h.getModelStatus()
        S = self._hs.HighsModelStatus
        if run != self._hs.HighsStatus.kError:
            if status == S.kOptimal:
                sol = h.getSolution()
                return 0, np.array(sol.col_value, dtype=float), np.array(sol.row_dual, dtype=float)
            if status == S.kInfeasible:
                return 2, None, None
            if status == S.kUnbounded:
                return 3, None, None
        h.clearSolver()                                    # the next call starts afresh
        return None

    def _solve_fresh(self, cost, cols, values):
        self.fresh_solves += 1
        lower, upper = self.lower.copy(), self.upper.copy()
        lower[cols] = values
        upper[cols] = values
        bounds = [(None if not math.isfinite(a) else float(a), None if not math.isfinite(b) else float(b))
                  for a, b in zip(lower, upper)]
        res = scipy.optimize.linprog(cost, A_ub=self.A, b_ub=self.r, bounds=bounds, method="highs")
        if res.status == 0:
            return 0, res.x, np.asarray(res.ineqlin.marginals, dtype=float)
        return (res.status if res.status in (2, 3) else 2), None, None


def _lowered_rows(problem):
    """``(Gv, Gz, h − μ (1 + |h|))``: the rows :meth:`~.initial.InitialProblem.plan_at` meets."""
    Gv, Gz, h = problem.rows()
    return Gv, Gz, h - problem.mu * (1.0 + np.abs(h))


class WarmFeasibility:
    """The k = 0 problem with a faster float ``plan_at`` for the offset search
    (:func:`.region.choose_offsets`): the LP of :meth:`~.initial.InitialProblem.plan_at` as one
    HiGHS model in ``(p, z)`` kept between calls, ``z`` fixed by its column bounds (about ten
    times faster than a fresh solve on the manipulator's 250 rows).  Its verdicts near ``F``'s
    boundary may differ from a fresh solve within HiGHS's tolerances; it only proposes: the
    rigorous check (:func:`.region.certify_region`) runs with the original problem, and
    :func:`.region.region_and_plans` never hands it this oracle.  ``rows``, ``mu`` and every
    other attribute are the wrapped problem's."""

    def __init__(self, problem):
        self.problem = problem
        self.mu = problem.mu
        Gv, Gz, hm = _lowered_rows(problem)
        self._P = Gv.shape[1]
        self._cols = np.arange(self._P, self._P + Gz.shape[1])
        self._lp = _WarmLP(np.hstack([Gv, Gz]), hm)

    def __getattr__(self, name):
        return getattr(self.problem, name)

    def rows(self):
        return self.problem.rows()

    def plan_at(self, z0):
        """As :meth:`~.initial.InitialProblem.plan_at`: a float plan at ``z0`` or None."""
        status, x, _ = self._lp.solve(np.zeros(self._P + len(self._cols)), self._cols, np.asarray(z0, dtype=float))
        return None if status != 0 else x[:self._P].reshape(self.problem.plan_length, -1)


class FShape:
    """Float LPs about ``F`` (warm-started HiGHS models): supports and support points, and the
    gauge about the origin with a supporting normal."""

    def __init__(self, problem):
        Gv, Gz, hm = _lowered_rows(problem)
        self.Gz = Gz
        P, n = Gv.shape[1], Gz.shape[1]
        self.P, self.n = P, n
        self._support = _WarmLP(np.hstack([Gv, Gz]), hm)
        # gauge: min t over Gv p − t hm + Gz v <= 0, t >= 0, v fixed
        lower = np.concatenate([np.full(P, -np.inf), [0.0], np.full(n, -np.inf)])
        self._gauge = _WarmLP(np.hstack([Gv, -hm[:, None], Gz]), np.zeros(len(hm)), lower=lower)

    def support(self, d):
        """``(max dᵀ z over F, argmax z)``; ``(inf, None)`` unbounded, ``(-inf, None)`` empty."""
        c = np.concatenate([np.zeros(self.P), -np.asarray(d, dtype=float)])
        status, x, _ = self._support.solve(c, [], [])
        if status == 0:
            return float(np.dot(d, x[self.P:])), x[self.P:]
        return (np.inf if status == 3 else -np.inf), None

    def supports(self, D):
        return np.array([self.support(d)[0] for d in np.asarray(D, dtype=float)])

    def gauge(self, v):
        """``(min {t >= 0 : v ∈ t F}, a)`` with ``a`` a normal of F supporting it at ``v / t``
        (``aᵀ z <= aᵀ v / t`` on F; from the LP's duals); ``(inf, None)`` when no point of the ray
        lies in F."""
        c = np.zeros(self.P + 1 + self.n)
        c[self.P] = 1.0
        status, x, duals = self._gauge.solve(c, np.arange(self.P + 1, self.P + 1 + self.n), np.asarray(v, dtype=float))
        if status != 0:
            return np.inf, None
        lam = np.maximum(-duals, 0.0)
        return float(x[self.P]), self.Gz.T @ lam


def _pow2(x):
    """The power of two nearest ``x > 0`` (in the log)."""
    return math.ldexp(1.0, round(math.log2(float(x))))


def round_direction(a, scale, bits=DIRECTION_BITS):
    """The normal ``a`` (in z) as a dyadic row: in the coordinates ``z / scale`` (``scale`` powers
    of two) its entries become integers of magnitude at most ``2^bits`` (the largest ``±2^bits``),
    then the row is scaled by a power of two so its largest entry has magnitude in ``[1, 2)``.
    Every entry is an integer of at most ``bits`` significant bits times a power of two.  None for
    a zero or non-finite ``a``."""
    w = np.asarray(a, dtype=float) * np.asarray(scale, dtype=float)
    top = float(np.max(np.abs(w)))
    if not (top > 0 and math.isfinite(top)):
        return None
    d = np.round(w / top * 2.0 ** bits) / np.asarray(scale, dtype=float)
    m = float(np.max(np.abs(d)))
    return d * math.ldexp(1.0, 1 - math.frexp(m)[1]) + 0.0


def dyadic_bits(x):
    """Significant bits of the double ``x`` (0 for 0): the bits of its odd integer mantissa."""
    x = abs(float(x))
    if x == 0.0:
        return 0
    m, e = math.frexp(x)
    k = int(math.ldexp(m, 53))
    while k % 2 == 0:
        k //= 2
    return k.bit_length()


def _vertex_count(D, c):
    try:
        return len(_region.float_vertices(D, c))
    except (VerifiedRMPCError, RuntimeError):
        return None


def adapted_directions(problem, z_half, e_fn=None, max_rows=None, max_vertices=MAX_VERTICES,
                       bits=DIRECTION_BITS, tol=GAUGE_TOL, info=None):
    """Row directions for Z0 that follow the facets of F (module docstring), a float construction.

    ``problem``: the most constrained k = 0 QP (an :class:`~.initial.InitialProblem`, or anything
    with ``rows()`` and ``mu``); ``z_half``: the half-widths of Z (the coordinates' scales);
    ``e_fn(D)``: the error offsets of rows D (``lambda D: region.error_offsets(D, E_tilde, r_bar)``;
    None: zero), for the vertex count of P; ``max_rows`` (default ``MAX_ROWS_PER_DIM · n``) and
    ``max_vertices`` bound the result; ``bits``: the significant bits of each entry (at most
    ``bits + EXTRA_BITS`` after the retries); ``tol``: the gauge at which the cuts stop.
    ``info``: a dict that receives the record of the cuts.  Returns the rows, the axis rows
    ``e_0, −e_0, e_1, −e_1, …`` first (as :func:`.region.directions`; None-free, bounded).  Falls
    back to :func:`.region.directions` when F is unbounded or empty along an axis."""
    z_half = np.asarray(z_half, dtype=float)
    n = len(z_half)
    max_rows = MAX_ROWS_PER_DIM * n if max_rows is None else int(max_rows)
    e_fn = (lambda D: np.zeros(len(D))) if e_fn is None else e_fn
    scale = np.array([_pow2(v) for v in z_half])          # the coordinates' scales, powers of two
    shape = FShape(problem)
    axis = _region.directions(z_half)[:2 * n]
    s_axis = shape.supports(axis)
    if not np.all(np.isfinite(s_axis)) or np.any(s_axis <= 0):
        if info is not None:
            info.update({"rows": len(_region.directions(z_half)), "stop": "F unbounded or without the origin"})
        return _region.directions(z_half)
    D, s = [row for row in axis], list(s_axis)

    def vertices_of(D_new, s_new):
        e = np.asarray(e_fn(D_new), dtype=float)
        counts = (_vertex_count(D_new, s_new), _vertex_count(D_new, np.maximum(0.5 * (s_new - e), 0.0) + e))
        return None if None in counts else max(counts)

    gauges, skip, record = {}, set(), []
    worst, why = None, "max_rows"
    while len(D) < max_rows:
        try:
            V = _region.float_vertices(np.array(D), np.array(s))
        except (VerifiedRMPCError, RuntimeError):
            why = "vertex enumeration failed"
            break
        worst = None
        for v in V:
            key = tuple(np.round(v, 12))
            if key not in gauges:
                gauges[key] = shape.gauge(v)
            g, a = gauges[key]
            if key not in skip and a is not None and (worst is None or g > worst[0]):
                worst = (g, a, key)
        if worst is None or worst[0] <= 1.0 + tol:
            why = "gauge"
            break
        g, a, key = worst
        row = None
        for used in range(bits, bits + EXTRA_BITS + 1, 2):
            row = round_direction(a, scale, used)
            if row is not None and not any(np.array_equal(row, r) for r in D):
                break
            row = None
        if row is None:
            skip.add(key)
            record.append({"gauge": g, "skipped": "rounds onto a kept row"})
            continue
        sr, _ = shape.support(row)
        nv = vertices_of(np.vstack(D + [row]), np.array(s + [sr])) if math.isfinite(sr) else None
        if nv is None or nv > max_vertices:
            why = "max_vertices"
            record.append({"gauge": g, "row": row.tolist(), "skipped": "vertices"})
            break
        D.append(row)
        s.append(sr)
        record.append({"gauge": g, "row": row.tolist(), "bits": used, "vertices": nv})
    if info is not None:
        info.update({"rows": len(D), "stop": why, "gauge_lps": len(gauges),
                     "max_gauge": None if worst is None else float(worst[0]), "cuts": record})
    return np.array(D)
