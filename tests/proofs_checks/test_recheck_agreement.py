"""The re-checker agrees with the tool where the tool's bound is tight but true: a claim the tool
proves is confirmed when the re-checker only lacked precision, never by a looser check.

The case: the default manipulator with U = ±9 (or J = 1.1) is certified by the tool, and the
re-checker's ``v_inner_sound`` stayed *not confirmed*.  The inner input boxes were all confirmed
on the tool's reach sets; what failed was the first reach step, ``RT_τ(R_0, U) ⊆ R_1``: the
tool's R_1 lies 7.0e-8 above the flow of R_0's vertices in x4, and one Taylor step of order 4
(the Lagrange remainder ``τ⁴/4! L_4`` over the tube) leaves 7.7e-6 even from a single point, so
no subdivision could decide it.  The re-checker then fell back to its own, wider image of R_0,
on which the input box of time 1 (a margin of 3.5e-4 to U) is no longer inside V(x).  A piece
the flow's own order does not decide is now enclosed again at order 6.
"""

import json
from fractions import Fraction

import numpy as np
import pytest

from proofs_checks.recheck import bounds
from proofs_checks.recheck.flow import Flow

TAU = Fraction(1, 10)
U9 = ([Fraction(-9)], [Fraction(9)])
# the tool's first two reach sets of the initial input boxes for the manipulator with U = ±9
# (certificate controller.initial_input_boxes.reach, floats read exactly)
R0 = [0.049528229313901745, 0.03981769046973701, 0.11961772361201456, 0.4038447350229243]
R1 = [0.053704573864636125, 0.06470425887199481, 0.20455419817476123, 1.317379081027538]
OMEGA = [0.19974505522458796, 0.19974505522458796, 0.9105814768920539, 1.4416382246644184]


def _box(half):
    return [Fraction(-v) for v in half], [Fraction(v) for v in half]


@pytest.fixture(scope="module")
def flow():
    from verifiedrmpc.plant import load_plant
    return Flow(load_plant("manipulator"))       # the dynamics; U is passed to each enclosure


def test_a_reach_set_tighter_than_the_order_4_remainder_is_confirmed(flow, monkeypatch):
    """``RT_τ(R_0, U) ⊆ R_1`` with 7e-8 of slack: undecided at order 4 alone (1024 pieces), proven
    when an undecided piece is enclosed again at a higher order."""
    args = (flow, _box(R0), U9, TAU, _box(OMEGA), _box(R1))
    monkeypatch.setattr(bounds, "REACH_ORDER_STEP", 0, raising=False)   # the flow's own order only: as before
    assert bounds._reach_contained(*args) == "undecided"
    monkeypatch.undo()
    assert bounds._reach_contained(*args) == "proven"


def test_a_reach_set_below_the_true_flow_is_never_confirmed(flow):
    """R_1 lowered in x4 to 1e-7 below its upper bound, i.e. 3e-8 below the flow of R_0's
    vertex (R_0's upper corner, u = 9), which it must contain: not proven (a higher order only
    tightens a sound enclosure)."""
    lo, hi = _box(R1)
    hi[3] -= Fraction(1, 10 ** 7)
    got = bounds._reach_contained(flow, _box(R0), U9, TAU, _box(OMEGA), (lo, hi))
    assert got != "proven"


def test_the_higher_order_flow_enclosure_contains_the_true_solution(flow):
    """Order 6 (the order a piece is enclosed again at) from points and a small box: every DOP853
    solution (tolerance 1e-13; the point enclosures are 1e-9 wide) lies in the end box."""
    from scipy.integrate import solve_ivp
    rng = np.random.default_rng(1)
    order = flow.order + bounds.REACH_ORDER_STEP
    B0 = ([Fraction(-0.02)] * 4, [Fraction(0.02)] * 4)
    _, box_end = flow.period(B0, U9, TAU, 1, order)
    for _ in range(12):
        x0, u = rng.uniform(-0.02, 0.02, 4), float(rng.uniform(-9, 9))
        point = ([Fraction(v) for v in x0], [Fraction(v) for v in x0])
        _, end = flow.period(point, ([Fraction(u)], [Fraction(u)]), TAU, 1, order)
        sol = solve_ivp(lambda t, x: [x[1], -x[0] + x[2] - np.sin(x[0]), x[3], x[0] - x[2] + u], [0, 0.1], x0,
                        method="DOP853", rtol=1e-13, atol=1e-15)
        for i in range(4):
            assert float(end[1][i] - end[0][i]) < 1e-7
            assert float(end[0][i]) - 1e-12 <= sol.y[i, -1] <= float(end[1][i]) + 1e-12
            assert float(box_end[0][i]) - 1e-12 <= sol.y[i, -1] <= float(box_end[1][i]) + 1e-12


def _mutated(name, edit):
    from verifiedrmpc.plant import load_plant
    text = load_plant("manipulator").text
    out = edit(text)
    assert out != text, f"the mutation {name} did not apply"
    return out


MUTATIONS = {
    "U = ±9": lambda t: t.replace("U = { lower = [-10], upper = [10] }", "U = { lower = [-9], upper = [9] }"),
    "J = 1.1": lambda t: t.replace("J = 1            # motor inertia", "J = 1.1          # motor inertia"),
}


@pytest.mark.slow
@pytest.mark.parametrize("mutation", list(MUTATIONS))
def test_the_mutated_manipulator_re_checks_every_claim_the_tool_passes(mutation, tmp_path):
    """The two mutations of the issue, end to end (about a minute each): certified by the tool,
    every claim it passes confirmed by the re-checker."""
    import verifiedrmpc as vr
    from proofs_checks import certify
    from proofs_checks.recheck import passed, recheck
    from verifiedrmpc.plant import load_plant
    path = tmp_path / "manip.toml"
    path.write_text(_mutated(mutation, MUTATIONS[mutation]))
    d = vr.design(load_plant(str(path)))
    assert d.ok, d.reasons
    cert = json.loads(json.dumps(certify(d.plant, runs=2, steps=6, seed=0, workers=1, design=d,
                                         campaign_progress=False)))
    assert cert["verdict"] == "certified"
    results = recheck(cert, str(path), replay=False)  # searched again, not replayed
    got = {r["id"]: r["status"] for r in results if r["stated"] == "pass"}
    assert got.get("v_inner_sound") == "confirmed", got
    assert passed(results, cert), got
