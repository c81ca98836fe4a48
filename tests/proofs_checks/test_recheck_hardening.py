"""The re-checker against an attacker: false certificates it once accepted (regressions), numbers
no certificate can hold (exit 2 naming the key), stated fields compared with their sources, a
verdict its claims do not support, evidence that can only cost time, and its independence through
the console entry point.  The falsity of each edited certificate is shown here with exact
rationals, 200-bit arithmetic or the plant itself, never by the re-checker's own word."""

import copy
import hashlib
import json
import re
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy

from proofs_checks.recheck import CertificateError, loads, passed, recheck
from proofs_checks.recheck.__main__ import main as recheck_main

from .recheck import PREC_BITS, mp_function

ROOT = Path(__file__).resolve().parents[2]
REPORTS = ROOT / "reports"


@pytest.fixture(scope="module")
def manipulator():
    """The committed certificate of the default plant (tube scheme), parsed strictly."""
    return loads((REPORTS / "manipulator.json").read_text())


def _edit(cert, fn):
    c = copy.deepcopy(cert)
    fn(c)
    return c


def _status(results):
    return {r["id"]: r["status"] for r in results}


def _refused_naming(cert, key, plant=None):
    with pytest.raises(CertificateError) as info:
        recheck(cert, plant)
    assert info.value.key == key or info.value.key.startswith(key + "["), str(info.value)
    return str(info.value)


# ------------------------------------------------------------------ the four false acceptances

def _scaled_rows(c, name, factor):
    c["sets"][name]["b"] = [b * factor for b in c["sets"][name]["b"]]


def test_a_negative_rho_bar_with_a_shrunk_S_is_refused(manipulator):
    """S with every row × 0.9 is not invariant — an exact point of it leaves it under the tube
    dynamics (shown below in rationals) — and a ρ̄ of −0.2 had hidden that."""
    def attack(c):
        c["controller"]["tube"]["rho_bar"] = [-0.2] * 4
        _scaled_rows(c, "S", 0.9)
    c = _edit(manipulator, attack)
    _refused_naming(c, "controller.tube.rho_bar")
    # with the honest budget the shrunk S is not confirmed invariant
    honest = _edit(manipulator, lambda c: _scaled_rows(c, "S", 0.9))
    assert _status(recheck(honest, only=["tube_invariant"]))["tube_invariant"] != "confirmed"


def _halve_generators(c):
    s = c["sets"]["E_tilde_max"]
    s["generators"] = [[g / 2 for g in row] for row in s["generators"]]


@pytest.mark.parametrize("name", ["manipulator", "manipulator-paper-scheme", "example2d"])
def test_a_negative_r_bar_with_a_halved_error_set_is_refused(name):
    cert = loads((REPORTS / f"{name}.json").read_text())
    c = _edit(cert, lambda c: (c["controller"].update(r_bar=[-1.0] * len(c["controller"]["r_bar"])),
                               _halve_generators(c)))
    _refused_naming(c, "controller.r_bar")


def test_the_halved_error_set_is_false_and_never_confirmed(manipulator):
    """T(e) − T(0) at an exact vertex e of E leaves the halved Ẽ_max (200-bit evaluation against the
    zonotope's exact support), so no budget makes it true; with the stated r̄ it is not confirmed."""
    from verifiedrmpc.plant import load_plant
    plant = load_plant("manipulator")
    T = [sympy.sympify(t, locals={x.name: x for x in plant.states}) for t in manipulator["derivation"]["T"]]
    fn = mp_function(plant.states, T)
    e = [float(sympy.N(v, 30)) for v in plant.sets["E"].upper]
    e[0] = -e[0]
    e = [Fraction(v) for v in e]
    s = manipulator["sets"]["E_tilde_max"]
    c0 = [Fraction(x) for x in s["center"]]
    G = [[Fraction(g) / 2 for g in row] for row in s["generators"]]
    with mpmath.workprec(PREC_BITS):
        z = fn([mpmath.mpf(v.numerator) / v.denominator for v in e])
        # the direction z3: the halved set's support there
        i = 2
        support = c0[i] + sum(abs(g) for g in G[i])
        assert abs(z[i]) > mpmath.mpf(support.numerator) / support.denominator
    halved = _edit(manipulator, _halve_generators)
    assert _status(recheck(halved, only=["e_tilde_sound"]))["e_tilde_sound"] != "confirmed"


def test_a_negative_input_rounding_with_a_halved_W_is_refused(manipulator):
    def attack(c):
        c["controller"]["u_rounding"] = -1.0
        for name in ("W", "W_sound"):
            s = c["sets"][name]
            s["lower"] = [x / 2 for x in s["lower"]]
            s["upper"] = [x / 2 for x in s["upper"]]
            s["b"] = [x / 2 for x in s["b"]]
    _refused_naming(_edit(manipulator, attack), "controller.u_rounding")


def test_a_negative_r_bar_with_X0_replaced_by_its_reach_box_is_refused(manipulator):
    def attack(c):
        c["controller"]["r_bar"] = [-1.0] * 4
        lo, hi = c["controller"]["initial_input_boxes"]["X0_reach"]
        c["sets"]["X0"].update(lower=lo, upper=hi, b=list(hi) + [-x for x in lo])
    _refused_naming(_edit(manipulator, attack), "controller.r_bar")


# ------------------------------------------------------------------ numbers no certificate holds

def _dumped(fn):
    """A text edit made through the dict: Python's json writes NaN and Infinity as such."""
    def edit(text):
        c = json.loads(text)
        fn(c)
        return json.dumps(c)
    return edit


@pytest.mark.parametrize("edit, key", [
    (_dumped(lambda c: c["sets"]["X0"]["lower"].__setitem__(0, float("nan"))), "sets.X0.lower[0]"),
    (_dumped(lambda c: c["sets"]["E"]["upper"].__setitem__(1, float("inf"))), "sets.E.upper[1]"),
    (lambda t: t.replace('"mu": 1e-06', '"mu": 1e400', 1), "controller.mu"),
    (lambda t: t.replace('"N": 20', '"N": 100000000000000000000000', 1), "controller.N"),
    (lambda t: t.replace('"N": 20', '"N": ' + "9" * 5000, 1), "controller.N"),
    (lambda t: t.replace('"verdict": "certified"', '"verdict": "refused", "verdict": "certified"', 1), "verdict"),
])
def test_bad_numbers_and_repeated_keys_exit_2_naming_the_key(edit, key, tmp_path, capsys):
    text = (REPORTS / "manipulator.json").read_text()
    bad = edit(text)
    assert bad != text
    path = tmp_path / "bad.json"
    path.write_text(bad)
    assert recheck_main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f": {key}:" in err or f": {key}[" in err, err


@pytest.mark.parametrize("path, value, key", [
    (("controller", "mu"), -1e-6, "controller.mu"),
    (("controller", "eps"), -1e-9, "controller.eps"),
    (("controller", "tau"), 0.0, "controller.tau"),
    (("controller", "tau"), float("inf"), "controller.tau"),
    (("sets", "E", "upper", 0), float("nan"), "sets.E.upper[0]"),
    (("controller", "N"), 0, "controller.N"),
    (("controller", "r_bar"), [1e-11] * 3, "controller.r_bar"),
    (("claims", 17), {"id": "lemma3", "status": "pass", "kind": "empirical", "detail": "", "witness": None},
     "claims[17].id"),
])
def test_out_of_range_numbers_of_a_dict_certificate_are_refused(manipulator, path, value, key):
    def put(c):
        o = c
        for k in path[:-1]:
            o = o[k]
        if isinstance(o, list) and path[-1] == len(o):
            o.append(value)
        else:
            o[path[-1]] = value
    _refused_naming(_edit(manipulator, put), key)


# ------------------------------------------------------------------ stated fields and their sources

def _one_refuted(results, cid="stated_fields"):
    got = {r["id"]: r for r in results}
    assert got[cid]["status"] == "refuted", got[cid]
    return got[cid]["detail"]


def test_a_float_tau_that_is_not_tau_exact_is_refuted(manipulator):
    c = _edit(manipulator, lambda c: c["controller"].update(tau=0.2))
    r = recheck(c, only=())
    assert "controller.tau" in _one_refuted(r) and not passed(r, c)


def test_a_horizon_other_than_the_plant_files_is_refuted_even_with_plans_to_match(manipulator):
    def attack(c):
        c["controller"]["N"] = 21
        for p in c["controller"]["vertex_plans"]:
            p["plan"].append(p["plan"][-1])
    c = _edit(manipulator, attack)
    r = recheck(c, only=())
    assert "controller.N" in _one_refuted(r) and not passed(r, c)


@pytest.mark.parametrize("old, new, key", [("N = 20", "N = 21", "controller.N"),
                                           ("K = [[-35.7121421540009", "K = [[-35.8", "controller.K")])
def test_a_plant_file_edited_with_its_hash_updated_is_refuted(manipulator, tmp_path, old, new, key):
    from verifiedrmpc.plant import load_plant
    text = load_plant("manipulator").text
    assert old in text
    edited = text.replace(old, new)
    path = tmp_path / "manipulator.toml"
    path.write_text(edited)
    c = _edit(manipulator, lambda c: c["provenance"].update(plant_sha256=hashlib.sha256(edited.encode()).hexdigest()))
    r = recheck(c, str(path), only=())
    assert key in _one_refuted(r)


def test_the_tube_rows_the_online_qp_uses_are_compared_with_the_sets(manipulator):
    """g_S = Z, hS = 0, tV = 0 would let the online QP plan up to Z's edge; a point of S (exact)
    shows h_S > 0 in every direction, so the rows are refuted.  A 0.1 % looser g_S is refuted too."""
    def attack(c):
        t, Z = c["controller"]["tube"], c["sets"]["Z"]
        t["g_S"] = list(Z["upper"]) + [-x for x in Z["lower"]]
        t["hS"] = [0.0] * 8
        t["tV"] = [0.0, 0.0]
    r = recheck(_edit(manipulator, attack), only=())
    detail = _one_refuted(r)
    assert "tube.hS[1]" in detail and "tube.g_S[1]" in detail and "tube.tV[1]" in detail
    looser = _edit(manipulator, lambda c: c["controller"]["tube"].update(
        g_S=[x * 1.001 for x in c["controller"]["tube"]["g_S"]]))
    assert "tube.g_S" in _one_refuted(recheck(looser, only=()))
    # the stated rows of the true certificate hold
    assert _status(recheck(manipulator, only=()))["stated_fields"] == "confirmed"


def test_the_stated_derivation_is_compared_with_the_re_derivation(manipulator):
    c = _edit(manipulator, lambda c: c["derivation"]["u"].__setitem__(0, c["derivation"]["u"][0] + " + x1/1000"))
    got = {r["id"]: r for r in recheck(c, only=["fl_derivation"])}
    assert got["fl_derivation"]["status"] == "refuted" and "derivation.u" in got["fl_derivation"]["detail"]
    c = _edit(manipulator, lambda c: c["derivation"]["M"][2].__setitem__(0, "-cos(x1)"))
    got = {r["id"]: r for r in recheck(c, only=["fl_derivation"])}
    assert got["fl_derivation"]["status"] == "refuted" and "derivation.M[3,1]" in got["fl_derivation"]["detail"]


@pytest.mark.parametrize("claim", ["lemma3", "constraints", "recursive_feasibility"])
def test_a_certified_verdict_with_an_empirical_claim_not_passed_is_refused(manipulator, claim):
    def attack(c):
        for cl in c["claims"]:
            if cl["id"] == claim:
                cl["status"] = "fail"
    c = _edit(manipulator, attack)
    r = recheck(c, only=())
    assert claim in _one_refuted(r, "verdict") and not passed(r, c)


# ------------------------------------------------------------------ evidence only costs time

def _evidence_edit(cert, kind):
    c = copy.deepcopy(cert)
    for items in c["recheck"]["evidence"].values():
        bases = items.get("bases") or []
        if kind == "rows 0-3":
            items["bases"] = [[0, 1, 2, 3] for _ in bases]
        elif kind == "tiny multipliers":
            items["bases"] = [[[0, 1e-300]] for _ in bases]
        else:
            items["bases"] = list(reversed(bases))
            items["trees"] = list(reversed(items.get("trees") or []))
    return c


@pytest.mark.parametrize("kind", ["rows 0-3", "tiny multipliers", "reversed"])
def test_evidence_edits_give_the_verdict_without_evidence(manipulator, kind):
    """Each edit once gave exit 1 and a 'refuted (exact)' initial_feasibility from the loose dual
    bound of a supplied basis; now the result is that of a re-check without evidence."""
    c = _evidence_edit(manipulator, kind)
    r = recheck(c)
    assert passed(r, c), [(x["id"], x["status"], x["detail"][:200]) for x in r if x["status"] != "confirmed"]
    assert not any(x["status"] == "refuted" for x in r)


def test_a_broken_row_formed_with_upper_support_bounds_is_not_a_refutation(manipulator, monkeypatch):
    """If every support bound of S were loose (an upper bound far above the true support), the vertex
    plans would break the rows formed with it: that is *not confirmed*, never *refuted*."""
    from proofs_checks.recheck import linear
    real = linear.Polytope.support
    monkeypatch.setattr(linear.Polytope, "support", lambda self, c: None if (b := real(self, c)) is None else b + 1)
    got = _status(recheck(manipulator, only=["initial_feasibility"], replay=False))
    assert got["initial_feasibility"] == "not confirmed"


def test_polytope_lower_bounds_are_attained_by_exact_points():
    """The lower side of a support: an exact point of the polytope, so ``lower <= support``."""
    from proofs_checks.recheck.linear import Polytope
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(8, 3))
        P = Polytope(A.tolist(), (np.abs(rng.normal(size=8)) + 0.1).tolist())
        c = rng.normal(size=3).tolist()
        lo, up = P.lower(c), P.support(c)
        if up is None:
            continue
        assert lo is not None and lo <= up


# ------------------------------------------------------------------ independence through the entry point

def test_the_console_entry_point_loads_none_of_the_tools_numerics(tmp_path):
    """``verifiedrmpc recheck`` (the console script itself) imports no numerics and no symbolic layer."""
    import shutil
    script = shutil.which("verifiedrmpc")
    if script is None:
        pytest.fail("the console script verifiedrmpc is not installed (pip install . installs it)")
    proc = subprocess.run([sys.executable, "-X", "importtime", script, "recheck", str(REPORTS / "example2d.json")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:]
    loaded = {line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines() if line.startswith("import time")}
    forbidden = ("verifiedrmpc.intervals", "verifiedrmpc.sets", "verifiedrmpc.reach", "verifiedrmpc.rmpc",
                 "verifiedrmpc.sim", "verifiedrmpc.symbolic")
    assert "proofs_checks.recheck" in loaded
    assert not [m for m in loaded if m.startswith(forbidden)], sorted(m for m in loaded if m.startswith("verifiedrmpc"))


# ------------------------------------------------------------------ every field listed

def _paths(cert):
    out = set()
    for key, value in cert.items():
        out.add(key)
        if isinstance(value, dict) and key in SECTIONS_WITH_FIELDS:
            out |= {f"{key}.{k}" for k in value}
    return out


SECTIONS_WITH_FIELDS = ("sets", "controller", "derivation", "provenance", "recheck", "campaign", "design", "timing",
                        "regions", "units", "trajectory", "input_bounds", "given_sets")


def _documented():
    text = (ROOT / "docs" / "recheck.md").read_text()
    part = text.split("## Every field of the certificate", 1)[1].split("\n## ", 1)[0]
    names = set()
    for line in part.splitlines():
        if not line.startswith("| `"):
            continue
        cell = line.split("|")[1]
        section = re.findall(r"`([^`]+)`", cell)[0]
        names.add(section)
        for field in re.findall(r"`([^`]+)`", line.split("|")[2]):
            names.add(f"{section}.{field}")
    return names


@pytest.mark.parametrize("name", ["manipulator", "manipulator-paper-scheme", "example2d", "manipulator-paper"])
def test_every_field_of_a_certificate_is_named_in_the_docs(name):
    cert = json.loads((REPORTS / f"{name}.json").read_text())
    missing = sorted(_paths(cert) - _documented())
    assert not missing, f"docs/recheck.md does not say what checks {missing}"


def test_the_field_list_fails_on_a_field_it_does_not_name(manipulator):
    c = _edit(manipulator, lambda c: c["controller"].update(new_gain=[[1.0]]))
    assert "controller.new_gain" in _paths(c) - _documented()


# ------------------------------------------------------------------ a partial re-check is said

def test_a_partial_re_check_of_a_certified_certificate_never_reads_like_a_full_one(manipulator, monkeypatch):
    from proofs_checks.recheck import attach, claims
    from verifiedrmpc.report import render_report
    c = copy.deepcopy(manipulator)
    monkeypatch.setitem(claims.CHECKS, "v_inner_sound", lambda ctx: ("not confirmed", "undecided in the test"))
    import proofs_checks.recheck as rc
    monkeypatch.setattr(rc, "CHECKS", claims.CHECKS)
    rec = attach(c)
    assert rec["complete"] is False and rec["confirmed"] == rec["of"] - 1
    assert c["verdict"] == "certified"
    assert c["verdict_text"].startswith(f"certified; independent re-check: {rec['of'] - 1} of {rec['of']} confirmed "
                                        "(v_inner_sound: not confirmed, undecided in the test")
    html = render_report(c)
    assert 'class="verdict certified partial"' in html and "independent re-check:" in html
    full = copy.deepcopy(manipulator)
    monkeypatch.undo()
    assert attach(full)["complete"] is True and full["verdict_text"] == manipulator["verdict_text"]


# ------------------------------------------------------------------ the independent attack's findings

def _given(cert, plant=None):
    return {r["id"]: r for r in recheck(cert, plant, only=())}


def test_a_disturbance_the_plant_file_does_not_give_is_refused(manipulator):
    A = [[float(i == j) for j in range(4)] for i in range(4)] + [[-float(i == j) for j in range(4)] for i in range(4)]
    c = _edit(manipulator, lambda c: c["sets"].update(D={"A": A, "b": [1.0] * 8, "lower": [-1.0] * 4, "upper": [1.0] * 4}))
    got = _given(c)["given_sets"]
    assert got["status"] == "refuted"
    assert "disturbance" in got["detail"]


def test_w_sound_tampered_below_an_auto_W_is_refused(manipulator):
    def attack(c):
        Ws = c["sets"]["W_sound"]
        c["sets"]["W_sound"] = {**Ws, "lower": [0.0] * 4, "upper": [0.0] * 4, "b": [0.0] * 8}
    got = _given(_edit(manipulator, attack))["given_sets"]
    assert got["status"] == "refuted" and "W_sound" in got["detail"]


def test_zonotope_rows_that_cut_the_zonotope_are_refused(manipulator):
    c = _edit(manipulator, lambda c: c["sets"]["E_tilde_max"].update(b=[1e-9] * len(c["sets"]["E_tilde_max"]["b"])))
    got = _given(c)["given_sets"]
    assert got["status"] == "refuted" and "E_tilde_max" in got["detail"]


def test_an_x0_reach_that_misses_x0_is_refused(manipulator):
    c = _edit(manipulator, lambda c: c["controller"]["initial_input_boxes"].update(X0_reach=[[0.0] * 4, [0.0] * 4]))
    assert "X0_reach" in _one_refuted(recheck(c, only=()))


@pytest.mark.parametrize("edit", [lambda T: T + ["x1**2"], lambda T: T[:2]])
def test_a_stated_T_of_the_wrong_length_is_refuted(manipulator, edit):
    c = _edit(manipulator, lambda c: c["derivation"].update(T=edit(c["derivation"]["T"])))
    got = {r["id"]: r for r in recheck(c, only=["fl_derivation"])}
    assert got["fl_derivation"]["status"] == "refuted" and "components" in got["fl_derivation"]["detail"]


def test_a_plant_files_x0_larger_than_the_certificates_is_refused(manipulator, tmp_path):
    """The file's X0 is the set of starts the user asks for: x = (π/4, 0, 0, 0) lies in it and T₁(x) = π/4
    exceeds Z₁'s upper bound, so a certificate that kept a smaller X0 does not vouch for it."""
    from verifiedrmpc.plant import load_plant
    text = load_plant("manipulator").text.replace('W = "auto"\n', 'W = "auto"\nX0 = { lower = ["-pi/4", "-pi/4", '
                                                 '"-pi", "-pi"], upper = ["pi/4", "pi/4", "pi", "pi"] }\n', 1)
    assert Fraction(manipulator["sets"]["Z"]["upper"][0]) < Fraction(785, 1000)
    path = tmp_path / "m_x0.toml"
    path.write_text(text)
    c = _edit(manipulator, lambda c: c["provenance"].update(plant_sha256=hashlib.sha256(text.encode()).hexdigest()))
    got = _given(c, str(path))["given_sets"]
    assert got["status"] == "refuted" and "X0" in got["detail"]


# ------------------------------------------------------------------ the stated intersample tube

def _context(cert):
    from proofs_checks.recheck import _plant
    from proofs_checks.recheck.claims import Context
    from proofs_checks.recheck.derive import derive
    plant = _plant(cert, None)
    return Context(cert, plant, derive(plant, cert["derivation"]["relative_degree"]))


@pytest.mark.parametrize("name", ["manipulator", "example2d"])
def test_a_shrunk_intersample_tube_does_not_shrink_the_boxes_of_fl_derivation(name):
    """The certificate's intersample_tube collapsed to the point 0: the boxes T is proven injective
    and R regular on are formed from this checker's own tube, which still holds every simulated
    state between samples (DOP853 of the true plant from corners of Ω' under corner inputs)."""
    from proofs_checks.recheck.preimage import own_tube, preimage
    from .recheck import simulate
    cert = loads((REPORTS / f"{name}.json").read_text())
    n = len(cert["sets"]["intersample_tube"]["lower"])
    c = _edit(cert, lambda c: c["sets"]["intersample_tube"].update(lower=[0.0] * n, upper=[0.0] * n))
    res = _status(recheck(c, only=["fl_derivation"]))
    assert res["fl_derivation"] == "confirmed"
    ctx = _context(c)
    _, omega, _ = preimage(ctx)
    tube, why = own_tube(ctx, omega)
    assert tube is not None, why
    rng = np.random.default_rng(7)
    U = ctx.given("U", False)
    lo, hi = np.array([float(a) for a in tube[0]]), np.array([float(b) for b in tube[1]])
    assert np.all(hi - lo > 0)          # wider than the stated point: the stated tube was not used
    times = np.linspace(0.0, float(ctx.tau), 9)
    for _ in range(12):
        x0 = [float(a if rng.random() < 0.5 else b) for a, b in zip(*omega)]
        u = [float(a if rng.random() < 0.5 else b) for a, b in zip(*U)]
        states, err = simulate(ctx.plant, x0, u, times)
        assert np.all(states >= lo - 10 * err) and np.all(states <= hi + 10 * err)
