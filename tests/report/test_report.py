"""The HTML report: self-contained, escaped, with every section and figure."""

import json
import re

import jsonschema
import numpy as np

from proofs_checks import load_schema
from verifiedrmpc.report import render_report


def test_certificate_validates_against_the_shipped_schema(small_certificate):
    jsonschema.validate(small_certificate, load_schema())
    again = json.loads(json.dumps(small_certificate))
    jsonschema.validate(again, load_schema())
    # floats read back to the same doubles
    K = small_certificate["controller"]["K"]
    assert again["controller"]["K"] == K


def test_schema_rejects_a_wrong_certificate(small_certificate):
    bad = json.loads(json.dumps(small_certificate))
    bad["claims"][0]["status"] = "probably"
    try:
        jsonschema.validate(bad, load_schema())
    except jsonschema.ValidationError:
        return
    raise AssertionError("the schema accepted an unknown claim status")


def test_report_is_self_contained_and_complete(small_certificate):
    html = render_report(small_certificate)
    assert html.lstrip().startswith("<!DOCTYPE html>")
    # no external resource of any kind
    assert not re.search(r'(src|href)\s*=\s*"(https?:|//)', html)
    assert "@import" not in html and "url(http" not in html
    for section in ("<strong>Certified</strong> under the tube scheme", "Claims", "Plant and derived maps", "Sets", "W audit", "Margin table",
                    "Figures", "Campaign", "Timing", "Provenance"):
        assert section in html, section
    assert html.count("<svg") >= 5
    # element ids are unique across the inline figures
    ids = re.findall(r' id="([^"]+)"', html)
    assert len(ids) == len(set(ids))


def test_user_text_is_escaped(small_certificate):
    cert = json.loads(json.dumps(small_certificate))
    cert["plant_description"] = '<script>alert("x")</script>'
    cert["plant"] = "<b>evil</b>"
    html = render_report(cert)
    assert "<script>alert" not in html and "&lt;script&gt;" in html
    assert "<b>evil</b>" not in html


def test_refused_report_says_why():
    """A refused design (the paper's printed sets) renders without figures and shows the reasons."""
    from proofs_checks import certify
    cert = certify("manipulator-paper", runs=1, steps=1, workers=1, campaign_progress=False)
    assert cert["verdict"] == "refused"
    html = render_report(cert)
    assert "<strong>Refused</strong> under the paper" in html and "Design refused" in html
    statuses = {c["id"]: c["status"] for c in cert["claims"]}
    assert statuses["z_sound"] == "fail" and statuses["x0_sound"] == "fail" and statuses["w_sound"] == "fail"
    # witnesses as small tables with how to re-check them, the full numbers on hover
    assert html.count('<table class="witness">') == sum(1 for c in cert["claims"] if c["witness"])
    assert html.count("Re-check: ") == html.count('<table class="witness">')
    z = next(c for c in cert["claims"] if c["id"] == "z_sound")["witness"]["z"]
    assert f'title="{json.dumps(z)}"' in html
    # each reason of the refusal once
    reasons = cert["design"]["reasons"]
    assert len(reasons) == len(set(reasons))
    assert all(not b.startswith(a) for a in reasons for b in reasons if a is not b)


def test_report_shows_given_sets_as_decimals_with_the_exact_value_on_hover(small_certificate):
    html = render_report(small_certificate)
    assert 'title="[-pi/4, pi/4] × [-pi/4, pi/4] × [-pi, pi] × [-pi, pi]">[-0.7854, 0.7854] × [-0.7854, 0.7854] × ' \
           '[-3.142, 3.142] × [-3.142, 3.142]<' in html
    # provenance as a table, not a JSON dump
    assert "<td>plant_sha256</td>" in html and '"plant_sha256":' not in html


def test_units_of_the_plant_file_label_the_axes(monkeypatch, small_certificate):
    """``[units]``: the z and v units follow from the outputs' (z_k = y^(k-1)), and every figure
    axis of a state, z, v or u carries its unit."""
    from verifiedrmpc.report import figures
    cert = json.loads(json.dumps(small_certificate))
    cert["units"] = {"states": ["rad", "rad", "rad/s", "rad/s"], "inputs": ["N m"], "outputs": ["rad"],
                     "z": ["rad", "rad/s", "rad/s^2", "rad/s^3"], "v": ["rad/s^4"]}
    labels = []
    real = figures.svg_of

    def capture(fig):
        for ax in fig.axes:
            labels.extend([ax.get_xlabel(), ax.get_ylabel(), ax.get_title()])
        return real(fig)
    monkeypatch.setattr(figures, "svg_of", capture)
    html = render_report(cert)
    assert "<th>z2 [rad/s]</th>" in html
    for text in ("x1 [rad]", "z3 [rad/s^2]", "v1 [rad/s^4] and its bounds", "u [N m] applied to the plant"):
        assert any(text in label for label in labels), (text, labels)


def test_units_section_derives_z_and_v_units_from_the_outputs():
    from proofs_checks.evidence import units_section
    from tests.conftest import VALID_PLANT
    from verifiedrmpc.plant import plant_from_text
    import verifiedrmpc as vr
    p = plant_from_text(VALID_PLANT + '\n[units]\nstates = ["m", "m/s"]\ninputs = ["N"]\n')
    u = units_section(p, vr.linearize(p))
    assert u == {"states": ["m", "m/s"], "inputs": ["N"], "outputs": ["m"], "z": ["m", "m/s"], "v": ["m/s^2"]}
    bare = plant_from_text(VALID_PLANT)
    assert units_section(bare, vr.linearize(bare))["z"] == ["", ""]


# ------------------------------------------------------------------ the start region 𝒳0 (tube scheme)

def _synthetic_regions(n=4, printed=True, seed=0):
    """A regions section of n states with slices of an ellipse-shaped region (codes 0/1/2, a few
    undecided points on its edge, seeded)."""
    rng = np.random.default_rng(seed)
    X = {"lower": [-1.0] * n, "upper": [1.0] * n}
    out = {"X": X, "Omega": {"lower": [-0.6] * n, "upper": [0.6] * n}, "X0": {"lower": [-0.1] * n, "upper": [0.1] * n},
           "Z": {"lower": [-0.6] * n, "upper": [0.6] * n}, "states": [f"x{i + 1}" for i in range(n)],
           "printed_X0": {"lower": [-0.5] * n, "upper": [0.5] * n, "source": "a paper"} if printed else None,
           "X0_hull": {"lower": [-0.4] * n, "upper": [0.4] * n}, "slice_codes": {"0": "not certified", "1": "certified",
                                                                                 "2": "undecided"},
           "slices": [], "region_volume": {"estimate": 0.01, "interval": [0.009, 0.011], "samples": 4000,
                                           "certified": 400, "undecided": 0, "seed": 0, "hull_volume": 0.1}}
    g = (0.01 / 1.0 ** n) ** (1 / n)
    if printed:
        out.update(region_g=g, region_g_interval=[(0.009) ** (1 / n), (0.011) ** (1 / n)], X0_g=0.2)
    grid = np.linspace(-1.0, 1.0, 41)
    for a, b in [(0, 1), (2, 3)][: 1 if n < 4 else 2]:
        rows = []
        for yv in grid:
            row = ""
            for xv in grid:
                r = (xv / 0.35) ** 2 + (yv / 0.2) ** 2
                row += "1" if r < 0.9 else ("2" if r < 1.1 and rng.random() < 0.5 else "0")
            rows.append(row)
        out["slices"].append({"pair": [a, b], "through": [0.0] * n, "x": grid.tolist(), "y": grid.tolist(),
                              "certified": rows})
    return out


def _captured(monkeypatch):
    """The figures ``svg_of`` is called with (their artists stay readable after it closes them)."""
    from verifiedrmpc.report import figures
    figs = []
    real = figures.svg_of

    def capture(fig):
        figs.append(fig)
        return real(fig)
    monkeypatch.setattr(figures, "svg_of", capture)
    return figs


def _titles(fig):
    return [ax.get_title() for ax in fig.axes if ax.axison]


def _by_gid(fig, gid):
    return [a for ax in fig.axes for a in ax.get_children() if a.get_gid() == gid]


def test_fig_regions_fills_the_slices_of_the_start_region(monkeypatch):
    from verifiedrmpc.report import figures
    figs = _captured(monkeypatch)
    regions = _synthetic_regions(4)
    svg = figures.fig_regions(regions, units={"states": ["rad", "rad", "rad/s", "rad/s"]})
    assert svg.startswith("<svg")
    assert 'id="certified-region-x1-x2"' in svg and 'id="certified-region-x3-x4"' in svg
    assert 'id="undecided-region-x1-x2"' in svg                # undecided points drawn, apart
    # the region is small against X: a second row zooms on it, one cell per grid point
    assert _titles(figs[-1]) == ["x1–x2 slice through the operating point (x3 = x4 = 0)",
                                 "x3–x4 slice through the operating point (x1 = x2 = 0)",
                                 "x1–x2 slice near the operating point: one cell per grid point",
                                 "x3–x4 slice near the operating point: one cell per grid point"]
    sl = regions["slices"][0]
    x, y = np.asarray(sl["x"]), np.asarray(sl["y"])
    codes = np.array([list(r) for r in sl["certified"]])
    (mesh,) = _by_gid(figs[-1], "region-cells-x1-x2")
    cells = np.asarray(mesh.get_array()).reshape(mesh.get_coordinates().shape[0] - 1, -1)
    keep_x, keep_y = (x >= -0.46 - 0.06) & (x <= 0.46 + 0.06), (y >= -0.46 - 0.06) & (y <= 0.46 + 0.06)
    want = np.select([codes == "1", codes == "2"], [0, 1], 2)[np.ix_(keep_y, keep_x)]
    assert cells.shape == want.shape and np.array_equal(cells, want)      # each cell its point's code
    (marks,) = _by_gid(figs[-1], "undecided-region-x1-x2")
    iy, ix = np.nonzero(codes == "2")
    assert sorted(zip(marks.get_xdata(), marks.get_ydata())) == sorted(zip(x[ix], y[iy]))
    text = " ".join(t.get_text() for ax in figs[-1].axes for t in ax.texts)
    count = {c: int(np.count_nonzero(codes == c)) for c in "012"}
    assert f"{count['1']} certified, {count['2']} undecided, {count['0']} not certified" in text
    old = _synthetic_regions(4)
    for key in ("slices", "slice_codes", "X0_hull", "region_volume", "region_g", "region_g_interval", "X0_g"):
        old.pop(key)
    svg = figures.fig_regions(old)                             # a certificate without Z0: boxes only, as before
    assert "certified-region" not in svg and not _by_gid(figs[-1], "region-cells-x1-x2")
    assert _titles(figs[-1]) == ["x1–x2 projection", "x3–x4 projection"] and len(figs[-1].axes) == 2
    assert [t.get_text() for t in figs[-1].axes[0].get_legend().get_texts()] == [
        "X (state constraint)", "hull of Ω = T⁻¹(Z)", "X0 printed by the paper (not certified)", "certified X0"]


def test_fig_regions_does_not_zoom_on_a_region_as_large_as_x(monkeypatch):
    from verifiedrmpc.report import figures
    figs = _captured(monkeypatch)
    regions = _synthetic_regions(4)
    regions["X0_hull"] = {"lower": [-0.9] * 4, "upper": [0.9] * 4}
    svg = figures.fig_regions(regions)
    assert 'id="certified-region-x1-x2"' in svg and not _by_gid(figs[-1], "region-cells-x1-x2")
    assert len(figs[-1].axes) == 2 and _titles(figs[-1])[0] == "x1–x2 slice through the operating point (x3 = x4 = 0)"
    codes = "".join(regions["slices"][0]["certified"])
    assert (f"{codes.count('1')} certified, {codes.count('2')} undecided, {codes.count('0')} not certified"
            in figs[-1].axes[0].texts[0].get_text())               # the counts in the panel itself


def test_fig_regions_of_a_small_plant_draws_its_region(monkeypatch):
    from proofs_checks.evidence import regions_section
    from verifiedrmpc.report import figures
    from ..conftest import design_of
    d = design_of("example2d")
    regions = regions_section(d.plant, d, samples=200)
    figs = _captured(monkeypatch)
    svg = figures.fig_regions(regions)
    assert 'id="certified-region-x1-x2"' in svg and _by_gid(figs[-1], "region-cells-x1-x2")
    assert _titles(figs[-1]) == ["x1–x2: the region itself (two states, no slice)",
                                 "x1–x2 near the operating point: one cell per grid point"]


def test_the_regions_heading_names_the_paper_only_with_a_printed_x0():
    from verifiedrmpc.report.render import regions_heading
    with_paper, without = _synthetic_regions(4, printed=True), _synthetic_regions(4, printed=False)
    assert "paper" in regions_heading(with_paper) and "paper" not in regions_heading(without)
    for r in (with_paper, without):
        assert regions_heading(r).startswith("Certified region 𝒳0 = {x ∈ X : T(x) ∈ Z0} (slices through the "
                                             "operating point)")
    assert regions_heading(with_paper, certified=False).startswith("Start region 𝒳0 (not certified) = {x ∈ X")
    boxes = {k: with_paper[k] for k in ("X", "Omega", "X0", "Z", "printed_X0", "states")}
    assert regions_heading(boxes) == "Certified region: X0 and Ω = T⁻¹(Z) against X and the paper's printed X0"
    boxes["printed_X0"] = None
    assert regions_heading(boxes) == "Certified region: X0 and Ω = T⁻¹(Z) against X"


def _report_of(regions, verdict="certified"):
    from pathlib import Path
    cert = json.loads((Path(__file__).resolve().parents[2] / "reports" / "example2d.json").read_text())
    cert["verdict"] = verdict
    cert["regions"] = regions
    return render_report(cert)


def test_the_verdict_banner_gives_the_region_and_its_g():
    from verifiedrmpc.report.render import region_text
    r = _synthetic_regions(4)
    html = _report_of(r)
    banner = re.search(r'<div class="verdict[^>]*id="verdict">(.*?)</div>', html, re.S).group(1)
    assert ("certified region 𝒳0: g = 0.316 (95 % 0.308–0.324) of the paper&#39;s printed X0 (g = (vol(𝒳0) / "
            "vol(printed X0))^(1/4); vol(𝒳0) by Monte Carlo, 4000 samples") in banner
    assert banner.endswith("the largest box X0 inside it: g = 0.2</span>")
    assert "Certified region 𝒳0 = {x ∈ X : T(x) ∈ Z0} (slices through the operating point)" in html
    assert "and the paper&#39;s printed X0</h3>" in html
    plain = _synthetic_regions(2, printed=False)
    text = region_text({"verdict": "certified", "regions": plain})
    assert text.startswith("certified region 𝒳0: volume 0.01 (95 % 0.009–0.011)") and "paper" not in text
    assert region_text({"verdict": "refused", "regions": plain}).startswith("start region 𝒳0 (not certified)")
    html = _report_of(plain)
    assert "paper" not in re.search(r"<h3>Certified region[^<]*</h3>", html).group(0)
    assert region_text({"verdict": "certified", "regions": {"X": plain["X"]}}) == ""   # no Z0: as before
    html = _report_of({k: plain[k] for k in ("X", "Omega", "X0", "Z", "printed_X0", "states")})
    assert 'id="verdict-region"' not in html
