"""The re-checker without a closed-form T⁻¹: Krawczyk's test on pieces of Z encloses the true
preimages (Newton solutions at 60 digits), a certificate of such a plant re-checks claim by claim,
and a Z whose preimage leaves X is never confirmed."""

import copy
import json
from fractions import Fraction

import mpmath
import pytest
from hypothesis import given, settings, strategies as st

from proofs_checks.recheck import passed, recheck
from proofs_checks.recheck.claims import Context
from proofs_checks.recheck.derive import derive
from proofs_checks.recheck.preimage import Krawczyk, injectivity_box

from ..testing.plants import CUBIC

@pytest.fixture(scope="module")
def cubic(tmp_path_factory):
    """The plant's certificate (a short campaign) and its file."""
    import verifiedrmpc as vr
    from proofs_checks import certify
    from verifiedrmpc.plant import plant_from_text
    plant = plant_from_text(CUBIC, source="cubic-output (test)")
    d = vr.design(plant)
    assert d.ok, d.reasons
    assert d.lin.T_inv is None                       # the case under test
    cert = json.loads(json.dumps(certify(plant, runs=2, steps=5, seed=0, workers=1, design=d, campaign_progress=False)))
    path = tmp_path_factory.mktemp("cubic") / "cubic.toml"
    path.write_text(plant.text)
    return cert, str(path), plant


def test_a_certificate_without_a_closed_form_inverse_re_checks(cubic):
    cert, path, _ = cubic
    results = recheck(cert, path)
    got = {r["id"]: r for r in results}
    assert "Krawczyk" in got["z_sound"]["detail"], got["z_sound"]
    assert all(r["status"] == "confirmed" for r in results if r["stated"] == "pass"), \
        {r["id"]: r["status"] for r in results}
    assert passed(results, cert)


def _preimage(z):
    """The preimage of z under T = (x1 + x1³/3, x2 (1 + x1²)) at 60 digits."""
    with mpmath.workdps(60):
        x1 = mpmath.findroot(lambda t: t + t ** 3 / 3 - z[0], 0)
        return [x1, z[1] / (1 + x1 ** 2)]


unit = st.integers(0, 2 ** 10).map(lambda k: Fraction(k, 2 ** 10))


@settings(max_examples=60, deadline=None)
@given(st.lists(unit, min_size=4, max_size=4), st.lists(unit, min_size=2, max_size=2))
def test_krawczyk_encloses_the_true_preimages(cubic, corners, inner):
    cert, _, plant = cubic
    ctx = Context(cert, plant, derive(plant, [2]))
    Z = ctx.box("Z")
    lo = [Z[0][i] + (Z[1][i] - Z[0][i]) * min(corners[2 * i:2 * i + 2]) for i in range(2)]
    hi = [Z[0][i] + (Z[1][i] - Z[0][i]) * max(corners[2 * i:2 * i + 2]) for i in range(2)]
    K = Krawczyk(ctx, injectivity_box(ctx)).piece(lo, hi)
    if K is None:
        return                                        # not proven on this piece: nothing claimed
    z = [a + (b - a) * t for a, b, t in zip(lo, hi, inner)]
    with mpmath.workdps(60):                          # every conversion and comparison at 60 digits
        x = _preimage([mpmath.mpf(v.numerator) / v.denominator for v in z])
        for i in range(2):
            assert mpmath.mpf(K[0][i].numerator) / K[0][i].denominator <= x[i] <= \
                mpmath.mpf(K[1][i].numerator) / K[1][i].denominator


def test_a_z_whose_preimage_leaves_x_is_never_confirmed(cubic):
    cert, path, _ = cubic
    tampered = copy.deepcopy(cert)
    Z = tampered["sets"]["Z"]
    reach = 1.5                                       # T1(1) = 4/3: z1 = 1.5 needs x1 > 1
    Z["upper"][0] = reach
    for i, row in enumerate(Z["A"]):
        if row[0] > 0:
            Z["b"][i] = reach
    results = recheck(tampered, path, only=["z_sound"])
    assert {r["id"]: r["status"] for r in results}["z_sound"] != "confirmed", results
    assert not passed(results, tampered)


def test_no_preimage_box_where_t_is_not_proven_injective(cubic):
    """A fold (output x1 − x1³/6: T' vanishes at x1 = √2) and an intersample tube widened to
    |x1| ≤ 3: a state beyond the fold (x1 ≈ 2.29) maps into Z too, so the preimages Krawczyk
    finds near 0 are not the only ones — no Ω', and z_sound is not confirmed (found by review:
    z_sound had relied on fl_derivation for the injectivity)."""
    from verifiedrmpc.plant import plant_from_text
    from proofs_checks.recheck.preimage import preimage, z_sound
    cert, _, _ = cubic
    fold = plant_from_text(CUBIC.replace('output = ["x1 + x1**3/3"]', 'output = ["x1 - x1**3/6"]'), source="fold (test)")
    assert preimage(Context(cert, fold, derive(fold, [2])))[1] is not None      # injective on X ⊕ E, tube
    wide = copy.deepcopy(cert)
    tube = wide["sets"]["intersample_tube"]
    tube["lower"][0], tube["upper"][0] = -3.0, 3.0
    ctx = Context(wide, fold, derive(fold, [2]))
    status, omega, detail = preimage(ctx)
    assert omega is None and "injective" in detail
    assert z_sound(ctx)[0] != "confirmed"
