"""The checks of the suite called directly on fixed data: the decorated rule for enclosures
(an enclosure where an intermediate is undefined fails, a DomainError must be justified), NaN
and empty enclosures, the zonotope test with and without the construction's layout, and the
reference points of a box."""

import numpy as np
import pytest
import sympy

from verifiedrmpc.errors import DomainError
from verifiedrmpc.intervals import interval_function
from verifiedrmpc.intervals.evaluator import IntervalFunction
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.testing import properties as props

from .plants import SQRT

BATCH_METHODS = ("enclose_batch", "natural_batch", "centred_batch")


@pytest.fixture(scope="module")
def sqrt_plant():
    return props.PlantUnderTest(plant_from_text(SQRT, source="sqrt.toml"))


@pytest.fixture(scope="module")
def example2d():
    return props.PlantUnderTest("example2d")


def _spec(put, label):
    return next(s for s in put.functions if s.label == label)


FRACTIONS = [[0.25], [0.5], [0.75], [0.9]]
CROSSING = (np.array([-1.01]), np.array([-0.99]))      # sqrt(x + 1.005) is undefined on part of it
INSIDE = (np.array([0.0]), np.array([0.5]))


def _set_semantics(monkeypatch):
    """Every batch evaluation returns the whole line: sound where defined, but an enclosure."""
    def whole_line(self, lo, hi):
        k = np.atleast_2d(lo).shape[0]
        shape = (k,) + self.shape if np.ndim(lo) == 2 else self.shape
        return np.full(shape, -np.inf), np.full(shape, np.inf)
    for name in BATCH_METHODS:
        monkeypatch.setattr(IntervalFunction, name, whole_line)


def _raising_where_sqrt_may_be_undefined(monkeypatch):
    """The evaluators' contract (errors.DomainError): raise where the argument of a square root
    may be negative on the box; evaluate as before elsewhere."""
    for name in BATCH_METHODS:
        real = getattr(IntervalFunction, name)

        def wrapped(self, lo, hi, real=real):
            entries = list(self.expr) if isinstance(self.expr, sympy.MatrixBase) else [self.expr]
            for entry in entries:
                for node in sympy.preorder_traversal(entry):
                    if node.is_Pow and node.exp == sympy.Rational(1, 2):
                        alo, _ = interval_function(node.base, self.variables).natural_batch(lo, hi)
                        if np.min(alo) < 0:
                            raise DomainError(f"{node} may leave its domain", expression=str(node), box=(lo, hi))
            return real(self, lo, hi)
        monkeypatch.setattr(IntervalFunction, name, wrapped)


@pytest.mark.parametrize("label", ["b", "f + G u"])
def test_an_enclosure_where_an_intermediate_is_undefined_fails(sqrt_plant, monkeypatch, label):
    spec = _spec(sqrt_plant, label)
    box = CROSSING if label == "b" else (np.array([-1.01, -1.0]), np.array([-0.99, 1.0]))
    _set_semantics(monkeypatch)
    with pytest.raises(AssertionError, match=r"an enclosure was returned although sqrt\(.*\) needs an argument >= 0"):
        props.check_enclosures(sqrt_plant, spec, box, [[0.5] * len(box[0])] * 4, props.Tally())


def test_the_same_enclosures_pass_inside_the_domain(sqrt_plant, monkeypatch):
    _set_semantics(monkeypatch)
    tally = props.Tally()
    props.check_enclosures(sqrt_plant, _spec(sqrt_plant, "b"), INSIDE, FRACTIONS, tally)
    assert tally.get("containments") > 0


def test_a_justified_domain_error_passes(sqrt_plant, monkeypatch):
    _raising_where_sqrt_may_be_undefined(monkeypatch)
    tally = props.Tally()
    props.check_enclosures(sqrt_plant, _spec(sqrt_plant, "b"), CROSSING, FRACTIONS, tally)
    # every path raised on the box (4), and the point boxes at x < -1.005 raised too
    assert tally.get("DomainErrors justified") >= 4 and tally.get("DomainErrors with a witness point") >= 4
    assert tally.get("containments") > 0             # the point boxes inside the domain were checked


def test_an_unjustified_domain_error_fails(sqrt_plant, monkeypatch):
    def refuse(self, lo, hi):
        raise DomainError("injected", expression="sqrt(400*x + 402)", box=(lo, hi))
    monkeypatch.setattr(IntervalFunction, "enclose_batch", refuse)
    with pytest.raises(AssertionError, match=r"DomainError without a reason: no intermediate's argument leaves its "
                                             r"domain there \(injected\)"):
        props.check_enclosures(sqrt_plant, _spec(sqrt_plant, "b"), INSIDE, FRACTIONS, props.Tally())


@pytest.mark.parametrize("bad", ["nan", "empty"])
def test_nan_and_empty_enclosures_fail(example2d, monkeypatch, bad):
    real = IntervalFunction.enclose_batch

    def broken(self, lo, hi):
        a, b = real(self, lo, hi)
        return (np.full_like(a, np.nan), b) if bad == "nan" else (b + 1.0, b)
    monkeypatch.setattr(IntervalFunction, "enclose_batch", broken)
    box = (np.array([0.1, 0.2]), np.array([0.3, 0.4]))
    with pytest.raises(AssertionError, match=r"example2d: T on the box .* \(enclose_batch\): entry T\[1\] has the "
                                             r"enclosure .* \(NaN or empty\)"):
        props.check_enclosures(example2d, _spec(example2d, "T"), box, [[0.5, 0.5]] * 4, props.Tally())


# ----------------------------------------------------------------------- error sets
SAMPLES = [(np.array([0.7, -0.9]), np.array([-0.0227, 0.0227])), (np.array([0.7, -0.9]), np.array([0.0227, -0.0227])),
           (np.array([0.7, -0.9]), np.array([0.01, 0.0]))]
POINT_S = (np.array([0.7, -0.9]), np.array([0.7, -0.9]))


def test_error_set_with_the_construction_layout(example2d):
    tally = props.Tally()
    assert props.check_error_set(example2d, POINT_S, SAMPLES, tally)
    assert tally.get("zonotope-form containments") == 6 and tally.get("box-form containments") == 6


def _other_layout(monkeypatch, scale):
    """error_set returns its zonotope with extra zero generators (another layout), scaled."""
    import verifiedrmpc.reach as reach
    real = reach.error_set

    def wrapped(model, S, form="zonotope", r_bar=None):
        Z = real(model, S, form=form, r_bar=r_bar)
        if form != "zonotope":
            return Z
        G = np.hstack([scale * np.asarray(Z.generators), np.zeros((Z.dim, 1))])
        return type(Z)(scale * np.asarray(Z.center), G)
    monkeypatch.setattr(reach, "error_set", wrapped)


def test_error_set_of_another_layout_is_decided_by_an_lp(example2d, monkeypatch):
    _other_layout(monkeypatch, 1.0)
    tally = props.Tally()
    assert props.check_error_set(example2d, POINT_S, SAMPLES, tally)
    assert tally.get("zonotope-form containments (LP)") == 3


def test_a_shrunk_zonotope_of_another_layout_fails(example2d, monkeypatch):
    _other_layout(monkeypatch, 0.5)
    with pytest.raises(AssertionError, match=r"T\(x\+e\) - T\(x\) is outside the zonotope form of E_tilde\(S\) by "
                                             r".* \(float LP\)"):
        props.check_error_set(example2d, POINT_S, SAMPLES, props.Tally())


def test_a_shrunk_residual_fails_with_the_construction_weights(example2d, monkeypatch):
    """Halving the residual box (the last n generators) refutes the construction's claim."""
    import verifiedrmpc.reach as reach
    real = reach.error_set

    def wrapped(model, S, form="zonotope", r_bar=None):
        Z = real(model, S, form=form, r_bar=r_bar)
        if form != "zonotope":
            return Z
        G = np.array(Z.generators)
        G[:, 2:] = 0.0
        return type(Z)(np.asarray(Z.center), G)
    monkeypatch.setattr(reach, "error_set", wrapped)
    with pytest.raises(AssertionError, match=r"outside the zonotope form of E_tilde\(S\) with the construction's "
                                             r"weights xi = \(e - c_E\)/r_E: its residual .* exceeds the radius 0.0"):
        props.check_error_set(example2d, POINT_S, SAMPLES, props.Tally())


def test_reference_points_are_corners_then_interior_points():
    lo, hi = np.array([0.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0])
    pts = props.reference_points(lo, hi, [[0.5, 0.5, 0.5], [0.0, 1.0, 0.25]])
    assert [p.tolist() for p in pts] == [[0.0, 1.0, 2.0], [1.0, 2.0, 3.0], [1.0, 1.0, 3.0], [0.0, 2.0, 2.0],
                                         [0.5, 1.5, 2.5], [0.0, 2.0, 2.25]]
    point = props.reference_points(lo, lo, [[0.5] * 3])
    assert [p.tolist() for p in point] == [lo.tolist(), lo.tolist()]       # a point box: one corner, once
