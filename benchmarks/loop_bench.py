"""Benchmarks of the reach layer, the online step, the offline design and the certifier.

Each ``bench_*`` returns ``{key: metric}`` with metrics ``{"value", "unit", "baseline", "ratio",
"notes"}``; ratios compare quantities measured in the same run.  Tightness ratios are widths
(or support values) of rigorous sets divided by those of dense sampled hulls: 1.0 is exact,
above 1 is overestimation (sampling only approaches the true set from inside).
"""

import os
import re
import subprocess
import sys
import tempfile
import time
from importlib import resources

import numpy as np
import sympy
from scipy.integrate import solve_ivp

import verifiedrmpc as vr
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.reach import compile_plant, error_set
from verifiedrmpc.reach.chain import chain_lists
from verifiedrmpc.reach.integrate import step_lists
from verifiedrmpc.rmpc import Controller, design
from verifiedrmpc.sim import run_closed_loop

__all__ = ["bench_online", "bench_reach", "bench_design", "bench_envelope", "bench_region", "bench_regions",
           "bench_certify", "metric"]


def metric(value, unit, baseline=None, ratio=None, notes=""):
    return {"value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "notes": notes}


def _plant_text(name="manipulator"):
    return (resources.files("verifiedrmpc.plant") / "embedded" / f"{name}.toml").read_text(encoding="utf-8")


#: The paper's printed X0 half-widths (section V-A): the reference of certified_x0_g.
PAPER_X0 = np.array([0.4655, 0.4655, 2.7598, 2.793])


def manipulator_variant(E_deg=None, N=None, name="manipulator", search_z=False):
    """An embedded manipulator (the default, tube scheme; or ``manipulator-paper-scheme``) with
    another uniform E (degrees) or horizon; ``search_z`` drops the file's Z so that the design
    searches its own."""
    text = _plant_text(name)
    if E_deg is not None:
        lo = ", ".join([f'"-{E_deg}*pi/180"'] * 4)
        hi = ", ".join([f'"{E_deg}*pi/180"'] * 4)
        text = re.sub(r"^E = .*$", f"E = {{ lower = [{lo}], upper = [{hi}] }}", text, flags=re.M)
    if N is not None:
        text = re.sub(r"^N = .*$", f"N = {N}", text, flags=re.M)
    if search_z:
        text = re.sub(r"^Z = .*\n", "", text, flags=re.M)
    return plant_from_text(text, source=f"{name} (E = {E_deg} deg, N = {N}, Z {'searched' if search_z else 'as in the file'})")


def x0_g(d):
    """Geometric mean of the certified X0's half-widths over the paper's printed ones (0 if none)."""
    X0 = d.sets.get("X0") if d.ok else None
    if X0 is None:
        return 0.0
    return float(np.exp(np.mean(np.log(np.asarray(X0.upper, dtype=float) / PAPER_X0))))


# ----------------------------------------------------------------------------- online step
def _loop_times(d, steps_total, seed0=0):
    ctrl = Controller(d)
    step, qp = [], []
    runs = max(1, steps_total // 100)
    for r in range(runs):
        rec = run_closed_loop(d, ctrl, 100, ("uniform", "adversarial", "vertex", "bang-bang", "bias")[r % 5], seed0 + r,
                              record_supports=False)
        step += rec["step_time_s"]
        qp += rec["qp_time_s"]
    return np.array(step) * 1e3, np.array(qp) * 1e3, ctrl


def _cvxpy_step_ms(d, count=40):
    """The same step with the QP rebuilt in CVXPY (uncondensed) each time: the step without its
    QP, plus a CVXPY build-and-solve of that step's QP data."""
    from verifiedrmpc.testing.qp_reference import cvxpy_reference
    ctrl = Controller(d)
    c = d.controller
    Fz = np.vstack([np.eye(ctrl.n), -np.eye(ctrl.n)])
    Fv = np.vstack([np.eye(ctrl.m), -np.eye(ctrl.m)])
    rec = run_closed_loop(d, ctrl, count, "uniform", 99, record_supports=False)
    times = []
    ctrl.reset()
    for x_hat in rec["x_hat"]:
        _, info = ctrl.step(x_hat)
        z_hat, g, h = ctrl.last_qp_data
        t0 = time.perf_counter()
        cvxpy_reference(c["A"], c["B"], c["Q"], c["R"], c["Q_f"], ctrl.N, Fz, Fv, ctrl.P_f.A, ctrl.P_f.b, z_hat, g, h,
                        margin=ctrl.mu)
        times.append((info.step_time_s - info.qp_time_s + time.perf_counter() - t0) * 1e3)
    return float(np.median(times))


def bench_online(quick=False):
    """online_step_ms (+ p99) on the default plant (tube scheme, N = 20), online_step_ms_tube and
    online_step_ms_paper, online_step_ms_N20 (the default plant at N = 20 against N = 10), and on
    the paper scheme (N = 10): reach_sets_ms, qp_solve_ms and the CVXPY rebuild baseline."""
    out = {}
    steps = 300 if quick else 1000
    d = design(vr.load_plant("manipulator"))
    st, _, _ = _loop_times(d, steps)
    med = float(np.median(st))
    out["online_step_ms"] = metric(med, "ms", notes=f"median over {st.size} steps of the default plant's step (tube "
                                                    f"scheme, N = {d.controller['N']}: z_hat, reach chain, input boxes, "
                                                    "QP in (lambda, v), rigorous plan check, u); goal <= 2 ms")
    out["online_step_p99_ms"] = metric(float(np.percentile(st, 99)), "ms", notes=f"99th percentile over {st.size} steps")
    out["online_step_ms_tube"] = metric(med, "ms", notes="= online_step_ms (the default plant runs the tube scheme)")
    d10 = design(manipulator_variant(N=10))
    if d10.ok:
        st10, _, _ = _loop_times(d10, 200 if quick else 500, seed0=50)
        m10 = float(np.median(st10))
        out["online_step_ms_N20"] = metric(med, "ms", baseline=m10, ratio=med / m10,
                                           notes=f"the default plant at N = 20; ratio to its N = 10 variant "
                                                 f"({m10:.3g} ms; goal <= 2.5)")
    else:
        out["online_step_ms_N20"] = metric(None, "ms", notes="the N = 10 variant is refused: " + "; ".join(d10.reasons))
    dp = design(manipulator_variant(N=10, name="manipulator-paper-scheme"))
    stp, qp, ctrl = _loop_times(dp, steps)
    medp = float(np.median(stp))
    out["online_step_ms_paper"] = metric(medp, "ms", notes=f"median over {stp.size} steps of the paper scheme "
                                                           "(manipulator-paper-scheme at N = 10: z_hat, reach chain, "
                                                           "error sets, input boxes, nesting, QP, rigorous plan check, u)")
    # reach_sets_ms: chain + error sets + input boxes of one paper-scheme step, measured alone
    reach = []
    rec = run_closed_loop(dp, Controller(dp), 50, "uniform", 7, record_supports=False)
    for x_hat in rec["x_hat"]:
        ctrl.reset()
        t0 = time.perf_counter()
        chain, _ = chain_lists(dp.model, list(x_hat), ctrl.N, omega=ctrl.omega_E)
        ctrl._error_supports(chain)
        ctrl._input_boxes(list(x_hat), chain, 0)
        reach.append((time.perf_counter() - t0) * 1e3)
    out["qp_solve_ms"] = metric(float(np.median(qp)), "ms", notes="median QP solve inside the paper scheme's step (DAQP)")
    out["reach_sets_ms"] = metric(float(np.median(reach)), "ms",
                                  notes="paper scheme: median of the chain j = 1..10 with the error sets and input boxes "
                                        "of every j (the plant's step cache warm, as in operation)")
    base = _cvxpy_step_ms(dp, 20 if quick else 40)
    out["baseline_cvxpy_rebuild_ms"] = metric(base, "ms", notes="the paper scheme's step with its QP rebuilt in CVXPY "
                                                                 "(uncondensed, as a CVX user writes it), Clarabel")
    out["speedup_vs_cvxpy_rebuild"] = metric(base / medp, "x", baseline=base, ratio=base / medp, notes="goal >= 20x")
    return out


# ----------------------------------------------------------------------------- reach tightness
def _flow(plant):
    F = plant.f + plant.G * sympy.Matrix(plant.inputs)
    fn = sympy.lambdify((list(plant.states), list(plant.inputs)), list(F), "numpy")
    return lambda x, u, tau: solve_ivp(lambda t, y: np.asarray(fn(y, u), dtype=float), (0, tau), x, method="DOP853",
                                       rtol=1e-11, atol=1e-13).y[:, -1]


def _sample_box(rng, lo, hi, count):
    n = lo.size
    corners = [np.where(np.array([(k >> i) & 1 for i in range(n)]) == 1, hi, lo) for k in range(2 ** n)]
    return corners + [lo + (hi - lo) * rng.random(n) for _ in range(count)]


def bench_reach(quick=False):
    """reach_step_us, reach_overestimation, e_tilde_overestimation, w_sound_overestimation,
    w_sound_manipulator."""
    out = {}
    plant = vr.load_plant("manipulator")
    model = compile_plant(plant)
    E = np.array(model.E_hi)
    c = np.array([0.1, -0.05, 0.4, -0.3])
    S = (list(c - E), list(c + E))
    step_lists(model, *S, z_form=False)
    reps = 200 if quick else 1000
    t0 = time.perf_counter()
    for _ in range(reps):
        step_lists(model, *S, z_form=False)
    us = (time.perf_counter() - t0) / reps * 1e6
    out["reach_step_us"] = metric(us, "us", notes="one validated step (Picard a-priori box, Taylor order 4 endpoint), "
                                                  "manipulator, box of width 2E, fast backend; aim <= 100 us")
    # overestimation of the one-step operator along the chain, j = 1..3
    rng = np.random.default_rng(0)
    flow = _flow(plant)
    tau = float(plant.tau)
    U = (np.array(model.U_lo_inner), np.array(model.U_hi_inner))
    cur = S
    worst = 1.0
    per_j = []
    count = 30 if quick else 120
    for j in range(1, 4):
        lo, hi, _, _, _, _ = step_lists(model, *cur, z_form=True)
        pts = _sample_box(rng, np.array(cur[0]), np.array(cur[1]), count)
        ends = [flow(x, [U[0][0] if k % 3 == 0 else (U[1][0] if k % 3 == 1 else rng.uniform(U[0][0], U[1][0]))], tau)
                for k, x in enumerate(pts)]
        ends += [flow(x, [u], tau) for x in pts[:16] for u in (U[0][0], U[1][0])]
        ends = np.array(ends)
        ratio = float(np.max((np.array(hi) - np.array(lo)) / (ends.max(0) - ends.min(0))))
        per_j.append(ratio)
        worst = max(worst, ratio)
        cur = ([a - 2 * e for a, e in zip(lo, E)], [b + 2 * e for b, e in zip(hi, E)])
    out["reach_overestimation"] = metric(worst, "x", notes="width of RT_tau(S, U) / width of the hull of "
                                         f"{count + 48} simulated end states (corners, interior, inputs at the vertices of U), "
                                         f"worst coordinate; per j = 1..3: {', '.join(f'{r:.4f}' for r in per_j)}; goal <= 1.5")
    # Ẽ: zonotope supports vs sampled T(x+e) - T(x), in the axes and tightening directions
    d = design(plant)
    T = sympy.lambdify(plant.states, list(d.lin.T), "numpy")
    dirs = [np.eye(4)[i] * s for i in range(4) for s in (1, -1)]
    Acl = d.controller["A"] + d.controller["B"] @ d.controller["K"]
    L = np.eye(4)
    for i in range(3):
        dirs += [L.T @ np.eye(4)[r] for r in range(4)]
        L = Acl @ L
    dirs = np.array(dirs)
    ratios = []
    for box in (S, (list(d.sets["Omega"].lower), list(d.sets["Omega"].upper))):
        Z = error_set(model, box)
        xs = _sample_box(rng, np.array(box[0]), np.array(box[1]), 200 if quick else 600)
        es = _sample_box(rng, np.array(model.E_lo_inner), np.array(model.E_hi_inner), 8)
        vals = np.array([np.array(T(*(x + e))) - np.array(T(*x)) for x in xs for e in es])
        sampled = (dirs @ vals.T).max(axis=1)
        ratios.append(float(np.max(Z.support(dirs) / sampled)))
    out["e_tilde_overestimation"] = metric(max(ratios), "x", notes=f"zonotope support / sampled support over the axes and "
                                           f"the directions L_i^T F_r (i < 3); small box {ratios[0]:.4f}, hull of Omega "
                                           f"{ratios[1]:.4f}; goal <= 1.2")
    # W_sound vs sampled mismatches on the design's Omega
    region = d.sets["Omega"]
    lin = d.lin
    q = sympy.lambdify(list(plant.states) + list(plant.inputs), list(model.q_expr), "numpy")
    A = np.array(lin.A.tolist(), dtype=float)
    B = np.array(lin.B.tolist(), dtype=float)
    lo, hi = np.asarray(region.lower), np.asarray(region.upper)
    ws = []
    for k in range(300 if quick else 1500):
        x = lo + (hi - lo) * (rng.integers(0, 2, 4) if k % 2 else rng.random(4))
        e = np.where(rng.random(4) < 0.5, model.E_lo_inner, model.E_hi_inner)
        u = U[0] if rng.random() < 0.5 else U[1]
        x1 = flow(x, list(u), tau)
        ws.append(np.array(T(*x1)) - A @ np.array(T(*x)) - B @ np.array(q(*(x + e), *u)))
    ws = np.array(ws)
    Ws = d.sets["W_sound"]
    ratio = (np.asarray(Ws.upper) - np.asarray(Ws.lower)) / (ws.max(0) - ws.min(0))
    out["w_sound_overestimation"] = metric(float(ratio.max()), "x", notes="W_sound width / hull of sampled sampled-data "
                                           f"mismatches per coordinate: {', '.join(f'{r:.3f}' for r in ratio)}; goal <= 2")
    paper = vr.load_plant("manipulator-paper")
    pm = compile_plant(paper)
    from verifiedrmpc.reach import audit_w
    aw = audit_w(pm, region, grid=2, budget=256, time_pieces=8)
    out["w_sound_manipulator"] = metric([float(v) for v in aw.W_sound.upper], "per coordinate",
                                        notes="W_sound upper bounds at the paper's E (1 deg) and tau (0.1 s) over the "
                                              "default manipulator's Omega; the paper's W is 1e-3 in every coordinate")
    return out


# ----------------------------------------------------------------------------- offline design
def bench_design(quick=False):
    """offline_design_s (the default plant, its Z from the file) and the design with the Z search."""
    t0 = time.perf_counter()
    d = design(vr.load_plant("manipulator"))
    total = time.perf_counter() - t0
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in d.timing.items() if k != "total_s")
    return {"offline_design_s": metric(total, "s", notes=f"manipulator (tube scheme), plant file to P_f and X0 "
                                                         f"({d.status}); {stages}; goal <= 10 s")}


def _design_passes(plant, z_candidates=None):
    """The offline design (``z_candidates`` as in :func:`design`) and every rigorous claim the
    design stage can check: ``(ok, why, design)``."""
    from proofs_checks import RIGOROUS, Context, run_claims
    d = design(plant, z_candidates=z_candidates)
    if not d.ok:
        return False, d.reasons[0] if d.reasons else "refused", d
    ctx = Context(plant=plant, lin=d.lin, design=d, model=d.model, backend="fast")
    needed = {"z_sound", "x0_sound", "w_sound", "e_tilde_sound", "v_inner_sound", "tube_invariant", "cp_invariant",
              "pf_nonempty", "initial_feasibility", "intersample"}
    claims = [c for c in run_claims(ctx, RIGOROUS) if c["id"] in needed]
    bad = [c["id"] for c in claims if c["status"] not in ("pass", "not_applicable")]
    return not bad, ", ".join(bad), d


def _envelope(name, quick, top=1.0):
    """Largest uniform E (bisection on [0, top] deg) for which the design of ``name`` (its tau, N,
    Q, R, K; Z searched, seeded with the file's Z and the last Z the bracket certified) passes
    every rigorous claim of the design stage.  The plant file's own E, when it passes, is the
    bracket's lower end (its design seeds the next)."""
    from verifiedrmpc.rmpc.zsearch import seed_half_widths
    lo, hi = 0.0, top
    ok_hi, _, _ = _design_passes(manipulator_variant(E_deg=hi, name=name), z_candidates=[])
    if ok_hi:
        return hi, f"passes at {top:g} deg (the top of the bracket)"
    log, last = [], []
    from verifiedrmpc.plant import load_plant
    E = load_plant(name).sets["E"]
    own = float(np.degrees(float(sympy.sympify(E.upper[0])))) if hasattr(E, "upper") else None
    if own is not None and 0.0 < own < top:
        ok, why, d = _design_passes(manipulator_variant(E_deg=own, name=name), z_candidates=[])
        log.append(f"{own:.4g} (the file's): {'pass' if ok else 'refused (' + why[:60] + ')'}")
        if ok:
            lo = own
            Z = d.sets["Z"]
            last = [(f"certified at {own:.4g} deg", seed_half_widths(Z.lower, Z.upper))]
        else:
            hi = own
    for _ in range(4 if quick else 5):
        mid = 0.5 * (lo + hi)
        ok, why, d = _design_passes(manipulator_variant(E_deg=mid, name=name), z_candidates=last)
        log.append(f"{mid:.4g}: {'pass' if ok else 'refused (' + why[:60] + ')'}")
        if ok:
            Z = d.sets["Z"]
            last = [(f"certified at {mid:.4g} deg", seed_half_widths(Z.lower, Z.upper))]
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo, f"bracket [{lo:.4g}, {hi:.4g}] deg; " + "; ".join(log)


def bench_envelope(quick=False):
    """certified_E_max_deg(_tube, _paper): the certifiable envelope of each scheme's manipulator."""
    e_t, note_t = _envelope("manipulator", quick, top=2.0)
    e_p, note_p = _envelope("manipulator-paper-scheme", quick)
    common = ("largest uniform E (bisection, the plant file's tau, N, Q, R, K; Z searched, seeded with the file's Z "
              "and the last certified Z) for which the design "
              "passes every rigorous claim of the design stage; ")
    return {"certified_E_max_deg": metric(e_t, "deg", notes="= certified_E_max_deg_tube (the default plant)"),
            "certified_E_max_deg_tube": metric(e_t, "deg", notes="manipulator (tube scheme): " + common + note_t
                                               + "; goal >= 1.1 (aim 1.5)"),
            "certified_E_max_deg_paper": metric(e_p, "deg", notes="manipulator-paper-scheme: " + common + note_p)}


def bench_region(quick=False):
    """certified_x0_g (tube) and certified_x0_g_paper: the certified X0 at E = 0.2 deg over the paper's
    printed X0 (geometric mean of the half-width ratios), Z searched by each design."""
    out = {}
    for key, name, goal in (("certified_x0_g", "manipulator", "goal >= 0.10 (aim 0.15)"),
                            ("certified_x0_g_paper", "manipulator-paper-scheme", "goal >= 0.08")):
        ok, why, d = _design_passes(manipulator_variant(E_deg=0.2, name=name, search_z=True))
        g = x0_g(d) if ok else 0.0
        X0 = d.sets.get("X0")
        half = "none" if X0 is None else "(" + ", ".join(f"{v:.4g}" for v in X0.upper) + ")"
        out[key] = metric(g, "", notes=f"{name} at E = 0.2 deg, Z searched: X0 half-widths {half} against the paper's "
                                       f"(0.4655, 0.4655, 2.7598, 2.793); {'certified' if ok else 'refused: ' + why}; "
                                       f"{goal}")
    return out


def region_g(d, samples, seed=0):
    """``(g, lo, hi, volume)``: the n-th root of vol(𝒳0) over the printed X0 box's volume, vol(𝒳0)
    by Monte Carlo over X0_hull with the rigorous membership test (``Design.covers``; undecided
    points count as outside), with a 95 % (Wilson) interval; zeros without a region."""
    hull = d.sets.get("X0_hull") if d.ok else None
    if hull is None or d.sets.get("Z0") is None:
        return 0.0, 0.0, 0.0, 0.0
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(hull.lower, dtype=float), np.asarray(hull.upper, dtype=float)
    hits = sum(d.covers(lo + (hi - lo) * rng.random(lo.size))[0] == "certified start" for _ in range(samples))
    p = hits / samples
    z = 1.96
    centre = (p + z * z / (2 * samples)) / (1 + z * z / samples)
    half = z * np.sqrt(p * (1 - p) / samples + z * z / (4 * samples * samples)) / (1 + z * z / samples)
    box = float(np.prod(hi - lo))
    printed = float(np.prod(2 * PAPER_X0))
    n = lo.size
    g = lambda q: (max(q, 0.0) * box / printed) ** (1.0 / n)  # noqa: E731
    return g(p), g(centre - half), g(centre + half), p * box


def region_over_F(d, samples, seed=1):
    """``(ratio, lo, hi, region_hits, F_hits)``: vol(𝒳0) over vol{x₀ : T(x₀ + e) ∈ F at e = 0 and
    every vertex of E} (F the feasible set of the design's most constrained k = 0 QP, its own
    initial input boxes), both counted on the **same** uniform samples of a box that holds both
    sets — the closed-form T⁻¹ of F's box hull (float LPs) widened by E, inside hull Ω (hull Ω
    without a closed form) — so the ratio is the fraction of the F-set's samples that are
    certified starts, with a 95 % (Wilson) interval.  𝒳0 by the rigorous membership
    (``Design.covers``, tried only where the float test of T(x) against Z0's rows passes with a
    margin; undecided points count as outside), the F-set by float LPs (warm HiGHS,
    :class:`~verifiedrmpc.rmpc.region_shape.WarmFeasibility`).  The former estimate (the two
    volumes from separate samples of hull Ω, about 1 % of which lie in the F-set) scattered by
    tens of percent and gave ratios above 1."""
    import itertools
    from verifiedrmpc.reach.model import set_box
    from verifiedrmpc.rmpc.initial import initial_problem
    from verifiedrmpc.rmpc.region_shape import FShape, WarmFeasibility
    c, s = d.controller, d.sets
    if not d.ok or s.get("Z0") is None:
        return 0.0, 0.0, 0.0, 0, 0
    Zl = (list(s["Z"].lower), list(s["Z"].upper))
    Vl = (list(s["V_inner_global"].lower), list(s["V_inner_global"].upper))
    boxes = (c.get("initial_input_boxes") or {}).get("boxes") or None
    Vs = None if not boxes else [(list(a), list(b)) for a, b in boxes]
    prob = initial_problem("tube", d.data, c, d.glob, Zl, Vl, s["P_f"], Vs, g_S=c["tube"]["g_S"], tV=c["tube"]["tV"])
    n = d.model.n
    om = s["Omega"]
    lo, hi = np.asarray(om.lower, dtype=float), np.asarray(om.upper, dtype=float)
    E_lo, E_hi = np.asarray(d.model.E_lo, dtype=float), np.asarray(d.model.E_hi, dtype=float)
    if d.model.T_inv is not None:
        shape = FShape(prob)
        eye = np.eye(n)
        z_lo = [-shape.support(-eye[i])[0] for i in range(n)]
        z_hi = [shape.support(eye[i])[0] for i in range(n)]
        try:
            a, b = d.model.T_inv.natural(z_lo, z_hi)
        except vr.VerifiedRMPCError:                 # no enclosure of T⁻¹ there: hull Ω as it is
            a, b = lo, hi
        lo = np.maximum(lo, np.asarray(a, dtype=float) - E_hi)
        hi = np.minimum(hi, np.asarray(b, dtype=float) - E_lo)
    warm = WarmFeasibility(prob)
    A, b0 = np.asarray(s["Z0"].A, dtype=float), np.asarray(s["Z0"].b, dtype=float)
    E = [np.zeros(n)] + [np.array(v) for v in itertools.product(*zip(E_lo, E_hi))]
    X_lo, X_hi = (np.asarray(v, dtype=float) for v in set_box(d.plant.sets["X"], "sets.X"))
    rng = np.random.default_rng(seed)
    pts = lo + (hi - lo) * rng.random((samples, n))

    def mid_T(x):
        t_lo, t_hi = d.model.T.batch(x, x, form="natural")
        return 0.5 * (t_lo + t_hi)

    shifted = [mid_T(pts + e) for e in E]
    in_F = np.ones(samples, dtype=bool)
    for k in range(samples):
        for tz in shifted:
            if warm.plan_at(tz[k]) is None:
                in_F[k] = False
                break
    near = np.all(shifted[0] @ A.T <= b0 + 1e-9 * (1.0 + np.abs(b0)), axis=1)
    near &= np.all((pts >= X_lo) & (pts <= X_hi), axis=1)
    in_region = np.zeros(samples, dtype=bool)
    for k in np.flatnonzero(near):
        in_region[k] = d.covers(pts[k])[0] == "certified start"
    m, h = int(in_F.sum()), int(np.sum(in_region & in_F))
    extra = int(np.sum(in_region & ~in_F))          # certified starts the float F-set misses
    if m == 0:
        return 0.0, 0.0, 0.0, int(in_region.sum()), 0
    z = 1.96
    p = h / m
    centre = (p + z * z / (2 * m)) / (1 + z * z / m)
    half = z * np.sqrt(p * (1 - p) / m + z * z / (4 * m * m)) / (1 + z * z / m)
    return (h + extra) / m, centre - half, centre + half, int(in_region.sum()), m


def bench_regions(quick=False):
    """certified_region_g (the default plant at its E), certified_region_g_E02 (E = 0.2 deg, Z
    searched), region_over_F (the default plant's region over the float estimate of the starts
    whose every estimate has a feasible k = 0 QP, :func:`region_over_F`)."""
    samples = 1500 if quick else 6000
    out = {}
    d = design(manipulator_variant())
    g, glo, ghi, vol = region_g(d, samples)
    out["certified_region_g"] = metric(g, "", notes=f"default plant at its E: vol(𝒳0) by Monte Carlo over X0_hull "
                                                     f"({samples} samples, rigorous membership), 95 % interval "
                                                     f"[{glo:.4f}, {ghi:.4f}] of g; box X0 g {x0_g(d):.4f}; goal >= 0.13 "
                                                     "at E = 1 deg (aim 0.2)")
    ratio, rlo, rhi, hits, f_hits = region_over_F(d, 6000 if quick else 20000)
    out["region_over_F"] = metric(ratio, "", notes=f"vol 𝒳0 over vol{{x0 : T(x0 + e) ∈ F at e = 0 and every vertex "
                                                   f"of E}} (the design's own k = 0 QP, float LPs), both on the same "
                                                   f"uniform samples of a box holding both ({f_hits} samples in the "
                                                   f"F-set, {hits} certified starts), 95 % interval [{rlo:.3f}, "
                                                   f"{rhi:.3f}]; goal >= 0.7")
    # Z searched, the file's Z one of the seeds (the search never returns less than a seed)
    ok, why, d2 = _design_passes(manipulator_variant(E_deg=0.2), z_candidates=[])
    g2, lo2, hi2, _ = region_g(d2, samples) if ok else (0.0, 0.0, 0.0, 0.0)
    out["certified_region_g_E02"] = metric(g2, "", notes=f"E = 0.2 deg, Z searched: 95 % interval [{lo2:.4f}, {hi2:.4f}]"
                                                         f"; {'certified' if ok else 'refused: ' + why}; goal >= 0.25 "
                                                         "(aim 0.35)")
    return out


def bench_certify(quick=False):
    """certify_default_s: the command line's default certification (100 runs x 100 steps)."""
    folder = tempfile.mkdtemp(prefix="vr-bench-")          # a folder of this run's own
    cert_path = os.path.join(folder, "cert.json")
    args = [sys.executable, "-m", "verifiedrmpc", "certify", "--json", cert_path, "--html",
            os.path.join(folder, "cert.html")]
    if quick:
        args += ["--runs", "8", "--steps", "30"]
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True)
    total = time.perf_counter() - t0
    verdict = next((ln for ln in proc.stdout.splitlines() if ln.startswith("verdict")), "no verdict")
    out = {"certify_default_s": metric(total, "s", notes=f"`verifiedrmpc certify` ({'8 x 30 (quick)' if quick else '100 x 100'}"
                                                          f", all cores, the re-check included), exit {proc.returncode}, "
                                                          f"{verdict}; goal <= 120 s")}
    # recheck_s: the independent re-check of that certificate, alone
    t0 = time.perf_counter()
    rproc = subprocess.run([sys.executable, "-m", "verifiedrmpc", "recheck", cert_path],
                           capture_output=True, text=True)
    rtime = time.perf_counter() - t0
    summary = next((ln for ln in rproc.stdout.splitlines() if ln.startswith("re-checked")), "no summary")
    out["recheck_s"] = metric(rtime, "s", notes=f"`verifiedrmpc recheck` of the default certificate, exit "
                                                f"{rproc.returncode}: {summary}; goal <= 60 s")
    return out

