"""``verifiedrmpc certify``: exit status 0 certified / 1 refused / 2 bad input / 3 failed
campaign / 130 interrupted, the default output paths ``reports/<plant>.json|html``, hostile plant
files (exit 2, one line, nothing executed, nothing written), and interrupted runs that leave no
certificate behind."""

import json
import os
import pathlib
import subprocess
import sys

import jsonschema
import pytest

import proofs_checks as pc
import verifiedrmpc
from verifiedrmpc.cli import main
from verifiedrmpc.errors import CampaignError

from .conftest import VALID_PLANT, design_of

TINY = ["--runs", "2", "--steps", "5", "--workers", "1"]


def _reject_constant(token):
    raise ValueError(f"non-standard JSON constant {token} in a certificate")


def _read_certificate(path):
    cert = json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)
    jsonschema.Draft202012Validator(pc.load_schema()).validate(cert)
    return cert


def _claims_table(out):
    """``{claim id: status}`` from the printed table (rows ``id kind status detail``)."""
    rows = {}
    for line in out.splitlines():
        words = line.split()
        if len(words) >= 3 and words[0] in pc.CLAIM_IDS:
            assert words[1] in ("rigorous", "empirical"), line
            rows[words[0]] = words[2]
    return rows


@pytest.fixture
def cached_design(monkeypatch):
    """``certify manipulator`` reuses the session's design (saves its offline design)."""
    cached = {"manipulator": design_of("manipulator")}        # computed before the patch below

    def design(plant, backend="fast", progress=None):
        return cached[plant.name]
    monkeypatch.setattr("verifiedrmpc.rmpc.design", design)


@pytest.fixture
def design_calls(monkeypatch):
    """Records every call of the offline design; a run that must stop at the input never calls it."""
    calls = []

    def design(plant, backend="fast", progress=None):
        calls.append(plant)
        raise AssertionError("the offline design must not run on bad input")
    monkeypatch.setattr("verifiedrmpc.rmpc.design", design)
    return calls


# ----------------------------------------------------------------------------- exit 0 and 1
def test_default_plant_is_certified_exit_0_with_reports_at_the_default_paths(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["certify"] + TINY)
    out, err = capsys.readouterr()
    assert code == 0, err
    assert sorted(os.listdir(tmp_path)) == ["reports"]
    assert sorted(os.listdir(tmp_path / "reports")) == ["manipulator.html", "manipulator.json"]   # no temp files left
    cert = _read_certificate(tmp_path / "reports" / "manipulator.json")
    assert cert["plant"] == "manipulator" and cert["verdict"] == "certified"
    assert cert["campaign"]["runs"] == 2 and cert["campaign"]["steps"] == 5
    html = (tmp_path / "reports" / "manipulator.html").read_text(encoding="utf-8")
    assert "<html" in html.lower() and "certified" in html
    assert _claims_table(out) == {claim_id: "pass" for claim_id in pc.CLAIM_IDS}
    assert "verdict: certified under the tube scheme: every claim holds" in out
    assert "certificate: reports/manipulator.json; report: reports/manipulator.html" in out


def test_paper_configuration_is_refused_exit_1_with_its_failing_claims(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["certify", "manipulator-paper"] + TINY)
    out, err = capsys.readouterr()
    assert code == 1, err
    cert = _read_certificate(tmp_path / "reports" / "manipulator-paper.json")
    assert (tmp_path / "reports" / "manipulator-paper.html").is_file()
    assert cert["verdict"] == "refused" and cert["campaign"] is None
    rows = _claims_table(out)
    assert rows["z_sound"] == rows["x0_sound"] == rows["w_sound"] == "fail"
    assert "design refused:" in out and "verdict: refused under the paper's scheme (Algorithm 1):" in out


def test_explicit_paths_are_used_and_no_default_directory_is_made(tmp_path, monkeypatch, capsys, cached_design):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    code = main(["certify", "--json", "out/c.json", "--html", "out/r.html"] + TINY)
    assert code == 0, capsys.readouterr().err
    assert sorted(os.listdir(tmp_path)) == ["out"]
    assert sorted(os.listdir(tmp_path / "out")) == ["c.json", "r.html"]
    assert _read_certificate(tmp_path / "out" / "c.json")["verdict"] == "certified"


def test_certificate_records_the_command_line_given_to_main(tmp_path, monkeypatch, capsys, cached_design):
    monkeypatch.chdir(tmp_path)
    argv = ["certify", "manipulator", "--runs", "1", "--steps", "3", "--seed", "5", "--workers", "1"]
    code = main(argv)
    assert code in (0, 1), capsys.readouterr().err
    p = _read_certificate(tmp_path / "reports" / "manipulator.json")["provenance"]
    assert p["seed"] == 5
    assert p["command"] == ["verifiedrmpc"] + argv


# ----------------------------------------------------------------------------- exit 2: usage
def _usage_cases(tmp_path):
    return {
        "unknown plant": ["certify", "no-such-plant"],
        "runs zero": ["certify", "--runs", "0"],
        "steps negative": ["certify", "--steps", "-3"],
        "workers not a number": ["certify", "--workers", "two"],
        "seed not a number": ["certify", "--seed", "x"],
        "unknown backend": ["certify", "--backend", "slow"],
        "unknown option": ["certify", "--bogus"],
        "two plants": ["certify", "manipulator", "example2d"],
        "json in a missing directory": ["certify", "--json", str(tmp_path / "missing" / "c.json")],
        "json is a directory": ["certify", "--json", str(tmp_path)],
        "html in a missing directory": ["certify", "--html", str(tmp_path / "missing" / "r.html")],
        "missing plant file": ["certify", str(tmp_path / "none.toml")],
    }


@pytest.mark.parametrize("case", list(_usage_cases(pathlib.Path("."))))
def test_bad_usage_exits_2_with_one_line_and_does_no_work(case, tmp_path, monkeypatch, capsys, design_calls):
    monkeypatch.chdir(tmp_path)
    code = main(_usage_cases(tmp_path)[case])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.startswith("verifiedrmpc") and err.count("\n") == 1 and "Traceback" not in err, err
    assert design_calls == []
    assert os.listdir(tmp_path) == []                    # no reports/ directory, no file


def test_a_plant_that_is_not_feedback_linearizable_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "zero-dynamics.toml"
    path.write_text(VALID_PLANT.replace('output = ["x1"]', 'output = ["x2"]'), encoding="utf-8")
    code = main(["certify", str(path)] + TINY)
    err = capsys.readouterr().err
    assert code == 2
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"verifiedrmpc: error: {path}: relative degrees (1,) sum to 1 < n = 2"), err
    assert "Traceback" not in err
    assert os.listdir(tmp_path / "reports") == []


# ----------------------------------------------------------------------------- hostile plant files
MARKER = "PWNED"          # replaced by a path in the test's directory: the file must never appear


def _sub(old, new, text=VALID_PLANT):
    assert old in text, old
    return text.replace(old, new, 1)


_TOUCH = f"__import__('pathlib').Path('{MARKER}').touch()"
_OPEN = f"open('{MARKER}', 'w')"

HOSTILE = {
    # code injection: each would create the marker file if anything in it were executed
    "os.system": _sub('"sin(x2)"', f'"__import__(\'os\').system(\'touch {MARKER}\')"'),
    "pathlib touch": _sub('"sin(x2)"', f'"{_TOUCH}"'),
    "open": _sub('"sin(x2)"', f'"{_OPEN}"'),
    "exec": _sub('"sin(x2)"', f'"exec(\\"{_OPEN}\\")"'),
    "eval": _sub('"sin(x2)"', f'"eval(\\"{_OPEN}\\")"'),
    "lambda": _sub('"-a*x1**2"', f'"(lambda: {_OPEN})()"'),
    "dunder attribute chain": _sub('"-a*x1**2"', '"x1.__class__.__base__.__subclasses__()"'),
    "comprehension": _sub('"-a*x1**2"', f'"[{_OPEN} for _ in (1,)][0]"'),
    "walrus": _sub('"-a*x1**2"', f'"(q := {_OPEN})"'),
    "f-string": _sub('"-a*x1**2"', '"f\'{open(\\"%s\\", \\"w\\")}\'"' % MARKER),
    "call inside sin": _sub('"sin(x2)"', f'"sin({_TOUCH})"'),
    "payload in a set bound": _sub('upper = ["pi/2", "pi/3"]', f'upper = ["pi/2", "{_TOUCH}"]'),
    "payload in a parameter": _sub('b2 = "2*a"', f'b2 = "{_TOUCH}"'),
    "payload in G": _sub('G = [["0"], ["b2"]]', f'G = [["0"], ["{_TOUCH}"]]'),
    "payload in K": _sub('R = "identity"', f'R = "identity"\nK = [["{_TOUCH}", 1]]'),
    "payload in printed": VALID_PLANT + f'\n[printed]\nT = ["{_TOUCH}", "x2"]\n',
    "payload as a TOML key": _sub('name = "test plant"', f'name = "test plant"\n"{_TOUCH}" = 1'),
    "attribute access": _sub('"sin(x2)"', '"x2.real"'),
    "subscript": _sub('"-a*x1**2"', '"x1[0]"'),
    # resource exhaustion
    "huge exponent": _sub('"-a*x1**2"', '"x1**1000000"'),
    "tower of exponents": _sub('"-a*x1**2"', '"x1**9**9**9"'),
    "huge constant power": _sub('"-a*x1**2"', '"9**9**9**9"'),
    "very long expression": _sub('"-a*x1**2"', '"' + "+x1" * 1000 + '"'),
    "deep parentheses": _sub('"-a*x1**2"', '"' + "(" * 500 + "x1" + ")" * 500 + '"'),
    # malformed files
    "empty file": "",
    "toml syntax error": VALID_PLANT + "\n[[[",
    "expression syntax error": _sub('"-a*x1**2"', '"x1 +* 2"'),
    "unknown top-level key": _sub('name = "test plant"', 'name = "t"\ncolour = 1'),
    "unknown set": _sub('W = "auto"', 'W = "auto"\nY = "auto"'),
    "unknown controller key": _sub('R = "identity"', 'R = "identity"\nx_e = [0, 0]'),
    "G wrong rows": _sub('G = [["0"], ["b2"]]', 'G = [["0"]]'),
    "f wrong length": _sub('f = ["sin(x2)", "-a*x1**2"]', 'f = ["sin(x2)"]'),
    "non-square system": _sub('output = ["x1"]', 'output = ["x1", "x2"]'),
    "set of wrong dimension": _sub("U = { lower = [-2], upper = [2] }", "U = { lower = [-2, -1], upper = [2, 1] }"),
    "empty H-polytope": _sub("U = { lower = [-2], upper = [2] }", "U = { A = [[1], [-1]], b = [-1, -1] }"),
    "lower above upper": _sub('lower = ["-pi/2", "-pi/3"]', 'lower = ["-pi/2", "2"]'),
    "E not containing 0": _sub("E = { lower = [-0.01, -0.01]", "E = { lower = [0.001, -0.01]"),
    "NaN bound": _sub("lower = [-2]", "lower = [nan]"),
    "infinite tau": _sub("tau = 0.1", "tau = inf"),
    "horizon zero": _sub("N = 5", "N = 0"),
    "indefinite Q": _sub('Q = "identity"', "Q = [[1, 0], [0, -1]]"),
    "duplicate state": _sub('states = ["x1", "x2"]', 'states = ["x1", "x1"]'),
    "file too large": VALID_PLANT + "#" * 200_001 + "\n",
}


def _write_hostile(tmp_path, label):
    marker = tmp_path / MARKER
    text = HOSTILE[label].replace(MARKER, str(marker))
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    return path, marker


def test_there_are_at_least_24_hostile_files():
    assert len(HOSTILE) >= 24
    assert sum(MARKER in text for text in HOSTILE.values()) >= 12       # that many try to run code


@pytest.mark.parametrize("payload", [_TOUCH, _OPEN + ".close()"], ids=["pathlib touch", "open"])
def test_the_marker_detects_execution(payload, tmp_path):
    """The side effect the hostile-file tests watch for does happen when a payload is run."""
    marker = tmp_path / MARKER
    eval(payload.replace(MARKER, str(marker)))          # noqa: S307 - the control experiment
    assert marker.exists()


@pytest.mark.parametrize("label", list(HOSTILE))
def test_hostile_plant_file_exits_2_with_one_line_and_nothing_executed(label, tmp_path, monkeypatch, capsys,
                                                                       design_calls):
    path, marker = _write_hostile(tmp_path, label)
    monkeypatch.chdir(tmp_path)
    code = main(["certify", str(path)] + TINY)
    out, err = capsys.readouterr()
    assert code == 2, err
    assert out == ""
    assert err.startswith(f"verifiedrmpc: error: {path}: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    assert not marker.exists(), "the plant file ran code"
    assert design_calls == []                                 # no stage after the loader ran
    assert sorted(os.listdir(tmp_path)) == ["hostile.toml"]   # nothing written


def test_binary_plant_file_exits_2(tmp_path, monkeypatch, capsys, design_calls):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00name = 1")
    assert main(["certify", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not UTF-8" in err
    assert design_calls == [] and sorted(os.listdir(tmp_path)) == ["binary.toml"]


def test_hostile_file_in_a_real_process_runs_nothing(tmp_path):
    path, marker = _write_hostile(tmp_path, "os.system")
    root = os.path.dirname(os.path.dirname(os.path.abspath(verifiedrmpc.__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + sys.path))
    proc = subprocess.run([sys.executable, "-m", "verifiedrmpc", "certify", str(path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == "" and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not marker.exists()
    assert sorted(os.listdir(tmp_path)) == ["hostile.toml"]


# ----------------------------------------------------------------------------- interrupted / failed runs
def _interrupt_in_run_campaign(monkeypatch):
    def run_campaign(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr("verifiedrmpc.sim.campaign.run_campaign", run_campaign)


def _interrupt_during_the_runs(monkeypatch):
    """Ctrl-C arriving while the runs execute: run_campaign turns it into CampaignInterrupted."""
    def execute(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr("verifiedrmpc.sim.executors.run_in_process", execute)


@pytest.mark.parametrize("previous", [None, '{"verdict": "an older certificate"}\n'], ids=["no file", "older file"])
@pytest.mark.parametrize("interrupt", [_interrupt_in_run_campaign, _interrupt_during_the_runs],
                         ids=["run_campaign raises", "during the runs"])
def test_interrupted_certify_exits_130_and_writes_no_certificate(interrupt, previous, tmp_path, monkeypatch, capsys,
                                                                 cached_design):
    monkeypatch.chdir(tmp_path)
    reports = tmp_path / "reports"
    reports.mkdir()
    if previous is not None:
        (reports / "manipulator.json").write_text(previous, encoding="utf-8")
    interrupt(monkeypatch)
    code = main(["certify"] + TINY)
    err = capsys.readouterr().err
    assert code == 130
    assert err.strip().splitlines()[-1] == "verifiedrmpc: interrupted" and "Traceback" not in err
    expected = [] if previous is None else ["manipulator.json"]
    assert sorted(os.listdir(reports)) == expected            # no new certificate, report or temp file
    if previous is not None:
        assert (reports / "manipulator.json").read_text(encoding="utf-8") == previous


def test_failed_campaign_exits_3_and_writes_no_certificate(tmp_path, monkeypatch, capsys, cached_design):
    monkeypatch.chdir(tmp_path)

    def run_campaign(*args, **kwargs):
        raise CampaignError("a campaign worker process died (run 1)")
    monkeypatch.setattr("verifiedrmpc.sim.campaign.run_campaign", run_campaign)
    code = main(["certify"] + TINY)
    err = capsys.readouterr().err
    assert code == 3
    assert err.strip().splitlines()[-1] == ("verifiedrmpc: error: the campaign failed, no certificate was written: "
                                            "a campaign worker process died (run 1)")
    assert os.listdir(tmp_path / "reports") == []
