"""The online step of the tube scheme: from ``x̂_k`` to a verified ``u_k`` with a kept nominal.

Per step (the design's sets are in :mod:`.tube`; the QP in :mod:`.tube_qp`):

1. ``ẑ_k = T(x̂_k)`` (midpoint of a rigorous point enclosure, error at most ``r̄``).
2. The reach chain ``X_{k+j|k}`` of the **true state under all u ∈ U** (eq. 12, intersected with
   ``Ω ⊕ E`` and the previous step's sets: nested), only for the input boxes: the nominal is a
   decision variable and is never what a reach set starts from.
3. The input boxes ``V̲_{k+j|k}`` (``j < N``), grown exactly as in the paper scheme: one input — the
   interval hull with the previous box of the same time, ``V_inner_global`` and the initial input
   box of the time (a run that started in X0); several — the previous box unless the hull is
   verified.  ``j = 0`` is the box of the point ``x̂_k`` (the exact ``V(x̂_k)`` rounded inward),
   grown alike.
4. The QP in ``(λ, v̄)``: ``z̄_0 = ẑ_k + λ (z̄⁺ − ẑ_k)`` with ``z̄⁺ = z̄_{1|k−1}`` (``λ = 0`` at k = 0);
   rows ``z̄_j ∈ Z ⊖ S`` (``j < N``), ``z̄_N ∈ P_f``, the applied ``v_k = v̄_0 + K(ẑ_k − z̄_0)`` in the
   ``j = 0`` box (exact, not tightened) and ``v̄_j ∈ V̲_{k+j|k} ⊖ K(S ⊕ Ẽ_max)``.
5. **Rigorous check** of the plan actually used: ``z̄_0`` is the float point of an enclosure of the
   re-centred nominal; the nominal states are enclosed with the exact ``A``, ``B``; every state,
   input and terminal row is checked with the upper end of its enclosure; the applied ``v_k`` is
   the midpoint of an enclosure that must lie in the ``j = 0`` box; and the rounding of the
   stored next nominal ``z̄⁺`` and of ``v_k`` (carried to the next step) and that of the
   re-centring must each stay within ``ρ̄/2``, so that the deviation at the next step carries at
   most ``ρ̄`` (the box S was verified to absorb).
6. **Fallback**: the shifted candidate — ``λ = 1``, ``v̄_{j|k} = v̄_{j+1|k−1}`` and ``K z̄_{N|k−1}``
   last — after the same check; at k = 0 the barycentric combination of the verified vertex
   plans (``λ = 0``).  No unchecked input is ever returned.
7. ``u_k = u(x̂_k, v_k)``, checked to lie in U with a rounding error below ``ε_u``.

A run's guarantee rests on ``x_0 ∈ X0`` (as the whole certificate does): the initial input boxes
are used only when ``x̂_0 ∈ X0 ⊕ E`` (outside it ``x_0 ∉ X0`` is proven) and never after the
history was reset by a step without a verified input.

Why it is sound (``ε_k := z_k − z̄_{0|k}``): ``ε_0 = −ẽ_0 ∈ S``;
``z_{k+1} − z̄⁺ = (A+BK) ε_k + BK ẽ_k + w_k`` (plus the rounding, inside ``ρ̄``) lies in S; the
re-centred ``ε_{k+1} = λ (z_{k+1} − z̄⁺) + (1−λ)(−ẽ_{k+1})`` lies in S by convexity.  So
``z_k ∈ z̄_{0|k} ⊕ S ⊆ Z``, ``x_k ∈ Ω`` and W, Ẽ_max stay valid.  The candidate's ``j = 0`` row holds
because ``ẑ_{k+1} − z̄⁺ ∈ S ⊕ Ẽ_max``.
"""

import time

import numpy as np

from ..errors import ReachError, VerifiedRMPCError
from ..reach.chain import chain_lists
from ..sets import rigor
from .controller import Controller, StepInfo
from .plan import TubePrediction, check_tube_plan_point, prediction_matrices, tube_prediction_rows

__all__ = ["TubeController"]


def _mid_rad(lo, hi):
    """Float midpoint and a rigorous radius of the interval vector ``[lo, hi]``."""
    with np.errstate(invalid="ignore", over="ignore"):
        mid = lo + 0.5 * (hi - lo)
        rad = rigor.up(np.maximum(hi - mid, mid - lo))
    return mid, rad


class TubeController(Controller):
    """The tube scheme's online loop for an ``ok`` tube design (module docstring).  Build it as
    ``Controller(design)``: the class is chosen by the design's scheme.

    Parameters
    ----------
    design : Design
    solver : ignored (the tube QP is solved by DAQP)
    nesting : bool
        Intersect the reach sets with the previous step's (default True).
    z_form : bool
        Intersect each reach step with the z-space form too.
    """

    def __init__(self, design, solver=None, nesting=True, z_form=False):
        self._common_init(design, nesting, z_form)
        from .tube_qp import TubeMPC
        c = design.controller
        tube = c["tube"]
        self.g_S = np.asarray(tube["g_S"], dtype=float)
        self.tV = np.asarray(tube["tV"], dtype=float)
        self.rho_bar = np.asarray(tube["rho_bar"], dtype=float)
        self.absB = np.abs(np.asarray(self.B, dtype=float))
        self.scale = float(np.max(np.abs(self.gZ)))
        self.qp = TubeMPC(self.A, self.B, self.K, c["Q"], c["R"], c["Q_f"], self.N, self.g_S,
                          self.P_f.A, self.P_f.b)
        self.pred = TubePrediction.of(self.data, self.N)
        Pz, Pv = prediction_matrices(self.A, self.B, self.N)
        n, m = self.n, self.m
        self.Pz_last = np.ascontiguousarray(Pz[self.N * n:(self.N + 1) * n])
        self.Pv_last = np.ascontiguousarray(Pv[self.N * n:(self.N + 1) * n, :self.N * m])
        self.reset()

    def reset(self):
        super().reset()
        self.z_nom = None               # z̄⁺ = z̄_{1|k−1}, the kept nominal (float)
        self.z_end = None               # z̄_{N|k−1}, for the candidate's appended input
        self.prev_vbar = None
        self._next_input = None         # (v̄_{1|k}, box of time k+1) for next_margin

    # ------------------------------------------------------------------ pieces
    def _rows(self, Vboxes):
        """Input rows ``(v_lo, v_hi)`` (N, m): row 0 the applied input's box, rows ``j ≥ 1`` the
        boxes tightened by ``K(S ⊕ Ẽ_max)``."""
        m = self.m
        lo = np.array([b[0] for b in Vboxes], dtype=float)
        hi = np.array([b[1] for b in Vboxes], dtype=float)
        v_hi = rigor.dn(hi - self.tV[None, :m])
        v_lo = rigor.up(lo + self.tV[None, m:])
        v_lo[0], v_hi[0] = lo[0], hi[0]
        return v_lo, v_hi

    def _nominal_start(self, z_hat, lam):
        """``z̄_0`` (float point) and the rounding of the re-centring (per coordinate)."""
        if lam == 0.0 or self.z_nom is None:
            return z_hat.copy(), np.zeros(self.n)
        if lam == 1.0:
            return self.z_nom.copy(), np.zeros(self.n)
        d_lo, d_hi = rigor.dn(self.z_nom - z_hat), rigor.up(self.z_nom - z_hat)
        lo = rigor.dn(z_hat + np.minimum(rigor.mul_lower(lam, d_lo), rigor.mul_lower(lam, d_hi)))
        hi = rigor.up(z_hat + np.maximum(rigor.mul_upper(lam, d_lo), rigor.mul_upper(lam, d_hi)))
        return _mid_rad(lo, hi)

    def _applied(self, z_hat, z0, vbar0):
        """``v_k = v̄_0 + K(ẑ − z̄_0)``: its enclosure ``(lo, hi)``, midpoint and radius."""
        dlo, dhi = rigor.dn(z_hat - z0), rigor.up(z_hat - z0)
        dm, dr = _mid_rad(dlo, dhi)
        k_lo, k_hi = rigor.matvec_enclosure(self.K, dm)
        spread = rigor.matvec_enclosure(np.abs(self.K), dr)[1]
        lo = rigor.dn(vbar0 + rigor.dn(k_lo - spread))
        hi = rigor.up(vbar0 + rigor.up(k_hi + spread))
        mid, rad = _mid_rad(lo, hi)
        return lo, hi, mid, rad

    def _checked(self, z_hat, lam, vbar, v_lo, v_hi):
        """The rigorous check of step 5 for the plan ``(λ, v̄)``: ``(ok, why, v_k, z̄_0, z̄⁺, z̄_N, check)``.
        ``λ`` must lie in [0, 1] (and be 0 without a kept nominal): the convexity argument of S
        holds only for a point of the segment ``[ẑ_k, z̄⁺]``."""
        lam_max = 0.0 if self.z_nom is None else 1.0
        if not (isinstance(lam, (int, float)) and 0.0 <= lam <= lam_max):
            return False, f"λ = {lam!r} is outside [0, {lam_max:g}]", None, None, None, None, None
        z0, r2 = self._nominal_start(z_hat, float(lam))
        lo_in = v_lo.copy()
        hi_in = v_hi.copy()
        lo_in[0], hi_in[0] = -np.inf, np.inf              # row 0 is the applied input, checked below
        chk = check_tube_plan_point(self.pred, z0, vbar, self.g_S, lo_in, hi_in, self.P_f.A, self.P_f.b)
        if not chk.ok:
            return False, f"the plan fails the rigorous check at {chk.worst} (slack {chk.min_slack:.3g})", None, z0, None, None, chk
        alo, ahi, v, rv = self._applied(z_hat, z0, vbar[0])
        if np.any(alo < v_lo[0]) or np.any(ahi > v_hi[0]):
            return False, "the applied input v_k is not verified inside the box of j = 0", None, z0, None, None, chk
        # the kept nominal z̄⁺ = z̄_1 = A z̄_0 + B v̄_0 (exact A, B; enclosed, its float midpoint stored)
        lo, hi = tube_prediction_rows(self.pred, z0, vbar, 1)
        if lo is None:
            return False, "the nominal is not finite", None, z0, None, None, chk
        z_next, r1 = _mid_rad(lo, hi)
        z_end = self.Pz_last @ z0 + self.Pv_last @ np.asarray(vbar, dtype=float).reshape(-1)   # float: K z̄_N is checked when used
        # the deviation at k+1 carries this step's rounding of z̄⁺ and of v_k and the next step's
        # rounding of the re-centring: each gets half of ρ̄, so that their sum stays within ρ̄
        carried = rigor.up(r1 + rigor.matvec_enclosure(self.absB, rv)[1])
        half = 0.5 * self.rho_bar
        if not (np.all(np.isfinite(carried)) and np.all(np.isfinite(r2)) and np.all(carried <= half)
                and np.all(r2 <= half)):
            return False, "the rounding of the nominal arithmetic exceeds rho_bar", None, z0, None, None, chk
        return True, "", v, z0, z_next, z_end, chk

    def _candidate(self):
        """The shifted candidate ``(λ = 1, v̄)``: the previous plan moved one step, ``K z̄_{N|k−1}`` last."""
        vbar = np.vstack([self.prev_vbar[1:], (self.K @ self.z_end)[None, :]])
        return 1.0, vbar

    def _vertex_plan(self, z_hat):
        """At k = 0: the barycentric combination of the verified vertex plans (``λ = 0``)."""
        v = self._vertex_combination(z_hat)
        return None if v is None else (0.0, v)

    def next_margin(self, z_hat):
        """The smallest normalized slack the next step would face at the estimate ``ẑ`` (for the
        adversarial noise): the ``λ = 0`` state row ``ẑ ∈ Z ⊖ S`` and the candidate's applied input
        ``v̄_{1|k} + K(ẑ − z̄⁺)`` in this step's box of the next time (None before the first step)."""
        if self.k == 0 or self.z_nom is None:
            return None
        z = np.asarray(z_hat, dtype=float)
        scale = np.maximum(np.abs(self.gZ), 1e-300)
        slack = float(np.min((self.g_S - np.concatenate([z, -z])) / scale))
        nxt = self._next_input
        if nxt is not None:
            vbar1, lo, hi = nxt
            v = vbar1 + self.K @ (z - self.z_nom)
            width = np.maximum(np.asarray(hi) - np.asarray(lo), 1e-300)
            slack = min(slack, float(np.min(np.minimum(np.asarray(hi) - v, v - np.asarray(lo)) / width)))
        return slack

    # ------------------------------------------------------------------ the step
    def step(self, x_hat):
        """One step of the tube scheme; returns ``(u, info)`` (``u`` None only when no verified
        input exists, see the module docstring)."""
        t_start = time.perf_counter()
        x_hat, k, events, z_hat, z_ok = self._begin(x_hat)
        t0 = time.perf_counter()
        chain = None
        if self.N > 1:
            try:
                chain, _ = chain_lists(self.model, x_hat, self.N - 1, omega=self.omega_E,
                                       previous=self.prev_chain if self.nesting else None, z_form=self.z_form)
            except (ReachError, VerifiedRMPCError) as exc:
                events.append(f"reach chain failed: {exc}")
        Vboxes = self._input_boxes(x_hat, chain, k)
        reach_time = time.perf_counter() - t0
        v_lo, v_hi = self._rows(Vboxes)
        finite = bool(np.all(np.isfinite(z_hat)))
        source, lam, vbar, qp_status, qp_time, feasible = "none", None, None, "not_run", 0.0, False
        result = (False, "", None, None, None, None, None)
        if z_ok and finite:
            h = np.hstack([v_hi, -v_lo])
            res = self.qp.solve(z_hat, self.z_nom, h, margin=self.mu, scale=self.scale)
            qp_status, qp_time = res.status, res.solve_time_s
            if res.status == "optimal":
                out = self._checked(z_hat, res.lam, res.v, v_lo, v_hi)
                if out[0]:
                    source, lam, vbar, result, feasible = "qp", res.lam, res.v, out, True
                else:
                    events.append(f"QP plan: {out[1]}")
            else:
                events.append(f"QP status {res.status}")
        if not finite:
            events.append("the estimate is not finite: no plan can be checked")
        if source == "none" and finite and z_ok:
            # (a failed check r_k <= r_bar leaves no verified input: the candidate's applied input
            # v̄_{1|k} + K(ẑ_k − z̄⁺) rests on that very bound)
            cand, src = None, None
            if self.prev_vbar is not None and self.z_nom is not None:
                cand, src = self._candidate(), "fallback"
            elif k == 0:
                cand, src = self._vertex_plan(z_hat), "vertex_plans"
            if cand is not None:
                out = self._checked(z_hat, cand[0], cand[1], v_lo, v_hi)
                if out[0]:
                    source, (lam, vbar), result = src, cand, out
                else:
                    events.append(f"{src} plan: {out[1]}")
        u = None
        v_apply = None
        if source != "none":
            v_apply = np.asarray(result[2], dtype=float)
            u, err = self._apply(x_hat, v_apply)
            if u is None:
                events.append(f"u(x_hat, v) not verified inside U (rounding {err:.3g})")
                source = "none"
        if source != "none":
            _, _, _, z0, z_next, z_end, chk = result
            self.prev_vbar, self.z_nom, self.z_end = np.asarray(vbar, dtype=float), z_next, z_end
            self.prev_chain = chain
            self.prev_Vbox = {k + j: Vboxes[j] for j in range(self.N)}
            self._next_input = (self.prev_vbar[1], v_lo[1], v_hi[1]) if self.N > 1 else None
        else:
            z0, chk = None, result[6]
            self._forget()
            events.append("no verified input: the history is reset (the next step starts afresh)")
        self.k += 1
        info = StepInfo(k=k, z_hat=z_hat, v=v_apply if source != "none" else None, u=u, source=source,
                        qp_status=qp_status, feasible=feasible, fallback=source in ("fallback", "vertex_plans"),
                        reach=chain if chain is not None else [], supports=None, V=Vboxes, check=chk,
                        events=events, step_time_s=time.perf_counter() - t_start, qp_time_s=qp_time,
                        reach_time_s=reach_time, plan=None if source == "none" else np.asarray(vbar),
                        lam=lam, z_bar0=None if z0 is None else np.asarray(z0))
        return u, info
