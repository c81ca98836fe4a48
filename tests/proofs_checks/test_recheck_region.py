"""The re-checker against tampered start regions of the default plant's certificate.

Each edit makes the certificate false or unsupported, and each falsity is shown here by means
independent of the re-checker (pycddlib's exact vertex enumeration, exact zonotope supports in
rationals, the plant's own T): a stored vertex removed or moved, a region enlarged with its
vertices recomputed, the plans' polytope lowered, a plan removed, X0_reach shrunk.  The true
certificate confirms both region claims (a test that can fail: if it did not, every "not
confirmed" below would prove nothing)."""

import copy
import json
from fractions import Fraction
from pathlib import Path

import cdd
import pytest

from proofs_checks.recheck import loads, recheck

ROOT = Path(__file__).resolve().parents[2]
CLAIMS = ["x0_sound", "initial_feasibility"]


@pytest.fixture(scope="module")
def manipulator():
    cert = loads((ROOT / "reports" / "manipulator.json").read_text())
    assert "Z0" in cert["sets"], "the default plant's certificate carries a start region"
    return cert


@pytest.fixture(scope="module")
def honest(manipulator):
    return _status(manipulator)


def _status(cert, only=CLAIMS):
    return {r["id"]: (r["status"], r["detail"]) for r in recheck(cert, only=only) if r["id"] in only}


def _edit(cert, fn):
    c = copy.deepcopy(cert)
    fn(c)
    return c


def _exact_vertices(A, b):
    """Vertices of {A z <= b} (floats read as the rationals they are) by pycddlib in exact
    arithmetic — independent of both the tool's and the re-checker's enumeration."""
    rows = [[Fraction(bk)] + [-Fraction(a) for a in row] for row, bk in zip(A, b)]
    mat = cdd.Matrix(rows, number_type="fraction")
    mat.rep_type = cdd.RepType.INEQUALITY
    gen = cdd.Polyhedron(mat).get_generators()
    return {tuple(Fraction(v) for v in g[1:]) for g in gen if g[0] == 1}


def _stored(cert):
    return {tuple(Fraction(str(v)) for v in w) for w in cert["sets"]["Z0"]["vertices"]}


def test_the_true_region_is_confirmed_and_its_vertices_are_exact(manipulator, honest):
    assert honest["x0_sound"][0] == "confirmed", honest["x0_sound"]
    assert honest["initial_feasibility"][0] == "confirmed", honest["initial_feasibility"]
    Z0 = manipulator["sets"]["Z0"]
    assert _exact_vertices(Z0["A"], Z0["b"]) == _stored(manipulator)


def test_a_removed_vertex_is_refuted(manipulator):
    c = _edit(manipulator, lambda c: c["sets"]["Z0"]["vertices"].pop())
    Z0 = c["sets"]["Z0"]
    assert len(_exact_vertices(Z0["A"], Z0["b"])) == len(_stored(c)) + 1          # the truth
    status, detail = _status(c, ["x0_sound"])["x0_sound"]
    assert status == "refuted" and "vertex set" in detail, detail


def test_a_moved_vertex_is_refuted(manipulator):
    def attack(c):
        w = c["sets"]["Z0"]["vertices"][0]
        w[0] = str(Fraction(str(w[0])) * Fraction(101, 100))
    c = _edit(manipulator, attack)
    Z0 = c["sets"]["Z0"]
    assert _exact_vertices(Z0["A"], Z0["b"]) != _stored(c)
    assert _status(c, ["x0_sound"])["x0_sound"][0] == "refuted"


def test_an_enlarged_region_with_its_vertices_recomputed_is_refuted_by_the_plans_polytope(manipulator):
    """Z0's offsets raised 5 % with its vertices recomputed exactly: Z0 is consistent, but the
    plans' polytope P no longer contains Z0 ⊕ Ẽ_max ⊕ [−r̄, r̄] (shown with exact supports)."""
    def attack(c):
        Z0 = c["sets"]["Z0"]
        Z0["b"] = [b * 1.05 for b in Z0["b"]]
        Z0["vertices"] = [[str(v) for v in w] for w in sorted(_exact_vertices(Z0["A"], Z0["b"]))]
    c = _edit(manipulator, attack)
    # the truth: some row k has P_b[k] < b[k] + h_Ẽ(a_k) + |a_k|ᵀ r̄ (exact rationals)
    Z0, Et, r_bar = c["sets"]["Z0"], c["sets"]["E_tilde_max"], c["controller"]["r_bar"]
    centre, gens = Et["center"], Et["generators"]

    def need(k):
        a = [Fraction(x) for x in Z0["A"][k]]
        h = sum(a[i] * Fraction(centre[i]) for i in range(len(a)))
        h += sum(abs(sum(a[i] * Fraction(gens[i][j]) for i in range(len(a)))) for j in range(len(gens[0])))
        return Fraction(Z0["b"][k]) + h + sum(abs(a[i]) * Fraction(r_bar[i]) for i in range(len(a)))
    P_b = c["controller"]["region"]["P_b"]
    assert any(Fraction(P_b[k]) < need(k) for k in range(len(P_b)))
    status, detail = _status(c, ["initial_feasibility"])["initial_feasibility"]
    assert status == "refuted" and "P's row" in detail, detail


def test_a_lowered_plans_polytope_is_refuted(manipulator):
    c = _edit(manipulator, lambda c: c["controller"]["region"]["P_b"].__setitem__(
        0, c["sets"]["Z0"]["b"][0]))                     # P's row 1 at Z0's own offset
    status, detail = _status(c, ["initial_feasibility"])["initial_feasibility"]
    assert status == "refuted" and "row 1" in detail, detail


def test_a_removed_plan_is_not_confirmed(manipulator):
    c = _edit(manipulator, lambda c: c["controller"]["vertex_plans"].pop())
    status, detail = _status(c, ["initial_feasibility"])["initial_feasibility"]
    assert status not in ("confirmed", "refuted") and "carry no plan" in detail, detail


def test_a_shrunk_x0_reach_is_not_confirmed(manipulator):
    """X0_reach cut to X0 itself: the region has states outside X0 (a vertex of Z0 mapped back by
    the plant's own T⁻¹ lies outside the box), so X0_reach ⊇ region is false."""
    import sympy
    from verifiedrmpc.plant import load_plant
    from verifiedrmpc.symbolic import linearize
    lin = linearize(load_plant("manipulator"))
    X0 = manipulator["sets"]["X0"]
    w = max(_stored(manipulator), key=lambda w: abs(w[0]))
    x = [float(sympy.N(e.subs(dict(zip(lin.z, [sympy.Rational(v) for v in w]))), 30)) for e in lin.T_inv]
    assert any(not (lo <= xi <= hi) for xi, lo, hi in zip(x, X0["lower"], X0["upper"]))
    c = _edit(manipulator, lambda c: c["controller"]["initial_input_boxes"].update(
        X0_reach=[list(X0["lower"]), list(X0["upper"])]))
    status, detail = _status(c, ["x0_sound"])["x0_sound"]
    assert status != "confirmed", detail


def test_online_rows_tighter_than_the_sets_are_not_confirmed(manipulator):
    """The controller's QP uses the stated rows g_S, tV.  With g_S[1] = 0.10 the online QP has no
    plan for an estimate with ẑ₁ > 0.10 (λ = 0 at k = 0 fixes z̄₀ = ẑ₀), and Z0 has such a vertex
    (exact); with tV raised by 2 beyond V_inner_global the input rows after the table boxes are
    empty (exact).  stated_fields accepts both (tighter rows are sound), so the plans must be
    replayed against the stated rows: neither certificate may be confirmed."""
    c = _edit(manipulator, lambda c: c["controller"]["tube"].__setitem__("g_S", [0.10] + c["controller"]["tube"]["g_S"][1:]))
    assert max(w[0] for w in _stored(c)) > Fraction(1, 10)                        # the truth
    got = _status(c, ["initial_feasibility", "cp_invariant"])
    assert got["initial_feasibility"][0] == "not confirmed" and got["cp_invariant"][0] == "not confirmed", got
    c = _edit(manipulator, lambda c: c["controller"]["tube"].update(tV=[t + 2 for t in c["controller"]["tube"]["tV"]]))
    V = c["sets"]["V_inner_global"]
    t = c["controller"]["tube"]["tV"]
    assert Fraction(V["upper"][0]) - Fraction(t[0]) < Fraction(V["lower"][0]) + Fraction(t[1])   # the truth
    got = _status(c, ["initial_feasibility", "cp_invariant"])
    assert got["initial_feasibility"][0] == "not confirmed" and got["cp_invariant"][0] == "not confirmed", got


def test_a_plan_box_that_misses_its_vertex_is_not_confirmed(manipulator):
    """The k = 0 fallback combines the plans at their boxes' midpoints: boxes set to [0, 0]."""
    def attack(c):
        for p in c["controller"]["vertex_plans"]:
            p["box"] = [[0.0] * 4, [0.0] * 4]
    status, detail = _status(_edit(manipulator, attack), ["initial_feasibility"])["initial_feasibility"]
    assert status == "not confirmed" and "does not contain its vertex" in detail, detail
