"""The Z search (``verifiedrmpc/rmpc/zsearch.py``, ``stage_regions``): it never returns a candidate
scoring below a seed it was given, and a candidate whose checks raise is a rejected candidate,
not a refusal of the design."""

import math
import re

import numpy as np
import pytest

import verifiedrmpc as vr
from verifiedrmpc.errors import DomainError
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.rmpc import offline, zsearch
from verifiedrmpc.rmpc.zsearch import ZSearch, choose_z
from verifiedrmpc.sets import Box

#: A Z of example2d that its screening design scores above both of the search's own starts
#: (found by the full search: about -1.216 against -1.285 for the largest uniform box).
EXAMPLE2D_SEED = [0.862930947830958, 0.48670973533802964]


def _example2d_with_z(a):
    text = (vr.load_plant("example2d").text)
    line = f"Z = {{ lower = [{-a[0]!r}, {-a[1]!r}], upper = [{a[0]!r}, {a[1]!r}] }}\n"
    text = re.sub(r'^W = "auto"\n', 'W = "auto"\n' + line, text, flags=re.M)
    return plant_from_text(text, source="example2d-with-z.toml")


@pytest.fixture(scope="module")
def base():
    return offline.base_state(vr.load_plant("example2d"))


def _search(base, evaluate):
    return ZSearch(base.model, base.X_spec, base.search_box, base.delta, base.plant.constraints, base.closed_form,
                   evaluate, objective="test score")


def _a_full(base):
    from verifiedrmpc.rmpc.regions import image_hull
    from verifiedrmpc.rmpc.zsearch import box_lists
    return [max(abs(a), abs(b)) for a, b in zip(*image_hull(base.model, *box_lists(base.sets["X"])))]


def test_a_seed_better_than_the_searchs_own_starts_is_never_lost(monkeypatch):
    """With the budget of the search cut to its starts, the design returns the seed it was given
    (it scores above the starts), lists it with its score, and the Z it uses is verified."""
    monkeypatch.setattr(zsearch, "Z_SEARCH_EVALUATIONS", 3)
    d = offline.design(vr.load_plant("example2d"), z_candidates=[("known good", EXAMPLE2D_SEED)])
    zs = d.info["z_search"]
    assert d.info["z_source"] == "computed (seeded)"
    assert [s["source"] for s in zs["seeds"]] == ["known good"]
    seed_score = zs["seeds"][0]["score"]
    own = [c["score"] for c in zs["candidates"] if "seed" not in c]
    assert np.isfinite(seed_score) and own and seed_score > max(own)      # the seed beats the starts
    assert zs["start"] == "known good" and zs["score"] >= seed_score
    np.testing.assert_allclose(d.sets["Z"].upper, EXAMPLE2D_SEED)
    assert d.checks["z_sound"]["status"] == "pass"


def test_the_plant_files_z_is_a_seed_when_the_search_is_asked_for(monkeypatch):
    """``z_candidates=[]`` searches although the file gives Z, with the file's Z as a seed; without
    it the file's Z is used as given."""
    monkeypatch.setattr(zsearch, "Z_SEARCH_EVALUATIONS", 3)
    plant = _example2d_with_z(EXAMPLE2D_SEED)
    d = offline.design(plant, z_candidates=[])
    zs = d.info["z_search"]
    assert [s["source"] for s in zs["seeds"]] == ["plant file"]
    assert zs["score"] >= zs["seeds"][0]["score"] and np.isfinite(zs["score"])
    np.testing.assert_allclose(d.sets["Z"].upper, EXAMPLE2D_SEED)
    with pytest.raises(ValueError, match="either z"):
        offline.design(plant, z=EXAMPLE2D_SEED, z_candidates=[])


def test_choose_z_never_returns_below_its_best_seed(base):
    """A pluggable score (here a cheap function of the half-widths, no design run): for random
    seeds — admissible, inadmissible, malformed — the result scores at least the best seed."""
    rng = np.random.default_rng(7)
    a_full = _a_full(base)
    target = np.array([0.3, 0.2])

    def score(a, omega):
        return -float(np.sum(np.log(np.asarray(a) / target) ** 2)), {}

    for _ in range(6):
        search = _search(base, score)
        seeds = [list(np.asarray(a_full) * rng.uniform(0.01, 1.2, 2)) for _ in range(3)]
        seeds.append([0.1])                                              # malformed: not 2 half-widths
        a, info = choose_z(search, a_full, seeds=seeds)
        assert a is not None
        got = score(a, None)[0]
        seed_scores = [s["score"] for s in info["seeds"]]
        assert len(seed_scores) == 4 and seed_scores[3] == -math.inf
        assert got >= max(seed_scores) and info["score"] == pytest.approx(got)


def test_a_candidate_whose_checks_raise_is_rejected_and_the_design_succeeds(monkeypatch):
    """A DomainError while one candidate is checked (as a Newton step of the witness search does
    on a plant with sqrt when it leaves the domain) rejects that candidate only: the design goes
    on with the others, and the search info says why the candidate was rejected."""
    monkeypatch.setattr(zsearch, "Z_SEARCH_EVALUATIONS", 7)      # the starts, then five steps of x1
    real = zsearch.verify_z

    def verify_z(model, Z, *args, **kwargs):
        if Z[1][0] > 0.9:                     # above the best admissible x1 (0.863): its step × 1.4
            raise DomainError("sqrt(h1 + 10) may leave its real domain on the box: h1 + 10 encloses to [-2, 20]")
        return real(model, Z, *args, **kwargs)

    monkeypatch.setattr(zsearch, "verify_z", verify_z)
    d = offline.design(vr.load_plant("example2d"))
    assert d.ok, d.reasons
    log = d.info["z_search"]["candidates"]
    rejected = [c for c in log if "DomainError" in c.get("reason", "")]
    assert rejected and all(c["score"] == -math.inf and c["half_widths"][0] > 0.9 for c in rejected)
    assert d.sets["Z"].upper[0] <= 0.9 and np.isfinite(d.info["z_search"]["score"])


def test_a_screening_that_raises_rejects_the_candidate(monkeypatch):
    """The score function itself raising (any VerifiedRMPCError) is a rejection too."""
    monkeypatch.setattr(zsearch, "Z_SEARCH_EVALUATIONS", 4)
    real = offline.screen_candidate

    def screen(s, a, omega):
        if a[0] > 0.8:
            raise DomainError("1/(temp + 350) may leave its real domain on the box")
        return real(s, a, omega)

    monkeypatch.setattr(offline, "screen_candidate", screen)
    d = offline.design(vr.load_plant("example2d"))
    assert d.ok, d.reasons
    assert any("raised DomainError: 1/(temp + 350)" in c.get("reason", "") for c in d.info["z_search"]["candidates"])


def test_no_admissible_candidate_refuses_with_the_last_reason(monkeypatch):
    def verify_z(*args, **kwargs):
        raise DomainError("sqrt(x) may leave its real domain on the box")

    monkeypatch.setattr(zsearch, "verify_z", verify_z)
    d = offline.design(vr.load_plant("example2d"))
    assert d.status == "refused"
    assert any(r.startswith("no admissible box Z was found") and "DomainError: sqrt(x)" in r for r in d.reasons)
    # with a seed the search still admits nothing (its own check raises), and says why; the
    # seed's full design (which does not go through the search's check) then decides
    d = offline.design(vr.load_plant("example2d"), z_candidates=[EXAMPLE2D_SEED])
    zs = d.info["z_search"]
    assert "no candidate Z that is admissible" in zs["reason"] and "DomainError: sqrt(x)" in zs["reason"], zs
    assert d.ok and zs["region_choice"] == "z_candidates[0]", (d.reasons, zs.get("region_comparison"))


TWO_TANK = '''
name = "twotank"
states = ["h1", "h2"]
inputs = ["u"]
[dynamics]
f = ["-sqrt(h1 + 10) + sqrt(10)", "sqrt(h1 + 10) - sqrt(10) - h2"]
G = [["1"], ["0"]]
output = ["h2"]
[sets]
X = { lower = [-9, -3], upper = [5, 3] }
U = { lower = [-4], upper = [4] }
E = { lower = [-0.01, -0.01], upper = [0.01, 0.01] }
W = "auto"
[controller]
tau = 0.5
N = 10
scheme = "tube"
constraints = "sampled"
'''


def test_a_two_tank_plant_with_sqrt_reaches_the_search():
    """Regression: on this two-tank plant one period from the bottom of X drains below h1 = -10,
    where sqrt(h1 + 10) is undefined, and a Newton step of the witness search of a large Z leaves
    the domain too.  Both refused the whole design (DomainError) before any candidate was scored;
    now they are reasons of rejected candidates, and the search scores its candidates."""
    d = offline.design(plant_from_text(TWO_TANK, source="twotank.toml"))
    assert not any(r.startswith(("injectivity:", "regions:")) for r in d.reasons), d.reasons
    log = d.info["z_search"]["candidates"]
    assert log and any("DomainError" in c.get("reason", "") for c in log)
    assert d.checks["z_sound"]["status"] == "pass"


def test_seed_half_widths_is_the_largest_symmetric_box_inside():
    from verifiedrmpc.rmpc.zsearch import seed_half_widths
    assert seed_half_widths([-1.0, -0.5], [2.0, 0.25]) == [1.0, 0.25]


class _Stub:
    """A design as best_region reads it: status, info (region_volume_z, z_search) and sets["Z"]."""

    def __init__(self, half, volume, ok=True, zinfo=None):
        self.status = "ok" if ok else "refused"
        self.ok = ok
        self.sets = {"Z": Box([-v for v in half], list(half))}
        self.info = {"region_volume_z": volume}
        if zinfo is not None:
            self.info["z_search"] = zinfo


class _Plant:
    scheme = "tube"
    sets = {}


def test_best_region_returns_the_seed_with_the_larger_certified_region():
    """A wider seed with a smaller screened box but a larger region wins; a refused seed with a
    large recorded volume never does; ties keep the searched design."""
    seeds = [{"source": "plant file", "half_widths": [0.3, 0.3], "score": -1.5},
             {"source": "z_candidates[0]", "half_widths": [0.4, 0.4], "score": -1.2},
             {"source": "z_candidates[1]", "half_widths": [0.5, 0.5], "score": -np.inf}]
    searched = _Stub([0.2, 0.2], 1.0, zinfo={"seeds": seeds})
    designs = {(0.3, 0.3): _Stub([0.3, 0.3], 2.0), (0.4, 0.4): _Stub([0.4, 0.4], 9.0, ok=False)}
    asked = []

    def redesign(half):
        asked.append(tuple(half))
        return designs[tuple(half)]
    got = zsearch.best_region(searched, _Plant(), redesign)
    assert got is designs[(0.3, 0.3)]
    assert asked == [(0.4, 0.4), (0.3, 0.3)]                 # best screened first, at most two
    assert got.info["z_search"]["region_choice"] == "plant file"
    assert [t["volume_z"] for t in got.info["z_search"]["region_comparison"]] == [1.0, -1.0, 2.0]
    tie = {(0.3, 0.3): _Stub([0.3, 0.3], 1.0), (0.4, 0.4): _Stub([0.4, 0.4], 1.0)}
    assert zsearch.best_region(searched, _Plant(), lambda h: tie[tuple(h)]) is searched
    # a seed the search's admission rejected (score -inf) is designed too when the search's
    # own design is refused: the full design decides (the plant file's Z at E = 1° on the
    # manipulator: Ω ⊕ Δ leaves X while the one-period tube from Ω stays inside)
    refused = _Stub([0.2, 0.2], 0.0, ok=False, zinfo={"seeds": [dict(seeds[2], source="plant file")]})
    rescued = _Stub([0.5, 0.5], 3.0)
    got = zsearch.best_region(refused, _Plant(), lambda h: rescued)
    assert got is rescued and got.info["z_search"]["region_choice"] == "plant file"
    paper = type("P", (), {"scheme": "paper", "sets": {}})()
    assert zsearch.best_region(searched, paper, redesign) is searched
