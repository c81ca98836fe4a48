"""Design synthesis: a configuration that certifies the largest X0 (``verifiedrmpc tune PLANT``).

What the search may change: the gain ``K`` (LQR weights ``Q = diag(10^q)``, ``R = I``), the
scheme (paper or tube), and — only over ranges the user allows — the sampling period ``τ`` and
the horizon ``N``; ``Z``'s shape is chosen by the design's own region search.  The gain shapes
everything the constraints are tightened by — under the paper scheme the sums ``Σ L_i Ŵ`` and
``Σ K L_i Ŵ``, under the tube scheme the error set S and ``K(S ⊕ Ẽ_max)`` — and the one that is
best for one scheme is not for the other; ``τ`` sets ``W`` (a shorter period, a smaller
sampled-data mismatch) against the horizon time ``N τ``.

1. For every configuration (scheme, τ, N): the regions its candidates are screened on (the
   plant's own Z, else fractions of the largest admissible uniform box,
   :data:`~.tolerances.TUNE_Z_FRACTIONS`), and a few geometric weight patterns scored by the
   *screening design* of :func:`.offline.screen_candidate` — sound sets with cheaper settings,
   scored by the X0 they admit, ``-inf`` below the minimum slack, ties (no X0 anywhere) broken by
   the worst normalized slack of the margin table.  Screening is a pre-screen: it never decides.
2. On the best configurations (:data:`~.tolerances.TUNE_CONFIGS_REFINED`): random log-weights,
   then a coordinate search on ``q``.
3. The best few screened candidates over all configurations
   (:data:`~.tolerances.TUNE_FINALISTS`) get the full rigorous design (:func:`.offline.design`),
   with its own search for Z (seeded with the Z of the best finalist so far: a later finalist's
   search scores that Z too).  The result is the certified design with the largest certified
   start (under the tube scheme the region's volume, :func:`.region.region_score`; else the box
   X0's), else the refused one with the best margin table, and what blocks it (:func:`blocking_rows`).

Every figure the output reports comes from the rigorous design; ``time_s`` and a time budget
(``budget_s``: screening stops, the finalists still get their designs) bound the work.
"""

import dataclasses
import math
import time

import numpy as np
import sympy

from ..errors import SolverError, VerifiedRMPCError
from .design import lqr_gain
from .margins import worst_fraction
from .tolerances import (SEARCH_IMPROVEMENT, TUNE_CONFIGS_REFINED, TUNE_FINALISTS, TUNE_LOCAL_STEPS,
                         TUNE_LOG_WEIGHTS, TUNE_PATTERNS, TUNE_TAU_POINTS, TUNE_Z_FRACTIONS)

__all__ = ["tune", "controller_block", "candidate_weights", "configurations", "tau_values", "blocking_rows"]


def _lqr(A, B, q):
    try:
        return lqr_gain(A, B, np.diag(10.0 ** np.asarray(q)), np.eye(B.shape[1]))
    except SolverError:
        return None


def candidate_weights(n, count, rng):
    """Log10 diagonal weights to try: geometric patterns (heavy on the first states) and random."""
    tries = [np.array([3.0 - k * s for k in range(n)]) for s in (0.0, 0.5, 1.0, 1.5)]
    tries += [np.array([4.0 - k * s for k in range(n)]) for s in (1.0, 2.0)]
    tries += [rng.uniform(-1.0, 5.0, n) for _ in range(max(count - len(tries), 0))]
    return tries


def tau_values(lo, hi, own=None, points=TUNE_TAU_POINTS):
    """Sampling periods to try in ``[lo, hi]``: ``points`` geometric values (three significant
    digits, as exact rationals) and the plant's own ``τ`` when it lies in the range."""
    lo, hi = sympy.Rational(lo), sympy.Rational(hi)
    if not 0 < lo <= hi:
        raise ValueError(f"expected 0 < lo <= hi for the range of tau, found {lo}:{hi}")
    values = {lo, hi}
    if points > 2 and hi > lo:
        ratio = float(hi / lo) ** (1.0 / (points - 1))
        for k in range(1, points - 1):
            value = sympy.Rational(f"{float(lo) * ratio ** k:.3g}")
            if lo < value < hi:                   # rounding may leave a narrow range
                values.add(value)
    if own is not None and lo <= own <= hi:
        values.add(sympy.Rational(own))
    return sorted(values)


def configurations(plant, taus=None, horizons=None, schemes=None):
    """The plant variants the search covers: every (scheme, τ, N) combination, the plant's own first."""
    from ..plant.model import SCHEMES
    schemes = list(schemes) if schemes else [plant.scheme] + [s for s in SCHEMES if s != plant.scheme]
    taus = list(taus) if taus else [plant.tau]
    horizons = list(horizons) if horizons else [plant.N]
    out = []
    for scheme in schemes:
        for tau in taus:
            for N in horizons:
                out.append(dataclasses.replace(plant, scheme=scheme, tau=sympy.Rational(tau), N=int(N)))
    out.sort(key=lambda p: (p.scheme != plant.scheme, p.tau != plant.tau, p.N != plant.N))
    return out


def _screen_regions(base):
    """``[(half-widths, omega)]``: the regions candidates are screened on (module docstring)."""
    from .regions import image_hull, verify_z
    from .zsearch import ZSearch, box_lists, largest_uniform
    plant, model = base.plant, base.model
    search = ZSearch(model, base.X_spec, base.search_box, base.delta, plant.constraints, base.closed_form, None)
    if "Z" in plant.sets:
        from ..reach.model import set_box
        lo, hi = set_box(plant.sets["Z"], "sets.Z")
        boxes = [[max(-l, h) for l, h in zip(lo, hi)]]
    else:
        a_full = [max(abs(x), abs(y)) for x, y in zip(*image_hull(model, *box_lists(base.sets["X"])))]
        alpha = largest_uniform(search, a_full)
        boxes = [[f * alpha * v for v in a_full] for f in TUNE_Z_FRACTIONS]
    out = []
    for a in boxes:
        res = verify_z(model, ([-v for v in a], a), base.search_box, base.X_spec, closed_form=base.closed_form)
        if res.get("omega") is not None:
            out.append((a, res["omega"]))
    return out


def _label(p):
    return f"{p.scheme} scheme, tau = {p.tau}, N = {p.N}"


class _Config:
    """One plant variant of the search: its shared base state and screening regions."""

    def __init__(self, plant):
        from .offline import base_state
        self.plant = plant
        self.label = _label(plant)
        self.error = None
        self.base = self.regions = None
        try:
            self.base = base_state(plant)
            self.regions = _screen_regions(self.base)
        except VerifiedRMPCError as exc:
            self.error = f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"
        self.best = (-np.inf, -np.inf)

    def score(self, q, screened):
        """The best screening score of the gain over the regions, and its worst slack (which ranks
        gains while none admits an X0)."""
        from .offline import screen_candidate, with_gain
        if self.base is None or not self.regions:
            return -np.inf, -np.inf, None
        K = _lqr(self.base.ld.A, self.base.ld.B, q)
        if K is None:
            return -np.inf, -np.inf, None
        state = with_gain(self.base, K)
        best = (-np.inf, -np.inf)
        for a, omega in self.regions:
            value, info = screen_candidate(state, a, omega)
            best = max(best, (value, float(info.get("worst_slack_fraction", -np.inf))))
        screened.append({"configuration": self.label, "q": [float(v) for v in q], "score": float(best[0]),
                         "worst_slack_fraction": best[1]})
        self.best = max(self.best, best)
        return best[0], best[1], K


def _score_text(value):
    if not np.isfinite(value):
        return "no X0 admitted by the screening"
    return f"screening admits an X0 of about {math.exp(value):.3g} of X (geometric mean of half-widths)"


def _better(a, b):
    """Is the screening result ``(value, slack)`` ``a`` better than ``b``?"""
    if a[0] > b[0] + SEARCH_IMPROVEMENT:
        return True
    return a[0] == b[0] == -np.inf and a[1] > b[1] + SEARCH_IMPROVEMENT


def tune(plant, candidates=32, seed=0, progress=None, budget_s=None, finalists=TUNE_FINALISTS,
         taus=None, horizons=None, schemes=None, confirm=None):
    """Search a configuration for the largest certified X0 (module docstring).

    Parameters
    ----------
    plant : Plant
    candidates : int
        Weight candidates of the random phase on each refined configuration.
    taus, horizons : sequence, optional
        Sampling periods and horizons to try (default: the plant's own).
    schemes : sequence of str, optional
        Schemes to try (default: both, the plant's first).
    confirm : callable, optional
        ``confirm(design) -> reasons``: the certificate's rigorous claims on a finalist whose
        design passed (a list of the claims that did not pass, with why); a finalist with reasons
        counts as refused.  The command line passes the claim checks here, so that the block
        ``tune`` prints is one ``certify`` certifies.

    Returns
    -------
    dict
        ``Q`` (diagonal weights), ``K``, ``scheme``, ``tau``, ``N``, ``status`` and ``reasons`` of
        the final rigorous design, ``score`` (``(1/n) log`` of its certified start's volume over X's: the
        region's, else the box X0's; ``-inf`` without one), ``worst_slack_fraction`` of its margin table, ``design``, ``blocking``
        (:func:`blocking_rows` of a refused design), ``configurations`` (what each was found to
        admit, or why it could not be screened), ``screened`` and ``time_s``.
    """
    from .offline import design
    say = progress or (lambda text: None)
    t_start = time.perf_counter()
    rng = np.random.default_rng(seed)
    screened, results = [], []                    # results: (value, slack, q, K, config)

    def over_budget():
        return budget_s is not None and time.perf_counter() - t_start > budget_s

    configs = []
    for variant in configurations(plant, taus, horizons, schemes):
        if configs and over_budget():
            break
        say(f"tune: {_label(variant)}: screening regions")
        cfg = _Config(variant)
        configs.append(cfg)
        n = plant.n
        for q in candidate_weights(n, 0, rng)[:TUNE_PATTERNS]:
            if over_budget():
                break
            value, slack, K = cfg.score(q, screened)
            results.append((value, slack, tuple(np.round(q, 6)), K, cfg))
        say(f"tune: {cfg.label}: {_score_text(cfg.best[0])}" + (f" ({cfg.error})" if cfg.error else ""))
    ranked = sorted(configs, key=lambda c: c.best, reverse=True)
    for cfg in ranked[:TUNE_CONFIGS_REFINED]:
        for i, q in enumerate(candidate_weights(plant.n, candidates, rng)[TUNE_PATTERNS:]):
            if over_budget():
                break
            value, slack, K = cfg.score(q, screened)
            results.append((value, slack, tuple(np.round(q, 6)), K, cfg))
        own = [r for r in results if r[4] is cfg]
        if not own:
            continue
        best = max(own, key=lambda r: (r[0], r[1]))
        for step in TUNE_LOCAL_STEPS:                       # coordinate search on the log weights
            improved = True
            while improved and not over_budget():
                improved = False
                for i in range(plant.n):
                    for sign in (1.0, -1.0):
                        q = np.array(best[2], dtype=float)
                        q[i] = min(max(q[i] + sign * step, TUNE_LOG_WEIGHTS[0]), TUNE_LOG_WEIGHTS[1])
                        if tuple(np.round(q, 6)) == best[2]:
                            continue
                        value, slack, K = cfg.score(q, screened)
                        if _better((value, slack), best[:2]):
                            best = (value, slack, tuple(np.round(q, 6)), K, cfg)
                            results.append(best)
                            improved = True
                            say(f"tune: {cfg.label}: refined weights; {_score_text(value)}")
    results.sort(key=lambda r: (r[0], r[1]), reverse=True)
    out, tried = None, set()
    for value, slack, q, K, cfg in results:
        if len(tried) >= finalists:
            break
        if K is None or (q, cfg.label) in tried or (out is not None and over_budget()):
            continue
        tried.add((q, cfg.label))
        say(f"tune: rigorous design, {cfg.label}, log10 Q = {[round(float(v), 3) for v in q]}")
        d = design(_with_controller(cfg.plant, q, K), z_candidates=_previous_z(plant, out))
        status, reasons = d.status, list(d.reasons)
        if d.ok and confirm is not None:
            say(f"tune: the certificate's rigorous claims, {cfg.label}")
            failed = confirm(d)
            if failed:
                status, reasons = "refused", reasons + failed
        sc = _design_score(plant, d) if status == "ok" else -np.inf
        entry = {"Q": [float(f"{10.0 ** v:.6g}") for v in q], "K": np.asarray(K).tolist(), "scheme": cfg.plant.scheme,
                 "tau": cfg.plant.tau, "N": cfg.plant.N, "status": status, "reasons": reasons, "score": sc,
                 "worst_slack_fraction": worst_fraction(d.margins) if d.margins else -np.inf, "design": d}
        if out is None or (entry["status"] == "ok", entry["score"], entry["worst_slack_fraction"]) > (
                out["status"] == "ok", out["score"], out["worst_slack_fraction"]):
            out = entry
    summary = [{"configuration": c.label, "best_screen_score": float(c.best[0]),
                "worst_slack_fraction": float(c.best[1]), "error": c.error,
                "regions": 0 if not c.regions else len(c.regions)} for c in configs]
    if out is None:
        reasons = [f"{c.label}: {c.error}" for c in configs if c.error] or [
            "no gain could be screened (no admissible Z, or every LQR weight failed)"]
        return {"Q": None, "K": None, "scheme": plant.scheme, "tau": plant.tau, "N": plant.N, "status": "refused",
                "score": -np.inf, "worst_slack_fraction": -np.inf, "screened": screened, "configurations": summary,
                "reasons": reasons, "blocking": [], "time_s": time.perf_counter() - t_start}
    out["blocking"] = [] if out["status"] == "ok" else blocking_rows(out["design"])
    out["screened"] = screened
    out["configurations"] = summary
    out["time_s"] = time.perf_counter() - t_start
    return out


def _previous_z(plant, out):
    """Seeds of a finalist's Z search: the Z of the best design so far (``None``, the design's
    own choice, when the plant file gives Z — it is then used as given — or no design ran yet)."""
    if "Z" in plant.sets or out is None or out["design"].sets.get("Z") is None:
        return None
    from .zsearch import seed_half_widths
    Z = out["design"].sets["Z"]
    return [("previous finalist", seed_half_widths(Z.lower, Z.upper))]


def _design_score(plant, d):
    """A finalist's score: the certified start region's (:func:`.region.region_score`) when the
    design has one, else its box X0's; both ``(1/n) log(vol / vol X)``."""
    if d.sets.get("Z0") is not None:
        from .region import region_score
        return region_score(d.model, d.sets, plant.sets["X"])
    return _x0_score(plant, d.sets.get("X0"))


def _x0_score(plant, X0):
    from ..reach.model import set_box
    if X0 is None:
        return -np.inf
    lo, hi = set_box(plant.sets["X"], "sets.X")
    half = np.minimum(-np.asarray(X0.lower, dtype=float), np.asarray(X0.upper, dtype=float))
    xh = np.minimum(-np.asarray(lo), np.asarray(hi))
    return float(np.mean(np.log(np.maximum(half, 1e-300) / xh)))


def _with_controller(plant, q, K):
    Qm = sympy.diag(*[sympy.Rational(str(float(f"{10.0 ** v:.6g}"))) for v in q])
    Km = sympy.Matrix([[sympy.Rational(repr(float(v))) for v in row] for row in np.asarray(K)])
    return dataclasses.replace(plant, Q=Qm, R=sympy.eye(plant.m), K=Km)


#: The terms of a margin-table row, what each grows with, and how a factor ``c`` of that term
#: translates into a change of the plant file (an estimate for a first edit, not a certificate).
_TERMS = {
    "E_tilde": ("Ẽ_max", "E"),
    "sum_L_W_hat": ("Σ L_i Ŵ", "W"),
    "sum_KL_W_hat": ("Σ K L_i Ŵ", "W"),
    "terminal_tail": ("the terminal set's tail", "W"),
    "S": ("the tube's error set S", "W and E"),
    "K_S_E_tilde": ("K(S ⊕ Ẽ_max)", "W and E"),
}


def blocking_rows(d, count=3):
    """The rows of a refused design's margin table that block it, worst first: for each, the term
    that takes most of the margin, the factor ``c`` by which that term alone would have to shrink
    for the row to keep a non-negative slack (``None`` when the other terms alone use the margin),
    and a hint of what would have to change (``E`` scales ``Ẽ_max`` about linearly; the
    sampled-data mismatch ``W`` scales about as ``τ²`` for a short period, so ``τ ≤ τ·√c``).
    An estimate for the next edit — only a design decides."""
    rows = [r for r in (d.margins or []) if not r.get("slack_fraction", 0.0) >= 0.0]
    rows.sort(key=lambda r: r["slack_fraction"])
    out = []
    tau = float(d.plant.tau)
    for r in rows[:count]:
        if r.get("note"):
            out.append({"row": r["row"], "term": None, "factor": None, "hint": r["note"] + " (a smaller Z, "
                        "or a larger U, or an input that acts more uniformly over X)"})
            continue
        terms = {k: float(r.get(k, 0.0)) for k in _TERMS if k in r}
        key = max(terms, key=terms.get)
        other = sum(v for k, v in terms.items() if k != key)
        room = float(r["available"]) - other
        factor = room / terms[key] if terms[key] > 0 and room > 0 else None
        name, grows = _TERMS[key]
        if factor is None:
            hint = f"the terms other than {name} alone use the margin of {r['row']}: a larger Z in that row"
        elif grows == "E":
            hint = f"{name} would have to shrink by ×{factor:.3g}: E ≲ ×{factor:.3g} of the given E"
        elif grows == "W":
            hint = (f"{name} would have to shrink by ×{factor:.3g}: W ≲ ×{factor:.3g}, e.g. τ ≲ "
                    f"{tau * math.sqrt(factor):.3g} s (W ~ τ²)")
        else:
            hint = (f"{name} would have to shrink by ×{factor:.3g}: it grows with W (~ τ², τ ≲ "
                    f"{tau * math.sqrt(factor):.3g} s) and with E (E ≲ ×{factor:.3g})")
        out.append({"row": r["row"], "term": key, "factor": factor, "hint": hint})
    return out


def controller_block(plant, result):
    """A ``[controller]`` TOML block for the plant file, with what the design certified (X0, E,
    the Z it chose) or, for a refused one, its reasons and what blocks it, as comments."""
    if result.get("K") is None:
        return "# no gain found: " + "; ".join(result.get("reasons", []))
    n = plant.n
    Q = [[result["Q"][i] if i == j else 0 for j in range(n)] for i in range(n)]
    tau = result.get("tau", plant.tau)
    lines = ["[controller]", f'tau = "{tau}"', f"N = {result.get('N', plant.N)}",
             "Q = [" + ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in Q) + "]",
             "R = [" + ", ".join("[" + ", ".join("1" if i == j else "0" for j in range(plant.m)) + "]"
                                 for i in range(plant.m)) + "]",
             "K = [" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in result["K"]) + "]",
             f'constraints = "{plant.constraints}"', f'scheme = "{result.get("scheme", plant.scheme)}"',
             f"# design {result['status']}; worst normalized slack of the margin table "
             f"{result['worst_slack_fraction']:.4g}"]
    d = result.get("design")
    if d is not None and d.sets.get("Z") is not None:
        Z = d.sets["Z"]
        lines.append("# the Z the design chose ([sets]): Z = { lower = [" + ", ".join(repr(float(v)) for v in Z.lower)
                     + "], upper = [" + ", ".join(repr(float(v)) for v in Z.upper) + "] }")
    if d is not None and d.ok and d.sets.get("E") is not None:
        E = d.sets["E"]
        lines.append("# certified for the plant's E: half-widths [" + ", ".join(
            f"{max(-float(a), float(b)):.4g}" for a, b in zip(E.lower, E.upper)) + "]")
    score = (f" (geometric mean {np.exp(result['score']):.4g} of X's)" if np.isfinite(result["score"]) else "")
    if d is not None and d.sets.get("Z0") is not None:
        lines.append(f"# certified start region {{x in X : T(x) in Z0}}: Z0 with {len(d.sets['Z0'].b)} rows; "
                     f"volume-equivalent half-widths{score}")
        score = ""
    if d is not None and d.sets.get("X0") is not None:
        X0 = d.sets["X0"]
        lines.append("# certified X0 half-widths: [" + ", ".join(f"{float(v):.4g}" for v in X0.upper) + "]" + score)
    if result.get("status") != "ok":
        lines += [f"# refused: {r}" for r in result.get("reasons", [])]
        lines += [f"# blocking row {b['row']}: {b['hint']}" for b in result.get("blocking", [])]
    if result.get("time_s") is not None:
        lines.append(f"# tune took {result['time_s']:.0f} s over {len(result.get('configurations', []))} "
                     "configuration(s)")
    return "\n".join(lines)
