"""The independent re-checker: it confirms fresh certificates, catches tampering claim by claim,
refuses malformed certificates and mismatched plants (exit 2), and imports none of the tool's
numerics.  Its arithmetic is tested against 200-bit and exact references."""

import ast
import copy
import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy
from hypothesis import given, settings, strategies as st

from proofs_checks.recheck import RecheckError, passed, recheck
from proofs_checks.recheck.__main__ import main as recheck_main
from proofs_checks.recheck.balls import Enclosure, bisect_until, compile_expr, endpoints, interval
from proofs_checks.recheck.linear import Polytope

ROOT = Path(__file__).resolve().parents[2]
IMPLEMENTED = ("given_sets", "fl_derivation", "e_contains_origin", "z_sound", "x0_sound", "w_sound", "e_tilde_sound",
               "v_inner_sound", "tube_invariant", "cp_invariant", "pf_nonempty", "initial_feasibility", "intersample")


@pytest.fixture(scope="module")
def cert():
    """A fresh certificate of example2d (tube scheme, closed-form T⁻¹ through asin)."""
    from proofs_checks import certify
    from ..conftest import design_of
    d = design_of("example2d")
    c = certify(d.plant, runs=2, steps=6, seed=0, workers=1, design=d, campaign_progress=False)
    return json.loads(json.dumps(c))


def _status(results):
    return {r["id"]: r["status"] for r in results}


def test_a_fresh_certificate_is_confirmed_claim_by_claim(cert):
    results = recheck(cert)
    got = _status(results)
    assert {k: got[k] for k in IMPLEMENTED} == {k: "confirmed" for k in IMPLEMENTED}, got
    assert passed(results)                                        # exit 0


def _tampered(cert, edit):
    c = copy.deepcopy(cert)
    edit(c)
    return c


def _scale(values, factor, rows=None):
    return [v * factor if rows is None or i in rows else v for i, v in enumerate(values)]


TAMPERING = {
    # one number (or one set) of the certificate changed so that exactly this claim becomes false
    "cp_invariant": lambda c: c["sets"]["P_f"].update(b=_scale(c["sets"]["P_f"]["b"], 0.01, {0})),
    "x0_sound": lambda c: c["sets"]["X0"].update(upper=_scale(c["sets"]["X0"]["upper"], 3.0)),
    "tube_invariant": lambda c: c["sets"]["S"].update(b=_scale(c["sets"]["S"]["b"], 0.9, {0})),
    "z_sound": lambda c: c["sets"]["Z"].update(upper=_scale(c["sets"]["Z"]["upper"], 2.5)),
    "v_inner_sound": lambda c: c["sets"]["V_inner_global"].update(upper=_scale(c["sets"]["V_inner_global"]["upper"],
                                                                               1.5)),
    "given_sets": lambda c: c["sets"]["E"].update(upper=_scale(c["sets"]["E"]["upper"], 0.5)),
    "e_contains_origin": lambda c: c["sets"]["E"].update(b=[-abs(c["sets"]["E"]["b"][0])] + c["sets"]["E"]["b"][1:]),
    "w_sound": lambda c: c["sets"]["W"].update(upper=_scale(c["sets"]["W"]["upper"], 0.05),
                                               b=_scale(c["sets"]["W"]["b"], 0.05)),
    "e_tilde_sound": lambda c: c["sets"]["E_tilde_max"].update(
        generators=[[0.5 * g for g in row] for row in c["sets"]["E_tilde_max"]["generators"]]),
    "initial_feasibility": lambda c: c["controller"]["vertex_plans"][0].update(
        plan=[[10 * v for v in row] for row in c["controller"]["vertex_plans"][0]["plan"]]),
}


@pytest.mark.parametrize("claim", sorted(TAMPERING))
def test_tampering_is_caught_by_the_claim_it_falsifies(cert, claim):
    c = _tampered(cert, TAMPERING[claim])
    results = recheck(c, only=[claim])
    assert _status(results)[claim] in ("refuted", "not confirmed"), results
    assert not passed(results)                                    # never exit 0


def test_a_tampered_reach_set_of_the_initial_input_boxes_is_not_confirmed(cert):
    def shrink(c):
        reach = c["controller"]["initial_input_boxes"]["reach"]
        assert len(reach) >= 2
        reach[1] = [[0.5 * v for v in reach[1][0]], [0.5 * v for v in reach[1][1]]]
    assert _status(recheck(_tampered(cert, shrink), only=["v_inner_sound"]))["v_inner_sound"] == "not confirmed"


def test_a_different_gain_breaks_the_invariance_claims(cert):
    c = _tampered(cert, lambda c: c["controller"].update(K=[[3 * k for k in c["controller"]["K"][0]]]))
    got = _status(recheck(c, only=["tube_invariant", "cp_invariant"]))
    assert got["tube_invariant"] != "confirmed" or got["cp_invariant"] != "confirmed"


def test_exit_status_0_when_confirmed_2_on_malformed_or_mismatch(cert, tmp_path, capsys):
    good = tmp_path / "c.json"
    good.write_text(json.dumps(cert))
    assert recheck_main([str(good)]) == 0
    assert "re-checked independently:" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    broken = copy.deepcopy(cert)
    del broken["claims"]
    bad.write_text(json.dumps(broken))
    assert recheck_main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "schema" in err and "Traceback" not in err
    other = tmp_path / "example2d.toml"
    text = (ROOT / "verifiedrmpc/plant/embedded/example2d.toml").read_text()
    other.write_text(text.replace("N = 10", "N = 11"))
    assert recheck_main([str(good), "--plant", str(other)]) == 2
    assert "SHA-256" in capsys.readouterr().err
    with pytest.raises(RecheckError):
        recheck(cert, str(other))


def test_the_recheck_command_is_on_the_command_line(cert, tmp_path):
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cert))
    proc = subprocess.run([sys.executable, "-m", "verifiedrmpc", "recheck", str(path)], capture_output=True,
                          text=True, cwd=ROOT)
    assert proc.returncode == 0 and "z_sound" in proc.stdout and "12/12" in proc.stdout


def test_the_recheck_imports_none_of_the_tools_numerics(cert, tmp_path):
    """Statically (no import statement names them) and at run time (a re-check loads none of them)."""
    forbidden = ("verifiedrmpc.intervals", "verifiedrmpc.sets", "verifiedrmpc.reach", "verifiedrmpc.rmpc",
                 "verifiedrmpc.sim", "verifiedrmpc.symbolic")
    for path in (ROOT / "proofs_checks" / "recheck").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.startswith(forbidden) or (isinstance(node, ast.ImportFrom) and node.level > 1)
                           for n in names), (path.name, names)
    cpath = tmp_path / "c.json"
    cpath.write_text(json.dumps(cert))
    code = ("import sys, json; from proofs_checks.recheck import recheck; "
            f"recheck(json.load(open({str(cpath)!r}))); "
            "print(sorted(m for m in sys.modules if m.startswith('verifiedrmpc')))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    loaded = ast.literal_eval(proc.stdout.strip().splitlines()[-1])
    assert not [m for m in loaded if m.startswith(forbidden)], loaded


# ----------------------------------------------------------------------------- its arithmetic

X, Y = sympy.symbols("x y", real=True)
EXPRESSIONS = [sympy.sin(X) * Y ** 2 - sympy.exp(X - Y), sympy.cos(X + Y) / (2 + X ** 2), sympy.sqrt(1 + X ** 2) * Y,
               sympy.atan(X * Y) + X ** 3 - Y ** 4, sympy.tanh(X) - sympy.log(3 + Y)]


@settings(max_examples=200, deadline=None)
@given(st.integers(0, len(EXPRESSIONS) - 1), st.floats(-2, 2), st.floats(-2, 2), st.floats(0, 1), st.floats(0, 1),
       st.floats(0, 1), st.floats(0, 1))
def test_ball_enclosures_contain_the_200_bit_value(k, a, b, wa, wb, ta, tb):
    """200 examples: the natural and the mean-value ball enclosures of a box contain the value at
    a point of the box, evaluated at 200 bits."""
    expr = EXPRESSIONS[k]
    lo, hi = [a, b], [a + wa, b + wb]
    point = [Fraction(lo[0]) + Fraction(ta) * (Fraction(hi[0]) - Fraction(lo[0])),
             Fraction(lo[1]) + Fraction(tb) * (Fraction(hi[1]) - Fraction(lo[1]))]
    with mpmath.workprec(200):
        value = sympy.N(expr.xreplace({X: sympy.Rational(point[0].numerator, point[0].denominator),
                                       Y: sympy.Rational(point[1].numerator, point[1].denominator)}), 60)
        value = mpmath.mpf(str(value))
        nat = compile_expr(expr, [X, Y])([interval(lo[0], hi[0]), interval(lo[1], hi[1])])
        both = Enclosure([expr], [X, Y])(lo, hi)[0]
        for ball in (nat, both):
            e_lo, e_hi = endpoints(ball)
            assert mpmath.mpf(e_lo.numerator) / e_lo.denominator <= value + mpmath.mpf(10) ** -50
            assert value - mpmath.mpf(10) ** -50 <= mpmath.mpf(e_hi.numerator) / e_hi.denominator


def test_a_ball_of_a_box_is_never_narrower_than_the_box():
    for lo, hi in ((0.1, 0.3), (-1e-7, 3e-7), (2.0, 2.0), (-5.0, 1e300)):
        a, b = endpoints(interval(lo, hi))
        assert a <= Fraction(lo) and Fraction(hi) <= b


@settings(max_examples=100, deadline=None)
@given(st.integers(2, 4), st.integers(0, 10 ** 6))
def test_polytope_support_bounds_the_lp_optimum_from_above(n, seed):
    """100 examples: the exact dual bound is >= every vertex value a float LP finds, and equal to
    the exact optimum of a box (where it is known in closed form)."""
    rng = np.random.default_rng(seed)
    A = np.vstack([np.eye(n), -np.eye(n), rng.normal(size=(3, n))])
    b = np.concatenate([rng.uniform(0.5, 2, n), rng.uniform(0.5, 2, n), rng.uniform(0.3, 3, 3)])
    P = Polytope(A.tolist(), b.tolist())
    c = rng.normal(size=n)
    bound = P.support(c.tolist())
    import scipy.optimize
    res = scipy.optimize.linprog(-c, A_ub=A, b_ub=b, bounds=[(None, None)] * n, method="highs")
    assert bound is not None and float(bound) >= -res.fun - 1e-9 * (1 + abs(res.fun))
    box = Polytope(np.vstack([np.eye(n), -np.eye(n)]).tolist(), [1.0] * (2 * n))
    assert box.support(c.tolist()) == sum(abs(Fraction(v)) for v in c)


def test_bisection_reports_undecided_within_the_budget_and_proven_when_it_can():
    # x^2 - x + 0.26 > 0 on [0, 1] needs pieces narrower than about 0.01 near 1/2
    f = compile_expr(X ** 2 - X + sympy.Rational(26, 100), [X])

    def holds(lo, hi):
        return True if f([interval(lo[0], hi[0])]) > 0 else None

    assert bisect_until([0], [1], holds, 8)[0] == "undecided"
    assert bisect_until([0], [1], holds, 4096)[0] == "proven"


def test_the_flow_enclosure_contains_the_true_solution():
    from scipy.integrate import solve_ivp

    from proofs_checks.recheck.flow import Flow
    from verifiedrmpc.plant import load_plant
    plant = load_plant("manipulator")
    flow = Flow(plant)
    B0 = ([Fraction(-0.02)] * 4, [Fraction(0.02)] * 4)
    U = ([Fraction(-10)], [Fraction(10)])
    tube, end = flow.period(B0, U, Fraction(1, 10), 2)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x0, u = rng.uniform(-0.02, 0.02, 4), rng.uniform(-10, 10)
        sol = solve_ivp(lambda t, x: [x[1], -x[0] + x[2] - np.sin(x[0]), x[3], x[0] - x[2] + u], [0, 0.1], x0,
                        rtol=1e-12, atol=1e-14, dense_output=True)
        for t in np.linspace(0, 0.1, 11):
            assert all(float(tube[0][i]) <= sol.sol(t)[i] <= float(tube[1][i]) for i in range(4))
        assert all(float(end[0][i]) - 1e-12 <= sol.y[i, -1] <= float(end[1][i]) + 1e-12 for i in range(4))


def test_settings_the_plant_file_fixes_are_read_from_it_not_from_the_certificate(cert):
    """Review finding: a certificate stating a shorter period (with a W shrunk to match) was
    confirmed 12/12, the mismatch being bounded over the stated period while A and B came from
    the plant file's.  The period, the scheme and the constraint semantics are now the plant
    file's, and a certificate stating others is refuted."""
    def shorter(c):
        c["controller"]["tau_exact"] = "1/100"
        for key in ("W", "W_sound"):
            c["sets"][key].update(b=_scale(c["sets"][key]["b"], 0.2), lower=_scale(c["sets"][key]["lower"], 0.2),
                                  upper=_scale(c["sets"][key]["upper"], 0.2))
    results = recheck(_tampered(cert, shorter), only=["w_sound"])
    got = _status(results)
    assert got["given_sets"] == "refuted" and got["w_sound"] in ("refuted", "not confirmed"), results
    assert not passed(results)

    def sampled(c):
        c["controller"]["constraints"] = "sampled"
        next(x for x in c["claims"] if x["id"] == "intersample")["status"] = "not_applicable"
    results = recheck(_tampered(cert, sampled), only=["intersample"])
    assert _status(results)["given_sets"] == "refuted" and _status(results)["intersample"] == "confirmed"
    assert not passed(results)


def test_a_certified_verdict_with_claims_not_passed_is_never_exit_0(cert):
    """Review finding: every claim marked inconclusive under a certified verdict gave '0/0
    confirmed', exit 0."""
    c = copy.deepcopy(cert)
    for x in c["claims"]:
        x["status"] = "inconclusive"
    results = recheck(c, only=["pf_nonempty"])
    assert not passed(results, c)
    assert {r["id"]: r["status"] for r in results}["verdict"] == "refuted"   # the verdict line names it too
    assert passed(recheck(cert), cert)


def test_a_refutation_of_a_claim_the_certificate_fails_is_agreement_not_an_error():
    base = [{"id": "given_sets", "status": "confirmed", "stated": None},
            {"id": "fl_derivation", "status": "confirmed", "stated": "pass"}]
    agreed = base + [{"id": "z_sound", "status": "refuted", "stated": "fail"}]
    assert passed(agreed, {"verdict": "refused"})
    for stated in ("pass", "inconclusive", None):
        assert not passed(base + [{"id": "z_sound", "status": "refuted", "stated": stated}], {"verdict": "refused"})
    # a certified verdict never has a failed claim to agree with
    assert not passed(agreed, {"verdict": "certified"})


def test_a_box_whose_rows_say_otherwise_is_refused(cert):
    """The checks read a box's bounds; its rows A x <= b (what a reader of the certificate may use)
    widened in one place is caught by given_sets (found by review: the rows were never read)."""
    def widen_rows(c):
        Z = c["sets"]["Z"]
        Z["b"] = [2 * Z["b"][0]] + Z["b"][1:]
    results = recheck(_tampered(cert, widen_rows), only=["z_sound"])
    got = {r["id"]: r for r in results}
    assert got["given_sets"]["status"] == "refuted" and "Z: its rows" in got["given_sets"]["detail"], got["given_sets"]
    assert not passed(results)
