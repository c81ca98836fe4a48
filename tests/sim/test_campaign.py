"""Campaigns: deterministic plans, identical statistics on 1 and 2 processes and on a Dask
LocalCluster, interrupts and crashed workers raising with nothing returned, and broken
controllers (nesting disabled, shrunk reach sets) showing up as violations whose witnesses replay."""

import json
import multiprocessing
import os
import signal
import sys
import threading
import time

import numpy as np
import pytest

from tests.conftest import design_of
from verifiedrmpc.sim import STRATEGIES, analysis
from verifiedrmpc.sim.campaign import (CLAIMS, KINDS, STATISTICS_KEYS, CampaignError, CampaignInterrupted,
                                       plan_runs, replay_run, run_campaign, run_one)

#: The small campaign of these tests (6 runs x 8 steps: every strategy, every kind of x0).
RUNS, STEPS, SEED = 6, 8, 3

#: The keys the certificate's ``campaign`` block must hold.
CERTIFICATE_KEYS = ("runs", "steps", "strategies", "qp_solves", "infeasible", "fallbacks", "state_violations",
                    "input_violations", "lemma3_violations", "nesting_violations")

_COUNTED = ("completed_steps", "qp_solves", "infeasible", "fallbacks", "state_violations", "input_violations",
            "lemma3_violations", "nesting_violations", "recursive_feasibility_violations", "stability_violations")


@pytest.fixture(scope="module")
def manipulator():
    return design_of("manipulator-paper-scheme")


@pytest.fixture(scope="module")
def in_process(manipulator):
    return run_campaign(manipulator, runs=RUNS, steps=STEPS, seed=SEED, workers=1, progress=False)


@pytest.fixture(scope="module")
def two_processes(manipulator):
    return run_campaign(manipulator, runs=RUNS, steps=STEPS, seed=SEED, workers=2, progress=False)


# ----------------------------------------------------------------------------- injected faults
# Module-level so that worker processes can import them (they are pickled by reference).
def _interrupting_run(spec, design, options):
    if spec.index == 1:
        raise KeyboardInterrupt
    return run_one(spec, design, options)


def _raising_run(spec, design, options):
    if spec.index == 2:
        raise ValueError("injected fault in run 2")
    return run_one(spec, design, options)


def _crashing_run(spec, design, options):
    if spec.index == 1:
        os._exit(3)                     # the worker process dies without a word
    return run_one(spec, design, options)


def _sleeping_run(spec, design, options):
    time.sleep(60)
    return run_one(spec, design, options)


@pytest.fixture
def no_workers_left():
    """After the test: no child process started during it is still alive (a Dask cluster's
    workers, started before, may be)."""
    before = set(multiprocessing.active_children())
    yield
    assert set(multiprocessing.active_children()) <= before


# ----------------------------------------------------------------------------- planning
def test_plan_is_deterministic_and_covers_every_strategy_and_kind():
    runs = len(STRATEGIES) * len(KINDS)          # coprime counts: every pair within these runs
    plan = plan_runs(runs, 4, 11)
    assert plan == plan_runs(runs, 4, 11)
    assert {(s.strategy, s.x0_kind) for s in plan} == {(a, b) for a in STRATEGIES for b in KINDS}
    assert [s.index for s in plan] == list(range(runs)) and all(s.steps == 4 for s in plan)
    # run i depends on (seed, i) only: a shorter campaign repeats the first runs of a longer one
    assert plan_runs(4, 4, 11) == plan[:4]
    seeds = [(s.seed, s.x0_seed) for s in plan]
    assert len(set(seeds)) == runs
    assert seeds != [(s.seed, s.x0_seed) for s in plan_runs(15, 4, 12)]
    assert json.loads(json.dumps(plan[3].to_json())) == plan[3].to_json()


@pytest.mark.parametrize("args, match", [((0, 5, 0), "runs: expected an integer >= 1, got 0"),
                                         ((3, 0, 0), "steps: expected an integer >= 1, got 0"),
                                         ((3, 5, -1), "seed: expected an integer >= 0, got -1"),
                                         ((2.5, 5, 0), "runs: expected an integer >= 1, got 2.5")])
def test_plan_rejects_bad_counts(args, match):
    with pytest.raises(ValueError, match=match):
        plan_runs(*args)


# ----------------------------------------------------------------------------- determinism
def test_statistics_keys_and_totals(in_process):
    stats = in_process.statistics
    assert set(CERTIFICATE_KEYS) <= set(stats) and set(stats) == set(STATISTICS_KEYS)
    assert stats["runs"] == RUNS and stats["steps"] == STEPS and stats["strategies"] == list(STRATEGIES)
    summaries = in_process.summaries
    assert [s["index"] for s in summaries] == list(range(RUNS))
    for key in _COUNTED:
        assert stats[key] == sum(s[key] for s in summaries), key
    assert stats["stability_entry_steps"] == [s["stability_entry_step"] for s in summaries]
    # the sound controller on the manipulator: every step verified, no claim refuted
    assert stats["completed_steps"] == RUNS * STEPS
    assert stats["qp_solves"] + stats["fallbacks"] >= RUNS * STEPS - stats["infeasible"]
    for key in ("lemma3_violations", "nesting_violations", "recursive_feasibility_violations",
                "state_violations", "input_violations"):
        assert stats[key] == 0, key
    assert all(stats["checked"][claim] > 0 for claim in CLAIMS)
    # no safety claim is refuted; a run this short may not reach the terminal set yet, so the
    # stability witness is there exactly when a run did not enter it
    safety = [c for c in CLAIMS if c != "stability"]
    assert {c: in_process.witnesses[c] for c in safety} == {c: None for c in safety}
    assert (in_process.witnesses["stability"] is None) == (stats["stability_violations"] == 0)
    assert in_process["qp_solves"] == stats["qp_solves"]
    # JSON-ready, floats read back to the same doubles
    block = in_process.to_json(summaries=True)
    assert json.loads(json.dumps(block)) == block
    assert block["timing"]["steps_per_s"] > 0 and block["timing"]["workers"] == 1


def test_same_results_on_one_and_two_processes(in_process, two_processes):
    assert two_processes.timing["workers"] == 2
    assert in_process.deterministic() == two_processes.deterministic()


def test_a_summary_is_a_pure_function_of_its_spec(manipulator, in_process):
    spec = plan_runs(RUNS, STEPS, SEED)[4]
    again = run_one(spec, manipulator)
    again.pop("timing")
    expected = dict(in_process.summaries[4])
    expected.pop("timing")
    assert again == expected
    assert again["strategy"] == STRATEGIES[4] and again["x0_kind"] == KINDS[4 % len(KINDS)]
    assert np.all(np.asarray(again["x0"]) >= manipulator.sets["X0"].lower)
    assert np.all(np.asarray(again["x0"]) <= manipulator.sets["X0"].upper)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


def test_dask_local_cluster_gives_the_same_statistics(manipulator, two_processes, cluster):
    from dask import distributed
    with distributed.Client(cluster) as client:
        by_client = run_campaign(manipulator, runs=RUNS, steps=STEPS, seed=SEED, scheduler=client, progress=False)
        assert client.status == "running"              # a client passed in is left open
    by_address = run_campaign(manipulator, runs=RUNS, steps=STEPS, seed=SEED, scheduler=cluster.scheduler_address,
                              progress=False)
    assert by_client.timing["executed"] == "dask client"
    assert by_address.timing["executed"] == f"dask {cluster.scheduler_address}"
    assert by_client.deterministic() == two_processes.deterministic()
    assert by_address.deterministic() == two_processes.deterministic()


def test_a_run_raising_on_dask_is_a_campaign_error(manipulator, cluster):
    with pytest.raises(CampaignError, match=r"run 2 .* ValueError: injected fault in run 2") as info:
        run_campaign(manipulator, runs=4, steps=2, scheduler=cluster.scheduler_address, progress=False,
                     _run=_raising_run)
    assert info.value.failed_run.index == 2


def test_bad_scheduler_is_a_type_error(manipulator):
    pytest.importorskip("dask.distributed")
    with pytest.raises(TypeError, match="expected a Dask scheduler address .* got int"):
        run_campaign(manipulator, runs=2, steps=2, scheduler=8786, progress=False)


def test_without_dask_the_error_names_the_extra(manipulator, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)       # import dask now raises ImportError
    with pytest.raises(CampaignError, match=r"pip install 'verifiedrmpc\[dask\]'"):
        run_campaign(manipulator, runs=2, steps=2, scheduler="tcp://127.0.0.1:1", progress=False)


def test_progress_bar_on_stderr(manipulator, capsys):
    run_campaign(manipulator, runs=2, steps=1, workers=1, progress=True)
    captured = capsys.readouterr()
    assert "campaign" in captured.err and "2/2" in captured.err and captured.out == ""
    run_campaign(manipulator, runs=2, steps=1, workers=1, progress=False)
    assert capsys.readouterr().err == ""


# ----------------------------------------------------------------------------- interrupts and crashes
def test_interrupt_in_process_returns_nothing(manipulator):
    with pytest.raises(CampaignInterrupted, match="interrupted after 1 of 4 runs") as info:
        run_campaign(manipulator, runs=4, steps=2, workers=1, progress=False, _run=_interrupting_run)
    assert isinstance(info.value, KeyboardInterrupt)
    assert [s["index"] for s in info.value.completed_runs] == [0]


def test_interrupt_in_a_worker_stops_the_pool(manipulator, no_workers_left):
    with pytest.raises(CampaignInterrupted, match="pending runs were cancelled"):
        run_campaign(manipulator, runs=4, steps=2, workers=2, progress=False, _run=_interrupting_run)


def test_ctrl_c_in_the_parent_stops_running_workers(manipulator, no_workers_left):
    """SIGINT while both workers are busy: the parent stops them at once (they ignore SIGINT)."""
    timer = threading.Timer(6.0, os.kill, (os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(CampaignInterrupted, match="after 0 of 4 runs"):
            run_campaign(manipulator, runs=4, steps=2, workers=2, progress=False, _run=_sleeping_run)
    finally:
        timer.cancel()
    assert time.perf_counter() - t0 < 30.0               # the 60 s runs were not waited for


def test_a_run_raising_in_a_worker_is_a_campaign_error(manipulator, no_workers_left):
    with pytest.raises(CampaignError, match=r"run 2 \(strategy bang-bang, seed \d+\) failed: "
                                            r"ValueError: injected fault in run 2") as info:
        run_campaign(manipulator, runs=4, steps=2, workers=2, progress=False, _run=_raising_run)
    assert info.value.failed_run.index == 2
    assert 2 not in [s["index"] for s in info.value.completed_runs]


def test_a_run_raising_in_process_is_the_same_error(manipulator):
    with pytest.raises(CampaignError, match=r"run 2 .* ValueError: injected fault in run 2"):
        run_campaign(manipulator, runs=4, steps=2, workers=1, progress=False, _run=_raising_run)


def test_a_crashed_worker_is_a_campaign_error(manipulator, no_workers_left):
    with pytest.raises(CampaignError, match="worker process died") as info:
        run_campaign(manipulator, runs=4, steps=2, workers=2, progress=False, _run=_crashing_run)
    assert info.value.failed_run is not None


# ----------------------------------------------------------------------------- broken controllers
def _check_witness_replays(witness, design, check):
    """The witness names a run that, replayed, shows the same first violation."""
    rec = replay_run(witness, design)
    first = check(rec, design)["first"]
    assert first is not None
    assert {k: witness[k] for k in first} == json.loads(json.dumps(first))


def test_nesting_disabled_shows_up_as_nesting_violations(manipulator, two_processes):
    """Controller(design, nesting=False), passed to the workers: support values increase where
    the same campaign with nesting has none."""
    broken = run_campaign(manipulator, runs=RUNS, steps=STEPS, seed=SEED, workers=2, progress=False,
                          controller_options={"nesting": False})
    assert two_processes["nesting_violations"] == 0
    assert broken["nesting_violations"] > 0
    assert broken["controller_options"] == {"nesting": False}
    assert sum(s["nesting_by_kind"]["supports"] for s in broken.summaries) > 0
    witness = broken.witnesses["nesting"]
    assert witness["claim"] == "nesting" and witness["controller_options"] == {"nesting": False}
    assert witness["run"] == min(s["index"] for s in broken.summaries if s["nesting_violations"])
    _check_witness_replays(witness, manipulator, analysis.nesting)


def test_shrunk_reach_sets_show_up_as_lemma3_violations(manipulator, monkeypatch):
    """Reach boxes shrunk to a tenth of their width about the centre: the true states leave them."""
    from verifiedrmpc.rmpc import controller as cmod
    real = cmod.chain_lists

    def shrunk(*args, **kwargs):
        sets, tubes = real(*args, **kwargs)
        out = []
        for lo, hi in sets:
            c, r = 0.5 * (np.asarray(lo) + np.asarray(hi)), 0.05 * (np.asarray(hi) - np.asarray(lo))
            out.append((list(c - r), list(c + r)))
        return out, tubes

    monkeypatch.setattr(cmod, "chain_lists", shrunk)
    result = run_campaign(manipulator, runs=3, steps=6, seed=0, workers=1, progress=False)
    assert result["lemma3_violations"] > 0
    witness = result.witnesses["lemma3"]
    # the witness re-checks from its data alone: the true state is outside the claimed box
    x, lo, hi = (np.asarray(witness[k]) for k in ("x", "lower", "upper"))
    assert np.any(x < lo) or np.any(x > hi)
    _check_witness_replays(witness, manipulator, analysis.lemma3)
