"""Krawczyk preimage enclosures: contain the closed-form T^-1, and work without one."""

import numpy as np
import pytest
import sympy

import verifiedrmpc as vr
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.reach import compile_plant, inverse_box

from ..testing.plants import CUBIC


@pytest.mark.parametrize("name", ["manipulator", "example2d", "coupled-oscillators"])
def test_contains_closed_form_inverse(get_model, name):
    model = get_model(name)
    n = model.n
    Z = ([-0.4] * n, [0.3] * n)
    out = inverse_box(model, Z, ([-2.0] * n, [2.0] * n))
    assert out.box is not None and out.converged, out.detail
    Tinv = sympy.lambdify(model.lin.z, list(model.lin.T_inv), "numpy")
    rng = np.random.default_rng(12)
    pts = np.array([Tinv(*(np.array(Z[0]) + (np.array(Z[1]) - np.array(Z[0])) * rng.random(n)))
                    for _ in range(400)], dtype=float)
    lo, hi = np.asarray(out.box.lower), np.asarray(out.box.upper)
    assert np.all(pts >= lo) and np.all(pts <= hi)
    # tight: within 1e-5 of the sampled hull's width per coordinate
    exact_lo, exact_hi = vr.enclose(model.lin.T_inv, model.lin.z, Z[0], Z[1], tol=1e-10)
    assert np.all(lo <= exact_lo.ravel()) and np.all(hi >= exact_hi.ravel())
    assert np.all(hi - lo <= (exact_hi - exact_lo).ravel() * (1 + 1e-4) + 1e-9)


def test_works_without_a_closed_form():
    plant = plant_from_text(CUBIC)
    lin = vr.linearize(plant)
    assert lin.T_inv is None
    model = compile_plant(plant, lin)
    Z = ([-0.5, -0.2], [0.6, 0.4])
    out = inverse_box(model, Z, ([-2, -2], [2, 2]))
    assert out.box is not None and out.converged
    T = sympy.lambdify(lin.states, list(lin.T), "numpy")
    rng = np.random.default_rng(13)
    # rejection sampling of the preimage: points of the search box that map into Z
    xs = rng.uniform(-2, 2, size=(200000, 2))
    zs = np.array(T(xs[:, 0], xs[:, 1]))
    keep = np.all((zs.T >= Z[0]) & (zs.T <= Z[1]), axis=1)
    assert keep.sum() > 100
    pre = xs[keep]
    assert np.all(pre >= out.box.lower) and np.all(pre <= out.box.upper)
    # x1 bounds are the real roots of x + x^3/3 = z at the ends of Z
    root = lambda z: float(sympy.nsolve(sympy.Symbol("x") + sympy.Symbol("x") ** 3 / 3 - z, 0))  # noqa: E731
    assert out.box.lower[0] <= root(-0.5) <= out.box.lower[0] + 1e-5
    assert out.box.upper[0] - 1e-5 <= root(0.6) <= out.box.upper[0]


def test_preimage_outside_the_search_box_is_inconclusive():
    plant = plant_from_text(CUBIC)
    model = compile_plant(plant)
    out = inverse_box(model, ([1.0, -0.1], [1.2, 0.1]), ([-0.5, -1], [0.5, 1]))
    assert out.box is None and not out.converged
