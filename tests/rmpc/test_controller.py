"""The online step of Algorithm 1 in closed loop on the true plant (embedded manipulator; the
MIMO coupled-oscillators too).

Lemma 3, nesting of the support values, recursive feasibility and the constraints are checked
on 200 closed-loop trajectories over every noise strategy; the fallback is exercised by an
injected solver failure; a design with nesting disabled is caught by the nesting check.
"""

import numpy as np
import pytest

from verifiedrmpc.rmpc import Controller
from verifiedrmpc.rmpc.qp import QPResult
from verifiedrmpc.sim import STRATEGIES, run_closed_loop
from verifiedrmpc.sim import analysis

from ..conftest import design_of


@pytest.fixture(scope="module")
def manipulator():
    d = design_of("manipulator-paper-scheme")
    assert d.ok, d.reasons
    return d


def test_design_is_certifiable(manipulator):
    d = manipulator
    for key in ("z_sound", "x0_sound", "w_sound", "intersample", "pf_nonempty", "initial_feasibility",
                "T_injective", "R_regular"):
        assert d.checks[key]["status"] == "pass", (key, d.checks[key])
    assert all(r["slack"] > 0 for r in d.margins)


def _closed_loop_checks(d, runs, steps, seed0=1000):
    """Lemma 3, nesting, recursive feasibility and constraints on ``runs`` closed loops of
    ``steps`` steps from corners, faces and the interior of X0, over every noise strategy;
    returns the number of inclusions checked."""
    ctrl = Controller(d)
    checked = 0
    n = d.lin.n
    for run in range(runs):
        noise = STRATEGIES[run % len(STRATEGIES)]
        rng = np.random.default_rng(seed0 + run)
        X0 = d.sets["X0"]
        lo, hi = np.asarray(X0.lower), np.asarray(X0.upper)
        kind = run % 3
        x0 = np.where(rng.random(n) < 0.5, lo, hi) if kind == 0 else lo + (hi - lo) * rng.random(n)
        if kind == 1:
            i = rng.integers(n)
            x0[i] = lo[i] if rng.random() < 0.5 else hi[i]
        rec = run_closed_loop(d, ctrl, steps, noise, seed=run, x0=x0)
        l3 = analysis.lemma3(rec, d)
        ne = analysis.nesting(rec, d)
        rf = analysis.recursive_feasibility(rec, d)
        co = analysis.constraints(rec, d)
        assert l3["violations"] == 0, (run, noise, l3["first"])
        assert ne["violations"] == 0, (run, noise, ne["first"])
        assert rf["violations"] == 0, (run, noise, rf["first"], rec["events"])
        assert co["violations"] == 0, (run, noise, co["first"])
        checked += l3["checked"] + ne["checked"]
    return checked


def test_200_closed_loop_trajectories(manipulator):
    """Lemma 3, nesting, recursive feasibility, constraints: 200 runs x 10 steps, all strategies."""
    assert _closed_loop_checks(manipulator, 200, 10) > 20000


def test_mimo_closed_loop_trajectories():
    """The same checks on the MIMO plant (two inputs, non-diagonal state-dependent R, the MIMO
    inner input boxes): 30 runs x 10 steps, all strategies."""
    d = design_of("coupled-oscillators")
    assert d.ok, d.reasons
    assert d.lin.m == 2
    assert _closed_loop_checks(d, 30, 10, seed0=2000) > 2000


def test_the_default_plant_in_closed_loop_under_the_tube_scheme():
    """The default manipulator (tube scheme, E = 1°): the same checks on 40 runs x 25 steps
    from corners, faces and the interior of X0, every strategy (the greedy worst case over the
    vertices of E against the next step's margins among them); the applied input is never
    outside U and every step had a verified input."""
    d = design_of("manipulator")
    assert d.ok, d.reasons
    assert d.controller["scheme"] == "tube"
    assert _closed_loop_checks(d, 40, 25, seed0=3000) > 1000


def test_converges_to_the_terminal_set(manipulator):
    d = manipulator
    rec = run_closed_loop(d, Controller(d), 60, "adversarial", seed=5)
    st = analysis.stability(rec, d)
    assert st["entry_step"] is not None and st["entry_step"] < 60


def test_injected_solver_failure_takes_the_verified_fallback(manipulator, monkeypatch):
    d = manipulator
    ctrl = Controller(d)
    rec0 = run_closed_loop(d, ctrl, 3, "vertex", seed=7)
    assert all(s == "qp" for s in rec0["source"])
    real = ctrl.qp.solve
    calls = {"k": 0}

    def failing(*args, **kwargs):
        calls["k"] += 1
        if calls["k"] % 2 == 0:
            return QPResult("error", None, None, float("nan"), 0, 0.0, "injected", message="injected failure")
        return real(*args, **kwargs)
    monkeypatch.setattr(ctrl.qp, "solve", failing)
    rec = run_closed_loop(d, ctrl, 12, "vertex", seed=7)
    assert "fallback" in rec["source"]
    assert "none" not in rec["source"]
    U_lo, U_hi = d.model.U_lo_inner, d.model.U_hi_inner
    for u, s in zip(rec["u"], rec["source"]):
        assert np.all(u >= U_lo) and np.all(u <= U_hi)
    assert analysis.lemma3(rec, d)["violations"] == 0
    assert analysis.nesting(rec, d)["violations"] == 0


def test_first_step_failure_uses_the_vertex_plans(manipulator, monkeypatch):
    d = manipulator
    ctrl = Controller(d)
    monkeypatch.setattr(ctrl.qp, "solve", lambda *a, **k: QPResult("error", None, None, float("nan"), 0, 0.0,
                                                                   "injected", message="injected"))
    X0 = d.sets["X0"]
    x0 = 0.5 * (np.asarray(X0.lower) + np.asarray(X0.upper)) + 0.3 * (np.asarray(X0.upper) - np.asarray(X0.lower))
    u, info = ctrl.step(x0)
    assert info.source == "vertex_plans" and u is not None and info.check.ok


def test_nesting_disabled_is_caught(manipulator):
    """Without the support-value minimum, values increase between steps: the check sees it."""
    d = manipulator
    ctrl = Controller(d, nesting=False)
    found = 0
    for seed in range(6):
        rec = run_closed_loop(d, ctrl, 12, "bang-bang", seed=seed)
        found += analysis.nesting(rec, d)["by_kind"]["supports"]
    assert found > 0


def test_no_unchecked_input_when_nothing_verifies(manipulator, monkeypatch):
    """If neither the QP nor the candidate passes the check, the step returns no input."""
    d = manipulator
    ctrl = Controller(d)
    X0 = d.sets["X0"]
    x0 = np.asarray(X0.upper)
    ctrl.step(x0)
    monkeypatch.setattr(ctrl.qp, "solve", lambda *a, **k: QPResult("error", None, None, float("nan"), 0, 0.0,
                                                                   "injected", message="injected"))
    from verifiedrmpc.rmpc import controller as cmod
    from verifiedrmpc.rmpc.plan import PlanCheck
    monkeypatch.setattr(cmod, "check_plan", lambda *a, **k: PlanCheck(ok=False, min_slack=-1.0, worst=("injected",)))
    u, info = ctrl.step(x0)
    assert u is None and info.source == "none"


def test_remembered_error_supports_change_nothing(manipulator, monkeypatch):
    """The controller's cache of error-set support values (keyed by box) gives the same inputs,
    bit for bit, as computing every value afresh; the cached arrays are read-only."""
    import verifiedrmpc.rmpc.controller as controller_module
    runs = {}
    for size in (512, 0):
        monkeypatch.setattr(controller_module, "SUPPORT_CACHE_SIZE", size)
        ctrl = Controller(manipulator)
        runs[size] = [np.asarray(run_closed_loop(manipulator, ctrl, 25, "adversarial", seed=s)["u"]) for s in (3, 4)]
        if size:
            assert ctrl._support_cache, "nothing was remembered"
            sup = next(iter(ctrl._support_cache.values()))
            with pytest.raises(ValueError):
                sup.E[0] = 0.0
    assert all(np.array_equal(a, b) for a, b in zip(runs[512], runs[0]))


def test_a_failed_rounding_check_of_z_hat_leaves_no_input_not_the_fallback(manipulator, monkeypatch):
    """Paper scheme: when ``r_k <= r̄`` fails, the shifted candidate's input (through ŵ_k) rests on
    that very bound, so the step has no verified input (the code before the fix applied it)."""
    d = manipulator
    ctrl = Controller(d)
    X0 = d.sets["X0"]
    x0 = 0.5 * (np.asarray(X0.lower) + np.asarray(X0.upper))
    u0, info0 = ctrl.step(x0)
    assert u0 is not None and ctrl.prev_plan is not None        # a candidate exists for the next step
    monkeypatch.setattr(ctrl, "r_bar", np.full_like(ctrl.r_bar, -1.0))   # every r_k <= r̄ check fails
    u, info = ctrl.step(x0)
    assert u is None and info.source == "none"
    assert any("r_bar" in e for e in info.events)
