"""Initial feasibility (Theorem 1 starts from a feasible QP), the region X0 of initial states, and
the initial input boxes.

**The most constrained QP.**  With every time-varying value capped by the global one (paper
scheme) or constant (tube scheme), and every online input box grown to contain the boxes below,
the QP built from the global sets (and the solve margin μ) is the most constrained QP the
controller can meet at ``k = 0``.  Its feasible set in ``ẑ_0`` is a convex polytope (a
projection), so a box ``B₀ ⊇ T(X0 ⊕ E) ⊕ [−r̄, r̄]`` lies in it iff each of its 2ⁿ vertices does:
one float LP (a plan) and one rigorous plan check per vertex.  The verified vertex plans are
kept: they are the ``k = 0`` fallback (their barycentric combination is feasible by convexity).

**Initial input boxes.**  A run starts at ``x_0 ∈ X0``, so at the absolute times ``t = 0, 1, …``
the true state lies in ``R_t``: ``R_0 = X0``, ``R_{t+1} = RT_τ(R_t, U) ∩ hull Ω`` (validated reach
steps; the closed loop keeps the state in Ω), and the estimate in ``R_t ⊕ E``.  A box
``V_t ⊆ ∩_{x ∈ R_t ⊕ E} V(x)`` is therefore a sound input box at time ``t`` — much larger than
``V_inner_global = V̲(Ω ⊕ E)`` while ``R_t`` is still small (the range of ``b`` over it is).  The
controller takes it into the hull of its input boxes for time ``t`` (one input: every box lies
in the interval ``∩ V(x)`` over a set containing the estimate, so their hull does; several inputs:
``V_t`` is built to contain ``V_inner_global`` and verified, and is the box a hull must grow from),
so the most constrained QP at ``k = 0`` may use ``V_t`` instead of ``V_inner_global``.  The
boxes are computed from a box ``X0_reach ⊇ X0``; by monotonicity of the true reachable sets they
stay sound for any smaller X0.

**Choosing X0.**  A plant's own X0 is verified.  Otherwise X0 is the symmetric box ``[−a, a]``
that maximizes ``Σ log(a_i / X_i)`` (the geometric mean of its half-widths relative to X's) such
that the most constrained QP is feasible on ``[−w, w]``, ``w = |M|max (a + |E|) + r̄`` (a rigorous
bound of ``T(X0 ⊕ E) ⊕ [−r̄, r̄]`` by the mean-value theorem, ``|M|max`` bounding ``|∂T/∂x|`` on
``X0_reach ⊕ E``; ``T(0) = 0``): one LP in ``a`` and a plan per vertex, solved by sequential
linear programming on the concave objective (a float construction; the vertex plans are then
verified on the tight box ``B₀``).
"""

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse

from ..errors import ReachError, VerifiedRMPCError
from ..intervals import bound_range
from ..reach.boxes import box_add, box_hull, box_intersect
from ..reach.inputs import inner_input_lists, verify_inner_box
from ..reach.integrate import step_lists
from ..reach.model import set_box
from ..sets import Box, rigor
from .plan import check_plan, check_tube_plan, paper_stacked_constraints, tube_stacked_constraints
from .regions import image_hull, set_contains_box, verify_x0
from .terminal import check_result
from .tolerances import (INIT_V_BUDGET, SEARCH_INIT_V_BUDGET, V_INNER_SHRINK, X0_SLP_GAIN, X0_Z_MARGIN, X0_GROWTH, X0_ROUNDS, X0_SCREEN_ROUNDS, X0_SHRINK, X0_SLP_ITERATIONS,
                         X0_TRUST)

__all__ = ["global_rows", "b0_of", "initial_input_boxes", "reach_sequence", "InitialProblem", "initial_problem", "optimize_x0",
           "x0_and_plans", "start_boxes", "verified_vertex_plans", "shrunk_inner"]


def global_rows(data, glob, Z, V, mu, V_steps=None):
    """Right-hand sides of the paper scheme's most constrained QP: ``(g_state (N+1, rZ), v_lo,
    v_hi (N, m))`` from the global values; the input box of time ``j`` is ``V_steps[j]`` where
    given (the initial input boxes) and ``V`` otherwise."""
    N, n, m = data.N, data.n, data.m
    gz = np.concatenate([Z[1], -np.asarray(Z[0])])
    g_state = np.empty((N + 1, 2 * n))
    for j in range(N + 1):
        t = rigor.sum_enclosure(np.vstack([glob.WZ[:j], glob.EZ[None, :]]), axis=0)[1] if j else glob.EZ
        g_state[j] = rigor.dn(gz - t)
    v_lo = np.empty((N, m))
    v_hi = np.empty((N, m))
    for j in range(N):
        box = start_boxes(V_steps, V, j)
        t = rigor.sum_enclosure(glob.WV[:j], axis=0)[1] if j else np.zeros(2 * m)
        v_hi[j] = rigor.dn(np.asarray(box[1]) - t[:m])
        v_lo[j] = rigor.up(np.asarray(box[0]) + t[m:])
    return g_state, v_lo, v_hi


def start_boxes(V_steps, V_global, t):
    """The input box a run that started in X0 may use at the absolute time ``t``: the initial
    input box of time ``t`` if there is one, else ``V_inner_global``."""
    if V_steps is not None and t < len(V_steps):
        return V_steps[t]
    return V_global


def b0_of(model, X0, r_bar):
    """A box containing ``T(X0 ⊕ E) ⊕ [−r̄, r̄]`` (rigorous image hull)."""
    lo, hi = image_hull(model, *box_add(*X0, model.E_lo, model.E_hi))
    return box_add(lo, hi, [-r for r in r_bar], list(r_bar))


def shrunk_inner(V):
    """An inner input box pulled in by ``V_INNER_SHRINK`` of its width on each side: a box found by
    the closed-form bounds touches ``∩ V(x)`` up to rounding, and an independent re-verification
    (another enclosure of the same law) must still find it inside.  None stays None."""
    if V is None:
        return None
    lo, hi = V
    w = [b - a for a, b in zip(lo, hi)]
    return ([rigor.up(a + V_INNER_SHRINK * d) for a, d in zip(lo, w)],
            [rigor.dn(b - V_INNER_SHRINK * d) for b, d in zip(hi, w)])


def _inner_box_containing(model, Slo, Shi, V_global, budget=INIT_V_BUDGET):
    """An input box inside ``∩_{x ∈ S} V(x)`` that contains ``V_inner_global`` (None if none is
    verified): one input — the interval hull of ``V̲(S)`` (pulled in, :func:`shrunk_inner`) and
    ``V_inner_global`` (both lie in the interval ``∩ V(x)``); several — the hull of the verified
    inner box and ``V_inner_global``, verified again."""
    try:
        box = shrunk_inner(inner_input_lists(model, Slo, Shi, budget))
    except (ReachError, VerifiedRMPCError):
        return None
    if box is None:
        return None
    hull = box_hull(*box, *V_global)
    if model.m == 1:
        return hull
    return hull if verify_inner_box(model, Slo, Shi, *hull) else None


def reach_sequence(model, X0_reach, omega):
    """The boxes ``R_0 = X0_reach``, ``R_{t+1} = RT_τ(R_t, U) ∩ hull Ω`` (validated steps), as
    ``(lo, hi)`` float lists; ends where a step fails or misses ``hull Ω``."""
    om = (list(map(float, omega.lower)), list(map(float, omega.upper)))
    R = (list(map(float, X0_reach[0])), list(map(float, X0_reach[1])))
    while R is not None:
        yield R
        try:
            lo, hi, *_ = step_lists(model, R[0], R[1], model.U_lo, model.U_hi)
        except (ReachError, VerifiedRMPCError):
            return
        R = box_intersect(lo, hi, *om)


def initial_input_boxes(model, X0_reach, omega, V_global, steps, budget=INIT_V_BUDGET):
    """The initial input boxes ``V_0 … V_{t−1}`` (module docstring), as ``(lo, hi)`` lists, from
    the box ``X0_reach`` of initial states (on the reach sets of :func:`reach_sequence`); stops
    early (the rest is ``V_inner_global``) when a box adds nothing, the reach set fills
    ``hull Ω`` or a validated step fails."""
    om = (list(map(float, omega.lower)), list(map(float, omega.upper)))
    omE = box_add(*om, model.E_lo, model.E_hi)
    out = []
    for R in reach_sequence(model, X0_reach, omega):
        if len(out) == steps:
            break
        RE = box_intersect(*box_add(*R, model.E_lo, model.E_hi), *omE)
        if RE is None:
            break
        box = _inner_box_containing(model, *RE, V_global, budget)
        if box is None or (list(box[0]) == list(V_global[0]) and list(box[1]) == list(V_global[1])):
            break
        out.append((list(box[0]), list(box[1])))
    return out


@dataclass
class InitialProblem:
    """The most constrained QP at ``k = 0`` of one scheme as LP rows ``Gv p + Gz ẑ_0 <= h`` and a
    rigorous check of a plan ``p`` at a point ``ẑ_0``.

    ``scheme`` ``"paper"``: ``p = (v_0 … v_N)``, rows ``g_state``, ``v_lo``, ``v_hi``, terminal
    ``P_f`` on ``(z̄_{N+1}, v_N)``; ``"tube"``: ``p = (v̄_0 … v̄_{N−1})`` with ``λ = 0``, rows
    ``g_S`` (``Z ⊖ S``), the input boxes ``v_lo``, ``v_hi`` (row 0 the untightened box of
    ``j = 0``), terminal ``P_f`` on ``z̄_N``."""

    scheme: str
    data: object
    A: np.ndarray
    B: np.ndarray
    N: int
    g: np.ndarray
    v_lo: np.ndarray
    v_hi: np.ndarray
    P_f: object
    mu: float

    def rows(self):
        if not hasattr(self, "_rows"):
            build = paper_stacked_constraints if self.scheme == "paper" else tube_stacked_constraints
            self._rows = build(self.A, self.B, self.N, self.g, self.v_lo, self.v_hi, self.P_f.A, self.P_f.b)
        return self._rows

    @property
    def plan_length(self):
        return self.N + 1 if self.scheme == "paper" else self.N

    def plan_at(self, z0):
        """A float plan meeting the rows lowered by ``μ (1 + |rhs|)`` at ``z0`` (an LP), or None."""
        Gv, Gz, h = self.rows()
        rhs = h - self.mu * (1.0 + np.abs(h)) - Gz @ np.asarray(z0, dtype=float)
        res = scipy.optimize.linprog(np.zeros(Gv.shape[1]), A_ub=Gv, b_ub=rhs, bounds=[(None, None)] * Gv.shape[1],
                                     method="highs")
        if res.status != 0:
            return None
        return res.x.reshape(self.plan_length, -1)

    def check(self, z0, plan):
        """The rigorous plan check of the scheme at the point ``z0`` (a PlanCheck)."""
        z0 = np.asarray(z0, dtype=float)
        return self.check_box(z0, z0, plan)

    def check_box(self, z_lo, z_hi, plan):
        """The rigorous plan check of the scheme for every ``ẑ_0`` in the box ``[z_lo, z_hi]``."""
        z_lo, z_hi = np.asarray(z_lo, dtype=float), np.asarray(z_hi, dtype=float)
        if self.scheme == "paper":
            return check_plan(self.data, z_lo, z_hi, plan, self.g, self.v_lo, self.v_hi, self.P_f.A, self.P_f.b)
        return check_tube_plan(self.data, z_lo, z_hi, plan, self.g, self.v_lo, self.v_hi, self.P_f.A, self.P_f.b)[0]

    def verified_plan(self, z0):
        plan = self.plan_at(z0)
        if plan is None:
            return None
        return plan if self.check(z0, plan).ok else None


def initial_problem(scheme, data, controller, glob, Z, V, P_f, V_steps, g_S=None, tV=None):
    """The most constrained QP at ``k = 0`` of ``scheme`` (an :class:`InitialProblem`) with the
    initial input boxes ``V_steps`` (None: ``V`` at every time).  Paper scheme: the global rows
    (:func:`global_rows`); tube scheme: ``Z ⊖ S`` (``g_S``), the box of time 0 untightened (it
    bounds the applied input) and the later boxes tightened by ``K(S ⊕ Ẽ_max)`` (``tV``)."""
    N, m = data.N, data.m
    if scheme == "paper":
        g, v_lo, v_hi = global_rows(data, glob, Z, V, controller["mu"], V_steps)
    else:
        tV = np.asarray(tV, dtype=float)
        g = np.asarray(g_S, dtype=float)
        v_lo, v_hi = np.empty((N, m)), np.empty((N, m))
        for j in range(N):
            lo, hi = start_boxes(V_steps, V, j)
            if j == 0:
                v_lo[j], v_hi[j] = lo, hi
            else:
                v_hi[j] = rigor.dn(np.asarray(hi) - tV[:m])
                v_lo[j] = rigor.up(np.asarray(lo) + tV[m:])
    return InitialProblem(scheme=scheme, data=data, A=controller["A"], B=controller["B"], N=N, g=g, v_lo=v_lo,
                          v_hi=v_hi, P_f=P_f, mu=controller["mu"])


def verified_vertex_plans(problem, B0):
    """Verified plans at all vertices of the box B0, or None at the first vertex without one."""
    plans = []
    for corner in itertools.product(*zip(*B0)):
        vtx = np.array(corner, dtype=float)
        plan = problem.verified_plan(vtx)
        if plan is None:
            return None
        plans.append({"vertex": vtx.tolist(), "plan": plan.tolist()})
    return plans


def _jacobian_bound(model, box):
    """Rigorous ``|∂T/∂x|`` upper bounds (n × n) over the box (bisected range of M)."""
    lo, hi, _ = bound_range(model.M.fn, np.asarray(box[0], dtype=float), np.asarray(box[1], dtype=float),
                            budget=64, backend=model.backend)
    n = model.n
    return np.maximum(np.abs(lo), np.abs(hi)).reshape(n, n)


def optimize_x0(problem, Mabs, e_half, r_bar, a_max, x_half, z_half, a_start=None):
    """The half-widths ``a`` of the X0 that maximizes ``Σ log(a_i / x_half_i)`` with the most
    constrained QP feasible on the vertices of ``[−w, w]``, ``w = Mabs (a + e_half) + r̄``, and
    ``Mabs a <= z_half``, ``a <= a_max`` (module docstring; a float construction, sequential LPs).
    Returns ``a`` (None when even the smallest box is infeasible)."""
    Gv, Gz, h = problem.rows()
    n = Mabs.shape[0]
    P = Gv.shape[1]
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=n)))
    c = Mabs @ np.asarray(e_half, dtype=float) + np.asarray(r_bar, dtype=float)
    hm = h - problem.mu * (1.0 + np.abs(h))
    Gv_s = scipy.sparse.csr_matrix(Gv)
    blocks_a, rhs = [], []
    for sigma in signs:
        GzS = Gz * sigma[None, :]
        blocks_a.append(GzS @ Mabs)
        rhs.append(hm - GzS @ c)
    k = len(signs)
    A_a = np.vstack(blocks_a)
    A_p = scipy.sparse.block_diag([Gv_s] * k, format="csr")
    A_ub = scipy.sparse.vstack([scipy.sparse.hstack([scipy.sparse.csr_matrix(A_a), A_p]),
                                scipy.sparse.hstack([scipy.sparse.csr_matrix(Mabs),
                                                     scipy.sparse.csr_matrix((n, k * P))])], format="csr")
    b_ub = np.concatenate(rhs + [np.asarray(z_half, dtype=float) * (1 - X0_Z_MARGIN)])
    upper = np.minimum(a_max, x_half)
    free = [(None, None)] * (k * P)

    def solve(cost, lo, hi):
        bounds = [(float(a), float(b)) for a, b in zip(lo, hi)] + free
        res = scipy.optimize.linprog(np.concatenate([cost, np.zeros(k * P)]), A_ub=A_ub, b_ub=b_ub, bounds=bounds,
                                     method="highs")
        return res.x[:n] if res.status == 0 else None

    # a start: the largest multiple of the shape a_start (or of upper) that is feasible
    shape = np.asarray(upper if a_start is None else a_start, dtype=float)
    A_alpha = scipy.sparse.hstack([scipy.sparse.csr_matrix(A_ub[:, :n] @ shape[:, None]), A_ub[:, n:]], format="csr")
    res = scipy.optimize.linprog(np.concatenate([[-1.0], np.zeros(k * P)]), A_ub=A_alpha, b_ub=b_ub,
                                 bounds=[(0.0, float(np.min(upper / np.maximum(shape, 1e-300))))] + free,
                                 method="highs")
    if res.status != 0 or res.x[0] <= 0:
        return None
    a = res.x[0] * shape
    for _ in range(X0_SLP_ITERATIONS):
        lo = np.maximum(a / X0_TRUST, 0.0)
        hi = np.minimum(a * X0_TRUST, upper)
        new = solve(-1.0 / np.maximum(a, 1e-300), lo, hi)
        if new is None:
            break
        gain = float(np.sum(np.log(np.maximum(new, 1e-300) / np.maximum(a, 1e-300))))
        a = new
        if gain < X0_SLP_GAIN:
            break
    return a


def x0_and_plans(plant, model, problem_for, omega, Z, rb, checks, V_global, screen=False):
    """X0 (verified or computed), the initial input boxes and the verified plans at the vertices
    of B0 ⊇ T(X0 ⊕ E) ⊕ r̄; writes ``checks["x0_sound"]`` and ``checks["initial_feasibility"]``.

    ``problem_for(V_steps)`` builds the scheme's :class:`InitialProblem` with the initial input
    boxes ``V_steps``.  Returns ``(X0 Box or None, plans, info)`` with ``info`` holding
    ``X0_reach``, ``boxes`` (the initial input boxes), what the search did and ``x0_estimate``
    (the log geometric mean of X0's half-widths relative to X's).  ``screen``: fewer rounds and no
    verification — only ``info["x0_estimate"]`` is meaningful (the region search's score)."""
    steps = problem_for(None).N
    info = {}
    X_lo, X_hi = set_box(plant.sets["X"], "sets.X")
    x_half = np.minimum(-np.asarray(X_lo), np.asarray(X_hi))
    om_lo = np.asarray(omega.lower, dtype=float)
    om_hi = np.asarray(omega.upper, dtype=float)
    if "X0" in plant.sets:
        X0 = set_box(plant.sets["X0"], "sets.X0")
        if checks["x0_sound"]["status"] != "pass":
            checks["initial_feasibility"] = check_result("inconclusive", "X0 is not verified (T(X0) ⊄ Z)")
            return Box(*X0), [], info
        reach = X0
        V_steps = initial_input_boxes(model, reach, omega, V_global, steps)
    else:
        z_half = np.minimum(-np.asarray(Z[0], dtype=float), np.asarray(Z[1], dtype=float))
        e_half = np.maximum(np.abs(model.E_lo), np.abs(model.E_hi))
        a_cap = np.minimum(-om_lo, om_hi)
        X0, reach, V_steps, best = None, None, None, -np.inf
        guess = a_cap.copy()
        rounds = []
        for r in range(X0_SCREEN_ROUNDS if screen else X0_ROUNDS):
            Vs = None if r == 0 else initial_input_boxes(model, (list(-guess), list(guess)), omega, V_global, steps,
                                                         SEARCH_INIT_V_BUDGET if screen else INIT_V_BUDGET)
            Mabs = _jacobian_bound(model, box_add(list(-guess), list(guess), model.E_lo, model.E_hi))
            a = optimize_x0(problem_for(Vs), Mabs, e_half, rb, guess, x_half, z_half)
            if a is None:
                rounds.append({"guess": guess.tolist(), "result": None})
                break
            a = a * X0_SHRINK
            value = float(np.mean(np.log(a / x_half)))
            rounds.append({"guess": guess.tolist(), "result": a.tolist(), "log_geomean": value,
                           "initial_input_boxes": 0 if Vs is None else len(Vs)})
            cand = (list(-a), list(a))
            if value > best and (screen or verify_x0(model, cand, Z)["status"] == "pass"):
                best, X0, reach, V_steps = value, cand, (list(-guess), list(guess)), Vs
            # the next round computes the initial input boxes for a box around this result
            guess = np.minimum(a * X0_GROWTH, a_cap)
        info["x0_search"] = rounds
        if X0 is None:
            checks["x0_sound"] = check_result("fail", "no box X0 around the equilibrium with T(X0) in Z and a feasible "
                                                      "start was found")
            checks["initial_feasibility"] = check_result("fail", "the QP with the global sets is infeasible near the "
                                                                 "equilibrium")
            return None, [], info
    half = np.minimum(-np.asarray(X0[0], dtype=float), np.asarray(X0[1], dtype=float))
    info["x0_estimate"] = float(np.mean(np.log(np.maximum(half, 1e-300) / x_half)))
    if screen:
        return Box(*X0), [], info
    info["X0_reach"] = [list(map(float, reach[0])), list(map(float, reach[1]))]
    info["boxes"] = [] if V_steps is None else [[list(lo), list(hi)] for lo, hi in V_steps]
    # the reach sets the boxes were verified on: evidence for an independent re-check
    info["reach"] = [[list(lo), list(hi)] for lo, hi in
                     itertools.islice(reach_sequence(model, reach, omega), len(info["boxes"]))]
    problem = problem_for(V_steps)
    if "X0" not in plant.sets:
        checks["x0_sound"] = verify_x0(model, X0, Z)
    in_x = set_contains_box(plant.sets["X"], *X0)[0]
    if in_x != "pass":
        checks["x0_sound"] = check_result("fail" if in_x == "fail" else "inconclusive", "X0 is not inside X")
    B0 = b0_of(model, X0, rb)
    plans = verified_vertex_plans(problem, B0)
    if plans is None:
        checks["initial_feasibility"] = check_result("fail" if "X0" in plant.sets else "inconclusive",
                                                     "the QP with the global sets and the solve margin is infeasible at "
                                                     "a vertex of the box containing T(X0 ⊕ E) ⊕ [-r_bar, r_bar]")
        return Box(*X0), [], info
    checks["initial_feasibility"] = check_result("pass", f"verified plans at all {len(plans)} vertices of B0 ⊇ "
                                                         "T(X0 ⊕ E) ⊕ [-r_bar, r_bar] (QP with the global sets and the "
                                                         "solve margin)", B0=[list(B0[0]), list(B0[1])])
    return Box(*X0), plans, info
