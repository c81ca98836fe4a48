"""Unusual inputs on the pendulum example (docs/examples/pendulum.toml): a step that gets no
input, malformed estimates, asymmetric and flat estimation-error sets, an output not zero at the
origin, a zero state weight, and usage errors of the command line.  Each test pins a bug an
independent review of the reach layer, the controller and the certifier found."""

from pathlib import Path

import numpy as np
import pytest

import verifiedrmpc as vr
from verifiedrmpc.cli import main
from verifiedrmpc.errors import DimensionError, LinearizationError
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.rmpc import Controller, design
from verifiedrmpc.sim import TruePlant, analysis

PENDULUM = (Path(__file__).resolve().parents[2] / "docs" / "examples" / "pendulum.toml").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def pendulum():
    d = design(plant_from_text(PENDULUM, "pendulum.toml"))
    assert d.ok, d.reasons
    return d


def test_a_step_without_input_resets_the_history(pendulum):
    """After a step returns no input, the next step must not intersect with reach sets of another
    time (the controller once matched the previous chain by index, not by time)."""
    d = pendulum
    ctrl = Controller(d)
    plant = TruePlant(d.plant)
    x = np.array([d.sets["X0"].lower[0], d.sets["X0"].upper[1]])
    E = np.array([0.0099, 0.0099])
    u_last = np.zeros(1)
    rec = {"x": [x.copy()], "reach": [], "sim_error": []}
    for k in range(8):
        e = E if k % 2 == 0 else -E
        x_hat = x + e if k != 2 else np.array([np.nan, np.nan])
        u, info = ctrl.step(x_hat)
        if k == 2:
            assert u is None and info.source == "none"
            assert any("history is reset" in ev for ev in info.events)
        else:
            assert u is not None
            u_last = np.asarray(u)
        rec["reach"].append([(list(lo), list(hi)) for lo, hi in info.reach] if u is not None else [])
        period = plant.period(x, u_last)
        x = period.x
        rec["x"].append(x.copy())
        rec["sim_error"].append(period.error)
    assert analysis.lemma3(rec, d)["violations"] == 0


def test_malformed_estimates_are_clear_errors(pendulum):
    ctrl = Controller(pendulum)
    for bad in ([0.0], [0.0, 0.0, 0.0], None, 0.0, ["a", "b"]):
        with pytest.raises(DimensionError, match="expected an estimate of 2 numbers"):
            ctrl.step(bad)
    u, info = ctrl.step([np.inf, 0.0])
    assert u is None and info.source == "none"


def test_asymmetric_estimation_error_contains_zero():
    text = PENDULUM.replace("E = { lower = [-0.01, -0.01], upper = [0.01, 0.01] }",
                            "E = { lower = [-0.005, -0.005], upper = [0.01, 0.01] }")
    plant = plant_from_text(text, "pendulum-asymmetric.toml")
    d = design(plant)
    from proofs_checks import Context, e_tilde_sound
    res = e_tilde_sound.check(Context(plant=plant, lin=d.lin, design=d, model=d.model, backend="fast"))
    assert res["status"] == "pass", res


def test_an_output_not_zero_at_the_origin_is_refused():
    text = PENDULUM.replace('output = ["theta"]', 'output = ["theta - 1/10"]')
    plant = plant_from_text(text, "pendulum-shifted.toml")
    d = design(plant)
    assert not d.ok and any("equilibrium" in r for r in d.reasons)
    from proofs_checks import Context, fl_derivation
    res = fl_derivation.check(Context(plant=plant, lin=d.lin, design=d, model=d.model, backend="fast"))
    assert res["status"] == "fail" and "T(0)" in res["detail"] or "T[1]" in res["detail"], res


def test_zero_state_weight_is_a_clear_refusal(tmp_path, capsys):
    text = PENDULUM.replace("Q = [[100, 0], [0, 10]]", "Q = [[0, 0], [0, 0]]")
    path = tmp_path / "pendulum-q0.toml"
    path.write_text(text)
    with pytest.raises(LinearizationError, match="pendulum-q0.toml: controller"):
        design(vr.load_plant(str(path)))
    assert main(["certify", str(path), "--runs", "1", "--steps", "1", "--workers", "1",
                 "--json", str(tmp_path / "c.json"), "--html", str(tmp_path / "c.html")]) == 2
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln.startswith("verifiedrmpc")]
    assert len(err) == 1 and "controller" in err[0] and "Traceback" not in err[0]


def test_flat_estimation_error_polytope_simulates(tmp_path):
    text = PENDULUM.replace("E = { lower = [-0.01, -0.01], upper = [0.01, 0.01] }",
                            "E = { A = [[1, 0], [-1, 0], [0, 1], [0, -1]], b = [0.01, 0.01, 0, 0] }")
    path = tmp_path / "pendulum-flatE.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--steps", "3", "--noise", "vertex"]) in (0, 1)


def test_negative_seed_and_shared_output_path_are_usage_errors(tmp_path, capsys):
    assert main(["simulate", "manipulator", "--steps", "3", "--seed", "-1"]) == 2
    assert "non-negative integer" in capsys.readouterr().err
    same = str(tmp_path / "o.json")
    assert main(["certify", "manipulator", "--json", same, "--html", same]) == 2
    assert "same file" in capsys.readouterr().err
