"""The tube scheme: its sets (S, P_f), its claims' failing cases, its controller's checks, and a
closed-loop property test on a linear plant whose truth is exact (a double integrator: T is the
identity, the sampled-data model is exact, W comes from a bounded exogenous disturbance)."""

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import proofs_checks as pc
import verifiedrmpc as vr
from proofs_checks import cp_invariant, tube_invariant
from tests.profiles import examples
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.rmpc.tube import closed_loop_enclosure, s_star_supports, template_directions, verify_tube
from verifiedrmpc.sets import HPolytope
from verifiedrmpc.sim import analysis, run_closed_loop

from ..conftest import design_of

DOUBLE_INTEGRATOR = '''
name = "double-integrator"
description = "a double integrator with a bounded disturbance (tests)"
states = ["x1", "x2"]
inputs = ["u"]

[dynamics]
f = ["x2", "0"]
G = [["0"], ["1"]]
output = ["x1"]

[sets]
X = {{ lower = [-1, -1], upper = [1, 1] }}
U = {{ lower = [-1], upper = [1] }}
E = {{ lower = [-{e1}, -{e2}], upper = [{e1}, {e2}] }}
D = {{ lower = [-{d1}, -{d2}], upper = [{d1}, {d2}] }}
W = "auto"

[controller]
tau = 0.1
N = 12
Q = [[{q1}, 0], [0, {q2}]]
R = [[1]]
scheme = "tube"
'''


def _plant(e1=0.01, e2=0.02, d1=0.01, d2=0.03, q1=10, q2=1):
    return plant_from_text(DOUBLE_INTEGRATOR.format(e1=e1, e2=e2, d1=d1, d2=d2, q1=q1, q2=q2),
                           source="double-integrator (test)")


@pytest.fixture(scope="module")
def di():
    d = vr.design(_plant())
    assert d.ok, d.reasons
    return d


def _ctx(d):
    return pc.Context(plant=d.plant, lin=d.lin, design=d, model=d.model, backend="fast")


def _with_set(d, name, new):
    sets = dict(d.sets)
    sets[name] = new
    return dataclasses.replace(d, sets=sets)


def test_tube_design_certifies_its_sets(di):
    ctx = _ctx(di)
    assert tube_invariant.check(ctx)["status"] == "pass"
    assert cp_invariant.check(ctx)["status"] == "pass"
    assert di.controller["scheme"] == "tube" and di.sets["S"] is not None and di.sets["C_p"] is None
    # the tightening is constant: Z ⊖ S and the input rows do not depend on the step
    tube = di.controller["tube"]
    assert np.all(np.asarray(tube["g_S"]) > 0) and np.all(np.asarray(tube["g_V"]) > 0)


def test_tube_invariant_is_not_applicable_under_the_paper_scheme():
    d = design_of("coupled-oscillators")
    assert tube_invariant.check(_ctx(d))["status"] == "not_applicable"


def test_an_S_that_is_not_invariant_fails_with_a_witness(di):
    S = di.sets["S"]
    shrunk = HPolytope(S.A, S.b * 0.8)
    res = tube_invariant.check(_ctx(_with_set(di, "S", shrunk)))
    assert res["status"] == "fail", res["detail"]
    assert res["witness"] is not None


def test_an_S_too_small_for_the_error_set_fails():
    """−Ẽ_max ⊄ S: a row of S below the exact support of −Ẽ (the invariance rows are fine here)."""
    d = vr.design(_plant())
    (lo, hi), _ = closed_loop_enclosure(d.lin.A, d.lin.B, d.controller["K"])
    from proofs_checks.tube_invariant import tube_data
    Acl_lo, Acl_hi, D, rho = tube_data(_ctx(d))
    E = d.sets["E_tilde_max"]
    H, _ = template_directions(lo + 0.5 * (hi - lo), d.controller["K"], 24)
    s = s_star_supports(lo + 0.5 * (hi - lo), D, E, H)
    row = 0
    b = s * 1.01
    b[row] = 0.5 * float(E.support(-H[row]))            # below what −Ẽ needs in this direction
    status, detail = verify_tube(HPolytope(H, b), Acl_lo, Acl_hi, D, E, rho)
    assert status != "pass"
    assert detail["error_set_inside"] == "fail"


def test_a_terminal_set_leaving_Z_minus_S_fails(di):
    P = di.sets["P_f"]
    res = cp_invariant.check(_ctx(_with_set(di, "P_f", HPolytope(P.A, P.b * 3.0))))
    assert res["status"] == "fail", res["detail"]
    # (A+BK)P_f ⊆ P_f is homogeneous, so only the containment fails: the named part is Z ⊖ S
    assert "P_f leaves Z ⊖ S (row" in res["detail"], res["detail"]
    w = np.asarray(res["witness"], dtype=float)
    S, Z = di.sets["S"], di.sets["Z"]
    h_S = np.array([float(S.support(np.eye(len(w))[i] * sgn)) for sgn in (1, -1) for i in range(len(w))])
    # the witness lies in P_f and outside Z ⊖ S in some coordinate (float check of a float witness
    # with a margin of a millionth of Z's scale: a witness, not a proof)
    assert np.all(P.A @ w <= 3.0 * P.b + 1e-9 * np.abs(P.b).max())
    limit = np.concatenate([np.asarray(Z.upper), -np.asarray(Z.lower)]) - h_S
    assert np.any(np.concatenate([w, -w]) > limit + 1e-6 * np.abs(limit).max())


def test_a_lambda_outside_the_unit_interval_is_rejected(di):
    ctrl = vr.Controller(di)
    x = np.array(di.sets["X0"].upper) * 0.5
    u, info = ctrl.step(x)
    assert u is not None and info.source in ("qp", "vertex_plans")
    z_hat, _ = ctrl._z_hat(list(x))
    v_lo, v_hi = ctrl._rows(info.V)
    for lam in (-0.1, 1.2, float("nan")):
        ok, why, *_ = ctrl._checked(z_hat, lam, info.plan, v_lo, v_hi)
        assert not ok and "outside" in why
    # at k = 0 (no kept nominal) only λ = 0 is allowed
    ctrl.reset()
    ok, why, *_ = ctrl._checked(z_hat, 0.5, info.plan, v_lo, v_hi)
    assert not ok


def test_controller_is_chosen_by_the_scheme(di):
    from verifiedrmpc.rmpc.tube_controller import TubeController
    assert isinstance(vr.Controller(di), TubeController)
    assert type(vr.Controller(design_of("coupled-oscillators"))).__name__ == "Controller"


@settings(max_examples=examples(5))
@given(e1=st.sampled_from([0.002, 0.01, 0.02]), e2=st.sampled_from([0.005, 0.02, 0.04]),
       d1=st.sampled_from([0.0, 0.01]), d2=st.sampled_from([0.01, 0.05]),
       q1=st.sampled_from([1, 10, 100]), q2=st.sampled_from([0.1, 1, 10]))
def test_closed_loop_on_an_exact_linear_plant_has_no_violation(e1, e2, d1, d2, q1, q2):
    """Property (5 examples): random E, disturbance D (hence W) and LQR weights (hence K); every
    design that is certified keeps the true state in X, the input in U, and has a verified plan at
    every step, against adversarial estimation errors and bang-bang disturbances."""
    d = vr.design(_plant(e1, e2, d1, d2, q1, q2))
    if not d.ok:                      # a refused design makes no promise (its reasons are named)
        assert d.reasons
        return
    ctrl = vr.Controller(d)
    for noise, seed in (("adversarial", 1), ("vertex", 2)):
        rec = run_closed_loop(d, ctrl, 40, noise, seed)
        assert all(s in ("qp", "fallback", "vertex_plans") for s in rec["source"]), rec["events"]
        for name in ("lemma3", "nesting", "recursive_feasibility", "constraints"):
            assert getattr(analysis, name)(rec, d)["violations"] == 0, name
        # the exact truth: z = x (T is the identity), and it stays in the nominal's tube
        S = d.sets["S"]
        for x, zb in zip(rec["x"], rec["z_bar0"]):
            eps = np.asarray(x) - np.asarray(zb)
            assert np.all(S.A @ eps <= S.b + 1e-9 * (1 + np.abs(S.b)))


def test_tube_plan_check_compiled_and_interpreted_agree_and_refuse_a_hair(di, code_path):
    """The tube plan check (the paper's compiled check on the same rows, or the NumPy enclosure)
    passes the controller's plan and refuses it once one input leaves its box by a relative 1e-12."""
    from verifiedrmpc.rmpc.plan import check_tube_plan_point
    ctrl = vr.Controller(di)
    x = np.array(di.sets["X0"].upper) * 0.5
    _, info = ctrl.step(x)
    z_hat, _ = ctrl._z_hat(list(x))
    v_lo, v_hi = ctrl._rows(info.V)
    lo_in, hi_in = v_lo.copy(), v_hi.copy()
    lo_in[0], hi_in[0] = -np.inf, np.inf
    args = (ctrl.g_S, lo_in, hi_in, ctrl.P_f.A, ctrl.P_f.b)
    assert check_tube_plan_point(ctrl.pred, z_hat, info.plan, *args).ok
    bad = np.array(info.plan, dtype=float)
    j = 1
    bad[j, 0] = v_hi[j, 0] * (1 + 1e-12) + 1e-300
    chk = check_tube_plan_point(ctrl.pred, z_hat, bad, *args)
    assert not chk.ok and chk.worst[0] in ("input", "terminal")


def test_the_mimo_plant_is_certified_under_the_tube_scheme_too():
    """coupled-oscillators (two inputs, non-diagonal R(x)) with scheme = "tube", its Z replaced by
    the box the tube design's own Z search chose: every claim passes."""
    from importlib import resources
    text = (resources.files("verifiedrmpc.plant") / "embedded" / "coupled-oscillators.toml").read_text(encoding="utf-8")
    text = text.replace('R = [[1, 0], [0, 1]]', 'R = [[1, 0], [0, 1]]\nscheme = "tube"', 1)
    z = [0.37308013, 0.38218308, 0.52231218, 0.52753107]
    text = re.sub(r"^Z = .*$", 'Z = { lower = [' + ", ".join(str(-v) for v in z) + '], upper = ['
                  + ", ".join(str(v) for v in z) + '] }', text, count=1, flags=re.M)
    plant = plant_from_text(text, source="coupled-oscillators-tube.toml")
    cert = pc.certify(plant, runs=3, steps=15, seed=1, workers=1, campaign_progress=False)
    assert cert["controller"]["scheme"] == "tube"
    assert {c["id"]: c["status"] for c in cert["claims"]} == {i: "pass" for i in pc.CLAIM_IDS}, [
        (c["id"], c["detail"]) for c in cert["claims"] if c["status"] != "pass"]
    assert cert["verdict"] == "certified"


def test_the_rounding_of_the_nominal_arithmetic_is_held_to_its_budget(di):
    """A plan whose nominal arithmetic rounds by more than half the budget ρ̄ in either part (the
    rounding carried to the next step, or the re-centring's) is refused: the deviation at the next
    step carries both, and S absorbs only ρ̄."""
    ctrl = vr.Controller(di)
    x = np.array(di.sets["X0"].upper) * 0.5
    _, info = ctrl.step(x)                       # k = 0: λ = 0, z̄_0 = ẑ
    ctrl.reset()
    z_hat, _ = ctrl._z_hat(list(x))
    v_lo, v_hi = ctrl._rows(info.V)
    ok, *_ = ctrl._checked(z_hat, 0.0, info.plan, v_lo, v_hi)
    assert ok
    ctrl.rho_bar = np.zeros_like(ctrl.rho_bar)   # no budget: the stored nominal's rounding exceeds it
    ok, why, *_ = ctrl._checked(z_hat, 0.0, info.plan, v_lo, v_hi)
    assert not ok and "rounding" in why


def test_a_failed_rounding_check_of_z_hat_leaves_no_input_not_the_fallback(di, monkeypatch):
    """Tube scheme: when ``r_k <= r̄`` fails, the candidate's applied input ``v̄_{1|k} + K(ẑ_k − z̄⁺)``
    rests on that very bound: no verified input (the code before the fix checked and applied it)."""
    ctrl = vr.Controller(di)
    X0 = di.sets["X0"]
    x0 = 0.5 * (np.asarray(X0.lower) + np.asarray(X0.upper))
    u0, _ = ctrl.step(x0)
    assert u0 is not None and ctrl.prev_vbar is not None
    monkeypatch.setattr(ctrl, "r_bar", np.full_like(ctrl.r_bar, -1.0))
    u, info = ctrl.step(x0)
    assert u is None and info.source == "none"
    assert any("r_bar" in e for e in info.events)
