"""The offline design of Algorithm 1: K, Q_f, Z, X0, Ω, W, Ẽ_max, Ŵ_max, V_inner_global, Y, C_p, P_f.

:func:`design` runs a pipeline of named stages over one :class:`DesignState`:

1. ``linear`` — ``A``, ``B`` exact; ``K`` LQR unless configured; ``Q_f`` by Lyapunov; the
   equilibrium;
2. ``injectivity`` — a box ``B ⊇ X ⊕ E`` on which ``T`` is certified injective (regular interval
   Jacobian);
3. ``regions`` — ``Z`` from the plant file (verified: ``T⁻¹(Z) ⊆ X``, a refusal names the
   coordinate and a witness) or computed (:mod:`.zsearch`; with ``design(..., z_candidates=...)``
   searched from seeds, the file's Z among them); ``Ω = T⁻¹(Z)`` (its box hull);
4. ``w_audit`` — the W audit over Ω (``W_sound``, the intersample tube), the configured ``W``
   checked against ``W_sound`` or ``W = W_sound`` (``"auto"``); injectivity on the final box
   ``hull(X ⊕ E, tube)``; the intersample claim;
5. ``decoupling`` — ``R(x)`` nonsingular on a box containing ``Ω ⊕ E`` and the tube;
6. ``error_and_input_sets`` — ``r̄``, ``Ẽ_max = Ẽ(hull Ω) ⊕ [−r̄, r̄]`` (zonotope),
   ``V_inner_global = V̲(Ω ⊕ E)``, the global support values of ``Ŵ_max`` (enlarged by ε), the
   margin table (:mod:`.margins`);
7. ``terminal`` — ``Y``, ``C_p`` (maximal RPI subset of Y for ``p⁺ = Φ p + D_N ŵ``), ``P_f``
   (:mod:`.terminal`);
8. ``initial`` — ``X0`` (verified, or computed so that the QP with the global sets and the solve
   margin is feasible at every vertex of a box containing ``T(X0 ⊕ E) ⊕ [−r̄, r̄]``) with the
   verified vertex plans (:mod:`.initial`).

A stage records what it checked in ``state.checks``.  A failed check *refuses* the design
(``state.refuse``) and the pipeline goes on; a stage that cannot produce what later stages need
raises :class:`Blocked`, whose reason is recorded the same way, and so does a stage whose
enclosures or LPs fail (a derived expression not proved defined on a box, a validated step with
no a-priori enclosure): a valid plant file is refused with the reason, never an error.  Every stage whose inputs exist
runs — so a refusal lists every blocker, not only the first — and a stage whose inputs are missing
is skipped (``info["skipped_stages"]``).
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import (DomainError, LinearizationError, NonTerminationError, ReachError, SetError, SolverError,
                      VerifiedRMPCError)
from ..reach import audit_w, check_w, compile_plant, error_set, r_bar_bound
from ..reach.audit import u_rounding_bound
from ..reach.boxes import box_add, box_hull
from ..reach.inputs import inner_input_lists
from ..reach.model import constant_enclosure, set_box
from ..reach.regularity import decoupling_regularity, equilibrium_check, inverse_branch_check, jacobian_regularity
from ..sets import Box, HPolytope, max_rpi, rigor
from ..sets.tolerances import MAX_SPECTRAL_RADIUS
from .design import linear_design
from .exact import interval_map_outer
from .initial import initial_problem, shrunk_inner, x0_and_plans
from .region import stage_region
from .margins import margin_table, terminal_tail, tube_margin_table, worst_fraction
from .regions import displacement_bound, image_hull, set_contains_box, verify_x0, verify_z, violation_text
from .serialize import jsonable, set_from_json
from .terminal import check_result, eps_zonotope, pf_check, w_hat_max, w_set, y_rows
from .tightening import box_rows, global_values, tightening_data
from .tolerances import (AUDIT_BUDGET, AUDIT_GRID, AUDIT_TIME_PIECES, EPS_REL, MIN_SLACK, MU_REL,
                         SEARCH_AUDIT_BUDGET, SEARCH_AUDIT_TIME_PIECES, SEARCH_V_BUDGET, TUBE_ROUNDING_REL,
                         V_INNER_BUDGET)
from .tube import (build_tube_set, closed_loop_enclosure, tube_disturbance, tube_terminal_set, tube_tightening,
                   verify_tube_terminal)
from .zsearch import ZSearch, best_region, box_lists, choose_z, seed_half_widths

__all__ = ["Design", "design", "margin_table", "terminal_tail", "DESIGN_SET_KEYS", "DesignState", "Blocked",
           "STAGES", "base_state", "with_gain", "screen_candidate", "run_stages"]

DESIGN_SET_KEYS = ("X", "U", "E", "D", "W", "W_sound", "Z", "X0", "E_tilde_max", "W_hat_max",
                   "V_inner_global", "Y", "C_p", "P_f", "intersample_tube", "S", "Z0", "X0_hull")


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

    def covers(self, x):
        """Is ``x`` a start this design certifies?  ``(status, margin, where)``: ``"certified
        start"``, ``"not certified"`` or ``"undecided"`` (decided with outward rounding: ``x ∈ X``
        and ``T(x) ∈ Z0`` for a start region, ``x ∈ X0`` for a box), the closest row's margin and
        which row (:func:`~verifiedrmpc.rmpc.region.covers`)."""
        from .region import covers
        return covers(self.model, self.sets, self.plant.sets["X"], x)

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


class Blocked(Exception):
    """Raised by a stage that cannot produce what later stages need; the message is the reason."""


@dataclass
class DesignState:
    """Everything the stages of :func:`design` read and write (``None``: not computed)."""

    plant: object
    backend: str
    say: object
    z_override: object = None
    z_candidates: object = None
    screen: bool = False
    checks: dict = field(default_factory=dict)
    reasons: list = field(default_factory=list)
    sets: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    margins: list = field(default_factory=list)
    vertex_plans: list = field(default_factory=list)
    lin: object = None
    model: object = None
    ld: object = None
    data: object = None
    X_spec: object = None
    search_box: object = None
    delta: object = None
    inj: object = None
    closed_form: object = None
    Z: object = None
    omega: object = None
    omegaE: object = None
    audit: object = None
    W: object = None
    tube_box: object = None
    r_regular: object = None
    r_bar: object = None
    E_max: object = None
    V: object = None
    eps: object = None
    glob: object = None
    W_hat: object = None
    P_f: object = None

    def refuse(self, reason):
        """Record a reason of refusal, once: a reason that only extends one already recorded (the
        same check repeated on a larger box) replaces it."""
        for i, old in enumerate(self.reasons):
            if reason.startswith(old):
                self.reasons[i] = reason
                return
            if old.startswith(reason):
                return
        self.reasons.append(reason)

    def design(self, t_start):
        """The :class:`Design` of this state (every set key present, ``None`` where missing)."""
        for key in DESIGN_SET_KEYS:
            self.sets.setdefault(key, None)
        self.timing["total_s"] = time.perf_counter() - t_start
        return Design(plant=self.plant, lin=self.lin, model=self.model, data=self.data, glob=self.glob,
                      sets=self.sets, controller=self.controller, margins=self.margins, checks=self.checks,
                      vertex_plans=self.vertex_plans, status="refused" if self.reasons else "ok",
                      reasons=self.reasons, timing=self.timing, info=self.info)


def _float_matrix(M):
    return np.array([[float(v) for v in M.row(i)] for i in range(M.rows)], dtype=float)


def _inner_spec_box(spec):
    lo = [constant_enclosure(v)[1] for v in spec.lower]
    hi = [constant_enclosure(v)[0] for v in spec.upper]
    return lo, hi


# ----------------------------------------------------------------------------- stages
def stage_linear(s):
    """Derivation, interval evaluators, the linear design (A, B exact; K; Q_f), the equilibrium."""
    from ..symbolic import linearize
    plant = s.plant
    s.say("derivation and interval evaluators")
    s.lin = linearize(plant)
    s.model = compile_plant(plant, s.lin, backend=s.backend)
    N = plant.N
    Q, Rw = _float_matrix(plant.Q), _float_matrix(plant.R)
    K_cfg = None if plant.K is None else _float_matrix(plant.K)
    try:
        s.ld = linear_design(s.lin, Q, Rw, N, K=K_cfg)
    except (np.linalg.LinAlgError, SolverError) as exc:
        raise LinearizationError(f"{plant.source}: controller: no terminal weight or gain for these Q, R, K "
                                 f"({exc}); the closed loop A + BK must be stable") from None
    ld = s.ld
    rho = float(np.max(np.abs(np.linalg.eigvals(ld.A + ld.B @ ld.K))))
    s.info["spectral_radius"] = rho
    s.data = tightening_data(s.lin.A, s.lin.B, ld.K, N)
    s.controller = {"A": ld.A, "B": ld.B, "K": ld.K, "Q": Q, "R": Rw, "Q_f": ld.Q_f, "N": N,
                    "tau": float(s.model.tau), "tau_exact": str(plant.tau), "constraints": plant.constraints,
                    "mu": MU_REL, "u_rounding": u_rounding_bound(s.model), "scheme": plant.scheme}
    eq = equilibrium_check(plant, s.lin)
    s.checks["equilibrium"] = eq
    if eq["status"] != "pass":
        s.refuse(f"the equilibrium x_e = 0: {eq['detail']}")
    if not rho < MAX_SPECTRAL_RADIUS:
        s.refuse(f"A + BK is not stable enough: spectral radius {rho:.6g} (need < {MAX_SPECTRAL_RADIUS})")
    model = s.model
    s.X_spec = plant.sets["X"]
    s.sets["X"] = Box(*set_box(s.X_spec, "sets.X"))
    s.sets["U"] = Box(model.U_lo, model.U_hi)
    s.sets["E"] = Box(model.E_lo, model.E_hi)
    s.sets["D"] = None if model.D_lo is None else Box(model.D_lo, model.D_hi)


def stage_injectivity(s):
    """T injective on B = X ⊕ E (B must contain X ⊕ E and every state one period reaches from Ω;
    the latter is only known once Z is, so the search uses B = X ⊕ E and the final box
    ``hull(X ⊕ E, tube(Ω))`` is certified again in :func:`stage_w_audit`)."""
    s.say("injectivity of T")
    model = s.model
    X_box = box_lists(s.sets["X"])
    try:
        s.delta = displacement_bound(model, *X_box)
    except VerifiedRMPCError as exc:
        s.delta = None
        s.info["displacement_on_X"] = f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"
    s.search_box = box_add(*X_box, model.E_lo, model.E_hi)
    box = (np.array(s.search_box[0]), np.array(s.search_box[1]))
    s.inj = jacobian_regularity(s.lin, box, backend=s.backend)
    if s.inj["status"] != "pass":
        s.checks["T_injective"] = s.inj
        s.refuse(f"T is not certified injective on the box X ⊕ E: {s.inj['detail']}")
    # R need only be regular where the controller meets estimates (Ω ⊕ E and the tube, checked
    # later); a singular point in X ⊕ E is not a refusal, but it is what the regions must avoid,
    # so a refused design names it (the witness of `derive`)
    r_x = decoupling_regularity(s.lin, box, backend=s.backend)
    s.checks["R_regular_on_X"] = r_x
    if r_x["status"] == "fail":
        s.info["decoupling_singular_in_X"] = r_x


def stage_regions(s):
    """Z (argument, plant file or search), verified; Ω; a plant's own X0 checked; Ω ⊕ E."""
    plant, model = s.plant, s.model
    t0 = time.perf_counter()
    X_box = box_lists(s.sets["X"])
    a_full = [max(abs(a), abs(b)) for a, b in zip(*image_hull(model, *X_box))]
    branch = inverse_branch_check(s.lin, (np.array(s.search_box[0]), np.array(s.search_box[1])), backend=s.backend)
    s.checks["T_inverse_branch"] = branch
    s.closed_form = branch["status"] == "pass"
    search = ZSearch(model, s.X_spec, s.search_box, s.delta, plant.constraints, s.closed_form,
                     lambda a, omega: screen_candidate(s, a, omega))
    if s.z_override is not None:
        Z = ([-float(v) for v in s.z_override], [float(v) for v in s.z_override])
        s.info["z_source"] = "argument"
    elif "Z" in plant.sets and s.z_candidates is None:
        Z = set_box(plant.sets["Z"], "sets.Z")
        s.info["z_source"] = "plant file"
    else:
        # the search, seeded with the plant file's Z (when given) and the caller's candidates:
        # it returns none that scores below a seed
        seeds = []
        if "Z" in plant.sets:
            seeds.append(("plant file", seed_half_widths(*set_box(plant.sets["Z"], "sets.Z"))))
        for i, c in enumerate(s.z_candidates or ()):
            seeds.append(c if isinstance(c, tuple) and len(c) == 2 and isinstance(c[0], str)
                         else (f"z_candidates[{i}]", c))
        s.say("choosing Z")
        a, zinfo = choose_z(search, a_full, seeds=seeds)
        s.info["z_search"] = zinfo
        s.info["z_source"] = "computed" + (" (seeded)" if seeds else "")
        if a is None:
            s.timing["z_choice_s"] = time.perf_counter() - t0
            raise Blocked(zinfo["reason"])
        Z = ([-v for v in a], list(a))
    s.timing["z_choice_s"] = time.perf_counter() - t0
    s.Z = Z
    zres = verify_z(model, Z, s.search_box, s.X_spec, closed_form=s.closed_form)
    s.checks["z_sound"] = {k: v for k, v in zres.items() if k != "omega"}
    s.sets["Z"] = Box(*Z)
    if zres["status"] != "pass":
        s.refuse(f"Z: {zres['detail']}")
        if zres.get("omega") is None:
            return
        # the design is refused, but every later set is still computed on this Ω: a plant's own
        # W and X0 get their evidence too
    s.omega = zres["omega"]
    s.sets["Omega"] = s.omega
    if "X0" in plant.sets:                 # a plant's own X0 is checked whatever happens next
        X0_cfg = set_box(plant.sets["X0"], "sets.X0")
        s.sets["X0"] = Box(*X0_cfg)
        s.checks["x0_sound"] = verify_x0(model, X0_cfg, Z)
        if s.checks["x0_sound"]["status"] != "pass":
            s.refuse(f"X0: {s.checks['x0_sound']['detail']}")
    s.omegaE = box_add(*box_lists(s.omega), model.E_lo, model.E_hi)
    s.sets["Omega_E"] = Box(*s.omegaE)


def stage_w_audit(s):
    """The W audit over Ω, W, injectivity on hull(X ⊕ E, tube), the intersample claim."""
    plant, model = s.plant, s.model
    s.say("W audit")
    if s.screen:
        audit = audit_w(model, s.omega, grid=1, budget=SEARCH_AUDIT_BUDGET, time_pieces=SEARCH_AUDIT_TIME_PIECES)
    else:
        audit = audit_w(model, s.omega, grid=AUDIT_GRID, budget=AUDIT_BUDGET, time_pieces=AUDIT_TIME_PIECES)
    s.audit = audit
    s.sets["W_sound"] = audit.W_sound
    s.sets["intersample_tube"] = audit.tube
    W = w_set(plant, audit)
    s.W = W
    s.sets["W"] = W
    if plant.w_auto:
        s.checks["w_sound"] = check_result("pass", "W = W_sound (auto): the rigorous bound of the sampled-data "
                                                   "mismatch")
    else:
        if isinstance(W, Box):
            wres = check_w(model, box_lists(Box(*_inner_spec_box(plant.sets["W"]))), audit)
        else:
            status, detail = W.contains_verified(audit.W_sound)
            wres = check_result("pass" if status == "pass" else "inconclusive", f"W ⊇ W_sound: {status} ({detail})")
        s.checks["w_sound"] = wres
        if wres["status"] != "pass":
            s.refuse(f"W: {wres['detail']}")
    final_box = box_hull(*s.search_box, *box_lists(audit.tube))
    s.sets["injectivity_box"] = Box(*final_box)
    inj = s.inj
    if final_box != s.search_box and not s.screen:
        fb = (np.array(final_box[0]), np.array(final_box[1]))
        inj = jacobian_regularity(s.lin, fb, backend=s.backend)
        closed = s.closed_form and inverse_branch_check(s.lin, fb, backend=s.backend)["status"] == "pass"
        zres2 = verify_z(model, s.Z, final_box, s.X_spec, closed_form=closed)
        if zres2["status"] != "pass":
            s.checks["z_sound"] = {k: v for k, v in zres2.items() if k != "omega"}
            s.refuse(f"Z: {zres2['detail']} (within the box of X ⊕ E and the one-period tube)")
    s.checks["T_injective"] = inj
    if inj["status"] != "pass":
        s.refuse(f"T is not certified injective on a box containing X ⊕ E and the one-period tube: {inj['detail']}")
    tube_status, tube_worst = set_contains_box(s.X_spec, *box_lists(audit.tube))
    if plant.constraints == "continuous":
        s.checks["intersample"] = check_result(
            tube_status, "the one-period tube from Ω under U lies in X" if tube_status == "pass"
            else f"the one-period tube from Ω leaves X ({violation_text(s.X_spec, tube_worst)})")
        if tube_status != "pass":
            s.refuse(s.checks["intersample"]["detail"])
    else:
        s.checks["intersample"] = check_result("not_applicable", "sample-time semantics: constraints hold at the "
                                                                 "sampling instants")
    s.info["w_audit_pieces"] = audit.pieces
    s.tube_box = box_lists(audit.tube)


def stage_decoupling(s):
    """R(x) nonsingular on a box containing Ω ⊕ E and the one-period tube."""
    r_box = box_hull(*s.omegaE, *s.tube_box)
    rres = decoupling_regularity(s.lin, (np.array(r_box[0]), np.array(r_box[1])), backend=s.backend)
    s.checks["R_regular"] = rres
    if rres["status"] != "pass":
        raise Blocked(f"R(x) is not certified nonsingular on a box containing Ω ⊕ E and the tube: {rres['detail']}")
    s.r_regular = True


def stage_error_and_input_sets(s):
    """r̄, Ẽ_max, V_inner_global, the global support values, Ŵ_max and the margin table."""
    model, ld, data = s.model, s.ld, s.data
    s.say("error and input sets")
    s.r_bar = r_bar_bound(model, s.omegaE)
    s.controller["r_bar"] = s.r_bar
    s.E_max = error_set(model, s.omega, r_bar=s.r_bar)
    s.sets["E_tilde_max"] = s.E_max
    V = shrunk_inner(inner_input_lists(model, *s.omegaE, budget=SEARCH_V_BUDGET if s.screen else V_INNER_BUDGET))
    s.sets["V_inner_global"] = None if V is None else Box(*V)
    Z = s.Z
    s.eps = EPS_REL * max(max(abs(v) for v in Z[0]), max(abs(v) for v in Z[1]))
    s.controller["eps"] = s.eps
    s.glob = global_values(s.W, s.E_max, data, s.eps)
    s.W_hat = w_hat_max(s.W, s.E_max, data, s.eps)
    s.sets["W_hat_max"] = s.W_hat
    if s.plant.scheme == "paper":
        s.margins = margin_table(Z, V, s.glob, data, terminal_tail(s.W_hat, ld.K, ld.A + ld.B @ ld.K, data.N,
                                                                         model.n, model.m))
    if V is None:
        raise Blocked("V_inner_global is empty: b(x) varies over Ω ⊕ E by more than R(x) U allows (shrink Z)")
    s.V = V


def stage_terminal(s):
    """Y, C_p and P_f of the paper scheme (:mod:`.terminal`)."""
    model, ld, data = s.model, s.ld, s.data
    n, m = model.n, model.m
    s.say("terminal set")
    gz, gv = y_rows(s.Z, s.V, s.glob)
    Fz, Fv = box_rows(n), box_rows(m)
    if np.any(gz + np.roll(gz, n) < 0) or np.any(gv + np.roll(gv, m) < 0):
        s.sets["Y"] = None
        raise Blocked("Y is empty: the tightening uses up the margin of some row (see the margin table)")
    Y = HPolytope(np.block([[Fz, np.zeros((2 * n, m))], [np.zeros((2 * m, n)), Fv]]), np.concatenate([gz, gv]))
    s.sets["Y"] = Y
    D = interval_map_outer(eps_zonotope(s.W_hat, s.eps), data.DN_lo, data.DN_hi)
    Phi = np.block([[ld.A + ld.B @ ld.K, np.zeros((n, m))], [ld.K, np.zeros((m, m))]])
    s.controller["Phi"] = Phi
    try:
        C_p, rinfo = max_rpi(Phi, Y, D, certify=not s.screen)
    except VerifiedRMPCError as exc:
        raise Blocked(f"C_p: {exc}") from None
    s.info["rpi"] = {"determinedness_index": rinfo.determinedness_index, "iterations": rinfo.iterations,
                     "empty": rinfo.empty, "certificate": rinfo.certificate}
    if rinfo.empty:
        raise Blocked("C_p is empty: no robust invariant set of the terminal controller inside Y")
    s.sets["C_p"] = C_p
    P_f = C_p.pontryagin_difference(D)
    s.sets["P_f"] = P_f
    pf = pf_check(P_f, n + m)
    s.checks["pf_nonempty"] = pf
    if pf["status"] != "pass":
        s.refuse(f"P_f: {pf['detail']}")
        return
    s.P_f = P_f


def _initial_problem(s, V_steps):
    """The most constrained QP at k = 0 of the design's scheme with the initial input boxes."""
    tube = s.controller.get("tube") or {}
    return initial_problem(s.plant.scheme, s.data, s.controller, s.glob, s.Z, s.V, s.P_f, V_steps,
                           g_S=tube.get("g_S"), tV=tube.get("tV"))


def stage_initial(s):
    """X0, the initial input boxes and the verified vertex plans of the initial-feasibility
    certificate (:mod:`.initial`)."""
    plant = s.plant
    if plant.scheme == "tube" and "X0" not in plant.sets and not s.screen:
        return stage_region(s, lambda V_steps: _initial_problem(s, V_steps))
    s.say("X0 and initial feasibility")
    x0res, plans, info = x0_and_plans(plant, s.model, lambda V_steps: _initial_problem(s, V_steps), s.omega, s.Z,
                                      s.r_bar, s.checks, s.V, screen=s.screen)
    s.sets["X0"] = x0res
    s.vertex_plans = plans
    if "x0_estimate" in info:
        s.info["x0_estimate"] = info["x0_estimate"]
    if s.screen:
        if x0res is None:
            s.refuse("no X0")
        return
    s.controller["initial_input_boxes"] = {"X0_reach": info.get("X0_reach"), "boxes": info.get("boxes", []),
                                           "reach": info.get("reach", [])}
    if "x0_search" in info:
        s.info["x0_search"] = info["x0_search"]
    if s.checks["initial_feasibility"]["status"] != "pass":
        s.refuse(f"initial feasibility: {s.checks['initial_feasibility']['detail']}")
    if s.checks["x0_sound"]["status"] != "pass" and "X0" not in plant.sets:
        s.refuse(f"X0: {s.checks['x0_sound']['detail']}")


def stage_tube(s):
    """The tube scheme's sets (:mod:`.tube`): the verified error set S, the constant tightening,
    the margin table and the nominally invariant P_f."""
    model, ld = s.model, s.ld
    n, m = model.n, model.m
    s.say("tube: error set S and terminal set")
    (Acl_lo, Acl_hi), (BK_lo, BK_hi) = closed_loop_enclosure(s.lin.A, s.lin.B, ld.K)
    Z = s.Z
    half = np.maximum(np.abs(np.asarray(Z[0], dtype=float)), np.abs(np.asarray(Z[1], dtype=float)))
    rho_bar = rigor.up(TUBE_ROUNDING_REL * (1.0 + half))
    D = tube_disturbance(s.W, s.E_max, BK_lo, BK_hi, rho_bar)
    S, sinfo = build_tube_set(Acl_lo, Acl_hi, ld.K, D, s.E_max, rho_bar, verify=not s.screen)
    s.info["tube_set"] = {k: v for k, v in sinfo.items() if k != "verification"}
    if S is None:
        s.checks["tube_invariant"] = check_result("inconclusive", "no error set S with (A+BK)S ⊕ BK·Ẽ_max ⊕ W ⊆ S "
                                                                  "and −Ẽ_max ⊆ S was verified", tried=sinfo["tried"])
        raise Blocked("tube: no invariant error set S was verified (the closed loop A + BK contracts too little "
                      "for W ⊕ BK·Ẽ_max)")
    detail = sinfo.get("verification", {})
    s.checks["tube_invariant"] = check_result("pass" if sinfo.get("verified") else "inconclusive",
                                              "(screening: not verified)") if s.screen else check_result(
        "pass", f"(A+BK)S ⊕ BK·Ẽ_max ⊕ W ⊆ S ({S.n_constraints} rows, smallest verified margin "
                f"{detail.get('min_margin_lower_bound', float('nan')):.3g}) and −Ẽ_max ⊆ S (smallest slack "
                f"{detail.get('error_set_min_slack', float('nan')):.3g})")
    s.sets["S"] = S
    hS, tV, g_S, g_V = tube_tightening(S, s.E_max, ld.K, Z, s.V)
    s.controller["tube"] = {"rho_bar": rho_bar, "hS": hS, "tV": tV, "g_S": g_S, "g_V": g_V}
    s.margins = tube_margin_table(Z, s.V, hS, tV)
    if np.any(g_S + np.roll(g_S, n) < 0) or np.any(g_V + np.roll(g_V, m) < 0):
        raise Blocked("tube: Z ⊖ S or V_inner_global ⊖ K(S ⊕ Ẽ_max) is empty (see the margin table)")
    P_f, Y, pinfo = tube_terminal_set(Acl_lo, Acl_hi, ld.K, g_S, g_V, s.eps)
    s.sets["Y"] = Y
    s.info["terminal"] = pinfo
    if P_f is None:
        raise Blocked("P_f is empty: no nominally invariant set of the terminal controller inside Z ⊖ S and "
                      "K⁻¹(V_inner_global ⊖ K(S ⊕ Ẽ_max))")
    status, detail = ("pass", {}) if s.screen else verify_tube_terminal(P_f, Acl_lo, Acl_hi, Y)
    s.checks["terminal_invariant"] = check_result(status, f"(A+BK)P_f ⊆ P_f and P_f ⊆ Y_T: {status} (smallest "
                                                          f"verified margin {detail.get('min_margin_lower_bound', float('nan')):.3g})")
    s.sets["P_f"] = P_f
    pf = pf_check(P_f, n)
    s.checks["pf_nonempty"] = pf
    if status != "pass":
        s.refuse(f"P_f: {s.checks['terminal_invariant']['detail']}")
        return
    if pf["status"] != "pass":
        s.refuse(f"P_f: {pf['detail']}")
        return
    s.P_f = P_f


_COMMON = (
    ("linear", stage_linear, (), "derivation_s"),
    ("injectivity", stage_injectivity, ("model",), "injectivity_s"),
    ("regions", stage_regions, ("search_box",), None),
    ("w_audit", stage_w_audit, ("omega",), "w_audit_s"),
    ("decoupling", stage_decoupling, ("tube_box",), None),
    ("error_and_input_sets", stage_error_and_input_sets, ("r_regular",), "sets_s"),
)
#: The stages of :func:`design` per scheme: ``(name, function, inputs it needs, timing key)``.
STAGES = {
    "paper": _COMMON + (("terminal", stage_terminal, ("V",), "terminal_set_s"),
                        ("initial", stage_initial, ("P_f",), "x0_s")),
    "tube": _COMMON + (("tube", stage_tube, ("V",), "terminal_set_s"),
                       ("initial", stage_initial, ("P_f",), "x0_s")),
}


#: The stages a candidate Z is screened with (after ``regions``).
_SCREEN_FROM = "w_audit"


def base_state(plant, backend="fast"):
    """A state after the stages ``linear`` and ``injectivity`` (what every candidate of a search
    shares), with the branch of T⁻¹ checked on the search box."""
    state = DesignState(plant=plant, backend=backend, say=lambda text: None)
    stage_linear(state)
    stage_injectivity(state)
    branch = inverse_branch_check(state.lin, (np.array(state.search_box[0]), np.array(state.search_box[1])),
                                  backend=backend)
    state.closed_form = branch["status"] == "pass"
    return state


def with_gain(s, K):
    """A copy of the state ``s`` (after ``linear``) with the gain K: its linear design, tightening
    data and controller entries replaced (``Q_f`` from the Lyapunov equation)."""
    import copy
    ld = linear_design(s.lin, s.controller["Q"], s.controller["R"], s.plant.N, K=np.asarray(K, dtype=float))
    out = copy.copy(s)
    out.checks, out.reasons, out.info, out.timing = dict(s.checks), list(s.reasons), dict(s.info), dict(s.timing)
    out.sets = dict(s.sets)
    out.ld = ld
    out.data = tightening_data(s.lin.A, s.lin.B, ld.K, s.plant.N)
    out.controller = dict(s.controller, K=ld.K, Q_f=ld.Q_f)
    return out


def screen_candidate(s, a, omega):
    """The score of a candidate Z (half-widths ``a``, verified preimage hull ``omega``) for the
    region search (:mod:`.zsearch`): the stages after ``regions`` run on a copy of the state with
    the screening settings; the score is the log geometric mean of the X0 they find relative to
    X's half-widths, ``-inf`` when a stage refuses or the margin table's worst normalized slack is
    below :data:`~.tolerances.MIN_SLACK`."""
    sub = DesignState(plant=s.plant, backend=s.backend, say=lambda text: None, screen=True)
    for attr in ("lin", "model", "ld", "data", "X_spec", "search_box", "delta", "inj", "closed_form"):
        setattr(sub, attr, getattr(s, attr))
    sub.controller = dict(s.controller)
    sub.sets = {k: s.sets[k] for k in ("X", "U", "E", "D")}
    sub.Z = ([-v for v in a], list(a))
    sub.omega = omega
    sub.omegaE = box_add(*box_lists(omega), s.model.E_lo, s.model.E_hi)
    if "X0" in s.plant.sets:
        sub.checks["x0_sound"] = verify_x0(s.model, set_box(s.plant.sets["X0"], "sets.X0"), sub.Z)
    stages = STAGES[s.plant.scheme]
    start = [name for name, *_ in stages].index(_SCREEN_FROM)
    d = run_stages(sub, stages[start:], time.perf_counter())
    worst = worst_fraction(d.margins) if d.margins else -np.inf
    info = {"worst_slack_fraction": worst}
    if d.reasons:
        return -np.inf, dict(info, reason=d.reasons[0])
    if worst < MIN_SLACK:
        return -np.inf, dict(info, reason=f"worst normalized slack {worst:.3g} below {MIN_SLACK}")
    return float(d.info.get("x0_estimate", -np.inf)), info


def run_stages(state, stages, t_start):
    """Run ``stages`` in order over ``state`` (module docstring); a stage with a missing input is
    skipped, a :class:`Blocked` stage's reason becomes a refusal."""
    for name, fn, needs, timing_key in stages:
        if any(getattr(state, attr) is None for attr in needs):
            state.info.setdefault("skipped_stages", []).append(name)
            continue
        t0 = time.perf_counter()
        try:
            fn(state)
        except Blocked as exc:
            state.refuse(str(exc))
        except (DomainError, ReachError, SetError, SolverError, NonTerminationError) as exc:
            # the tool's own numerics could not establish what the stage needs (an enclosure of a
            # derived expression that is not proved defined, a validated step that finds no
            # a-priori box, an LP that fails): the design is refused with that reason — a plant
            # file that is valid never makes the design raise
            if name == "linear":
                raise
            state.refuse(f"{name}: not established by the tool's numerics ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())[:300]})")
        if timing_key is not None:
            state.timing[timing_key] = time.perf_counter() - (t_start if name == "linear" else t0)
    singular = state.info.get("decoupling_singular_in_X")
    if state.reasons and singular is not None and not state.screen:
        state.refuse(f"note: the decoupling matrix R(x) is singular in X ⊕ E ({singular['detail']}); Z, Ω and the "
                     "one-period tube must stay away from it, which may be what left too little room above")
    return state.design(t_start)


def design(plant, backend="fast", progress=None, z=None, z_candidates=None):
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
    z_candidates : sequence, optional
        Seeds of the Z search: each the half-widths of a symmetric Z (or a ``(label,
        half-widths)`` pair).  When given (even empty), Z is searched although the plant file
        gives one, and the file's Z (the largest symmetric box inside it) is a seed too; the
        search scores the seeds alongside its own candidates and returns none that scores below
        a seed (:func:`.zsearch.choose_z`).  ``info["z_search"]["seeds"]`` lists them with their
        scores.  Under the tube scheme the best seeds are then designed too and the design with
        the largest certified region is returned (:func:`.zsearch.best_region`).  The Z returned is verified as any other.
    """
    if z is not None and z_candidates is not None:
        raise ValueError("design: give either z (a fixed Z) or z_candidates (seeds of the Z search), not both")
    t_start = time.perf_counter()
    state = DesignState(plant=plant, backend=backend, say=progress or (lambda text: None), z_override=z,
                        z_candidates=None if z_candidates is None else list(z_candidates))
    d = run_stages(state, STAGES[plant.scheme], t_start)
    return best_region(d, plant, lambda half: design(plant, backend=backend, progress=progress, z=half))

