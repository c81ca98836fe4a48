"""The re-check's evidence: recorded once, replayed without any search, and never trusted — a
tampered record costs a search, not a wrong verdict."""

import copy
import json
from fractions import Fraction

import pytest
from hypothesis import given, settings, strategies as st

from proofs_checks.recheck import passed, recheck, summary
from proofs_checks.recheck.balls import bisect_until
from proofs_checks.recheck.evidence import Evidence, claim, pack_bits, unpack_bits
from proofs_checks.recheck.linear import Polytope

from .test_recheck import TAMPERING


@settings(max_examples=200)
@given(st.lists(st.integers(0, 1), max_size=300))
def test_bits_round_trip(bits):
    assert unpack_bits(pack_bits(bits)) == bits


@pytest.mark.parametrize("bad", ["x:AA==", "9:AA==", "-1:", "3:!!"])
def test_malformed_bits_are_refused(bad):
    with pytest.raises(ValueError):
        unpack_bits(bad)


def _disk(lo, hi):
    """The bound "x² + y² < 1.3" by its natural interval extension: decided once a piece is small
    enough (the box [-0.8, 0.8]² reaches 1.28 at its corners, so the cuts go there)."""
    sq = [max(Fraction(a) ** 2, Fraction(b) ** 2) + (Fraction(b) - Fraction(a)) ** 2 for a, b in zip(lo, hi)]
    return True if sq[0] + sq[1] < Fraction(13, 10) else None


BOX = ([Fraction(-4, 5)] * 2, [Fraction(4, 5)] * 2)


def test_a_recorded_subdivision_replays_to_the_same_proof_without_search():
    ev = Evidence()
    with claim(ev):
        found = bisect_until(*BOX, _disk, 4096)
    assert found[0] == "proven" and ev.searched["trees"] == 1
    calls = []
    ev2 = Evidence({"trees": ev.recorded["trees"]})
    with claim(ev2):
        again = bisect_until(*BOX, lambda lo, hi: calls.append(1) or _disk(lo, hi), 4096)
    assert again == found and ev2.replayed["trees"] == 1 and ev2.searched["trees"] == 0
    assert len(calls) == sum(1 for b in unpack_bits(ev.recorded["trees"][0]) if b == 0)   # leaves only


@pytest.mark.parametrize("tamper", ["1:AA==", "0:", "5:+A==", None, "nonsense"])
def test_a_tampered_subdivision_falls_back_to_the_search(tamper):
    """A record that claims fewer cuts (one leaf: the whole box, undecided), bits left over, or
    garbage: the replay does not verify, the search runs, the verdict is the search's."""
    with claim(Evidence({"trees": [tamper]})) as ev:
        got = bisect_until(*BOX, _disk, 4096)
    assert got[0] == "proven" and ev.searched["trees"] == 1
    # and a record cannot make an undecidable bound proven
    with claim(Evidence({"trees": ["1:AA=="]})):
        assert bisect_until(*BOX, lambda lo, hi: None, 64)[0] == "undecided"


def test_a_recorded_basis_is_verified_exactly_and_a_wrong_one_is_not_used():
    # the square |x|, |y| <= 1: max x + y = 2 with the basis {x <= 1, y <= 1} (rows 0 and 1)
    P = Polytope([[1, 0], [0, 1], [-1, 0], [0, -1]], [1, 1, 1, 1])
    with claim(Evidence({"bases": [[0, 1]]})) as ev:
        assert P.support([1, 1]) == 2 and ev.replayed["bases"] == 1
    # a basis whose multipliers are negative (rows 2, 3 give y = (-1, -1)) or out of range is searched again
    for wrong in ([2, 3], [7, 1], [[0, 0.5], [1, 0.5]], [[9, 1.0]]):
        with claim(Evidence({"bases": [wrong]})) as ev:
            bound = P.support([1, 1])
        assert bound >= 2
        assert ev.searched["bases"] + ev.replayed["bases"] == 1
    # float multipliers with a residual: (0.5, 0.5) on rows 0, 1 leave r = (0.5, 0.5), bounded by
    # the coordinate radius 1: 1 + 1 = 2 (valid, replayed)
    with claim(Evidence({"bases": [[[0, 0.5], [1, 0.5]]]})) as ev:
        assert P.support([1, 1]) == 2 and ev.replayed["bases"] == 1


@pytest.fixture(scope="module")
def cert_with_evidence():
    from proofs_checks import certify
    from ..conftest import design_of
    d = design_of("example2d")
    c = json.loads(json.dumps(certify(d.plant, runs=2, steps=6, seed=0, workers=1, design=d, campaign_progress=False)))
    c["recheck"] = summary(c)
    return json.loads(json.dumps(c))


def test_a_certificates_evidence_replays_with_no_search(cert_with_evidence):
    results = recheck(cert_with_evidence)
    assert passed(results, cert_with_evidence)
    for r in results:
        assert "searched" not in r["detail"] or ", 0 and 0 searched]" in r["detail"], r


def test_tampered_evidence_never_changes_a_verdict(cert_with_evidence):
    c = copy.deepcopy(cert_with_evidence)
    for items in c["recheck"]["evidence"].values():
        items["trees"] = ["1:AA==" for _ in items.get("trees", [])]        # every subdivision: one leaf
        items["bases"] = [[0] for _ in items.get("bases", [])]             # every basis: row 0 alone
    results = recheck(c)
    assert passed(results, c)
    assert any(", 0 and 0 searched]" not in r["detail"] for r in results if "evidence:" in r["detail"])


@pytest.mark.parametrize("which", sorted(TAMPERING))
def test_the_honest_evidence_does_not_rescue_a_tampered_certificate(cert_with_evidence, which):
    c = copy.deepcopy(cert_with_evidence)
    TAMPERING[which](c)
    results = recheck(c, only=[which])
    assert {r["id"]: r["status"] for r in results}[which] in ("refuted", "not confirmed")
    assert not passed(results)
