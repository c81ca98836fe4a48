"""The HTML report: self-contained, escaped, with every section and figure."""

import json
import re

import jsonschema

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
    for section in ("Verdict: certified", "Claims", "Plant and derived maps", "Sets", "W audit", "Margin table",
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
    assert "Verdict: refused" in html and "Design refused" in html
    statuses = {c["id"]: c["status"] for c in cert["claims"]}
    assert statuses["z_sound"] == "fail" and statuses["x0_sound"] == "fail" and statuses["w_sound"] == "fail"
