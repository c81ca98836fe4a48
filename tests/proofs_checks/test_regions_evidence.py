"""The report's data of the certified start region 𝒳0 = {x ∈ X : T(x) ∈ Z0}: slices through the
operating point classified by the rigorous membership test, and the region's volume and g."""

import dataclasses
import math

import numpy as np
import pytest

from proofs_checks import evidence
from verifiedrmpc.plant.model import BoxSpec
from verifiedrmpc.rmpc.region import membership

from ..conftest import design_of

CODE = {"0": "not certified", "1": "certified", "2": "undecided"}


@pytest.fixture(scope="module")
def small():
    d = design_of("example2d")
    assert d.ok and d.controller.get("scheme") == "tube" and d.sets.get("Z0") is not None
    return d


def test_slices_of_a_small_plant_follow_the_membership_test(small):
    d = small
    slices = evidence.region_slices(d.plant, d)
    assert [s["pair"] for s in slices] == [[0, 1]]            # two states: one pair
    sl = slices[0]
    X = d.sets["X"]
    x, y = np.asarray(sl["x"]), np.asarray(sl["y"])
    assert np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)
    assert x[0] == float(X.lower[0]) and x[-1] == float(X.upper[0])      # X's extent
    assert y[0] == float(X.lower[1]) and y[-1] == float(X.upper[1])
    assert 0.0 in sl["x"] and 0.0 in sl["y"] and sl["through"] == [0.0, 0.0]
    assert len(sl["certified"]) == len(y) and {len(r) for r in sl["certified"]} == {len(x)}
    assert set("".join(sl["certified"])) <= set(CODE)
    Z0 = d.sets["Z0"]
    for i, row in enumerate(sl["certified"]):                 # every point, against membership itself
        for j, c in enumerate(row):
            assert membership(d.model, Z0.A, Z0.b, d.plant.sets["X"], [x[j], y[i]])[0] == CODE[c]
    # the finest part of the grid lies on the slice itself: it spans many columns and rows
    cert = np.array([list(r) for r in sl["certified"]]) == "1"
    assert cert.any(axis=0).sum() >= evidence.SLICE_FINE // 2 and cert.any(axis=1).sum() >= evidence.SLICE_FINE // 2
    i0, j0 = sl["y"].index(0.0), sl["x"].index(0.0)
    assert sl["certified"][i0][j0] == "1"                     # the operating point is certified
    assert d.covers([0.0, 0.0])[0] == "certified start"
    hull = d.sets["X0_hull"]                                   # X0_hull ⊇ 𝒳0
    for i, row in enumerate(sl["certified"]):
        for j, c in enumerate(row):
            if c == "1":
                assert hull.lower[0] <= x[j] <= hull.upper[0] and hull.lower[1] <= y[i] <= hull.upper[1]
    # the certified box X0 lies in the region: its grid points are certified
    X0 = d.sets["X0"]
    inside = [(i, j) for i in range(len(y)) for j in range(len(x))
              if X0.lower[0] <= x[j] <= X0.upper[0] and X0.lower[1] <= y[i] <= X0.upper[1]]
    assert inside and all(sl["certified"][i][j] == "1" for i, j in inside)


def test_the_region_volume_is_seeded_and_its_interval_holds_the_estimate(small):
    d = small
    a = evidence.region_volume(d.plant, d, samples=300, seed=3)
    b = evidence.region_volume(d.plant, d, samples=300, seed=3)
    assert a == b
    assert a["samples"] == 300 and 0 < a["certified"] <= 300 and a["seed"] == 3
    lo, hi = a["interval"]
    assert 0 <= lo <= a["estimate"] <= hi <= a["hull_volume"]
    # X0 ⊆ 𝒳0 ⊆ X0_hull: the estimate is not absurd
    X0 = d.sets["X0"]
    v0 = float(np.prod(np.asarray(X0.upper, dtype=float) - np.asarray(X0.lower, dtype=float)))
    assert hi >= v0 * 0.8
    # two states: the slice is the region itself, and its grid's area (each certified point its
    # cell) agrees with the Monte Carlo estimate
    sl = evidence.region_slices(d.plant, d)[0]

    def widths(v):
        v = np.asarray(v)
        return np.diff(np.concatenate([[v[0]], 0.5 * (v[1:] + v[:-1]), [v[-1]]]))
    certified = np.array([list(r) for r in sl["certified"]]) == "1"
    area = float((np.outer(widths(sl["y"]), widths(sl["x"])) * certified).sum())
    assert a["estimate"] == pytest.approx(area, rel=0.1)


def _fake_membership(model, D, b, X_spec, x):
    """A stand-in of the membership test with a known answer: certified on the box
    [0.1, 0.5] × [-0.2, 0.2] (off the origin), undecided on a band of width 0.05 around it."""
    def inside(w):
        return 0.1 - w <= x[0] <= 0.5 + w and abs(x[1]) <= 0.2 + w
    if inside(0.0):
        return "certified", 0.0, 0
    return ("undecided" if inside(0.05) else "not certified"), 0.0, 0


def test_slices_and_volume_take_each_code_from_the_membership_test(small, monkeypatch):
    from verifiedrmpc.rmpc import region
    d = small
    monkeypatch.setattr(region, "membership", _fake_membership)
    sl = evidence.region_slices(d.plant, d)[0]
    codes = {c: 0 for c in CODE}
    for i, row in enumerate(sl["certified"]):
        for j, c in enumerate(row):
            assert CODE[c] == _fake_membership(None, None, None, None, [sl["x"][j], sl["y"][i]])[0]
            codes[c] += 1
    assert codes["1"] and codes["2"] and codes["0"]
    vol = evidence.region_volume(d.plant, d, samples=3000, seed=1)
    frac = vol["hull_volume"] / vol["samples"]
    box, band = 0.4 * 0.4, 0.5 * 0.5 - 0.4 * 0.4                 # the certified box, the undecided band
    lo, hi = vol["interval"]
    assert lo <= box <= hi and vol["estimate"] == pytest.approx(box, rel=0.1)    # undecided counts outside
    assert vol["undecided"] * frac == pytest.approx(band, rel=0.15)


def test_regions_section_gives_g_only_against_a_printed_x0(small):
    d = small
    plain = evidence.regions_section(d.plant, d, samples=200)
    assert plain["printed_X0"] is None and "region_g" not in plain and "X0_g" not in plain
    assert plain["slices"] and plain["region_volume"]["samples"] == 200 and plain["X0_hull"]
    assert plain["slice_codes"] == CODE
    printed = BoxSpec(lower=(-1, -1), upper=(1, 1))
    plant = dataclasses.replace(d.plant, printed={**d.plant.printed, "X0": printed}, printed_source="a test")
    got = evidence.regions_section(plant, d, samples=200)
    vol = got["region_volume"]
    assert got["region_g"] == pytest.approx(math.sqrt(vol["estimate"] / 4.0))
    lo, hi = got["region_g_interval"]
    assert lo <= got["region_g"] <= hi
    w = np.asarray(got["X0"]["upper"]) - np.asarray(got["X0"]["lower"])
    assert got["X0_g"] == pytest.approx(math.sqrt(float(np.prod(w)) / 4.0))
    assert got["X0_g"] <= hi                                   # the box is inside the region


def test_regions_section_of_a_design_without_a_start_region_is_as_before(small):
    d = small
    sets = dict(d.sets)
    sets.pop("Z0")
    got = evidence.regions_section(d.plant, dataclasses.replace(d, sets=sets))
    assert set(got) == {"X", "Omega", "X0", "Z", "printed_X0", "states"}
