"""The hypothesis strategies draw valid objects: sub-boxes inside their region (points, one-ulp
and whole-region boxes among them), and points inside the *exact* plant sets, vertices included.

Membership in an exact set is decided with rationals (``sympy.Rational`` of the double against
the set's exact bounds), so a point rounded outward by one ulp fails these tests.
"""

import math

import numpy as np
import pytest
import sympy
from hypothesis import Phase, find, given, settings
from hypothesis import strategies as st

from tests.profiles import examples
import verifiedrmpc as vr
from verifiedrmpc.errors import DimensionError, SetError
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.testing.strategies import (box_points, boxes, disturbances, estimation_errors, inputs,
                                             plant_states)

from .plants import TRIANGLE

REGION = (np.array([-1.0, 0.5, 2.0]), np.array([1.0, 0.5, 7.0]))      # second coordinate degenerate
EXAMPLE2D = vr.load_plant("example2d")
TRIANGLE_PLANT = plant_from_text(TRIANGLE, source="triangle.toml")
EXAMPLE2D_LIN = vr.linearize(EXAMPLE2D)


def _reaches(strategy, condition, examples=2000):
    """The strategy draws an example with ``condition`` within ``examples`` (NoSuchExample if not)."""
    return find(strategy, condition, settings=settings(max_examples=examples, database=None, phases=[Phase.generate]))


def _in_exact_box(spec, x):
    return all(sympy.Rational(float(v)) >= lo and sympy.Rational(float(v)) <= hi
               for v, lo, hi in zip(x, spec.lower, spec.upper))


def _in_exact_h(spec, x):
    xs = [sympy.Rational(float(v)) for v in x]
    return all(sum(a * v for a, v in zip(row, xs)) <= b for row, b in zip(spec.A, spec.b))


def _inner(spec):
    """The largest double above each exact lower bound and below each upper bound, by rationals."""
    def inward(value, up):
        f = float(value)
        if up and sympy.Rational(f) < value:
            f = math.nextafter(f, math.inf)
        if not up and sympy.Rational(f) > value:
            f = math.nextafter(f, -math.inf)
        return f
    return np.array([inward(v, True) for v in spec.lower]), np.array([inward(v, False) for v in spec.upper])


@settings(max_examples=examples(300))
@given(box=boxes(*REGION))
def test_boxes_are_sub_boxes(box):
    """300 boxes: float arrays with region.lower <= lo <= hi <= region.upper."""
    lo, hi = box
    assert lo.dtype == np.float64 and lo.shape == (3,) and hi.shape == (3,)
    assert np.all(REGION[0] <= lo) and np.all(lo <= hi) and np.all(hi <= REGION[1])


@pytest.mark.parametrize("what, condition", [
    ("a point", lambda b: np.array_equal(b[0], b[1])),
    ("a one-ulp box", lambda b: all(h == math.nextafter(l, math.inf) for l, h in zip(b[0][[0, 2]], b[1][[0, 2]]))),
    ("the whole region", lambda b: np.array_equal(b[0], REGION[0]) and np.array_equal(b[1], REGION[1])),
    ("a tiny box", lambda b: np.all((b[1] - b[0])[[0, 2]] > 1e-13) and np.all((b[1] - b[0])[[0, 2]] < 1e-5)),
    ("a box on a face", lambda b: b[0][0] == -1.0 and b[1][0] < 1.0),
])
def test_boxes_reach_the_hard_cases(what, condition):
    _reaches(boxes(*REGION), condition)


@pytest.mark.parametrize("args, error, match", [
    (([0.0, 0.0], [1.0]), DimensionError, "expected lower and upper of the same length, got 2 and 1"),
    (([0.0, 3.0], [1.0, 1.0]), SetError, r"expected lower <= upper, got lower\[2\] = 3.0 > upper\[2\] = 1.0"),
    (([0.0, -np.inf], [1.0, 1.0]), SetError, "expected finite bounds"),
])
def test_boxes_reject_a_bad_region(args, error, match):
    with pytest.raises(error, match=match):
        boxes(*args)


def test_boxes_reject_a_bad_width():
    with pytest.raises(ValueError, match=r"expected relative widths in \[0, 1\] or 'ulp', got 2"):
        boxes([0.0], [1.0], widths=(0.0, 2))


@settings(max_examples=examples(200))
@given(x=box_points(*REGION))
def test_box_points_lie_in_the_box(x):
    """200 points inside the box."""
    assert np.all(REGION[0] <= x) and np.all(x <= REGION[1])


def test_box_points_reach_every_kind():
    for condition in (lambda x: np.array_equal(x, REGION[1]),                      # a vertex
                      lambda x: x[2] == 2.0 and -1.0 < x[0] < 1.0,                  # a face
                      lambda x: -1.0 < x[0] < 1.0 and 2.0 < x[2] < 7.0):            # the interior
        _reaches(box_points(*REGION), condition)


# ---------------------------------------------------------------------------- plant sets
@settings(max_examples=examples(100))
@given(x=plant_states(EXAMPLE2D), e=estimation_errors(EXAMPLE2D), u=inputs(EXAMPLE2D))
def test_plant_points_lie_in_the_exact_sets(x, e, u):
    """100 triples: x in X = [-pi/2, pi/2] x [-pi/3, pi/3], e in E, u in U, exactly."""
    assert x.shape == (2,) and e.shape == (2,) and u.shape == (1,)
    assert _in_exact_box(EXAMPLE2D.sets["X"], x)
    assert _in_exact_box(EXAMPLE2D.sets["E"], e)
    assert _in_exact_box(EXAMPLE2D.sets["U"], u)


@pytest.mark.parametrize("name, strategy", [("X", plant_states(EXAMPLE2D)), ("E", estimation_errors(EXAMPLE2D)),
                                            ("U", inputs(EXAMPLE2D))])
def test_plant_points_reach_the_vertices_of_the_float_box_inside(name, strategy):
    """The vertices drawn are the corners of the float box inside the exact set (pi/3 rounded
    down, -0.0227 rounded up): the largest box of doubles in the set."""
    lo, hi = _inner(EXAMPLE2D.sets[name])
    _reaches(strategy, lambda p: np.array_equal(p, hi))
    _reaches(strategy, lambda p: np.array_equal(p, lo))


@settings(max_examples=examples(60))
@given(x=plant_states(TRIANGLE_PLANT), x0=plant_states(TRIANGLE_PLANT, region="X0"))
def test_h_polytope_states_pass_the_exact_test(x, x0):
    """60 states of the triangle X = {x1, x2 >= -1, x1 + x2 <= 1/3} and of X0 (pi/10 bounds)."""
    assert _in_exact_h(TRIANGLE_PLANT.sets["X"], x)
    assert _in_exact_box(TRIANGLE_PLANT.sets["X0"], x0)


@settings(max_examples=examples(60))
@given(x=plant_states(EXAMPLE2D, region="X+E"))
def test_states_of_x_plus_e(x):
    """60 points of X ⊕ E = [-pi/2 - 0.0227, pi/2 + 0.0227] x [-pi/3 - 0.0227, pi/3 + 0.0227]."""
    X, E = EXAMPLE2D.sets["X"], EXAMPLE2D.sets["E"]
    for i in range(2):
        v = sympy.Rational(float(x[i]))
        assert X.lower[i] + E.lower[i] <= v <= X.upper[i] + E.upper[i]


def test_x_plus_e_reaches_beyond_x():
    _reaches(plant_states(EXAMPLE2D, region="X+E"), lambda x: x[0] > math.pi / 2)


def test_plant_states_reject_unknown_and_missing_regions():
    with pytest.raises(ValueError, match="expected region one of X, X0, X\\+E, got 'Z'"):
        plant_states(EXAMPLE2D, region="Z")
    with pytest.raises(SetError, match="the plant 'example2d' has no set X0"):
        plant_states(EXAMPLE2D, region="X0")
    with pytest.raises(SetError, match="region 'X\\+E' needs X and E as boxes"):
        plant_states(TRIANGLE_PLANT, region="X+E")


def test_plants_are_loaded_by_name_and_without_d_the_disturbance_is_zero():
    x = _reaches(plant_states("example2d"), lambda x: True)
    assert x.shape == (2,)
    assert np.array_equal(_reaches(disturbances(EXAMPLE2D), lambda d: True), np.zeros(2))


@settings(max_examples=examples(40))
@given(data=st.data())
def test_boxes_of_a_plant_region_feed_the_library(data):
    """40 boxes of X ⊕ E for example2d: vr.enclose accepts each (shape, order)."""
    lin = EXAMPLE2D_LIN
    X, E = EXAMPLE2D.sets["X"], EXAMPLE2D.sets["E"]
    lo = np.array([float(a + b) for a, b in zip(X.lower, E.lower)])
    hi = np.array([float(a + b) for a, b in zip(X.upper, E.upper)])
    blo, bhi = data.draw(boxes(lo, hi))
    elo, ehi = vr.enclose(lin.T, lin.states, blo, bhi)
    assert elo.shape == (2, 1) and np.all(elo <= ehi)
