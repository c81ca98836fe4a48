"""``verifiedrmpc tune``: the configurations it covers, what it reports for a refused design, and
that the configuration it returns is certified by an independent run of the design."""

import math
import re
import tomllib
from types import SimpleNamespace

import numpy as np
import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.profiles import examples
import verifiedrmpc as vr
from verifiedrmpc.cli import main
from verifiedrmpc.rmpc.tune import blocking_rows, configurations, controller_block, tau_values, tune


@settings(max_examples=examples(200))
@given(st.fractions(min_value="1/1000", max_value="1"), st.fractions(min_value="1", max_value="20"),
       st.integers(2, 6))
def test_tau_values_cover_the_range_with_exact_rationals(lo, ratio, points):
    lo = sympy.Rational(lo.numerator, lo.denominator)
    hi = lo * sympy.Rational(ratio.numerator, ratio.denominator)
    values = tau_values(lo, hi, points=points)
    assert values == sorted(values) and values[0] == lo and values[-1] == hi
    assert all(isinstance(v, sympy.Rational) and lo <= v <= hi for v in values)
    assert len(values) <= points
    own = (lo + hi) / 2
    assert own in tau_values(lo, hi, own=own, points=points)


def test_tau_values_refuse_an_empty_range():
    with pytest.raises(ValueError, match="0 < lo <= hi"):
        tau_values(sympy.Rational(1, 5), sympy.Rational(1, 10))


def test_configurations_put_the_plants_own_first():
    p = vr.load_plant("example2d")
    cfgs = configurations(p, taus=[sympy.Rational(1, 20), p.tau], horizons=[5, p.N])
    assert len(cfgs) == 2 * 2 * 2
    assert (cfgs[0].scheme, cfgs[0].tau, cfgs[0].N) == (p.scheme, p.tau, p.N)
    assert {(c.scheme, c.tau, c.N) for c in cfgs} == {(s, t, n) for s in ("paper", "tube")
                                                       for t in (sympy.Rational(1, 20), p.tau) for n in (5, p.N)}
    assert [c.scheme for c in configurations(p, schemes=["paper"])] == ["paper"]


def test_blocking_rows_name_the_term_and_the_factor():
    """One z row whose slack is negative: Ẽ takes 0.3 of 0.4, the W sums 0.2; Ẽ alone would have
    to shrink to (0.4 - 0.2) / 0.3 = 2/3 of itself.  A W-dominated row gives a τ hint ∝ √c."""
    rows = [{"row": "z1 <= 0.4", "available": 0.4, "E_tilde": 0.3, "sum_L_W_hat": 0.15, "sum_KL_W_hat": 0.0,
             "terminal_tail": 0.05, "slack": -0.05, "slack_fraction": -0.25},
            {"row": "z2 <= 1", "available": 1.0, "E_tilde": 0.1, "sum_L_W_hat": 1.2, "sum_KL_W_hat": 0.0,
             "terminal_tail": 0.0, "slack": -0.3, "slack_fraction": -0.3},
            {"row": "z3 <= 1", "available": 1.0, "E_tilde": 0.1, "sum_L_W_hat": 0.1, "sum_KL_W_hat": 0.0,
             "terminal_tail": 0.0, "slack": 0.8, "slack_fraction": 0.8}]
    d = SimpleNamespace(margins=rows, plant=SimpleNamespace(tau=sympy.Rational(1, 10)))
    out = blocking_rows(d)
    assert [b["row"] for b in out] == ["z2 <= 1", "z1 <= 0.4"]
    assert out[0]["term"] == "sum_L_W_hat" and math.isclose(out[0]["factor"], 0.9 / 1.2)
    assert f"{0.1 * math.sqrt(0.75):.3g}" in out[0]["hint"]
    assert out[1]["term"] == "E_tilde" and math.isclose(out[1]["factor"], (0.4 - 0.2) / 0.3)
    assert "E ≲" in out[1]["hint"]


def test_tune_returns_a_configuration_that_an_independent_design_certifies(tmp_path):
    """The block tune prints, pasted into the plant file, gives a certified design with the same
    X0 (the design is deterministic), and the block says what it certified."""
    p = vr.load_plant("example2d")
    r = tune(p, candidates=6, schemes=["tube"], finalists=1, budget_s=10)
    assert r["status"] == "ok" and np.isfinite(r["score"]), r["reasons"]
    block = controller_block(p, r)
    assert "# certified X0 half-widths" in block and "# certified for the plant's E" in block
    from importlib.resources import files
    text = (files("verifiedrmpc.plant") / "embedded" / "example2d.toml").read_text()
    head = text.split("[controller]")[0]
    tail = "\n[printed]" + text.split("[printed]")[1] if "[printed]" in text else ""
    path = tmp_path / "tuned.toml"
    path.write_text(head + block + "\n" + tail)
    assert tomllib.loads(path.read_text())["controller"]["scheme"] == "tube"
    d = vr.design(vr.load_plant(str(path)))
    assert d.ok, d.reasons
    x0 = re.search(r"certified X0 half-widths: \[([^\]]+)\]", block).group(1)
    np.testing.assert_allclose([float(v) for v in x0.split(",")], np.asarray(d.sets["X0"].upper, dtype=float),
                               rtol=1e-3)


@pytest.mark.parametrize("args, message", [
    (["--tau", "0.2:0.1"], "argument --tau"),
    (["--tau", "abc"], "argument --tau"),
    (["--tau", "-0.1,0.2"], "argument --tau"),
    (["--N", "0,5"], "argument --N"),
    (["--N", "9:3"], "argument --N"),
    (["--scheme", "mpc"], "argument --scheme"),
])
def test_tune_rejects_bad_ranges_with_exit_2(capsys, args, message):
    assert main(["tune", "example2d", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and "Traceback" not in "\n".join(err)


def test_a_finalist_whose_claims_do_not_pass_is_refused_with_their_reasons():
    """The command line passes the certificate's rigorous claims as ``confirm``: a finalist whose
    design passed but whose claims do not counts as refused, with the claims' reasons (a Van der
    Pol design once passed the design and failed v_inner_sound)."""
    p = vr.load_plant("example2d")
    seen = []

    def confirm(design):
        seen.append(design.ok)
        return ["claim v_inner_sound inconclusive: (a stand-in for a claim that does not pass)"]

    r = tune(p, candidates=4, schemes=["tube"], finalists=1, budget_s=5, confirm=confirm)
    assert seen == [True]
    assert r["status"] == "refused" and not np.isfinite(r["score"])
    assert any(reason.startswith("claim v_inner_sound inconclusive") for reason in r["reasons"])


def test_a_finalists_z_search_is_seeded_with_the_best_design_so_far():
    """The second finalist's design scores the first one's Z as a seed (unless the plant file
    gives Z, which every finalist then uses as given)."""
    from verifiedrmpc.rmpc.tune import _previous_z
    from verifiedrmpc.sets import Box
    p = vr.load_plant("example2d")
    first = {"design": SimpleNamespace(sets={"Z": Box([-0.5, -0.25], [0.5, 0.25])})}
    assert _previous_z(p, None) is None
    assert _previous_z(p, first) == [("previous finalist", [0.5, 0.25])]
    assert _previous_z(vr.load_plant("coupled-oscillators"), first) is None      # its file gives Z
