"""The offline design of Algorithm 1: K, Q_f, Z, X0, Ω, W, Ẽ_max, Ŵ_max, V_inner_global, Y, C_p, P_f.

:func:`design` goes from a plant to a :class:`Design`, in this order:

1. the linear part (``A``, ``B`` exact; ``K`` LQR unless configured; ``Q_f`` by Lyapunov);
2. a box ``B`` on which ``T`` is certified injective (regular interval Jacobian), containing
   ``X ⊕ E`` and every state one period can reach from X;
3. ``Z`` — taken from the plant file and verified (``T⁻¹(Z) ⊆ X``, a refusal names the
   coordinate and a witness) or computed: a coordinate search over per-axis half-widths among
   the *verified* boxes, maximizing the worst normalized slack of the margin table (the largest Z
   is not the best: ``V_inner_global = V̲(Ω ⊕ E)`` shrinks as Ω grows); under continuous-time
   semantics only boxes whose intersample excursion stays in X are admitted;
4. ``Ω = T⁻¹(Z)`` (its box hull), the W audit over it (``W_sound``, the intersample tube), the
   configured ``W`` checked against ``W_sound`` or ``W = W_sound`` (``"auto"``);
5. ``r̄``, ``Ẽ_max = Ẽ(hull Ω) ⊕ [−r̄, r̄]`` (zonotope), ``V_inner_global = V̲(Ω ⊕ E)``, the global
   support values of ``Ŵ_max = W ⊕ Ẽ_max ⊕ (−A Ẽ_max)`` (enlarged by ε) in every tightening
   direction, ``Y``, ``C_p`` (maximal RPI subset of Y for ``p⁺ = Φ p + D_N ŵ``), ``P_f``;
6. ``X0`` (verified, or computed so that the QP with the global sets and the solve margin is
   feasible at every vertex of a box containing ``T(X0 ⊕ E) ⊕ [−r̄, r̄]``) with the verified
   vertex plans.

Each step records what it checked in ``Design.checks``; a failed step makes the design
``refused`` with the reason, and the margin table says which tightening used up which margin.
"""

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import LinearizationError, ReachError, SolverError, VerifiedRMPCError
from ..reach import audit_w, check_w, compile_plant, error_set, inner_input_box, r_bar_bound
from ..reach.audit import u_rounding_bound
from ..reach.boxes import box_add, box_hull
from ..reach.inputs import inner_input_lists, _range
from ..reach.model import constant_enclosure, set_box
from ..reach.regularity import decoupling_regularity, equilibrium_check, inverse_branch_check, jacobian_regularity
from ..sets import Box, HPolytope, Zonotope, max_rpi, rigor
from ..sets.tolerances import MAX_SPECTRAL_RADIUS
from .design import linear_design
from .exact import interval_map_outer
from .plan import check_plan, feasible_plan
from .serialize import jsonable, set_from_json
from .regions import violation_text, displacement_bound, image_hull, set_contains_box, verify_x0, verify_z
from .tightening import box_rows, global_values, tightening_data
from .tolerances import (AUDIT_BUDGET, AUDIT_GRID, AUDIT_TIME_PIECES, EPS_REL, MU_REL, PF_RADIUS_REL,
                         SCALE_BISECTIONS, SEARCH_AUDIT_BUDGET, SEARCH_AUDIT_TIME_PIECES,
                         V_INNER_BUDGET, V_INNER_SHRINK, Z_SEARCH_EVALUATIONS, Z_SEARCH_STEPS)

__all__ = ["Design", "design", "margin_table", "terminal_tail", "DESIGN_SET_KEYS"]

DESIGN_SET_KEYS = ("X", "U", "E", "D", "W", "W_sound", "Z", "X0", "E_tilde_max", "W_hat_max",
                   "V_inner_global", "Y", "C_p", "P_f", "intersample_tube")


def _check(status, detail, witness=None, **extra):
    out = {"status": status, "detail": detail, "witness": witness}
    out.update(extra)
    return out


@dataclass
class Design:
    """The offline design of a plant (see the module docstring).

    ``sets`` maps the names of :data:`DESIGN_SET_KEYS` (plus ``Omega``, ``Omega_E``,
    ``injectivity_box``) to Box / Zonotope / HPolytope objects (``None`` where not computed);
    ``controller`` holds ``A``, ``B``, ``K``, ``Q``, ``R``, ``Q_f``, ``N``, ``tau``, ``r_bar``,
    ``eps``, ``mu``, ``u_rounding``, ``constraints``; ``margins`` is the margin table;
    ``checks`` the verifications made (``{status, detail, witness}`` each); ``vertex_plans``
    the verified initial plans; ``status`` ``"ok"`` or ``"refused"`` with ``reasons``.
    """

    plant: object
    lin: object
    model: object
    data: object
    glob: object
    sets: dict
    controller: dict
    margins: list
    checks: dict
    vertex_plans: list
    status: str
    reasons: list
    timing: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def ok(self):
        return self.status == "ok"

    def to_json(self):
        """A JSON-ready dict (sets as H-representations plus their native data; floats exact)."""
        ctrl = {k: v for k, v in self.controller.items()}
        return jsonable({"plant": self.plant.name, "backend": self.model.backend, "status": self.status,
                         "reasons": self.reasons, "sets": self.sets, "controller": ctrl,
                         "margins": self.margins, "checks": self.checks, "vertex_plans": self.vertex_plans,
                         "timing": self.timing, "info": self.info})

    @classmethod
    def from_json(cls, data, plant=None):
        """Rebuild a design written by :meth:`to_json` (the plant is reloaded by name unless
        given; the interval evaluators and the exact tightening data are rebuilt, the sets are
        read back as stored)."""
        from ..plant import load_plant
        from ..symbolic import linearize
        plant = load_plant(data["plant"]) if plant is None else plant
        lin = linearize(plant)
        model = compile_plant(plant, lin, backend=data.get("backend", "fast"))
        ctrl = dict(data["controller"])
        for key in ("A", "B", "K", "Q", "R", "Q_f", "Phi"):
            if key in ctrl:
                ctrl[key] = np.asarray(ctrl[key], dtype=float)
        sets = {k: set_from_json(v) if isinstance(v, dict) else v for k, v in data["sets"].items()}
        tdata = tightening_data(lin.A, lin.B, ctrl["K"], int(ctrl["N"]))
        glob = None
        if sets.get("E_tilde_max") is not None and sets.get("W") is not None:
            glob = global_values(sets["W"], sets["E_tilde_max"], tdata, float(ctrl["eps"]))
        return cls(plant=plant, lin=lin, model=model, data=tdata, glob=glob, sets=sets, controller=ctrl,
                   margins=data["margins"], checks=data["checks"], vertex_plans=data["vertex_plans"],
                   status=data["status"], reasons=data["reasons"], timing=data.get("timing", {}),
                   info=data.get("info", {}))


# ----------------------------------------------------------------------------- helpers
def _float_matrix(M):
    return np.array([[float(v) for v in M.row(i)] for i in range(M.rows)], dtype=float)


def _box_lists(b):
    return list(map(float, b.lower)), list(map(float, b.upper))


def _outer_spec(spec, name):
    lo, hi = set_box(spec, name)
    return lo, hi


def _w_set(plant, audit):
    """The W the design uses: W_sound (``"auto"``) or the configured set (as a set object)."""
    if plant.w_auto:
        return audit.W_sound
    spec = plant.sets["W"]
    if hasattr(spec, "lower"):
        return Box(*set_box(spec, "sets.W"))
    A = np.array([[float(a) for a in row] for row in spec.A])
    b = np.array([constant_enclosure(v)[1] for v in spec.b])
    return HPolytope(A, b)


def _y_rows(Z, V, glob, n, m):
    """Right-hand sides of Y = (Z ⊖ ⊕L_iŴ ⊖ (−Ẽ)) × (V_ig ⊖ ⊕KL_iŴ) for box rows [I; −I]."""
    gz = np.concatenate([Z[1], -np.asarray(Z[0])])
    gv = np.concatenate([V[1], -np.asarray(V[0])])
    return rigor.dn(gz - glob.tZ), rigor.dn(gv - glob.tV)


def terminal_tail(W_hat, K, Acl, N, n, m, terms=400):
    """Float estimate of what the terminal set needs beyond Y's tightening: the support of the
    minimal RPI set of the terminal dynamics, ``Σ_{i>=N} h_Ŵ(L_iᵀ F_r)`` for the z rows and
    ``Σ_{i>=N−1} h_Ŵ((K L_i)ᵀ F_r)`` for the v rows (truncated; informational: C_p's own
    construction decides).  If a row's slack is below it, C_p is empty."""
    Fz, Fv = box_rows(n), box_rows(m)
    L = np.linalg.matrix_power(Acl, N - 1)
    tz, tv = np.zeros(2 * n), np.zeros(2 * m)
    for i in range(N - 1, N - 1 + terms):
        if i >= N:
            tz += W_hat.support(Fz @ L)
        tv += W_hat.support(Fv @ K @ L)
        L = Acl @ L
    return tz, tv


def margin_table(Z, V, glob, data, tail=None):
    """Rows of the margin table: for each constraint row of Z and of V_inner_global, the
    margin available, what each tightening term consumed, the slack left (normalized too),
    and (``tail``, from :func:`terminal_tail`) what the terminal invariant set still needs."""
    n, m, N = data.n, data.m, data.N
    tz, tv = (np.zeros(2 * n), np.zeros(2 * m)) if tail is None else tail
    rows = []
    gz = np.concatenate([Z[1], -np.asarray(Z[0])])
    names_z = [f"z{i + 1} <= {Z[1][i]:.4g}" for i in range(n)] + [f"z{i + 1} >= {Z[0][i]:.4g}" for i in range(n)]
    for r in range(2 * n):
        consumed_e = float(glob.EZ[r])
        consumed_w = float(np.sum(glob.WZ[:, r]))
        entry = {"row": names_z[r], "set": "Z", "available": float(gz[r]), "E_tilde": consumed_e,
                 "sum_L_W_hat": consumed_w, "sum_KL_W_hat": 0.0}
        entry["slack"] = float(gz[r] - consumed_e - consumed_w)
        entry["terminal_tail"] = float(tz[r])
        entry["slack_fraction"] = (entry["slack"] - entry["terminal_tail"]) / max(abs(entry["available"]), 1e-300)
        rows.append(entry)
    if V is None:
        for r in range(2 * m):
            rows.append({"row": f"v{r % m + 1} {'upper' if r < m else 'lower'}", "set": "V", "available": float("nan"),
                         "E_tilde": 0.0, "sum_L_W_hat": 0.0, "sum_KL_W_hat": float(glob.tV[r]),
                         "slack": float("-inf"), "slack_fraction": float("-inf"),
                         "note": "V_inner_global is empty: b(x) varies over Ω ⊕ E by more than R U allows"})
        return rows
    gv = np.concatenate([V[1], -np.asarray(V[0])])
    names_v = [f"v{i + 1} <= {V[1][i]:.4g}" for i in range(m)] + [f"v{i + 1} >= {V[0][i]:.4g}" for i in range(m)]
    for r in range(2 * m):
        consumed = float(glob.tV[r])
        entry = {"row": names_v[r], "set": "V", "available": float(gv[r]), "E_tilde": 0.0, "sum_L_W_hat": 0.0,
                 "sum_KL_W_hat": consumed, "slack": float(gv[r] - consumed), "terminal_tail": float(tv[r])}
        entry["slack_fraction"] = (entry["slack"] - entry["terminal_tail"]) / max(abs(entry["available"]), 1e-300)
        rows.append(entry)
    return rows


def _worst_fraction(rows):
    return min(r["slack_fraction"] for r in rows)


# ----------------------------------------------------------------------------- Z search
class _ZSearch:
    """Evaluates candidate Z boxes (symmetric half-widths a) for the coordinate search."""

    def __init__(self, model, plant, data, X_spec, X_box, search, delta, semantics, closed_form, K, Acl):
        self.model, self.plant, self.data = model, plant, data
        self.K, self.Acl = K, Acl
        self.closed_form = closed_form
        self.X_spec, self.X_box, self.search, self.delta = X_spec, X_box, search, delta
        self.semantics = semantics
        self.evaluations = 0
        self.cache = {}

    def feasible(self, a):
        """``(ok, omega)``: T⁻¹(Z) ⊆ X verified (and Ω ⊕ Δ ⊆ X under continuous semantics)."""
        Z = ([-v for v in a], list(a))
        res = verify_z(self.model, Z, self.search, self.X_spec, closed_form=self.closed_form, tol=1e-4)
        if res["status"] != "pass":
            return False, None
        omega = res["omega"]
        if self.semantics == "continuous":
            lo, hi = box_add(*_box_lists(omega), *self.delta)
            if set_contains_box(self.X_spec, lo, hi)[0] != "pass":
                return False, omega
        return True, omega

    def score(self, a):
        key = tuple(round(v, 12) for v in a)
        if key in self.cache:
            return self.cache[key]
        self.evaluations += 1
        ok, omega = self.feasible(a)
        if not ok:
            self.cache[key] = (-np.inf, None)
            return self.cache[key]
        model = self.model
        try:
            audit = audit_w(model, omega, grid=1, budget=SEARCH_AUDIT_BUDGET, time_pieces=SEARCH_AUDIT_TIME_PIECES)
        except ReachError:
            self.cache[key] = (-np.inf, None)
            return self.cache[key]
        W = _w_set(self.plant, audit)
        omegaE = box_add(*_box_lists(omega), model.E_lo, model.E_hi)
        rb = r_bar_bound(model, omegaE)
        E_max = error_set(model, omega, r_bar=rb)
        V = _v_inner_raw(model, omegaE, budget=128)
        eps = EPS_REL * max(a)
        glob = global_values(W, E_max, self.data, eps)
        W_hat = _w_hat_max(W, E_max, self.data, eps)
        tail = terminal_tail(W_hat, self.K, self.Acl, self.data.N, model.n, model.m)
        rows = margin_table(([-v for v in a], list(a)), V, glob, self.data, tail)
        value = _worst_fraction(rows)
        self.cache[key] = (value, rows)
        return self.cache[key]


def _v_inner_raw(model, omegaE, budget):
    """``(lo, hi)`` of V̲(Ω ⊕ E), possibly with ``lo > hi`` (SISO: how far from existing); MIMO
    returns None when no inner box was verified."""
    Slo, Shi = omegaE
    if model.m == 1:
        from ..reach.inputs import r_sign
        sign = r_sign(model, Slo, Shi, budget)
        if sign == 0:
            return None
        at_min, at_max = model.siso_input_bounds()
        lo_min, hi_min = _range(at_min, Slo, Shi, budget, model.backend)
        lo_max, hi_max = _range(at_max, Slo, Shi, budget, model.backend)
        return ([hi_min[0]], [lo_max[0]]) if sign > 0 else ([hi_max[0]], [lo_min[0]])
    return inner_input_lists(model, Slo, Shi, budget)


def _largest_uniform(search, shape):
    """Largest α with ``α · shape`` feasible (bisection on α; shape > 0)."""
    lo, hi = 0.0, 1.0
    ok, _ = search.feasible([hi * s for s in shape])
    if ok:
        return hi
    for _ in range(SCALE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if search.feasible([mid * s for s in shape])[0]:
            lo = mid
        else:
            hi = mid
    return lo


def _choose_z(search, a_full):
    """Coordinate search over per-axis half-widths for the best worst normalized slack."""
    alpha = _largest_uniform(search, a_full)
    if alpha <= 0:
        return None, {"reason": "no verified box Z with T^-1(Z) inside X was found"}
    current = [alpha * v for v in a_full]
    best, rows = search.score(current)
    improved = True
    while improved and search.evaluations < Z_SEARCH_EVALUATIONS:
        improved = False
        for i in range(len(current)):
            for step in Z_SEARCH_STEPS:
                trial = list(current)
                trial[i] = current[i] * step
                value, trial_rows = search.score(trial)
                if value > best + 1e-9:
                    best, rows, current = value, trial_rows, trial
                    improved = True
                if search.evaluations >= Z_SEARCH_EVALUATIONS:
                    break
    return current, {"worst_slack_fraction": best, "evaluations": search.evaluations, "uniform_alpha": alpha}


# ----------------------------------------------------------------------------- design
def design(plant, backend="fast", progress=None, z=None):
    """The offline design of Algorithm 1 for ``plant`` (module docstring); a :class:`Design`.

    Parameters
    ----------
    plant : Plant
    backend : {"fast", "mpmath"}
        Interval backend of every enclosure.
    progress : callable, optional
        Called with a short text before each stage.
    z : sequence of float, optional
        Half-widths of a symmetric Z to use instead of the plant's Z or the search.
    """
    from ..symbolic import linearize
    say = progress or (lambda text: None)
    timing = {}
    t_start = time.perf_counter()
    checks, reasons, sets, info = {}, [], {}, {}

    say("derivation and interval evaluators")
    lin = linearize(plant)
    model = compile_plant(plant, lin, backend=backend)
    n, m, N = model.n, model.m, plant.N
    Q = _float_matrix(plant.Q)
    Rw = _float_matrix(plant.R)
    K_cfg = None if plant.K is None else _float_matrix(plant.K)
    try:
        ld = linear_design(lin, Q, Rw, N, K=K_cfg)
    except (np.linalg.LinAlgError, SolverError) as exc:
        raise LinearizationError(f"{plant.source}: controller: no terminal weight or gain for these Q, R, K "
                                 f"({exc}); the closed loop A + BK must be stable") from None
    rho = float(np.max(np.abs(np.linalg.eigvals(ld.A + ld.B @ ld.K))))
    info["spectral_radius"] = rho
    data = tightening_data(lin.A, lin.B, ld.K, N)
    semantics = plant.constraints
    controller = {"A": ld.A, "B": ld.B, "K": ld.K, "Q": Q, "R": Rw, "Q_f": ld.Q_f, "N": N,
                  "tau": float(model.tau), "tau_exact": str(plant.tau), "constraints": semantics,
                  "mu": MU_REL, "u_rounding": u_rounding_bound(model)}
    timing["derivation_s"] = time.perf_counter() - t_start

    def refuse(reason):
        reasons.append(reason)

    eq = equilibrium_check(plant, lin)
    checks["equilibrium"] = eq
    if eq["status"] != "pass":
        refuse(f"the equilibrium x_e = 0: {eq['detail']}")
    if not rho < MAX_SPECTRAL_RADIUS:
        refuse(f"A + BK is not stable enough: spectral radius {rho:.6g} (need < {MAX_SPECTRAL_RADIUS})")

    X_spec = plant.sets["X"]
    X_box = _outer_spec(X_spec, "sets.X")
    sets["X"] = Box(*X_box)
    sets["U"] = Box(model.U_lo, model.U_hi)
    sets["E"] = Box(model.E_lo, model.E_hi)
    sets["D"] = None if model.D_lo is None else Box(model.D_lo, model.D_hi)

    # ------------------------------------------------------------------ injectivity box
    # B must contain X ⊕ E (estimates) and every state one period reaches from Ω; the latter is
    # only known once Z is, so the search uses B = X ⊕ E and the final box B = hull(X ⊕ E,
    # tube(Ω)) is certified again below (under continuous-time semantics the tube lies in X).
    t0 = time.perf_counter()
    say("injectivity of T")
    delta = displacement_bound(model, *X_box)
    search_box = box_add(*X_box, model.E_lo, model.E_hi)
    inj = jacobian_regularity(lin, (np.array(search_box[0]), np.array(search_box[1])), backend=backend)
    if inj["status"] != "pass":
        checks["T_injective"] = inj
        refuse(f"T is not certified injective on the box X ⊕ E: {inj['detail']}")
    timing["injectivity_s"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ Z
    t0 = time.perf_counter()
    a_full = [max(abs(a), abs(b)) for a, b in zip(*image_hull(model, *X_box))]
    branch = inverse_branch_check(lin, (np.array(search_box[0]), np.array(search_box[1])), backend=backend)
    checks["T_inverse_branch"] = branch
    closed_form = branch["status"] == "pass"
    search = _ZSearch(model, plant, data, X_spec, X_box, search_box, delta, semantics, closed_form,
                      ld.K, ld.A + ld.B @ ld.K)
    if z is not None:
        Z = ([-float(v) for v in z], [float(v) for v in z])
        info["z_source"] = "argument"
    elif "Z" in plant.sets:
        Z = _outer_spec(plant.sets["Z"], "sets.Z")
        info["z_source"] = "plant file"
    else:
        say("choosing Z")
        a, zinfo = _choose_z(search, a_full)
        info["z_search"] = zinfo
        if a is None:
            refuse(zinfo["reason"])
            Z = None
        else:
            Z = ([-v for v in a], list(a))
        info["z_source"] = "computed"
    timing["z_choice_s"] = time.perf_counter() - t0
    if Z is None:
        return _finish(plant, lin, model, data, None, sets, controller, [], checks, [], reasons, timing, info, t_start)
    zres = verify_z(model, Z, search_box, X_spec, closed_form=closed_form)
    checks["z_sound"] = {k: v for k, v in zres.items() if k != "omega"}
    sets["Z"] = Box(*Z)
    if zres["status"] != "pass":
        refuse(f"Z: {zres['detail']}")
        if zres.get("omega") is None:
            return _finish(plant, lin, model, data, None, sets, controller, [], checks, [], reasons, timing, info, t_start)
        # the design is refused, but every later set is still computed on this Ω: a plant's own
        # W and X0 get their evidence too
    omega = zres["omega"]
    sets["Omega"] = omega
    if "X0" in plant.sets:                 # a plant's own X0 is checked whatever happens next
        X0_cfg = _outer_spec(plant.sets["X0"], "sets.X0")
        sets["X0"] = Box(*X0_cfg)
        checks["x0_sound"] = verify_x0(model, X0_cfg, Z)
        if checks["x0_sound"]["status"] != "pass":
            refuse(f"X0: {checks['x0_sound']['detail']}")
    omegaE = box_add(*_box_lists(omega), model.E_lo, model.E_hi)
    sets["Omega_E"] = Box(*omegaE)

    # ------------------------------------------------------------------ W audit, intersample
    t0 = time.perf_counter()
    say("W audit")
    audit = audit_w(model, omega, grid=AUDIT_GRID, budget=AUDIT_BUDGET, time_pieces=AUDIT_TIME_PIECES)
    sets["W_sound"] = audit.W_sound
    sets["intersample_tube"] = audit.tube
    W = _w_set(plant, audit)
    sets["W"] = W
    if plant.w_auto:
        checks["w_sound"] = _check("pass", "W = W_sound (auto): the rigorous bound of the sampled-data mismatch")
    else:
        if isinstance(W, Box):
            wres = check_w(model, _box_lists(Box(*_inner_spec_box(plant.sets["W"]))), audit)
        else:
            status, detail = W.contains_verified(audit.W_sound)
            wres = _check("pass" if status == "pass" else "inconclusive", f"W ⊇ W_sound: {status} ({detail})")
        checks["w_sound"] = wres
        if wres["status"] != "pass":
            refuse(f"W: {wres['detail']}")
    final_box = box_hull(*search_box, *_box_lists(audit.tube))
    sets["injectivity_box"] = Box(*final_box)
    if final_box != search_box:
        inj = jacobian_regularity(lin, (np.array(final_box[0]), np.array(final_box[1])), backend=backend)
        zres2 = verify_z(model, Z, final_box, X_spec, closed_form=closed_form and inverse_branch_check(
            lin, (np.array(final_box[0]), np.array(final_box[1])), backend=backend)["status"] == "pass")
        if zres2["status"] != "pass":
            checks["z_sound"] = {k: v for k, v in zres2.items() if k != "omega"}
            refuse(f"Z: {zres2['detail']} (within the box of X ⊕ E and the one-period tube)")
    checks["T_injective"] = inj
    if inj["status"] != "pass":
        refuse(f"T is not certified injective on a box containing X ⊕ E and the one-period tube: {inj['detail']}")
    tube_status, tube_worst = set_contains_box(X_spec, *_box_lists(audit.tube))
    if semantics == "continuous":
        checks["intersample"] = _check(tube_status, "the one-period tube from Ω under U lies in X" if tube_status == "pass"
                                       else f"the one-period tube from Ω leaves X ({violation_text(X_spec, tube_worst)})")
        if tube_status != "pass":
            refuse(checks["intersample"]["detail"])
    else:
        checks["intersample"] = _check("not_applicable", "sample-time semantics: constraints hold at the sampling instants")
    info["w_audit_pieces"] = audit.pieces
    timing["w_audit_s"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ R on Ω ⊕ E and the tube
    t0 = time.perf_counter()
    r_box = box_hull(*omegaE, *_box_lists(audit.tube))
    rres = decoupling_regularity(lin, (np.array(r_box[0]), np.array(r_box[1])), backend=backend)
    checks["R_regular"] = rres
    if rres["status"] != "pass":
        refuse(f"R(x) is not certified nonsingular on a box containing Ω ⊕ E and the tube: {rres['detail']}")
        return _finish(plant, lin, model, data, None, sets, controller, [], checks, [], reasons, timing, info, t_start)

    # ------------------------------------------------------------------ Ẽ_max, V_inner_global, Ŵ_max
    say("error and input sets")
    rb = r_bar_bound(model, omegaE)
    controller["r_bar"] = rb
    E_max = error_set(model, omega, r_bar=rb)
    sets["E_tilde_max"] = E_max
    V = _shrunk(inner_input_lists(model, *omegaE, budget=V_INNER_BUDGET))
    sets["V_inner_global"] = None if V is None else Box(*V)
    eps = EPS_REL * max(max(abs(v) for v in Z[0]), max(abs(v) for v in Z[1]))
    controller["eps"] = eps
    glob = global_values(W, E_max, data, eps)
    W_hat = _w_hat_max(W, E_max, data, eps)
    sets["W_hat_max"] = W_hat
    margins = margin_table(Z, V, glob, data, terminal_tail(W_hat, ld.K, ld.A + ld.B @ ld.K, N, n, m))
    timing["sets_s"] = time.perf_counter() - t0
    if V is None:
        refuse("V_inner_global is empty: b(x) varies over Ω ⊕ E by more than R(x) U allows (shrink Z)")
        return _finish(plant, lin, model, data, glob, sets, controller, margins, checks, [], reasons, timing, info, t_start)

    # ------------------------------------------------------------------ Y, C_p, P_f
    t0 = time.perf_counter()
    say("terminal set")
    gz, gv = _y_rows(Z, V, glob, n, m)
    Fz, Fv = box_rows(n), box_rows(m)
    if np.any(gz + np.roll(gz, n) < 0) or np.any(gv + np.roll(gv, m) < 0):
        refuse("Y is empty: the tightening uses up the margin of some row (see the margin table)")
        sets["Y"] = None
        return _finish(plant, lin, model, data, glob, sets, controller, margins, checks, [], reasons, timing, info, t_start)
    Y = HPolytope(np.block([[Fz, np.zeros((2 * n, m))], [np.zeros((2 * m, n)), Fv]]), np.concatenate([gz, gv]))
    sets["Y"] = Y
    D = interval_map_outer(_eps_zonotope(W_hat, eps), data.DN_lo, data.DN_hi)
    Phi = np.block([[ld.A + ld.B @ ld.K, np.zeros((n, m))], [ld.K, np.zeros((m, m))]])
    controller["Phi"] = Phi
    try:
        C_p, rinfo = max_rpi(Phi, Y, D)
    except VerifiedRMPCError as exc:
        refuse(f"C_p: {exc}")
        return _finish(plant, lin, model, data, glob, sets, controller, margins, checks, [], reasons, timing, info, t_start)
    info["rpi"] = {"determinedness_index": rinfo.determinedness_index, "iterations": rinfo.iterations,
                   "empty": rinfo.empty, "certificate": rinfo.certificate}
    if rinfo.empty:
        refuse("C_p is empty: no robust invariant set of the terminal controller inside Y")
        return _finish(plant, lin, model, data, glob, sets, controller, margins, checks, [], reasons, timing, info, t_start)
    sets["C_p"] = C_p
    P_f = C_p.pontryagin_difference(D)
    sets["P_f"] = P_f
    pf = _pf_check(P_f, n, m)
    checks["pf_nonempty"] = pf
    if pf["status"] != "pass":
        refuse(f"P_f: {pf['detail']}")
    timing["terminal_set_s"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ X0 and initial feasibility
    t0 = time.perf_counter()
    say("X0 and initial feasibility")
    plans = []
    if pf["status"] == "pass":
        x0res, plans = _x0_and_plans(plant, model, data, glob, Z, V, P_f, omega, rb, controller, checks)
        sets["X0"] = x0res
        if checks["initial_feasibility"]["status"] != "pass":
            refuse(f"initial feasibility: {checks['initial_feasibility']['detail']}")
        if checks["x0_sound"]["status"] != "pass" and "X0" not in plant.sets:
            refuse(f"X0: {checks['x0_sound']['detail']}")
    timing["x0_s"] = time.perf_counter() - t0
    return _finish(plant, lin, model, data, glob, sets, controller, margins, checks, plans, reasons, timing, info, t_start)


def _inner_spec_box(spec):
    lo = [constant_enclosure(v)[1] for v in spec.lower]
    hi = [constant_enclosure(v)[0] for v in spec.upper]
    return lo, hi


def _finish(plant, lin, model, data, glob, sets, controller, margins, checks, plans, reasons, timing, info, t_start):
    for key in DESIGN_SET_KEYS:
        sets.setdefault(key, None)
    timing["total_s"] = time.perf_counter() - t_start
    return Design(plant=plant, lin=lin, model=model, data=data, glob=glob, sets=sets, controller=controller,
                  margins=margins, checks=checks, vertex_plans=plans, status="refused" if reasons else "ok",
                  reasons=reasons, timing=timing, info=info)


def _shrunk(V):
    """V_inner_global pulled in by ``V_INNER_SHRINK`` of its width on each side: the box found by
    the closed-form bounds touches ∩V(x) up to rounding, and an independent re-verification (a
    different enclosure of the same law) must still find it inside."""
    if V is None:
        return None
    lo, hi = V
    w = [b - a for a, b in zip(lo, hi)]
    return ([rigor.up(a + V_INNER_SHRINK * d) for a, d in zip(lo, w)],
            [rigor.dn(b - V_INNER_SHRINK * d) for b, d in zip(hi, w)])


def _eps_zonotope(Z, eps):
    n = Z.dim
    return Zonotope(Z.center, np.hstack([Z.generators, eps * np.eye(n)]))


def _w_hat_max(W, E_max, data, eps):
    """``Ŵ_max = W ⊕ Ẽ_max ⊕ (−A Ẽ_max)`` as a zonotope (W a Box or Zonotope; an H-polytope W
    enters through its bounding box), without the ε box."""
    Wz = W.to_zonotope() if isinstance(W, Box) else (W if isinstance(W, Zonotope) else W.bounding_box_outer().to_zonotope())
    AE = interval_map_outer(E_max, -data.A_hi, -data.A_lo)
    return Wz.minkowski_sum(E_max).minkowski_sum(AE)


def _pf_check(P_f, n, m):
    """P_f has a Chebyshev ball of verified positive radius and contains 0 in its interior."""
    try:
        center, r = P_f.chebyshev_ball()
    except VerifiedRMPCError as exc:
        return _check("inconclusive", f"Chebyshev ball of P_f: {exc}")
    if center is None or not np.isfinite(r) or r <= 0:
        return _check("fail", "P_f is empty (no inscribed ball)")
    r_verified = P_f.verified_inner_radius(center)
    r0 = P_f.verified_inner_radius(np.zeros(n + m))
    bound = P_f.verified_radius()
    scale = bound if np.isfinite(bound) else 1.0
    if r_verified > PF_RADIUS_REL * scale and r0 > 0:
        return _check("pass", f"P_f contains a ball of radius {r_verified:.3g} and one of radius {r0:.3g} about 0",
                      radius=r_verified, origin_radius=r0)
    if r_verified > 0 and r0 <= 0:
        return _check("fail" if r0 < 0 else "inconclusive", "0 is not verified in the interior of P_f",
                      radius=r_verified, origin_radius=r0)
    return _check("inconclusive", f"P_f's verified inner radius {r_verified:.3g} is not positive", radius=r_verified)


def _global_rows(data, glob, Z, V, mu):
    """Right-hand sides of the most constrained QP (global values, solve margin μ)."""
    N, n, m = data.N, data.n, data.m
    gz = np.concatenate([Z[1], -np.asarray(Z[0])])
    g_state = np.empty((N + 1, 2 * n))
    for j in range(N + 1):
        t = rigor.sum_enclosure(np.vstack([glob.WZ[:j], glob.EZ[None, :]]), axis=0)[1] if j else glob.EZ
        g_state[j] = rigor.dn(gz - t)
    v_lo = np.empty((N, m))
    v_hi = np.empty((N, m))
    for j in range(N):
        t = rigor.sum_enclosure(glob.WV[:j], axis=0)[1] if j else np.zeros(2 * m)
        v_hi[j] = rigor.dn(np.asarray(V[1]) - t[:m])
        v_lo[j] = rigor.up(np.asarray(V[0]) + t[m:])
    return g_state, v_lo, v_hi


def _x0_and_plans(plant, model, data, glob, Z, V, P_f, omega, rb, controller, checks):
    """X0 (verified or computed) and the verified plans at the vertices of B0 ⊇ T(X0 ⊕ E) ⊕ r̄."""
    mu = controller["mu"]
    N, n, m = data.N, data.n, data.m
    g_state, v_lo, v_hi = _global_rows(data, glob, Z, V, mu)
    A, B = controller["A"], controller["B"]
    # the margined rows the LP aims at; the check uses the unmargined ones
    def lp_plan(zhat):
        return feasible_plan(A, B, N, zhat, g_state, v_lo, v_hi, P_f.A, P_f.b, margin=mu)

    def vertex_ok(vertex):
        j0 = np.concatenate([vertex, -vertex])
        if np.any(j0 > rigor.dn(g_state[0] - mu * (1 + np.abs(g_state[0])))):
            return None
        plan = lp_plan(vertex)
        if plan is None:
            return None
        chk = check_plan(data, vertex, vertex, plan, g_state, v_lo, v_hi, P_f.A, P_f.b)
        return plan if chk.ok else None

    def b0_of(X0):
        lo, hi = image_hull(model, *box_add(*X0, model.E_lo, model.E_hi))
        return box_add(lo, hi, [-r for r in rb], list(rb))

    def all_vertices(B0):
        plans = []
        for corner in itertools.product(*zip(*B0)):
            vtx = np.array(corner, dtype=float)
            plan = vertex_ok(vtx)
            if plan is None:
                return None
            plans.append({"vertex": vtx.tolist(), "plan": plan.tolist()})
        return plans

    if "X0" in plant.sets:
        X0 = _outer_spec(plant.sets["X0"], "sets.X0")
        if checks["x0_sound"]["status"] != "pass":
            checks["initial_feasibility"] = _check("inconclusive", "X0 is not verified (T(X0) ⊄ Z)")
            return Box(*X0), []
    else:
        shape = _box_lists(omega)
        lo_a, hi_a = 0.0, 1.0
        X0 = None
        for _ in range(SCALE_BISECTIONS if n <= 4 else 12):
            mid = 0.5 * (lo_a + hi_a)
            cand = ([mid * v for v in shape[0]], [mid * v for v in shape[1]])
            if verify_x0(model, cand, Z)["status"] == "pass" and all_vertices(b0_of(cand)) is not None:
                lo_a, X0 = mid, cand
            else:
                hi_a = mid
            if hi_a - lo_a < 1e-3:
                break
        if X0 is None:
            checks["x0_sound"] = _check("fail", "no box X0 around the equilibrium with T(X0) in Z and a feasible start was found")
            checks["initial_feasibility"] = _check("fail", "the QP with the global sets is infeasible near the equilibrium")
            return None, []
    if "X0" not in plant.sets:
        checks["x0_sound"] = verify_x0(model, X0, Z)
    in_x = set_contains_box(plant.sets["X"], *X0)[0]
    if in_x != "pass":
        checks["x0_sound"] = _check("fail" if in_x == "fail" else "inconclusive", "X0 is not inside X")
    B0 = b0_of(X0)
    plans = all_vertices(B0)
    if plans is None:
        checks["initial_feasibility"] = _check("fail" if "X0" in plant.sets else "inconclusive",
                                               "the QP with the global sets and the solve margin is infeasible at a vertex "
                                               "of the box containing T(X0 ⊕ E) ⊕ [-r_bar, r_bar]")
        return Box(*X0), []
    checks["initial_feasibility"] = _check("pass", f"verified plans at all {len(plans)} vertices of B0 ⊇ T(X0 ⊕ E) ⊕ "
                                                   "[-r_bar, r_bar] (QP with the global sets and the solve margin)",
                                           B0=[list(B0[0]), list(B0[1])])
    return Box(*X0), plans
