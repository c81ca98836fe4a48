"""Adversarial campaigns: many independent closed-loop runs, summarized into the campaign statistics.

A campaign is ``runs`` closed-loop runs of ``steps`` steps each.  Run ``i`` uses the noise
strategy ``STRATEGIES[i mod 5]`` (``adversarial`` included) and an initial state of kind
``KINDS[i mod 4]`` (a corner of X0, a point on a face, an interior point, a certified start of the
design's region 𝒳0 — a vertex of Z0 mapped back or a random point of it); since 5 and 4 are
coprime, every 20 consecutive runs cover every (strategy, kind) pair.  Its seeds come from
``np.random.SeedSequence(seed).spawn``: run ``i`` depends only on ``(seed, i)``, not on the
number of runs, the worker count or the order in which runs finish.

Each run is summarized by :func:`run_one` (a pure function of its spec and the design): counts
of QP solves, rejected plans, fallbacks, and of the violations found by the empirical checks of
:mod:`verifiedrmpc.sim.analysis` (Lemma 3, nesting, recursive feasibility, constraints,
stability), with the first witness of each violated claim — the run's seeds, strategy, initial
state and step, enough for anyone to replay the run (:func:`replay_run`) and re-check it.
Sampling refutes a claim, it never proves one: a campaign without violations is evidence, not a
proof.

This module plans the runs, runs and summarizes one, and gathers the summaries into the
statistics; :mod:`verifiedrmpc.sim.executors` runs them in parallel processes, in-process
(``workers=1``), or on a Dask cluster (``scheduler=``).  Every executor runs on the design
rebuilt from its JSON form (once per worker process, per Dask worker thread, or once
in-process), the design a certificate records; a fresh controller is built for every run, so
no solver state crosses from one run to the next.  Results are sorted by run index and the
statistics hold no timing, so they are identical wherever the runs went.  An interrupt or a
failed run cancels the pending runs and raises (:class:`CampaignInterrupted`,
:class:`CampaignError`): partial statistics are never returned as if complete.
"""

import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import CampaignError, CampaignInterrupted
from . import analysis, executors
from .noise import STRATEGIES
from .simulate import initial_state, run_closed_loop

__all__ = [
    "warm_compiled_paths",
    "KINDS",
    "CLAIMS",
    "STATISTICS_KEYS",
    "CampaignError",
    "CampaignInterrupted",
    "RunSpec",
    "CampaignResult",
    "plan_runs",
    "run_one",
    "summarize_run",
    "replay_run",
    "run_campaign",
]

#: Kinds of initial states, cycled over the runs (see :func:`~verifiedrmpc.sim.initial_state`).
KINDS = ("corner", "face", "interior", "region")

#: The empirical claims a campaign checks, in the order of the certificate.
CLAIMS = ("lemma3", "nesting", "recursive_feasibility", "constraints", "stability")

#: Keys of :attr:`CampaignResult.statistics` (the certificate's ``campaign`` block); none of them
#: depends on timing, the worker count or where the runs executed.
STATISTICS_KEYS = (
    "runs", "steps", "seed", "strategies", "runs_by_strategy", "x0_kinds", "controller_options",
    "completed_steps", "qp_solves", "infeasible", "fallbacks", "state_violations",
    "input_violations", "lemma3_violations", "nesting_violations",
    "recursive_feasibility_violations", "stability_violations", "stability_entry_steps", "checked",
)

@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: ``index``, noise ``strategy``, initial-state kind ``x0_kind``,
    ``seed`` (the noise and disturbance stream of :func:`run_closed_loop`), ``x0_seed`` (the
    stream that draws the initial state) and ``steps``."""

    index: int
    strategy: str
    x0_kind: str
    seed: int
    x0_seed: int
    steps: int

    def to_json(self):
        return asdict(self)


@dataclass
class CampaignResult:
    """What :func:`run_campaign` returns.

    ``statistics``: the keys of :data:`STATISTICS_KEYS` (deterministic: identical for the same
    design, runs, steps, seed and options, whatever ran them); ``witnesses``: per claim of
    :data:`CLAIMS`, the first witness over the runs in index order, or ``None``;
    ``summaries``: the per-run summaries of :func:`run_one`, sorted by index (their ``timing``
    entry aside, deterministic too); ``timing``: ``wall_s``, ``steps_per_s`` (completed steps
    per second of wall time, start-up included), ``cpu_s`` and ``steps_per_cpu_s`` (the runs'
    CPU time: throughput per core, independent of other load), step-time quantiles, worker
    count and where the runs executed (machine-dependent).
    """

    statistics: dict
    witnesses: dict
    summaries: list
    timing: dict = field(default_factory=dict)

    def __getitem__(self, key):
        """``result[key]`` reads a statistic (``result["qp_solves"]``)."""
        return self.statistics[key]

    def deterministic(self):
        """Everything that must not depend on where or how fast the runs executed."""
        return {"statistics": self.statistics, "witnesses": self.witnesses,
                "summaries": [{k: v for k, v in s.items() if k != "timing"} for s in self.summaries]}

    def to_json(self, summaries=False):
        """The certificate's ``campaign`` block: the statistics, ``witnesses`` and ``timing``
        (and the per-run ``summaries`` when asked)."""
        out = dict(self.statistics, witnesses=self.witnesses, timing=self.timing)
        if summaries:
            out["summaries"] = self.summaries
        return out


# ----------------------------------------------------------------------------- planning
def _check_count(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {value}")
    return int(value)


def plan_runs(runs, steps, seed):
    """The deterministic list of :class:`RunSpec` of a campaign (module docstring).

    Run ``i``'s two seeds are the first two 32-bit words of the ``i``-th child of
    ``SeedSequence(seed)``: they depend on ``(seed, i)`` only, so a longer campaign with the same
    seed repeats the runs of a shorter one.
    """
    runs = _check_count("runs", runs, 1)
    steps = _check_count("steps", steps, 1)
    seed = _check_count("seed", seed, 0)
    children = np.random.SeedSequence(seed).spawn(runs)
    specs = []
    for i, child in enumerate(children):
        noise_seed, x0_seed = (int(v) for v in child.generate_state(2))
        specs.append(RunSpec(index=i, strategy=STRATEGIES[i % len(STRATEGIES)], x0_kind=KINDS[i % len(KINDS)],
                             seed=noise_seed, x0_seed=x0_seed, steps=steps))
    return specs


# ----------------------------------------------------------------------------- one run
def _quantile(values, q):
    return float(np.quantile(np.asarray(values, dtype=float), q)) if len(values) else None


def summarize_run(spec, rec, design, controller_options=None):
    """The compact, JSON-ready summary of one run's record (see :func:`run_one`)."""
    from ..rmpc.serialize import jsonable
    checks = {
        "lemma3": analysis.lemma3(rec, design),
        "nesting": analysis.nesting(rec, design),
        "recursive_feasibility": analysis.recursive_feasibility(rec, design),
        "constraints": analysis.constraints(rec, design),
        "stability": analysis.stability(rec, design),
    }
    x0 = [float(v) for v in rec["x"][0]]
    options = dict(controller_options or {})
    witnesses = {}
    for claim in CLAIMS:
        result = checks[claim]
        if result["violations"] and result["first"] is not None:
            # everything needed to replay the run and re-check the claim at that step
            witnesses[claim] = jsonable(dict(result["first"], claim=claim, run=spec.index, strategy=spec.strategy,
                                             seed=spec.seed, x0=x0, steps=spec.steps,
                                             controller_options=options))
    stab = checks["stability"]
    step_times = rec["step_time_s"]
    return jsonable({
        "index": spec.index, "strategy": spec.strategy, "x0_kind": spec.x0_kind, "seed": spec.seed,
        "x0_seed": spec.x0_seed, "x0": x0, "steps": spec.steps, "controller_options": options,
        "completed_steps": int(rec["completed_steps"]),
        "qp_solves": sum(1 for s in rec["qp_status"] if s != "not_run"),
        "infeasible": checks["recursive_feasibility"]["qp_infeasible_or_rejected"],
        "fallbacks": checks["recursive_feasibility"]["fallbacks"],
        "state_violations": checks["constraints"]["state_violations"],
        "input_violations": checks["constraints"]["input_violations"],
        "lemma3_violations": checks["lemma3"]["violations"],
        "nesting_violations": checks["nesting"]["violations"],
        "nesting_by_kind": checks["nesting"]["by_kind"],
        "recursive_feasibility_violations": checks["recursive_feasibility"]["violations"],
        "stability_violations": stab["violations"],
        "stability_entry_step": stab["entry_step"],
        "stability_entered_and_left": stab["entered_and_left"],
        "checked": {claim: checks[claim]["checked"] for claim in CLAIMS},
        "witnesses": witnesses,
        "timing": {"median_step_s": _quantile(step_times, 0.5), "p99_step_s": _quantile(step_times, 0.99),
                   "step_time_s_total": float(sum(step_times))},
    })


def run_one(spec, design, controller_options=None):
    """Run one campaign run and summarize it; a pure function of ``spec``, ``design`` and the
    controller options (the ``timing`` entry of the summary aside).

    Parameters
    ----------
    spec : RunSpec
    design : Design
        An ``ok`` offline design.
    controller_options : dict, optional
        Keyword arguments of :class:`~verifiedrmpc.rmpc.Controller` (e.g. ``{"nesting": False}``
        to show that the nesting check catches a controller without it).

    Returns
    -------
    dict
        JSON-ready: ``index, strategy, x0_kind, seed, x0_seed, x0, steps, controller_options,
        completed_steps, qp_solves, infeasible`` (steps whose QP plan was infeasible, inaccurate
        or rejected by the rigorous check), ``fallbacks, state_violations, input_violations,
        lemma3_violations, nesting_violations, nesting_by_kind,
        recursive_feasibility_violations, stability_violations, stability_entry_step``
        (``None`` if z never entered C_p's projection to stay), ``stability_entered_and_left``,
        ``checked`` (per claim, the number of checks made), ``witnesses`` (per violated claim,
        its first witness with the run's seed, strategy, x0 and steps) and ``timing``
        (``median_step_s``, ``p99_step_s``, ``step_time_s_total``, and ``run_s`` / ``cpu_s``, the
        wall and CPU time of the run with its checks; machine-dependent).
    """
    from ..rmpc import Controller
    cpu0, wall0 = time.process_time(), time.perf_counter()
    x0 = initial_state(design, np.random.default_rng(spec.x0_seed), spec.x0_kind)
    controller = Controller(design, **dict(controller_options or {}))
    rec = run_closed_loop(design, controller, spec.steps, spec.strategy, spec.seed, x0=x0)
    summary = summarize_run(spec, rec, design, controller_options)
    summary["timing"].update(run_s=time.perf_counter() - wall0, cpu_s=time.process_time() - cpu0)
    return summary


def replay_run(witness, design):
    """Replay the run a witness (or a run summary) names and return its record, for re-checking:
    the same ``seed``, ``strategy``, ``x0``, ``steps`` and ``controller_options`` give the same
    trajectory (runs are deterministic)."""
    from ..rmpc import Controller
    controller = Controller(design, **dict(witness.get("controller_options") or {}))
    return run_closed_loop(design, controller, int(witness["steps"]), witness["strategy"], int(witness["seed"]),
                           x0=np.asarray(witness["x0"], dtype=float))


# ----------------------------------------------------------------------------- the campaign
def _statistics(specs, summaries, steps, seed, options):
    def total(key):
        return int(sum(s[key] for s in summaries))
    used = [s for s in STRATEGIES if any(spec.strategy == s for spec in specs)]
    return {
        "runs": len(specs), "steps": steps, "seed": seed, "strategies": used,
        "runs_by_strategy": {s: sum(1 for spec in specs if spec.strategy == s) for s in used},
        "x0_kinds": [k for k in KINDS if any(spec.x0_kind == k for spec in specs)],
        "controller_options": dict(options),
        "completed_steps": total("completed_steps"), "qp_solves": total("qp_solves"),
        "infeasible": total("infeasible"), "fallbacks": total("fallbacks"),
        "state_violations": total("state_violations"), "input_violations": total("input_violations"),
        "lemma3_violations": total("lemma3_violations"), "nesting_violations": total("nesting_violations"),
        "recursive_feasibility_violations": total("recursive_feasibility_violations"),
        "stability_violations": total("stability_violations"),
        "stability_entry_steps": [s["stability_entry_step"] for s in summaries],
        "checked": {claim: int(sum(s["checked"][claim] for s in summaries)) for claim in CLAIMS},
    }


def _first_witnesses(summaries):
    return {claim: next((s["witnesses"][claim] for s in summaries if claim in s["witnesses"]), None)
            for claim in CLAIMS}


def _timing(summaries, wall, workers, where):
    steps = sum(s["completed_steps"] for s in summaries)
    medians = [s["timing"]["median_step_s"] for s in summaries if s["timing"]["median_step_s"] is not None]
    p99s = [s["timing"]["p99_step_s"] for s in summaries if s["timing"]["p99_step_s"] is not None]
    cpu = sum(s["timing"].get("cpu_s", 0.0) for s in summaries)
    return {"wall_s": wall, "steps_per_s": steps / wall if wall > 0 else math.inf,
            "cpu_s": cpu, "steps_per_cpu_s": steps / cpu if cpu > 0 else None,
            "step_median_s": float(np.median(medians)) if medians else None,
            "step_p99_s_worst_run": max(p99s) if p99s else None,
            "workers": workers, "executed": where}


def warm_compiled_paths(design, say=False):
    """Run two controller steps in this process before workers start, so that every compiled
    function the online step uses is compiled once and written to Numba's disk cache: the
    workers then load it instead of each compiling it (on the first run after an installation,
    about 15 s).  ``say`` prints ``compiling … (first run only)`` on stderr when the cache is cold."""
    from ..intervals import kernel
    from ..rmpc import Controller
    if not kernel.ENABLED:
        return
    if say and not kernel.cache_is_warm():
        print("  compiling the online step's code (first run only)", file=sys.stderr, flush=True)
    X0 = design.sets.get("X0")
    x = np.zeros(design.model.n) if X0 is None else 0.5 * (np.asarray(X0.lower) + np.asarray(X0.upper))
    ctrl = Controller(design)
    ctrl.step(x)
    ctrl.step(x)


def run_campaign(design, runs=100, steps=100, seed=0, workers=None, scheduler=None, progress=True,
                 controller_options=None, _run=run_one):
    """Run a campaign (module docstring) and return its :class:`CampaignResult`.

    Parameters
    ----------
    design : Design
        An ``ok`` offline design.
    runs, steps : int
        ``runs`` closed-loop runs of ``steps`` steps each (at least 1).
    seed : int
        Non-negative; the campaign is a function of it (see :func:`plan_runs`).
    workers : int, optional
        Worker processes (default ``os.cpu_count()``, at most ``runs``); each rebuilds the
        design once from its JSON form.  ``1`` runs in this process (no pool), on the design
        rebuilt the same way.  Ignored with ``scheduler``.  Worker processes start by
        ``forkserver`` and import the main module: a script must call this under
        ``if __name__ == "__main__":``.
    scheduler : str or dask.distributed.Client, optional
        Run on a Dask cluster instead: a scheduler address (``"tcp://host:port"``; the client is
        closed afterwards) or a client (left open).  Needs the ``[dask]`` extra.  The design is
        scattered to every worker once and rebuilt once per worker thread.
    progress : bool
        A tqdm progress bar (runs done) on stderr.
    controller_options : dict, optional
        Keyword arguments of :class:`~verifiedrmpc.rmpc.Controller` for every run (recorded in
        the statistics); must be picklable.
    _run : callable
        ``_run(spec, design, controller_options) -> summary``, a module-level function (it is
        pickled by reference); a testing hook for injected faults.

    Returns
    -------
    CampaignResult
        Statistics identical for the same arguments whatever the worker count or cluster;
        ``timing`` holds ``wall_s`` and ``steps_per_s`` (completed steps per second of wall time).

    Raises
    ------
    CampaignInterrupted
        On Ctrl-C (or a run raising KeyboardInterrupt): pending runs cancelled, workers stopped.
    CampaignError
        When a run raises, a worker process dies or the cluster fails; also without dask
        installed when ``scheduler`` is given.  No partial statistics are returned.
    """
    from tqdm import tqdm
    if not design.ok:
        raise CampaignError(f"the design of {design.plant.name} is refused: no campaign without a controller: "
                            + "; ".join(design.reasons))
    specs = plan_runs(runs, steps, seed)
    options = dict(controller_options or {})
    if scheduler is None:
        workers = (os.cpu_count() or 1) if workers is None else _check_count("workers", workers, 1)
        workers = min(workers, len(specs))
        where = "in-process" if workers == 1 else f"{workers} processes"
    else:
        where = f"dask {scheduler}" if isinstance(scheduler, str) else "dask client"
        workers = None
    if workers != 1:
        warm_compiled_paths(design, progress)
    results = {}
    t0 = time.perf_counter()
    bar = tqdm(total=len(specs), desc="campaign", unit="run", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)
    try:
        if scheduler is not None:
            executors.run_on_dask(specs, design, options, _run, bar, results, scheduler)
        elif workers == 1:
            executors.run_in_process(specs, design, options, _run, bar, results)
        else:
            executors.run_in_pool(specs, design, options, _run, bar, results, workers)
    except KeyboardInterrupt as exc:
        raise CampaignInterrupted(f"campaign interrupted after {len(results)} of {len(specs)} runs: the pending "
                                  "runs were cancelled and no statistics are returned",
                                  completed_runs=executors.in_index_order(results)) from exc
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    if sorted(results) != list(range(len(specs))):      # never report an incomplete campaign
        missing = sorted(set(range(len(specs))) - set(results))
        raise CampaignError(f"campaign incomplete: runs {missing[:10]} have no result",
                            completed_runs=executors.in_index_order(results))
    summaries = executors.in_index_order(results)
    return CampaignResult(statistics=_statistics(specs, summaries, specs[0].steps, int(seed), options),
                          witnesses=_first_witnesses(summaries), summaries=summaries,
                          timing=_timing(summaries, wall, workers, where))
