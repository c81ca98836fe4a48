"""The W audit: W_sound contains the mismatch of sampled sampled-data steps (DOP853 at two
tolerances); the paper's W = 1e-3 box fails with a witness that re-checks."""

import numpy as np
import pytest
import sympy

from verifiedrmpc.reach import audit_w, check_w, compile_plant, w_mismatch_at
import verifiedrmpc as vr

from .sim import Simulator

REGION = ([-0.3, -0.3, -1.5, -1.5], [0.3, 0.3, 1.5, 1.5])


@pytest.fixture(scope="module")
def manipulator_audit():
    from .conftest import compiled
    model = compiled("manipulator")
    return model, audit_w(model, REGION, grid=2, budget=96)


def _mismatch(model, sim, x, e, u):
    """Float w = T(x1) - A T(x) - B v with v = q(x + e, u), and a bound on its float error."""
    lin = model.lin
    T = sympy.lambdify(model.states, list(lin.T), "numpy")
    q = sympy.lambdify(list(model.states) + list(model.inputs), list(model.q_expr), "numpy")
    A = np.array(lin.A.tolist(), dtype=float)
    B = np.array(lin.B.tolist(), dtype=float)
    xs, errs, _ = sim.run(x, [u], float(model.tau))
    w = np.array(T(*xs[1])) - A @ np.array(T(*x)) - B @ np.array(q(*(x + e), *u))
    return w, 10 * np.max(errs[1]) + 1e-13


def test_w_sound_contains_sampled_mismatches(manipulator_audit):
    model, audit = manipulator_audit
    sim = Simulator(model.plant)
    rng = np.random.default_rng(14)
    lo, hi = np.array(REGION[0]), np.array(REGION[1])
    Elo, Ehi = np.array(model.E_lo_inner), np.array(model.E_hi_inner)
    Ulo, Uhi = np.array(model.U_lo_inner), np.array(model.U_hi_inner)
    ws = []
    for k in range(120):
        x = lo + (hi - lo) * (rng.integers(0, 2, 4) if k % 2 else rng.random(4))
        e = np.where(rng.random(4) < 0.5, Elo, Ehi) if k % 3 else Elo + (Ehi - Elo) * rng.random(4)
        u = np.where(rng.random(1) < 0.5, Ulo, Uhi) if k % 2 else Ulo + (Uhi - Ulo) * rng.random(1)
        w, err = _mismatch(model, sim, x, e, u)
        assert np.all(w - err >= audit.W_sound.lower) and np.all(w + err <= audit.W_sound.upper), (x, e, u, w)
        ws.append(w)
    ws = np.array(ws)
    # the bound is not absurdly wide: within 3x of the sampled hull in every coordinate
    ratio = (audit.W_sound.upper - audit.W_sound.lower) / (ws.max(0) - ws.min(0))
    assert np.all(ratio >= 1.0) and np.all(ratio < 3.0), ratio


def test_tube_contains_intersample_states(manipulator_audit):
    model, audit = manipulator_audit
    sim = Simulator(model.plant)
    rng = np.random.default_rng(15)
    lo, hi = np.array(REGION[0]), np.array(REGION[1])
    for k in range(20):
        x = lo + (hi - lo) * rng.integers(0, 2, 4)
        u = [10.0 if k % 2 else -10.0]
        _, errs, between = sim.run(x, [np.array(u)], float(model.tau), dense_points=8)
        for _, xt in between:
            assert np.all(xt - errs[1] >= audit.tube.lower) and np.all(xt + errs[1] <= audit.tube.upper)


def test_paper_w_fails_with_a_witness_that_rechecks(manipulator_audit):
    model, audit = manipulator_audit
    W = ([-1e-3] * 4, [1e-3] * 4)
    result = check_w(model, W, audit)
    assert result["status"] == "fail"
    assert result["ratio"][3] > 20                 # z4's bound is tens of times the paper's 1e-3
    wit = result["witness"]
    i = wit["coordinate"]
    lo, hi = w_mismatch_at(model, wit["x"], wit["e"], wit["u"])
    assert lo[i] > 1e-3 or hi[i] < -1e-3                 # validated: outside W
    assert np.all(np.array(wit["x"]) >= REGION[0]) and np.all(np.array(wit["x"]) <= REGION[1])
    sim = Simulator(model.plant)
    w, err = _mismatch(model, sim, np.array(wit["x"]), np.array(wit["e"]), np.array(wit["u"]))
    assert abs(w[i]) - err > 1e-3                          # and by simulation


def test_pass_and_inconclusive(manipulator_audit):
    model, audit = manipulator_audit
    S = audit.W_sound
    wide = (list(1.01 * np.asarray(S.lower)), list(1.01 * np.asarray(S.upper)))
    assert check_w(model, wide, audit)["status"] == "pass"
    # a W a hair inside W_sound: no sampled step reaches it, so no witness: inconclusive
    hair = (list(S.lower), list(np.asarray(S.upper) * (1 - 1e-9)))
    out = check_w(model, hair, audit)
    assert out["status"] == "inconclusive" and out["witness"] is None


def test_w_audit_of_a_plant_with_state_dependent_R():
    """Coupled oscillators (MIMO, R(x) non-constant): sampled mismatches inside W_sound."""
    plant = vr.load_plant("coupled-oscillators")
    model = compile_plant(plant)
    region = ([-0.3] * 4, [0.3] * 4)
    audit = audit_w(model, region, grid=1, budget=32)
    sim = Simulator(plant)
    rng = np.random.default_rng(16)
    for k in range(40):
        x = -0.3 + 0.6 * rng.integers(0, 2, 4)
        e = np.where(rng.random(4) < 0.5, model.E_lo_inner, model.E_hi_inner)
        u = np.where(rng.random(2) < 0.5, model.U_lo_inner, model.U_hi_inner)
        w, err = _mismatch(model, sim, x, np.array(e), np.array(u))
        assert np.all(w - err >= audit.W_sound.lower) and np.all(w + err <= audit.W_sound.upper)
