"""The online step of Algorithm 1: from the estimate ``x̂_k`` to a verified input ``u_k``.

Per step (paper Algorithm 1, with the gaps closed):

1. ``ẑ_k = T(x̂_k)``: the midpoint of a rigorous point enclosure; its error must be at most the
   fixed ``r̄`` that every Ẽ carries (else the fallback is taken).
2. The reach chain ``X_{k+j|k}`` (eq. 12), intersected with the box of ``Ω ⊕ E`` and with the
   previous step's sets of the same times (:mod:`verifiedrmpc.reach.chain`).
3. ``Ẽ_{k+j|k} = Ẽ(X_{k+j|k} ∩ hull Ω) ⊕ [−r̄, r̄]`` (zonotopes) and their support values in
   every tightening direction; ``h_{Ŵ_t} = h_W + h_{Ẽ_t} + h_{Ẽ_{t−1}}(−Aᵀ·)``.
4. **Nesting and capping on support values.**  For every (row, lag, absolute time) the value used
   is the minimum of the new value, the value used at the previous step for the same time and
   lag, and the global value (Ŵ_max, Ẽ_max).  Each is a sound upper bound of the support of the
   same true set, so the minimum is sound; it is non-increasing from k to k+1 (what Theorem 1's
   shift argument needs: every term at k+1 at most the term at k for the same time) and at most
   the global value (what the terminal set argument needs, through ``C_p ⊆ Y``).  If the reach
   chain or an enclosure fails, the previous or the global values are used.
5. ``V̲_{k+j|k} = V̲(X_{k+j|k})`` with growth: SISO takes the interval hull with the previous
   step's box of the same time and with ``V_inner_global`` (all lie in the interval ``∩V(x)``);
   MIMO keeps the previous box unless the hull is verified (a hull of two boxes inside a convex
   set need not lie in it).  At j = 0 the set at the point ``x̂_k`` is used, grown alike: SISO the
   exact interval ``V(x̂_k)`` rounded inward, MIMO a verified inner box of the parallelogram ``V(x̂_k)``.
6. The QP (7) against the rows tightened by the solve margin μ; its float plan is then **checked**
   with outward rounding against the unmargined rows (every state row, the terminal row ``P_f``,
   the input rows) — the next step's candidate inherits the whole plan — and the applied
   ``u_k = u(x̂_k, v_{k|k})`` is checked to lie in U with a rounding error below ``ε_u`` (which
   W_sound carries).
7. **Fallback**: when the solver fails, is inaccurate or its plan fails the check, the shifted
   previous plan with disturbance feedback ``v_{k+j|k} = v_{k+j|k−1} + K L_j ŵ_k`` (and
   ``K z̄`` appended) — Theorem 1's candidate, feasible whenever the previous plan was — after the
   same check; at k = 0 the barycentric combination of the verified vertex plans of the
   initial-feasibility certificate.  No unchecked input is ever returned: if neither passes, the
   step reports ``no_verified_input`` and ``u`` is ``None``.
"""

import itertools
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from ..errors import DimensionError, ReachError, VerifiedRMPCError
from ..reach.boxes import box_add, box_hull, box_intersect
from ..reach.chain import chain_lists
from ..reach.error_sets import error_sets_batch, support_bounds_batch
from ..reach.inputs import inner_input_lists, siso_inner_batch, verify_inner_box
from ..sets import rigor
from .initial import start_boxes
from .plan import check_plan
from .tightening import input_tightening, split_supports, state_tightening, w_hat_values, w_supports

__all__ = ["Controller", "StepInfo"]

#: Error-set support values and inner input boxes remembered per controller, by box (each
#: cache is cleared when full; 0 remembers nothing).
SUPPORT_CACHE_SIZE = 512


def _remembered(cache, keys, compute):
    """The values of ``keys`` (``None`` for a ``None`` key): those in ``cache`` from it, the others
    from ``compute(indices)`` (their values in order, one index per distinct key), which are then
    remembered — except that of ``keys[0]``, the set at ``x̂_k`` (it does not recur and would only
    crowd the cache out).  The values must be pure functions of their keys (boxes)."""
    found = {k: cache[k] for k in keys if k is not None and k in cache}
    todo, seen = [], set()
    for i, k in enumerate(keys):
        if k is not None and k not in found and k not in seen:
            todo.append(i)
            seen.add(k)
    if todo:
        new = dict(zip((keys[i] for i in todo), compute(todo)))
        found.update(new)
        if todo[0] == 0:
            del new[keys[0]]
        if len(cache) + len(new) > SUPPORT_CACHE_SIZE:
            cache.clear()
        if SUPPORT_CACHE_SIZE:
            cache.update(new)
    return [None if k is None else found[k] for k in keys]


@dataclass
class StepInfo:
    """What one step did: ``k``, ``z_hat``, ``v`` (applied v_k), ``u``, ``source`` (``qp`` |
    ``fallback`` | ``vertex_plans`` | ``none``), ``qp_status``, ``feasible`` (the QP's plan passed
    the check), ``fallback`` (bool), ``reach`` (list of (lo, hi) per j), ``supports`` (the
    tightening values used; None under the tube scheme), ``V`` (input boxes used), ``check``
    (PlanCheck of the applied plan), ``events`` (list of texts), ``step_time_s``, ``qp_time_s``,
    ``reach_time_s``, ``plan``; under the tube scheme also ``lam`` (the re-centring λ) and
    ``z_bar0`` (the nominal ``z̄_{0|k}``)."""

    k: int
    z_hat: np.ndarray
    v: object
    u: object
    source: str
    qp_status: str
    feasible: bool
    fallback: bool
    reach: list
    supports: dict
    V: list
    check: object
    events: list = field(default_factory=list)
    step_time_s: float = 0.0
    qp_time_s: float = 0.0
    reach_time_s: float = 0.0
    plan: object = None
    lam: object = None
    z_bar0: object = None


class Controller:
    """Algorithm 1's online loop for a :class:`~verifiedrmpc.rmpc.offline.Design` (module docstring).

    Parameters
    ----------
    design : Design
        An ``ok`` design (``P_f`` nonempty).
    solver : str, optional
        QP solver of :mod:`.qp` (default: its default).
    nesting : bool
        Keep the support-value minimum across steps (default True; ``False`` only to show that
        the nesting check catches a design without it).
    z_form : bool
        Intersect each reach step with the z-space form too.
    """

    def __new__(cls, design, *args, **kwargs):
        if cls is Controller and design.controller.get("scheme", "paper") == "tube":
            from .tube_controller import TubeController
            cls = TubeController
        return super().__new__(cls)

    def __init__(self, design, solver=None, nesting=True, z_form=False):
        self._common_init(design, nesting, z_form)
        from .qp import CondensedMPC
        c = design.controller
        self.L = [np.linalg.matrix_power(self.A + self.B @ self.K, i) for i in range(self.N + 1)]
        self.glob = design.glob
        self.hW_Z, self.hW_V = w_supports(design.sets["W"], self.data, self.eps)
        Fz = np.vstack([np.eye(self.n), -np.eye(self.n)])
        Fv = np.vstack([np.eye(self.m), -np.eye(self.m)])
        kw = {} if solver is None else {"solver": solver}
        self.qp = CondensedMPC(self.A, self.B, c["Q"], c["R"], c["Q_f"], self.N, Fz, Fv,
                               self.P_f.A, self.P_f.b, **kw)
        self.reset()

    def _common_init(self, design, nesting, z_form):
        """What both schemes' controllers read from the design."""
        if not design.ok:
            raise VerifiedRMPCError(f"the design of {design.plant.name} is refused: " + "; ".join(design.reasons))
        self.design = design
        self.model = design.model
        self.data = design.data
        c = design.controller
        self.N = int(c["N"])
        self.n, self.m = self.model.n, self.model.m
        self.A, self.B, self.K = c["A"], c["B"], c["K"]
        self.r_bar = np.asarray(c["r_bar"], dtype=float)
        self.eps = float(c["eps"])
        self.mu = float(c["mu"])
        self.u_rounding = float(c["u_rounding"])
        Z = design.sets["Z"]
        self.Z = (list(map(float, Z.lower)), list(map(float, Z.upper)))
        self.gZ = np.concatenate([Z.upper, -np.asarray(Z.lower)])
        Vg = design.sets["V_inner_global"]
        self.V_global = (list(map(float, Vg.lower)), list(map(float, Vg.upper)))
        self.P_f = design.sets["P_f"]
        om = design.sets["Omega"]
        self.omega = (list(map(float, om.lower)), list(map(float, om.upper)))
        omE = design.sets["Omega_E"]
        self.omega_E = (list(map(float, omE.lower)), list(map(float, omE.upper)))
        self.nesting = nesting
        self.z_form = z_form
        B0 = design.checks.get("initial_feasibility", {}).get("B0")
        self.B0 = None if B0 is None else (np.asarray(B0[0]), np.asarray(B0[1]))
        plans = design.vertex_plans or []
        # a start region's plans sit on boxes around the exact vertices of P ⊇ Z0 ⊕ Ẽ_max ⊕ r̄;
        # a box X0's at the vertices of B0
        self.region_points = None
        if plans and "box" in plans[0]:
            self.region_points = np.array([0.5 * (np.asarray(p["box"][0]) + np.asarray(p["box"][1])) for p in plans])
            self.region_plans = np.array([p["plan"] for p in plans], dtype=float)
            # the k = 0 fallback's LP rows: the points and the weights' sum (fixed by the design)
            self._region_A_eq = np.vstack([self.region_points.T, np.ones((1, len(plans)))])
        self.vertex_plans = {} if self.region_points is not None else {
            tuple(p["vertex"]): np.asarray(p["plan"], dtype=float) for p in plans}
        init = c.get("initial_input_boxes") or {}
        self.V_init = [(list(lo), list(hi)) for lo, hi in (init.get("boxes") or [])]
        # the initial input boxes were formed on the reach sets of X0_reach (⊇ X0, ⊇ the region's
        # preimage): a run whose x̂_0 lies outside X0_reach ⊕ E cannot start in X0_reach — no
        # tables then; inside it, every start the certificate covers has its tables
        X0 = design.sets.get("X0")
        reach = init.get("X0_reach")
        start = reach if reach is not None else (None if X0 is None else (list(X0.lower), list(X0.upper)))
        self._x0E = None if start is None else box_add(list(map(float, start[0])), list(map(float, start[1])),
                                                       self.model.E_lo, self.model.E_hi)
        # the error sets' support values by box: a pure function of the box, and the late sets of
        # the chain recur exactly (the box of Ω ⊕ E) from one step to the next
        self._support_cache = {}
        self._input_cache = {}                  # V̲ of a box, likewise

    def reset(self):
        """Forget the history (a new run starts at k = 0)."""
        self.k = 0
        self.from_x0 = None             # decided at k = 0: may the initial input boxes be used
        self.prev_chain = None
        self.prev_plan = None           # the applied plan v (N+1, m)
        self.prev_z_hat = None
        self.prev_WZ = {}               # absolute time -> (lags, rZ) values used
        self.prev_WV = {}
        self.prev_EZ = {}
        self.prev_Vbox = {}
        self.next_rows = None
        self.last_qp_data = None

    # ------------------------------------------------------------------ pieces
    def _z_hat(self, x_hat):
        """``(ẑ, ok)``: the midpoint of a rigorous enclosure of ``T(x̂)``, ok when its error is at most
        ``r̄`` (an estimate where T cannot be enclosed — e.g. outside its domain — is not ok)."""
        try:
            lo, hi = self.model.T.natural(list(x_hat), list(x_hat))
        except VerifiedRMPCError:
            return np.full(self.n, np.nan), False
        lo, hi = np.asarray(lo), np.asarray(hi)
        with np.errstate(invalid="ignore", over="ignore"):      # a non-finite estimate: not ok below
            z = lo + 0.5 * (hi - lo)
            err = rigor.up(np.maximum(hi - z, z - lo))
        return z, bool(np.all(err <= self.r_bar))

    def _error_supports(self, boxes):
        """Support values of ``Ẽ(X_{k+j|k} ∩ hull Ω) ⊕ [−r̄, r̄]`` at every direction, all j at
        once (batch evaluation); ``None`` where the intersection is empty."""
        cuts = [box_intersect(lo, hi, *self.omega) for lo, hi in boxes]
        keys = [None if c is None else (tuple(c[0]), tuple(c[1])) for c in cuts]

        def compute(todo):
            lo = np.array([cuts[i][0] for i in todo])
            hi = np.array([cuts[i][1] for i in todo])
            c, Mc, rE, rho = error_sets_batch(self.model, lo, hi, self.r_bar)
            values = support_bounds_batch(self.data.D_lo, self.data.D_hi, c, Mc, rE, rho)
            values.setflags(write=False)               # shared by later steps: never written
            return [split_supports(self.data, values[:, col]) for col in range(len(todo))]

        return _remembered(self._support_cache, keys, compute)

    def _support_values(self, sups, t0):
        """Per time offset j: Ŵ values (lags, rows) and Ẽ values, after nesting and capping."""
        N = self.N
        g = self.glob
        WZ, WV, EZ = [None] * (N + 1), [None] * (N + 1), [None] * (N + 1)
        for j in range(N + 1):
            t = t0 + j
            e_new = sups[j].E if sups[j] is not None else g.EZ
            EZ[j] = np.minimum(e_new, g.EZ)
            if self.nesting and t in self.prev_EZ:
                EZ[j] = np.minimum(EZ[j], self.prev_EZ[t])
            if j == 0:
                continue
            if sups[j] is not None and sups[j - 1] is not None:
                wz, wv = w_hat_values(self.hW_Z, self.hW_V, sups[j], sups[j - 1])
            else:
                wz, wv = g.WZ, g.WV
            wz = np.minimum(wz, g.WZ)
            wv = np.minimum(wv, g.WV)
            if self.nesting and t in self.prev_WZ:
                wz = np.minimum(wz, self.prev_WZ[t])
                wv = np.minimum(wv, self.prev_WV[t])
            WZ[j], WV[j] = wz, wv
        return WZ, WV, EZ

    def _input_boxes(self, x_hat, chain_sets, t0):
        """V̲_{k+j|k}, j = 0 … N−1, grown (module docstring); SISO boxes in one batch."""
        boxes = [(list(x_hat), list(x_hat))] + [
            (chain_sets[j] if chain_sets is not None else self.omega_E) for j in range(1, self.N)]
        keys = [(tuple(lo), tuple(hi)) for lo, hi in boxes]

        def compute(todo):
            if self.m == 1:
                try:
                    vlo, vhi, ok = siso_inner_batch(self.model, [boxes[j][0] for j in todo],
                                                    [boxes[j][1] for j in todo])
                except VerifiedRMPCError:
                    return [None] * len(todo)
                return [((float(vlo[c]),), (float(vhi[c]),)) if ok[c] else None for c in range(len(todo))]
            out = []
            for j in todo:
                try:
                    box = inner_input_lists(self.model, *boxes[j])
                except VerifiedRMPCError:
                    box = None
                out.append(None if box is None else (tuple(box[0]), tuple(box[1])))
            return out

        # remembered as tuples; each use gets lists of its own
        news = [None if v is None else (list(v[0]), list(v[1]))
                for v in _remembered(self._input_cache, keys, compute)]
        out = []
        for j in range(self.N):
            old = self.prev_Vbox.get(t0 + j)
            if old is None:
                old = start_boxes(self.V_init if self.from_x0 else None, self.V_global, t0 + j)
            out.append(self._grow(news[j], old, *boxes[j]))
        return out

    def _begin(self, x_hat):
        """What every step starts with: the estimate as floats, whether this run may use the initial
        input boxes, ``ẑ_k`` and its error check: ``(x_hat, k, events, z_hat, z_ok)``."""
        x_hat = self._estimate(x_hat)
        self._start(x_hat)
        events = []
        z_hat, z_ok = self._z_hat(x_hat)
        if not z_ok:
            events.append("the float error of z_hat exceeds r_bar")
        return x_hat, self.k, events, z_hat, z_ok

    def _start(self, x_hat):
        """At k = 0: may this run use the initial input boxes?  Only if x̂_0 lies in X0 ⊕ E (else x_0
        is not in X0, the premise of the boxes)."""
        if self.k == 0 and self.from_x0 is None:
            box = self._x0E
            self.from_x0 = bool(box is not None and self.V_init and all(
                lo <= v <= hi for v, lo, hi in zip(x_hat, box[0], box[1])))

    def _grow(self, new, old, lo, hi):
        if self.m == 1:
            box = old if new is None else box_hull(*new, *old)
            return box_hull(*box, *self.V_global)
        if new is None:
            return old
        contains = all(a <= b for a, b in zip(new[0], old[0])) and all(a >= b for a, b in zip(new[1], old[1]))
        if contains:
            return new
        hull = box_hull(*new, *old)
        return hull if verify_inner_box(self.model, lo, hi, *hull) else old

    def _rows(self, WZ, WV, EZ, Vboxes):
        tZ = state_tightening(WZ, EZ)
        tV = input_tightening(WV)
        g_state = rigor.dn(self.gZ[None, :] - tZ)
        v_hi = np.empty((self.N, self.m))
        v_lo = np.empty((self.N, self.m))
        for j, (lo, hi) in enumerate(Vboxes):
            v_hi[j] = rigor.dn(np.asarray(hi) - tV[j, :self.m])
            v_lo[j] = rigor.up(np.asarray(lo) + tV[j, self.m:])
        return g_state, v_lo, v_hi

    def _apply(self, x_hat, v0):
        """``u(x̂, v_0)``: the float midpoint of a rigorous enclosure, if inside U with error <= ε_u
        (None also when the law cannot be enclosed there)."""
        try:
            ulo, uhi = self.model.control_law.natural(list(x_hat) + list(v0), list(x_hat) + list(v0))
        except VerifiedRMPCError:
            return None, float("inf")
        u = [a + 0.5 * (b - a) for a, b in zip(ulo, uhi)]
        err = max(max(b - x, x - a) for a, b, x in zip(ulo, uhi, u))
        ok = err <= self.u_rounding and all(a >= lo for a, lo in zip(ulo, self.model.U_lo_inner)) and all(
            b <= hi for b, hi in zip(uhi, self.model.U_hi_inner))
        return (u if ok else None), err

    def _candidate(self, z_hat):
        """Theorem 1's shifted plan with disturbance feedback, from the previous applied plan."""
        v_prev = self.prev_plan
        w = z_hat - (self.A @ self.prev_z_hat + self.B @ v_prev[0])
        N = self.N
        v = np.empty_like(v_prev)
        for j in range(N):
            v[j] = v_prev[j + 1] + self.K @ (self.L[j] @ w)
        z = z_hat.copy()
        for j in range(N):
            z = self.A @ z + self.B @ v[j]
        v[N] = self.K @ z
        return v

    def _region_combination(self, z_hat):
        """A convex combination of the start region's verified plans whose points combine to ẑ
        (weights by an LP; None when ẑ is not in their hull).  Only a proposal: it is checked."""
        k = len(self.region_points)
        b_eq = np.concatenate([np.asarray(z_hat, dtype=float), [1.0]])
        res = scipy.optimize.linprog(np.zeros(k), A_eq=self._region_A_eq, b_eq=b_eq, bounds=(0.0, None),
                                     method="highs")
        if res.status != 0:
            return None
        w = np.clip(res.x, 0.0, None)
        return np.tensordot(w / np.sum(w), self.region_plans, axes=1)

    def _vertex_combination(self, z_hat):
        """Barycentric (multilinear) combination of the verified vertex plans at ẑ ∈ B0 (a start
        region: :meth:`_region_combination`)."""
        if self.region_points is not None:
            return self._region_combination(z_hat)
        if self.B0 is None or not self.vertex_plans:
            return None
        lo, hi = self.B0
        if np.any(z_hat < lo) or np.any(z_hat > hi):
            return None
        frac = np.where(hi > lo, (z_hat - lo) / np.where(hi > lo, hi - lo, 1.0), 0.0)
        v = None
        for corner in itertools.product([0, 1], repeat=self.n):
            weight = float(np.prod([f if c else 1.0 - f for f, c in zip(frac, corner)]))
            vertex = tuple(float(h if c else l) for l, h, c in zip(lo, hi, corner))
            plan = self.vertex_plans.get(vertex)
            if plan is None:
                return None
            v = weight * plan if v is None else v + weight * plan
        return v

    # ------------------------------------------------------------------ the step
    def step(self, x_hat):
        """One step of Algorithm 1; returns ``(u, info)`` (``u`` None only when no verified input
        exists, see the module docstring)."""
        t_start = time.perf_counter()
        x_hat, k, events, z_hat, z_ok = self._begin(x_hat)
        t0 = time.perf_counter()
        try:
            chain, _ = chain_lists(self.model, x_hat, self.N, omega=self.omega_E, previous=self.prev_chain,
                                   z_form=self.z_form)
        except (ReachError, VerifiedRMPCError) as exc:
            events.append(f"reach chain failed: {exc}")
            chain = None
        try:
            sups = self._error_supports(chain) if chain is not None else [None] * (self.N + 1)
        except VerifiedRMPCError as exc:       # e.g. a DomainError: no new values, the old or global ones
            events.append(f"error sets failed: {exc}")
            sups = [None] * (self.N + 1)
        WZ, WV, EZ = self._support_values(sups, k)
        Vboxes = self._input_boxes(x_hat, chain, k)
        reach_time = time.perf_counter() - t0
        g_state, v_lo, v_hi = self._rows(WZ, WV, EZ, Vboxes)

        def checked(v):
            return check_plan(self.data, z_hat, z_hat, v, g_state, v_lo, v_hi, self.P_f.A, self.P_f.b)

        source, plan, result, qp_status = "none", None, None, "not_run"
        qp_time = 0.0
        feasible = False
        if z_ok:
            h = np.hstack([v_hi, -v_lo])
            self.last_qp_data = (z_hat, g_state[1:], h)
            res = self.qp.solve(z_hat, g_state[1:], h, margin=self.mu)
            qp_status, qp_time = res.status, res.solve_time_s
            if res.status in ("optimal",) and res.v is not None:
                chk = checked(res.v)
                if chk.ok:
                    source, plan, result, feasible = "qp", res.v, chk, True
                else:
                    events.append(f"QP plan failed the rigorous check at {chk.worst} (slack {chk.min_slack:.3g})")
            else:
                events.append(f"QP status {res.status}")
        finite = bool(np.all(np.isfinite(z_hat)))
        if not finite:
            events.append("the estimate is not finite: no plan can be checked")
        if plan is None and finite and z_ok:
            # (a failed check r_k <= r_bar leaves no verified input: the candidate's applied input,
            # through ŵ_k, rests on that very bound)
            cand = None
            if self.prev_plan is not None:
                cand, src = self._candidate(z_hat), "fallback"
            elif k == 0:
                cand, src = self._vertex_combination(z_hat), "vertex_plans"
            if cand is not None:
                chk = checked(cand)
                if chk.ok:
                    source, plan, result = src, cand, chk
                else:
                    events.append(f"{src} plan failed the rigorous check at {chk.worst} (slack {chk.min_slack:.3g})")
        u = None
        if plan is not None:
            u, err = self._apply(x_hat, plan[0])
            if u is None:
                events.append(f"u(x_hat, v) not verified inside U (rounding {err:.3g})")
                source, plan = "none", None
        # the rows the next step's first prediction will start from (for adversarial noise)
        self.next_rows = (g_state[1] if self.N >= 1 else g_state[0], np.maximum(np.abs(self.gZ), 1e-300))
        if plan is not None:
            self._remember(plan, z_hat, chain, WZ, WV, EZ, Vboxes, k)
        else:
            source = "none"
            # no verified input was applied: what the plant got is unknown, so nothing of this
            # history (reach sets, plan, support values, input boxes) may be used again
            self._forget()
            events.append("no verified input: the history is reset (the next step starts afresh)")
        self.k += 1
        info = StepInfo(k=k, z_hat=z_hat, v=None if plan is None else plan[0], u=u, source=source,
                        qp_status=qp_status, feasible=feasible, fallback=source in ("fallback", "vertex_plans"),
                        reach=chain if chain is not None else [], supports={"WZ": WZ, "WV": WV, "EZ": EZ},
                        V=Vboxes, check=result, events=events, step_time_s=time.perf_counter() - t_start,
                        qp_time_s=qp_time, reach_time_s=reach_time, plan=plan)
        return u, info

    def next_margin(self, z_hat):
        """The smallest normalized slack of the next QP's first state rows at the estimate ``ẑ``
        (for the adversarial noise); None when no step has set the rows up."""
        if self.next_rows is None:
            return None
        g, scale = self.next_rows
        z = np.asarray(z_hat, dtype=float)
        return float(np.min((g - np.concatenate([z, -z])) / scale))

    def _estimate(self, x_hat):
        """The estimate as n floats (NaN and inf pass: they lead to no verified input)."""
        try:
            values = [float(v) for v in x_hat]
        except (TypeError, ValueError):
            raise DimensionError(f"Controller.step: expected an estimate of {self.n} numbers, found "
                                 f"{type(x_hat).__name__} {x_hat!r}"[:200]) from None
        if len(values) != self.n:
            raise DimensionError(f"Controller.step: expected an estimate of {self.n} numbers, found {len(values)}")
        return values

    def _forget(self):
        """Drop the history but keep the step counter (absolute times stay consistent); the
        initial input boxes are not used again (nothing is known of the state any more)."""
        k = self.k
        self.reset()
        self.k = k
        self.from_x0 = False

    def _remember(self, plan, z_hat, chain, WZ, WV, EZ, Vboxes, k):
        self.prev_plan = plan
        self.prev_z_hat = z_hat
        self.prev_chain = chain
        N = self.N
        self.prev_WZ = {k + j: WZ[j] for j in range(1, N + 1)}
        self.prev_WV = {k + j: WV[j] for j in range(1, N + 1)}
        self.prev_EZ = {k + j: EZ[j] for j in range(N + 1)}
        self.prev_Vbox = {k + j: Vboxes[j] for j in range(N)}
