"""The certificate: the verdict rule, the shipped JSON Schema, floats that read back to the same
doubles, and the provenance (versions, the plant text's SHA-256, seed, command line)."""

import datetime
import hashlib
import json
import struct
import sys
from importlib import metadata, resources
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import proofs_checks as pc
import verifiedrmpc as vr
from proofs_checks.certificate import SET_KEYS, provenance, source_files, verdict_of
from verifiedrmpc.plant import load_plant, plant_from_text

from ..conftest import design_of

ARGV = ["verifiedrmpc", "certify", "manipulator", "--runs", "2", "--steps", "12", "--seed", "3"]


@pytest.fixture(scope="module")
def cert():
    return pc.certify("manipulator", runs=2, steps=12, seed=3, workers=1, design=design_of("manipulator"), argv=ARGV,
                      campaign_progress=False)


@pytest.fixture(scope="module")
def refused():
    return pc.certify("manipulator-paper", runs=2, steps=5, seed=0, workers=1, design=design_of("manipulator-paper"),
                      argv=["verifiedrmpc", "certify", "manipulator-paper"], campaign_progress=False)


def _validator():
    schema = pc.load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _strict_json(cert):
    """The certificate as JSON text: strict (no NaN / Infinity tokens) or this raises."""
    return json.dumps(cert, allow_nan=False)


# ----------------------------------------------------------------------------- the verdict rule
def _claims(semantics_na=False, **statuses):
    out = []
    for module in pc.RIGOROUS + pc.EMPIRICAL:
        status = statuses.get(module.ID, "pass")
        if semantics_na and module.ID == "intersample":
            status = "not_applicable"
        out.append(pc.claim(module.ID, status, "empirical" if module in pc.EMPIRICAL else "rigorous", "d"))
    return out


PAPER = "the paper's scheme (Algorithm 1)"


def test_every_claim_passing_certifies_at_all_times():
    assert verdict_of(_claims(), "continuous") == (
        "certified", f"certified under {PAPER}: every claim holds; constraints hold at all times (between samples too)")
    assert verdict_of(_claims(), "continuous", "tube") == (
        "certified", "certified under the tube scheme: every claim holds; constraints hold at all times (between "
                     "samples too)")


def test_not_applicable_intersample_certifies_at_the_sampling_instants():
    assert verdict_of(_claims(semantics_na=True), "sampled") == (
        "certified", f"certified under {PAPER}: every claim holds; constraints hold at the sampling instants")


def test_tube_invariant_not_applicable_certifies_only_under_the_paper_scheme():
    claims = _claims(tube_invariant="not_applicable")
    assert verdict_of(claims, "continuous", "paper")[0] == "certified"
    assert verdict_of(claims, "continuous", "tube") == (
        "refused", "refused under the tube scheme: tube_invariant did not pass")


@pytest.mark.parametrize("status", ["fail", "inconclusive"])
@pytest.mark.parametrize("claim_id", pc.CLAIM_IDS)
def test_one_claim_not_passing_refuses_and_is_named(claim_id, status):
    verdict, text = verdict_of(_claims(**{claim_id: status}), "continuous")
    assert verdict == "refused"
    assert text == f"refused under {PAPER}: {claim_id} did not pass"


def test_refusal_names_every_blocking_claim_in_order():
    verdict, text = verdict_of(_claims(z_sound="fail", lemma3="inconclusive", w_sound="fail"), "continuous")
    assert (verdict, text) == ("refused", f"refused under {PAPER}: z_sound, w_sound, lemma3 did not pass")


def test_not_applicable_certifies_only_for_intersample_under_sample_time_semantics():
    """issue 9: "`not_applicable` (only `intersample` under sample-time semantics) does not block
    the verdict".  Anywhere else it is a claim that was not established: under continuous-time
    semantics the verdict text would promise "between samples too", which only intersample
    proves; no other claim has a semantics under which it does not apply."""
    cases = {"intersample n/a, continuous": (_claims(semantics_na=True), "continuous"),
             "z_sound n/a, sampled": (_claims(semantics_na=True, z_sound="not_applicable"), "sampled"),
             "stability n/a, continuous": (_claims(stability="not_applicable"), "continuous")}
    verdicts = {label: verdict_of(claims, semantics)[0] for label, (claims, semantics) in cases.items()}
    assert verdicts == {label: "refused" for label in cases}


def test_certified_run_has_every_claim_passing_in_the_fixed_order(cert):
    assert [c["id"] for c in cert["claims"]] == list(pc.CLAIM_IDS)
    assert [c["kind"] for c in cert["claims"]] == ["rigorous"] * len(pc.RIGOROUS) + ["empirical"] * len(pc.EMPIRICAL)
    assert {c["id"]: c["status"] for c in cert["claims"]} == {i: "pass" for i in pc.CLAIM_IDS}
    assert cert["verdict"] == "certified"
    assert cert["verdict_text"] == verdict_of(cert["claims"], "continuous", "tube")[1]
    assert cert["controller"]["scheme"] == "tube" and cert["sets"]["S"] is not None
    assert cert["campaign"]["runs"] == 2 and cert["campaign"]["steps"] == 12


def test_refused_run_names_the_claims_that_did_not_pass_with_their_witnesses(refused):
    assert refused["verdict"] == "refused"
    blocking = [c["id"] for c in refused["claims"] if c["status"] not in ("pass", "not_applicable")]
    assert refused["verdict_text"] == f"refused under {PAPER}: {', '.join(blocking)} did not pass"
    status = {c["id"]: c for c in refused["claims"]}
    for claim_id in ("z_sound", "x0_sound", "w_sound", "intersample"):      # the printed Z, X0, W and the tube
        assert status[claim_id]["status"] == "fail" and status[claim_id]["witness"], claim_id
    assert refused["campaign"] is None                   # no controller, no campaign ...
    assert all(status[m.ID]["status"] == "inconclusive" for m in pc.EMPIRICAL)   # ... so no empirical pass


def test_sampled_semantics_certifies_with_intersample_not_applicable():
    d = design_of("manipulator")
    text = d.plant.text.replace('constraints = "continuous"', 'constraints = "sampled"')
    sampled = plant_from_text(text, source="manipulator-sampled.toml")
    c = pc.certify(sampled, runs=1, steps=3, seed=0, workers=1, design=d, argv=["x"], campaign_progress=False)
    status = {x["id"]: x["status"] for x in c["claims"]}
    assert status.pop("intersample") == "not_applicable"
    assert set(status.values()) == {"pass"}
    assert c["verdict"] == "certified"
    assert c["verdict_text"].endswith("constraints hold at the sampling instants")
    assert c["controller"]["constraints"] == "sampled"


# ----------------------------------------------------------------------------- the schema
def test_certified_and_refused_certificates_validate_against_the_shipped_schema(cert, refused):
    validator = _validator()
    for c in (cert, refused):
        validator.validate(json.loads(_strict_json(c)))
    assert set(SET_KEYS) <= set(cert["sets"])


def _mutations():
    def verdict(c):
        c["verdict"] = "maybe"

    def status(c):
        c["claims"][2]["status"] = "passed"

    def claim_id(c):
        c["claims"][0]["id"] = "trust_me"

    def few_claims(c):
        del c["claims"][-1]

    def missing_set(c):
        del c["sets"]["Z"]

    def short_hash(c):
        c["provenance"]["plant_sha256"] = "abc"

    def no_seed(c):
        del c["provenance"]["seed"]

    def no_versions(c):
        del c["provenance"]["versions"]["sympy"]

    def backend(c):
        c["provenance"]["backend"] = "fastest"

    def matrix(c):
        c["controller"]["K"] = [["-109.2"]]

    def campaign(c):
        del c["campaign"]["lemma3_violations"]
    return {f.__name__: f for f in (verdict, status, claim_id, few_claims, missing_set, short_hash, no_seed,
                                    no_versions, backend, matrix, campaign)}


@pytest.mark.parametrize("mutation", list(_mutations()))
def test_the_schema_rejects_a_malformed_certificate(cert, mutation):
    bad = json.loads(_strict_json(cert))
    _mutations()[mutation](bad)
    with pytest.raises(jsonschema.ValidationError):
        _validator().validate(bad)


# ----------------------------------------------------------------------------- floats
def _same(a, b, path="$"):
    """Structural equality with floats compared bit for bit."""
    assert type(a) is type(b), f"{path}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), f"{path}: {a!r} read back as {b!r}"
    else:
        assert a == b, path


def test_floats_read_back_to_the_same_doubles(cert, refused):
    for c in (cert, refused):
        _same(c, json.loads(_strict_json(c)))


def test_the_certificate_holds_the_designs_doubles_not_rounded_copies(cert):
    d = design_of("manipulator")
    back = json.loads(_strict_json(cert))
    for name in ("Z", "X0", "W_sound", "V_inner_global", "intersample_tube"):
        for side in ("lower", "upper"):
            _same(back["sets"][name][side], [float(v) for v in getattr(d.sets[name], side)], f"sets.{name}.{side}")
    _same(back["sets"]["S"]["b"], [float(v) for v in d.sets["S"].b], "sets.S.b")
    _same(back["sets"]["P_f"]["b"], [float(v) for v in d.sets["P_f"].b], "sets.P_f.b")
    _same(back["controller"]["K"], np.asarray(d.controller["K"], dtype=float).tolist(), "controller.K")
    # a float that needs all 17 digits survives (X0's half-widths do: the bisection's doubles)
    k = back["sets"]["X0"]["upper"][0]
    assert len(repr(k).lstrip("-").replace(".", "").lstrip("0")) >= 16 and float(f"{k:.15g}") != k


# ----------------------------------------------------------------------------- provenance
def _embedded_text(name):
    return (resources.files("verifiedrmpc.plant") / "embedded" / f"{name}.toml").read_bytes().decode("utf-8")


def test_provenance_names_the_source_by_its_hash(cert):
    """source_sha256 is the SHA-256 of the sha256sum manifest of every .py file of both packages,
    the embedded plants and the schema, sorted by path (recomputed here from the file tree, not
    from source_files); the report's templates are not part of it."""
    root = Path(pc.__file__).resolve().parents[1]
    files = [*root.glob("verifiedrmpc/**/*.py"), *root.glob("proofs_checks/**/*.py"),
             *root.glob("verifiedrmpc/plant/embedded/*.toml"), root / "proofs_checks" / "schema.json"]
    paths = sorted(f.relative_to(root).as_posix() for f in files)
    manifest = "".join(f"{hashlib.sha256((root / p).read_bytes()).hexdigest()}  {p}\n" for p in paths)
    assert cert["provenance"]["source_sha256"] == hashlib.sha256(manifest.encode()).hexdigest()
    listed = [p for p, _ in source_files()]
    assert listed == paths and "verifiedrmpc/sets/box.py" in listed and "proofs_checks/recheck/__init__.py" in listed
    assert not any(p.endswith(".j2") for p in listed)


def test_provenance_records_versions_plant_hash_seed_and_command(cert):
    p = cert["provenance"]
    assert p["verifiedrmpc"] == vr.__version__
    for package in ("numpy", "scipy", "sympy", "mpmath"):
        assert p["versions"][package] == metadata.version(package)
    assert p["plant_sha256"] == hashlib.sha256(_embedded_text("manipulator").encode("utf-8")).hexdigest()
    assert p["plant_source"] == "manipulator.toml"
    assert p["seed"] == 3 and cert["campaign"]["seed"] == 3
    assert p["command"] == ARGV
    assert p["backend"] == "fast"
    date = datetime.datetime.fromisoformat(p["date"])
    assert date.utcoffset() == datetime.timedelta(0)
    assert abs((datetime.datetime.now(datetime.timezone.utc) - date).total_seconds()) < 3600


def test_plant_hash_is_of_the_file_text_and_changes_with_one_character(tmp_path):
    text = _embedded_text("manipulator")
    path = tmp_path / "mine.toml"
    path.write_text(text, encoding="utf-8")
    p = provenance(load_plant(str(path)), "fast", 7, ["cmd"])
    assert p["plant_sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert p["plant_source"] == str(path)
    assert p["seed"] == 7 and p["command"] == ["cmd"]
    edited = tmp_path / "edited.toml"
    assert "E is 1 degree" in text
    edited.write_text(text.replace("E is 1 degree", "E is 1 degrees"), encoding="utf-8")   # a comment-only edit
    assert provenance(load_plant(str(edited)), "fast", 7, ["cmd"])["plant_sha256"] != p["plant_sha256"]


def test_command_defaults_to_the_process_command_line():
    p = provenance(load_plant("manipulator"), "mpmath", 0)
    assert p["command"] == list(sys.argv)
    assert p["backend"] == "mpmath"
