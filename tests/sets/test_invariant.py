"""Invariant sets: published examples, hand-derived cases, refusals, and failing certificates."""

import numpy as np
import pytest

import verifiedrmpc as vr
from verifiedrmpc.errors import NonTerminationError, SpectralRadiusError
from verifiedrmpc.rmpc import linear_design
from verifiedrmpc.sets import Box, HPolytope, Zonotope, certify_rpi, max_rpi, min_rpi_outer, rpi_alpha


def test_maximal_positively_invariant_set_of_bbm_example():
    """Borrelli, Bemporad, Morari, *Predictive Control for Linear and Hybrid Systems*, CUP 2017,
    Example 10.5 (as we recall it): x+ = [[0.5, 0], [1, -0.5]] x, -10 <= x <= 10, whose maximal
    positively invariant set adds the two rows |x1 - 0.5 x2| <= 10 and is determined after one
    step.  Derived by hand too: x+_2 = x1 - 0.5 x2 gives the new rows; the second step gives
    (0.25 x1, 0.25 x2), redundant inside the box."""
    Phi = np.array([[0.5, 0.0], [1.0, -0.5]])
    C, info = max_rpi(Phi, Box([-10, -10], [10, 10]), Zonotope(np.zeros(2)))
    assert info.determinedness_index == 1
    assert info.certificate["status"] == "pass"
    expected = HPolytope([[1, 0], [0, 1], [-1, 0], [0, -1], [1, -0.5], [-1, 0.5]], [10] * 6)
    D = np.random.default_rng(0).normal(size=(64, 2))
    np.testing.assert_allclose(C.support(D), expected.support(D), rtol=1e-8)


def test_min_rpi_outer_reproduces_rakovic_2005_alpha():
    """Raković, Kerrigan, Kouramas, Mayne, IEEE TAC 50(3) 2005, example (15): A = [[1, 1], [0, 1]],
    B = [1, 1]^T, K = -[1.17, 1.03], W the unit inf-ball: alpha°(10) ≈ 1.9e-5 (as published;
    Polyhedra.jl's reproduction gives the same)."""
    A = np.array([[1.0, 1.0], [0.0, 1.0]]) - np.array([[1.0], [1.0]]) @ np.array([[1.17, 1.03]])
    W = Box([-1, -1], [1, 1])
    assert rpi_alpha(A, W, 10) == pytest.approx(1.9e-5, rel=0.03)
    F, alpha, s = min_rpi_outer(A, W, eps=5e-5)
    assert alpha <= 5e-5 and alpha == pytest.approx(rpi_alpha(A, W, s))
    # F is RPI: A F ⊕ W ⊆ F (certified on its H-representation)
    H = F.to_hpolytope()
    status, detail = certify_rpi(H, A, W)
    assert status == "pass", detail


def test_scalar_rpi_set_by_hand():
    """x+ = a x + w, |w| <= 0.2, Y = [-1, 1], a = 0.5: rows |0.5^t x| <= 1 - 0.2 (1 + ... + 0.5^{t-1});
    the t = 1 row |x| <= 1.6 is redundant, so O_inf = Y, determined at t* = 0."""
    C, info = max_rpi(np.array([[0.5]]), Box([-1], [1]), Box([-0.2], [0.2]))
    assert info.determinedness_index == 0
    np.testing.assert_allclose(sorted(C.vertices().ravel()), [-1, 1], atol=1e-12)
    assert info.certificate["status"] == "pass"
    # a = 0.9, |w| <= 0.15: the row for t has offset 1 - 1.5 (1 - 0.9^t), negative from t = 11
    # on (0.9^11 < 1/3), so the maximal RPI subset is empty
    C, info = max_rpi(np.array([[0.9]]), Box([-1], [1]), Box([-0.15], [0.15]))
    assert info.empty and info.iterations == 12


def test_manipulator_sized_extended_state_rpi_is_certified():
    design = linear_design(vr.linearize(vr.load_plant("manipulator")), np.eye(4), np.eye(1), 10)
    Phi = design.Phi
    Y = Box([-0.5, -0.5, -2.5, -2.5, -5], [0.5, 0.5, 2.5, 2.5, 5])
    D = Zonotope(np.zeros(4), 1e-3 * np.eye(4)).linear_map(design.D_N)
    C, info = max_rpi(Phi, Y, D)
    assert info.certificate["status"] == "pass"
    assert info.certificate["contained_in_Y"] == "pass"
    # sampled check (refutation only): points of C stay in C
    rng = np.random.default_rng(1)
    center, r = C.chebyshev_ball()
    assert r > 0
    V = C.vertices()
    pts = V[rng.integers(0, len(V), 50)] * 0.999
    for p in pts:
        d = D.center + D.generators @ rng.uniform(-1, 1, D.order_count)
        assert C.contains(Phi @ p + d, tol=1e-9)


def test_spectral_radius_refusals():
    with pytest.raises(SpectralRadiusError, match="spectral radius of Phi is 1"):
        max_rpi(np.eye(2), Box([-1, -1], [1, 1]), Zonotope(np.zeros(2)))
    with pytest.raises(SpectralRadiusError, match="0.9995"):
        max_rpi(np.array([[0.9995]]), Box([-1], [1]), Zonotope(np.zeros(1)))
    with pytest.raises(SpectralRadiusError):
        min_rpi_outer(np.array([[1.2]]), Box([-1], [1]), 1e-3)


def test_non_termination_is_a_clear_error():
    rot = 0.99 * np.array([[np.cos(0.05), -np.sin(0.05)], [np.sin(0.05), np.cos(0.05)]])
    with pytest.raises(NonTerminationError, match="not determined after 3 iterations"):
        max_rpi(rot, Box([-1, -1], [1, 1]), Zonotope(np.zeros(2)), max_iterations=3)


def test_certificate_fails_on_a_set_that_is_not_invariant():
    Phi = np.array([[0.5, 0.0], [1.0, -0.5]])
    Y = Box([-10, -10], [10, 10]).to_hpolytope()
    status, detail = certify_rpi(Y, Phi, Zonotope(np.zeros(2)))      # the box itself is not invariant
    assert status == "fail"
    status, _ = certify_rpi(Box([-1], [1]).to_hpolytope(), np.array([[0.5]]), Box([-0.6], [0.6]))
    assert status == "fail"


def test_empty_maximal_rpi_set_is_reported():
    C, info = max_rpi(np.array([[0.5]]), Box([-1], [1]), Box([-1.5], [1.5]))
    assert info.empty
    assert info.certificate["status"] == "fail"
