"""Command line: plants, derive (text and JSON, with its checks), printed-formula comparison, usage errors."""

import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import verifiedrmpc as vr
from verifiedrmpc.cli import main

from .conftest import VALID_PLANT


def test_plants_lists_each_embedded_plant_with_a_description(capsys):
    assert main(["plants"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [ln.split("\t")[0] for ln in lines]
    assert names == sorted(names)
    assert {"manipulator", "manipulator-paper", "example2d", "coupled-oscillators"} <= set(names)
    assert all(len(ln.split("\t")) == 2 and ln.split("\t")[1] for ln in lines)


def test_derive_prints_and_writes_json(tmp_path, capsys):
    path = tmp_path / "d.json"
    assert main(["derive", "coupled-oscillators", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "relative degree: (2, 2)" in out and "R[1,2] = 3*cos(x2)*cos(x3)/10" in out
    assert "G[2,2] = 3*cos(x3)/10" in out and "f[3] = x1**2/5 + x4" in out
    data = json.loads(path.read_text())
    assert data["relative_degree"] == [2, 2]
    assert data["T"][3] == "x1**2/5 + x4"
    assert len(data["hessians"]) == 4 and len(data["M"]) == 4
    assert data["A_float"][0][1] == pytest.approx(0.1)
    assert data["T_inv"] is not None


def test_derive_reports_where_the_paper_disagrees(tmp_path, capsys):
    path = tmp_path / "p.json"
    assert main(["derive", "manipulator-paper", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "T[4]: DIFFERS, the derivation wins" in out and "printed - derived = 2*x2*cos(x1)" in out
    assert "T[3]: agrees" in out
    comparison = {c["quantity"]: c for c in json.loads(path.read_text())["printed_comparison"]}
    assert comparison["T[4]"]["status"] == "differs"
    assert comparison["b[1]"]["status"] == "differs"
    assert comparison["R[1,1]"]["status"] == "agrees"
    w = comparison["T[4]"]["witness"]
    assert float(w["printed_value"]) != pytest.approx(float(w["derived_value"]))


def test_printed_section_is_validated(tmp_path, capsys):
    bad = VALID_PLANT + '\n[printed]\nT = ["x1"]\n'
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    assert main(["derive", str(path)]) == 2
    assert "printed.T: expected a list of 2 expressions" in capsys.readouterr().err


def test_positions_count_from_1_in_loader_errors_derive_output_and_comparison(tmp_path, capsys):
    """One convention: the second entry of f is f[2] in derive's output, dynamics.f[2] in a loader
    error, T[2] in the printed comparison (text and JSON)."""
    assert main(["derive", "example2d", "--json", str(tmp_path / "d.json")]) == 0
    out = capsys.readouterr().out
    assert "  f[2] = -x1**2" in out and "  G[2,1] = 1" in out and "  T[2] = sin(x2)" in out
    assert "  M[2,2] = cos(x2)" in out and "  R[1,1] = cos(x2)" in out and "  x[2] = asin(z2)" in out
    assert "  T[2]: agrees" in out and "f[0]" not in out and "T[0]" not in out
    labels = [c["quantity"] for c in json.loads((tmp_path / "d.json").read_text())["printed_comparison"]]
    assert labels == ["T[1]", "T[2]", "u[1]"]
    bad = tmp_path / "bad.toml"
    bad.write_text(VALID_PLANT.replace('"-a*x1**2"', '"-a*x9**2"'))
    assert main(["derive", str(bad)]) == 2
    assert f"{bad}: dynamics.f[2]: unknown name 'x9'" in capsys.readouterr().err


def test_derive_prints_the_checks_on_x_plus_e(capsys, tmp_path):
    assert main(["derive", "example2d", "--json", str(tmp_path / "d.json")]) == 0
    out = capsys.readouterr().out
    assert re.search(r"checks on the box X \+ E = \[-1\.5935, 1\.5935\] x \[-1\.0699, 1\.0699\]", out)
    assert re.search(r"R\(x\) nonsingular: pass: R\(x\) = cos\(x2\) is positive on the box", out)
    assert "M(x) regular (T injective): pass: M(box) is regular" in out
    assert "T^-1(T(x)) = x: pass: T^-1(T(x)) = x on the box: x2 in [-pi/2, pi/2]" in out
    assert "T(0) = 0, f(0) = 0: pass" in out
    assert "    x2 in [-pi/2, pi/2] (asin(sin(y)) = y)" in out      # the branch condition of T^-1
    data = json.loads((tmp_path / "d.json").read_text())
    checks = data["checks"]
    assert {k: checks[k]["status"] for k in ("R_nonsingular", "M_regular", "T_inv_branch", "equilibrium")} == \
        dict.fromkeys(("R_nonsingular", "M_regular", "T_inv_branch", "equilibrium"), "pass")
    assert checks["R_nonsingular"]["sign"] == 1
    assert checks["box"]["sets"] == "X + E"
    # the box is an outer enclosure of X + E: pi/2 + 0.0227 rounded outward
    assert checks["box"]["upper"][0] >= 1.5707963267948966 + 0.0227 and checks["box"]["upper"][0] < 1.5936
    assert data["T_inv_conditions"] == [{"expression": "x2", "kind": "closed", "lower": "-pi/2", "upper": "pi/2",
                                         "step": "asin(sin(y)) = y"}]
    assert data["constraints"] == "continuous"


def test_derive_reports_a_failed_check_but_stays_informational(tmp_path, capsys):
    """R = x1 vanishes inside X: derive says FAIL with the point, and still exits 0."""
    text = (VALID_PLANT.replace('f = ["sin(x2)", "-a*x1**2"]', 'f = ["x2", "0"]')
            .replace('G = [["0"], ["b2"]]', 'G = [["0"], ["x1"]]'))
    path = tmp_path / "singular.toml"
    path.write_text(text)
    assert main(["derive", str(path)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"R\(x\) nonsingular: FAIL: R\(x\) = x1 is singular inside the box: R = 0 exactly at "
                     r"\(x1 = 0\.0, x2 = -?\d\.\d+(e-\d+)?\)", out)


def test_linearization_errors_name_the_plant_file(tmp_path, capsys):
    path = tmp_path / "zero-dynamics.toml"
    path.write_text(VALID_PLANT.replace('output = ["x1"]', 'output = ["x2"]'))
    assert main(["derive", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"verifiedrmpc: error: {path}: relative degrees (1,) sum to 1 < n = 2: the plant has zero dynamics "
                   "and is not feedback linearizable by this output (choose another output)\n")
    with pytest.raises(vr.LinearizationError) as info:
        vr.linearize(vr.load_plant(str(path)))
    assert info.value.source == str(path) and str(info.value).startswith(f"{path}: relative degrees")


def test_bare_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith("usage: verifiedrmpc") and "derive" in captured.out and "plants" in captured.out
    assert captured.err == ("verifiedrmpc: error: no command given (expected one of plants, derive, simulate, certify, "
                            "tune, recheck, covers; see the help above)\n")


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"verifiedrmpc {vr.__version__}\n"


def test_the_package_and_its_metadata_state_one_version():
    """pyproject.toml's version is the package's ``__version__`` (a bump changes both)."""
    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text(encoding="utf-8"))
    assert pyproject["project"]["version"] == vr.__version__


@pytest.mark.parametrize("target, message", [
    ("missing-dir/d.json", "no such directory"),
    (".", "it is a directory"),
])
def test_bad_json_path_fails_before_the_derivation(tmp_path, capsys, target, message):
    path = tmp_path / target
    assert main(["derive", "manipulator", "--json", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""                     # nothing derived, nothing printed
    assert captured.err.startswith(f"verifiedrmpc: error: cannot write {path}: {message}")
    assert captured.err.count("\n") == 1


def test_usage_errors_are_one_line_exit_2(capsys):
    assert main(["derive"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plant" in err
    assert main(["frobnicate"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_python_dash_m_runs():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-m", "verifiedrmpc", "plants"], capture_output=True, text=True,
                          timeout=120, env=env)
    assert proc.returncode == 0 and "manipulator" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "verifiedrmpc"], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2 and proc.stdout.startswith("usage:") and proc.stderr.count("\n") == 1
