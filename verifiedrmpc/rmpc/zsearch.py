"""The choice of Z for the largest certified X0 (docs/method.md section 3.1).

The largest verified Z is not the best one: ``V_inner_global = V̲(Ω ⊕ E)`` shrinks as Ω grows
(the range of ``b`` grows), W and Ẽ_max grow with Ω, and all of it tightens the constraints the
initial states must meet.  What users want is a large certified X0, so a candidate Z (a
symmetric box, half-widths ``a``) is scored by a pluggable *score function*
``evaluate(a, omega) -> (score, info)``.  The design's (:func:`.offline.screen_candidate`) is the
X0 its design would certify: the log of the geometric mean of X0's half-widths relative to X's,
from a *screening* run of the design's later stages (sound sets with cheaper settings, the
terminal set not certified, X0 from the float optimization without its final verification),
subject to a minimum normalized slack of the margin table (:data:`~.tolerances.MIN_SLACK`:
margin beyond it buys nothing, below it the design would be fragile).  A candidate is
*admissible* when ``T⁻¹(Z) ⊆ X`` is verified (and, under continuous-time semantics,
``Ω ⊕ Δ ⊆ X`` with Δ a validated bound on the one-period displacement).

:func:`choose_z` scores *seeds* first — half-widths a caller already knows to be good (the plant
file's Z, the Z of a previous design) — then its own starts, and refines the best of them by a
coordinate search.  The candidate it returns scores at least as well as every seed it was
given (it replaces the incumbent only by a strictly better one).  A candidate whose checks raise
(a :class:`~verifiedrmpc.errors.VerifiedRMPCError`, e.g. a ``DomainError`` of ``sqrt`` or ``1/x``
met by an enclosure on a large box) is a *rejected* candidate (score ``-inf``, the reason in the
log), never an error of the search.  Everything here is a construction: the design verifies the
chosen Z and builds every set again with its final settings.
"""

import math

import numpy as np

from ..errors import VerifiedRMPCError
from ..reach.boxes import box_add
from .regions import displacement_bound, set_contains_box, verify_z, violation_text
from .tolerances import SCALE_BISECTIONS, SEARCH_IMPROVEMENT, Z_SEARCH_EVALUATIONS, Z_SEARCH_STEPS, Z_VERIFY_TOL

__all__ = ["ZSearch", "largest_uniform", "choose_z", "box_lists", "seed_half_widths", "best_region", "X0_OBJECTIVE",
           "REGION_FINALISTS"]

#: What the design's score function measures (recorded in the search info).
X0_OBJECTIVE = "log geometric mean of X0 / X half-widths (screening design)"


def box_lists(b):
    """``(lower, upper)`` of a Box as float lists."""
    return list(map(float, b.lower)), list(map(float, b.upper))


def _error_text(exc):
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"


def seed_half_widths(lower, upper):
    """Half-widths of the largest symmetric box inside the box ``[lower, upper]`` (the box itself
    when it is symmetric about 0): a seed of the search that is admissible whenever the box is."""
    return [min(-float(lo), float(hi)) for lo, hi in zip(lower, upper)]


class ZSearch:
    """Admissibility and scores of candidate Z boxes (symmetric half-widths ``a``).

    ``evaluate(a, omega)`` is the score function (module docstring): it returns
    ``(score, info)`` for an admissible candidate (``-inf`` when the candidate fails; ``info`` may
    carry ``reason`` and ``worst_slack_fraction``, the tie-break among candidates without a finite
    score).  ``objective`` names what it measures.  Scores are cached by ``a``; ``log`` lists every
    candidate scored, ``last_reason`` the reason of the last one rejected."""

    def __init__(self, model, X_spec, search, delta, semantics, closed_form, evaluate, objective=X0_OBJECTIVE):
        self.model = model
        self.closed_form = closed_form
        self.X_spec, self.search, self.delta = X_spec, search, delta
        self.semantics = semantics
        self.evaluate = evaluate
        self.objective = objective
        self.evaluations = 0
        self.cache = {}
        self.log = []
        self.last_reason = None
        self.screened = 0                   # candidates whose score function returned (did not raise)

    def admit(self, a):
        """``(omega or None, why)``: Ω's hull when the candidate is admissible (``why`` None), else
        why not; a check that raises makes the candidate inadmissible with that error as the reason."""
        Z = ([-v for v in a], list(a))
        try:
            res = verify_z(self.model, Z, self.search, self.X_spec, closed_form=self.closed_form, tol=Z_VERIFY_TOL)
        except VerifiedRMPCError as exc:
            return None, f"T^-1(Z) ⊆ X not established ({_error_text(exc)})"
        if res["status"] != "pass":
            return None, res["detail"]
        omega = res["omega"]
        if self.semantics == "continuous":
            try:
                # Δ from all of X when the design has it, else from this Ω (a tighter bound of the
                # same displacement, since Ω ⊆ X)
                delta = self.delta if self.delta is not None else displacement_bound(self.model, *box_lists(omega))
            except VerifiedRMPCError as exc:
                return None, f"the one-period displacement from Ω not bounded ({_error_text(exc)})"
            lo, hi = box_add(*box_lists(omega), *delta)
            status, worst = set_contains_box(self.X_spec, lo, hi)
            if status != "pass":
                reach = ", ".join(f"x{i + 1}: [{lo_i:.3g}, {hi_i:.3g}]" for i, (lo_i, hi_i) in enumerate(zip(*delta)))
                return None, (f"under continuous-time constraints Ω ⊕ Δ must lie in X, and it leaves X "
                              f"({violation_text(self.X_spec, worst)}); Δ, the one-period displacement under every "
                              f"input of U, is {reach} (a shorter τ, a smaller U, or constraints = \"sampled\" leave "
                              "more room)")
        return omega, None

    def feasible(self, a):
        """``(ok, omega)``: T⁻¹(Z) ⊆ X verified (and Ω ⊕ Δ ⊆ X under continuous semantics)."""
        omega, why = self.admit(a)
        return why is None, omega

    def why_not(self, a):
        """Why the candidate ``a`` is not admissible, as text (``None`` when it is)."""
        return self.admit(a)[1]

    def score(self, a, source=None):
        """``(score, info)`` of the candidate (``-inf`` if inadmissible, failed or raising);
        ``source`` labels a seed in the log."""
        key = tuple(round(v, 12) for v in a)
        if key in self.cache:
            out = self.cache[key]
            if source is not None:
                self.log.append(self._entry(a, out, source, cached=True))
            return out
        self.evaluations += 1
        if not all(math.isfinite(v) and v > 0 for v in a):
            out = (-np.inf, {"reason": "not a box: every half-width must be positive and finite"})
        else:
            omega, why = self.admit(a)
            if why is not None:
                out = (-np.inf, {"reason": f"not admissible: {why}"})
            else:
                try:
                    value, info = self.evaluate(list(a), omega)
                    self.screened += 1
                    out = (float(value), dict(info))
                except VerifiedRMPCError as exc:
                    out = (-np.inf, {"reason": f"its checks raised {_error_text(exc)}"})
        if not np.isfinite(out[0]) and out[1].get("reason"):
            self.last_reason = out[1]["reason"]
        self.cache[key] = out
        self.log.append(self._entry(a, out, source))
        return out

    @staticmethod
    def _entry(a, out, source, cached=False):
        entry = {"half_widths": [float(v) for v in a], "score": float(out[0]),
                 **{k: v for k, v in out[1].items() if k in ("reason", "worst_slack_fraction")}}
        if source is not None:
            entry["seed"] = source
        if cached:
            entry["cached"] = True
        return entry


def largest_uniform(search, shape):
    """Largest α with ``α · shape`` admissible (bisection on α; shape > 0)."""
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


def _key(scored):
    """``(score, worst slack)``: candidates without a finite score are ranked by their margin table."""
    value, info = scored
    return float(value), float(info.get("worst_slack_fraction", -np.inf))


def _better(a, b, margin=SEARCH_IMPROVEMENT):
    """Is the key ``a`` better than ``b`` by more than ``margin`` (a larger score; without a
    finite score on both, a larger slack)?"""
    if np.isfinite(a[0]) or np.isfinite(b[0]):
        return a[0] > b[0] + margin
    return a[1] > b[1] + margin


def _seed_list(seeds, n):
    """``[(label, half-widths)]`` from ``(label, half-widths)`` pairs or bare half-widths."""
    out = []
    for i, seed in enumerate(seeds or ()):
        if isinstance(seed, tuple) and len(seed) == 2 and isinstance(seed[0], str):
            label, a = seed
        else:
            label, a = f"seed {i + 1}", seed
        try:
            a = [float(v) for v in a]
        except (TypeError, ValueError):
            a = None
        out.append((label, a if a is not None and len(a) == n else None))
    return out


def choose_z(search, a_full, progress=None, seeds=()):
    """The best-scoring Z (module docstring): ``(half-widths or None, info)``.

    The seeds (``(label, half-widths)`` pairs, or bare half-widths) are scored first, in order,
    the best of them the incumbent; then the search's own starts, the largest admissible multiple
    of ``a_full`` and half of it, each replacing the incumbent only when strictly better; then a
    coordinate search over per-axis half-widths from the incumbent.  ``None`` when no candidate at
    all is admissible and screened (``info["reason"]`` says why, with the last candidate's reason)."""
    n = len(a_full)
    best, current, start = None, None, None
    seed_info = []
    for label, a in _seed_list(seeds, n):
        if a is None:
            seed_info.append({"source": label, "half_widths": None, "score": -np.inf,
                              "reason": f"not {n} half-widths"})
            search.last_reason = f"seed {label}: not {n} half-widths"
            continue
        scored = search.score(a, source=label)
        seed_info.append({"source": label, "half_widths": [float(v) for v in a], "score": float(scored[0]),
                          **{k: v for k, v in scored[1].items() if k in ("reason", "worst_slack_fraction")}})
        value = _key(scored)
        if best is None or _better(value, best, margin=0.0):
            best, current, start = value, list(a), label
    alpha = largest_uniform(search, a_full)
    if alpha > 0:
        for label, a in (("uniform", [alpha * v for v in a_full]), ("half uniform", [0.5 * alpha * v for v in a_full])):
            value = _key(search.score(a))
            if best is None or _better(value, best):
                best, current, start = value, a, label
    elif not seed_info:
        tiny = [v * 0.5 ** SCALE_BISECTIONS for v in a_full]
        why = search.why_not(tiny)
        return None, {"reason": "no admissible box Z was found" + (f": {why}" if why else
                                                                  " (no box Z with T^-1(Z) inside X was verified)"),
                      "uniform_alpha": alpha, "seeds": seed_info, "candidates": search.log}
    improved = current is not None
    while improved and search.evaluations < Z_SEARCH_EVALUATIONS:
        improved = False
        for i in range(len(current)):
            for step in Z_SEARCH_STEPS:
                trial = list(current)
                trial[i] = current[i] * step
                value = _key(search.score(trial))
                if progress is not None:
                    progress(search.evaluations)
                if _better(value, best):
                    best, current = value, trial
                    improved = True
                if search.evaluations >= Z_SEARCH_EVALUATIONS:
                    break
            if search.evaluations >= Z_SEARCH_EVALUATIONS:
                break
    info = {"objective": search.objective, "evaluations": search.evaluations, "uniform_alpha": alpha,
            "seeds": seed_info, "candidates": search.log}
    if current is None or search.screened == 0:
        # no candidate was admissible and screened: refuse with the reason of the last one
        why = search.last_reason or (search.why_not([v * 0.5 ** SCALE_BISECTIONS for v in a_full])
                                     if alpha <= 0 else None)
        info["reason"] = ("the Z search found no candidate Z that is admissible and could be screened"
                          + (f"; the last reason: {why}" if why else ""))
        return None, info
    info.update({"score": best[0], "worst_slack_fraction": best[1], "start": start})
    if not np.isfinite(best[0]):
        # the design still runs on the best candidate, so that its refusal shows why
        info["note"] = "no candidate Z gave a screening design with a finite score and the minimum slack"
    return current, info


#: seeds the search's choice is compared with by the certified region (each costs one design)
REGION_FINALISTS = 2


def best_region(d, plant, redesign):
    """The searched design against the designs of its best seeds, by the certified region.

    The Z search screens candidates by the box X0 their float screening admits
    (:func:`.offline.screen_candidate`); under the tube scheme the certificate's start is the region
    ``{x ∈ X : T(x) ∈ Z0}``, which does not grow with the box (a wider Z can give a smaller box
    and a larger region), and the search's admission of a candidate (``Ω ⊕ Δ ⊆ X``, a sufficient
    condition) can reject a seed whose full design passes (its one-period tube from Ω lies in X).
    So when Z was searched, the seeds (the plant file's Z, the caller's candidates; at most
    :data:`REGION_FINALISTS`, best screened first, rejected ones last) are designed too (``redesign(half_widths)``, a full design with that Z), and the design
    whose certified region has the largest volume of Z0 (in z, from its exact vertices) is
    returned — a design that passes beats one refused, ties keep the searched one.  Every
    design compared is a full, verified design: the comparison only chooses.
    ``info["z_search"]["region_comparison"]`` lists the volumes."""
    zinfo = d.info.get("z_search")
    if plant.scheme != "tube" or not isinstance(zinfo, dict) or "X0" in plant.sets:
        return d
    chosen = [float(v) for v in d.sets["Z"].upper] if d.sets.get("Z") is not None else None
    seeds = sorted((s for s in zinfo.get("seeds", ()) if s.get("half_widths") and s["half_widths"] != chosen),
                   key=lambda s: -s.get("score", -np.inf))[:REGION_FINALISTS]
    if not seeds:
        return d

    def volume(x):
        return x.info.get("region_volume_z", 0.0) if x.ok else -1.0
    table = [{"source": "search", "half_widths": chosen, "status": d.status, "volume_z": volume(d)}]
    best = d
    for s in seeds:
        alt = redesign(s["half_widths"])
        table.append({"source": s["source"], "half_widths": s["half_widths"], "status": alt.status,
                      "volume_z": volume(alt)})
        if volume(alt) > volume(best):
            best = alt
    choice = table[[t["volume_z"] for t in table].index(volume(best))]["source"]
    best.info["z_search"] = dict(zinfo, region_comparison=table, region_choice=choice)
    if best is not d:
        best.info["z_source"] = f"computed (seeded): the seed '{choice}', by the certified region"
    return best
