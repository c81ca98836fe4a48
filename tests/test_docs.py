"""The documentation stays true: the worked example of docs/example.md is rerun (certified, and
its refusals), every Python block of docs/api.md runs, and docs/ stands alone (no reference to
files outside the repository, no broken relative link)."""

import io
import json
import re
import time
from pathlib import Path

import pytest

import verifiedrmpc as vr
from verifiedrmpc.cli import main
from verifiedrmpc.plant import plant_from_text

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PLANT = DOCS / "examples" / "pendulum.toml"
EXAMPLE = (DOCS / "example.md").read_text(encoding="utf-8")
#: The campaign of docs/example.md, section 3.
CAMPAIGN = ["--runs", "5", "--steps", "30"]


def _doc_files():
    return sorted(p for p in DOCS.rglob("*") if p.is_file())


def _variant(tmp_path, old, new, name):
    """The example's plant file with one change (as docs/example.md section 6 describes it)."""
    text = PLANT.read_text(encoding="utf-8")
    assert old in text, f"the example plant no longer contains {old!r}"
    path = tmp_path / name
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def _row(margins, name):
    return next(r for r in margins if r["row"] == name)


# ----------------------------------------------------------------------------- stand-alone docs

def test_docs_cite_nothing_outside_the_repository():
    for path in _doc_files():
        text = path.read_text(encoding="utf-8")
        for banned in ("DESIGN.md", "../shared", "shared/DESIGN"):
            assert banned not in text, f"{path.relative_to(ROOT)} mentions {banned!r}"


def _slug(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def test_relative_links_and_anchors_resolve():
    link = re.compile(r"\]\(([^)\s]+)\)")
    checked = 0
    for path in DOCS.glob("*.md"):
        for target in link.findall(path.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):
                continue
            file_part, _, anchor = target.partition("#")
            dest = (path.parent / file_part).resolve() if file_part else path
            assert dest.exists(), f"{path.name}: broken link {target}"
            if anchor:
                headings = re.findall(r"^#+ (.+)$", dest.read_text(encoding="utf-8"), re.M)
                assert anchor in {_slug(h) for h in headings}, f"{path.name}: no anchor #{anchor} in {dest.name}"
            checked += 1
    assert checked > 20


def test_tables_have_as_many_cells_in_every_row_as_in_their_header():
    """A ``|`` inside a code span still splits a Markdown table cell unless written ``\\|``."""
    for path in DOCS.glob("*.md"):
        header, in_code = None, False
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if line.startswith("```"):
                in_code = not in_code
                continue
            if in_code or not line.startswith("|"):
                header = None
                continue
            cells = len(re.findall(r"(?<!\\)\|", line))
            header = cells if header is None else header
            assert cells == header, f"{path.name}:{number}: {cells - 1} cells, the header has {header - 1}"


def test_example_page_quotes_the_plant_file_as_it_is():
    quoted = re.search(r"```toml\n(.*?)```", EXAMPLE, re.S).group(1)
    body = "".join(ln + "\n" for ln in PLANT.read_text(encoding="utf-8").splitlines() if not ln.startswith("#"))
    assert quoted.strip() == body.strip()


# ----------------------------------------------------------------------------- api.md

def test_every_python_block_of_the_api_page_runs(monkeypatch, capsys):
    text = (DOCS / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 10
    monkeypatch.chdir(ROOT)               # the page says: run in the repository's root directory
    namespace = {"__name__": "__main__"}  # the campaign blocks are guarded as scripts must be
    t0 = time.perf_counter()
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/api.md, python block {i + 1}", "exec"), namespace)
    assert time.perf_counter() - t0 < 60, "the api.md examples must stay fast"
    # a few results the page states in its comments
    assert namespace["lin"].relative_degree == (2,)
    assert namespace["d"].ok and namespace["d2"].ok
    assert namespace["info"].source == "qp"
    assert namespace["result"]["qp_solves"] == 10 and namespace["result"]["fallbacks"] == 0
    assert namespace["cert"]["verdict"] == "certified"
    out = capsys.readouterr().out
    assert "controller.N: expected a horizon between 1 and 200, found 0" in out


# ----------------------------------------------------------------------------- example.md

def test_worked_example_is_certified_with_the_numbers_the_page_quotes(tmp_path, capsys):
    json_path, html_path = tmp_path / "pendulum.json", tmp_path / "pendulum.html"
    out = io.StringIO()
    status = main(["certify", str(PLANT), *CAMPAIGN, "--json", str(json_path), "--html", str(html_path)], out=out)
    text = out.getvalue()
    assert status == 0, text
    assert ("verdict: certified under the paper's scheme (Algorithm 1): every claim holds; constraints hold at all "
            "times (between samples too)") in text
    assert "claim lemma3" in capsys.readouterr().err          # progress on standard error
    cert = json.loads(json_path.read_text(encoding="utf-8"))
    import jsonschema
    import proofs_checks
    jsonschema.validate(cert, proofs_checks.load_schema())
    assert cert["verdict"] == "certified"
    assert {c["id"]: c["status"] for c in cert["claims"]} == {
        i: ("not_applicable" if i == "tube_invariant" else "pass") for i in proofs_checks.CLAIM_IDS}
    sets = cert["sets"]
    # section 4 of docs/example.md
    assert sets["Z"]["upper"] == pytest.approx([0.5980120999738574, 0.5980120999738574], rel=1e-6)
    assert sets["X0"]["upper"] == pytest.approx([0.40937649157307876, 0.577432501403043], rel=1e-6)
    assert sets["W_sound"]["upper"] == pytest.approx([0.00025117641453349063, 0.006802171396612964], rel=1e-6)
    assert sets["V_inner_global"]["upper"] == pytest.approx([2.367957322529429], rel=1e-9)
    assert sets["intersample_tube"]["upper"] == pytest.approx([0.6728903523011677, 0.9563751603527302], rel=1e-6)
    assert len(sets["C_p"]["b"]) == 12
    margins = cert["design"]["margins"]
    assert _row(margins, "z1 <= 0.598")["sum_L_W_hat"] == pytest.approx(0.146, abs=5e-4)
    assert _row(margins, "z1 <= 0.598")["slack"] == pytest.approx(0.442, abs=5e-3)
    assert _row(margins, "z2 <= 0.598")["sum_L_W_hat"] == pytest.approx(0.251, abs=5e-4)
    assert _row(margins, "v1 <= 2.368")["sum_KL_W_hat"] == pytest.approx(0.744, abs=5e-4)
    assert min(r["slack_fraction"] for r in margins) == pytest.approx(0.49, abs=5e-3)
    claims = {c["id"]: c for c in cert["claims"]}
    assert "radius 0.176" in claims["pf_nonempty"]["detail"]
    assert "all 4 vertices" in claims["initial_feasibility"]["detail"]
    campaign = cert["campaign"]
    assert campaign["strategies"] == ["uniform", "vertex", "bang-bang", "bias", "adversarial"]
    assert (campaign["qp_solves"], campaign["infeasible"], campaign["fallbacks"]) == (150, 0, 0)
    assert campaign["stability_entry_steps"] == [6, 7, 1, 0, 10]
    for key in ("state_violations", "input_violations", "lemma3_violations", "nesting_violations",
                "recursive_feasibility_violations", "stability_violations"):
        assert campaign[key] == 0, key
    html = html_path.read_text(encoding="utf-8")
    assert "<strong>Certified</strong> under the paper" in html
    # the page quotes these very numbers
    for quoted in ("0.5980120999738574", "0.006802171396612964", "[-2.367957322529429]", "[6, 7, 1, 0, 10]",
                   "150 QP solves", "radius 0.176", "slack 0.337"):
        assert quoted in EXAMPLE, quoted


def test_tripled_estimation_error_is_refused_with_the_margin_table_the_page_shows(tmp_path):
    path = _variant(tmp_path, "0.01", "0.03", "pendulum-e003.toml")
    out = io.StringIO()
    status = main(["certify", str(path), *CAMPAIGN, "--json", str(tmp_path / "r.json"),
                   "--html", str(tmp_path / "r.html")], out=out)
    text = out.getvalue()
    assert status == 1
    assert "design refused: Y is empty: the tightening uses up the margin of some row" in text
    for line in re.findall(r"^  [zv]\d .*$", text, re.M):      # the margin table, as printed
        assert line in EXAMPLE, line
    assert ("verdict: refused under the paper's scheme (Algorithm 1): x0_sound, cp_invariant, pf_nonempty, "
            "initial_feasibility, lemma3") in text
    cert = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))
    assert cert["campaign"] is None
    assert _row(cert["design"]["margins"], "z2 <= 0.598")["slack"] == pytest.approx(-0.15, abs=5e-3)
    assert cert["sets"]["W_sound"]["upper"] == pytest.approx([0.00036, 0.0090], rel=2e-2)


def test_tripled_estimation_error_is_certified_under_the_tube_scheme_as_the_page_says(tmp_path):
    text = PLANT.read_text(encoding="utf-8").replace("0.01", "0.03")
    text = text.replace('constraints = "continuous"', 'constraints = "continuous"\nscheme = "tube"', 1)
    d = vr.design(plant_from_text(text, source="pendulum-e003-tube.toml"))
    assert d.ok, d.reasons
    assert _row(d.margins, "z1 <= 0.6877")["S"] == pytest.approx(0.0599, abs=5e-4)
    assert _row(d.margins, "z2 <= 0.598")["S"] == pytest.approx(0.156, abs=5e-4)
    assert d.sets["X0"].upper == pytest.approx([0.514, 0.354], abs=5e-4)
    assert len(d.sets["Z0"].exact_vertices) == 8
    flat = " ".join(EXAMPLE.split())
    assert "X0, is `±(0.514, 0.354)`" in flat and "Z0 a polygon of 8 vertices" in flat
    assert "S takes 0.0599 of `z₁` and 0.156 of `z₂`" in flat


@pytest.mark.parametrize("e, status", [("0.015", "ok"), ("0.02", "ok"), ("0.025", "refused")])
def test_envelope_of_the_estimation_error(e, status):
    plant = plant_from_text(PLANT.read_text(encoding="utf-8").replace("0.01", e), source=f"pendulum-{e}.toml")
    assert vr.design(plant).status == status
    sentence = " ".join("""the design is `ok` at E = 0.01 (above), 0.015 and 0.02 per
        coordinate and refused at 0.025 and 0.03.""".split())
    assert sentence in " ".join(EXAMPLE.split())


def test_angle_dependent_torque_gain_passes_v_inner_sound():
    """docs/example.md: with R = 1 + 0.3 cos(theta) the design is ok and V_inner_global, pulled in
    by the design's margin, re-verifies."""
    from proofs_checks import v_inner_sound
    from proofs_checks.base import Context
    text = PLANT.read_text(encoding="utf-8").replace('G = [["0"], ["1"]]', 'G = [["0"], ["1 + 0.3*cos(theta)"]]')
    plant = plant_from_text(text, source="pendulum-gain.toml")
    d = vr.design(plant)
    assert d.ok
    result = v_inner_sound.check(Context(plant=plant, lin=d.lin, design=d, model=d.model, backend="fast"))
    assert result["status"] == "pass"
    flat = " ".join(EXAMPLE.split())
    assert 'G = [["0"], ["1 + 0.3*cos(theta)"]]' in flat and "pulls `V_inner_global` in by 2⁻²⁰" in flat


def test_cli_page_lists_the_embedded_plants_as_the_command_prints_them(capsys):
    page = (DOCS / "cli.md").read_text(encoding="utf-8")
    block = re.search(r"\$ verifiedrmpc plants\n(.*?)```", page, re.S)
    assert block, "docs/cli.md has no `$ verifiedrmpc plants` block"
    assert main(["plants"]) == 0
    assert block.group(1) == capsys.readouterr().out


def test_method_page_quotes_the_default_manipulator_as_designed():
    """Section 17 quotes the default plant's E, W_sound, Z and X0; they must be the design's."""
    page = (DOCS / "method.md").read_text(encoding="utf-8")
    from tests.conftest import design_of
    d = design_of("manipulator")
    quoted = {"Z": r"computed Z is\s+`±\(([^)]*)\)`", "X0": r"its X0 `±\(([^)]*)\)`"}
    for key, pattern in quoted.items():
        found = re.search(pattern, page)
        assert found, f"method.md no longer quotes {key}"
        values = [float(v) for v in found.group(1).split(",")]
        assert values == pytest.approx([float(u) for u in d.sets[key].upper], abs=6e-4), key
    w4 = float(re.search(r"`W_sound` reaches ([0-9.]+) in\s+`z₄`", page).group(1))
    assert w4 == pytest.approx(float(d.sets["W_sound"].upper[3]), abs=6e-5)


def test_plant_file_page_quotes_the_embedded_mimo_plant_as_it_is():
    page = (DOCS / "plant-file.md").read_text(encoding="utf-8")
    body = (ROOT / "verifiedrmpc" / "plant" / "embedded" / "coupled-oscillators.toml").read_text(encoding="utf-8")
    body = body[body.index('name = "coupled-oscillators"'):]
    assert "```toml\n" + body.rstrip() + "\n```" in page


def test_plant_file_page_quotes_the_h_polytope_u_refusal(tmp_path, capsys):
    page = (DOCS / "plant-file.md").read_text(encoding="utf-8")
    quoted = re.search(r"stops with status 2 and `(sets\.U: [^`]+)`", page)
    assert quoted, "plant-file.md no longer quotes the refusal of an H-polytope U"
    path = _variant(tmp_path, "U = { lower = [-3], upper = [3] }", "U = { A = [[1], [-1]], b = [3, 3] }", "hu.toml")
    assert main(["simulate", str(path), "--steps", "2"]) == 2
    assert quoted.group(1) in capsys.readouterr().err


def test_cli_page_describes_no_crash_on_an_empty_inner_input_box():
    """A refused design whose V_inner_global is empty still gets its certificate (status 1)."""
    page = (DOCS / "cli.md").read_text(encoding="utf-8")
    assert "internal error" not in page.split("## `verifiedrmpc certify")[1].split("**Standard error**")[0]


def test_every_benchmark_key_is_documented():
    text = (ROOT / "benchmarks" / "run.py").read_text(encoding="utf-8")
    keys = re.findall(r'"(\w+)"', text[text.index("ALL_KEYS = ["):text.index("]", text.index("ALL_KEYS = ["))])
    assert len(keys) > 15
    page = (DOCS / "testing.md").read_text(encoding="utf-8")
    table = page[page.index("## Benchmarks"):]
    assert [k for k in keys if f"`{k}`" not in table] == []


@pytest.mark.parametrize("path", sorted((DOCS / "gallery").glob("*.toml")), ids=lambda p: p.stem)
def test_gallery_plants_derive_with_every_check_passing(path, capsys):
    """Each plant file of the gallery loads and derives (exit 0) with R, M, T⁻¹ and the
    equilibrium checks passing on X ⊕ E (what certify and tune then build on)."""
    from verifiedrmpc.cli import main
    assert main(["derive", str(path)]) == 0
    out = capsys.readouterr().out
    checks = out[out.index("checks on the box"):]
    assert checks.count(": pass:") == 4, checks
