"""The soundness property suite that ``pytest --vr-plant FILE`` runs on a plant (one item per
property and plant; the checks are in :mod:`.properties`).

The plant is loaded, linearized and compiled once per session (the fixture ``vr_plant``);
hypothesis draws the data of each property (``--vr-examples`` examples; ``--hypothesis-seed``
makes a run reproducible).  An item fails only on a refutation: a reference value (200-bit, or
a DOP853 simulation with its error estimate) outside the claimed set by more than its error.
An item is skipped, with the reason, when the claim could not be put to the test: the design is
refused (a plant may be uncertifiable — not a failure of the library), or no drawn box gave a
validated reach step, error set or audit.
"""

import contextlib

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from . import properties as props
from . import strategies as vst
from .plugin import MARKER, PLANTS_KEY, TALLY_PROPERTY
from .tolerances import POINTS_PER_BOX, SAMPLES_PER_AUDIT, SAMPLES_PER_ERROR_SET, SIMULATIONS_PER_STEP

pytestmark = getattr(pytest.mark, MARKER)

#: Relative widths of the drawn boxes, per property (sub-boxes of X, or of X ⊕ E for property 1).
STEP_WIDTHS = (0.0, "ulp", 1e-9, 1e-4, 1e-2, 0.05, 0.2, 1.0)
ERROR_SET_WIDTHS = vst.RELATIVE_WIDTHS
AUDIT_WIDTHS = (0.0, 1e-3, 0.02, 0.1, 0.3)
#: Corners among the reference points of a box (property 1); the rest are interior points.
_CORNERS = 4


def pytest_generate_tests(metafunc):
    if "vr_plant" in metafunc.fixturenames:
        entries = metafunc.config.stash.get(PLANTS_KEY, [])
        metafunc.parametrize("vr_plant", entries, ids=[e.id for e in entries], indirect=True, scope="session")


@pytest.fixture(scope="session")
def vr_plant(request):
    """The plant of this parameter as a :class:`~.properties.PlantUnderTest` (built once)."""
    from ..errors import VerifiedRMPCError
    entry = request.param
    try:
        return props.PlantUnderTest(entry.plant, backend=request.config.getoption("vr_backend"))
    except VerifiedRMPCError as exc:
        pytest.fail(f"--vr-plant {entry.source}: {type(exc).__name__}: {exc}", pytrace=False)


def _settings(config):
    # no shrinking: a failure message carries its whole witness (box, point, value, bound), and
    # shrinking an example of these properties takes minutes
    return settings(max_examples=config.getoption("vr_examples"), deadline=None,
                    phases=[Phase.explicit, Phase.reuse, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                           HealthCheck.data_too_large])


@contextlib.contextmanager
def _recorded(request, put, prop):
    """A Tally for the item, recorded in its ``user_properties`` whatever the outcome."""
    tally = props.Tally()
    try:
        yield tally
    finally:
        request.node.user_properties.append(
            (TALLY_PROPERTY, {"plant": put.name, "id": request.node.callspec.id, "property": prop,
                              "counts": dict(tally.counts), "notes": list(tally.notes)}))


def _skip_unless(tally, key, what):
    if tally.get(key) == 0:
        reasons = "; ".join(tally.notes) or "no reason recorded"
        pytest.skip(f"{what}: {reasons}")


def test_interval_enclosures_contain_200_bit_values(vr_plant, request):
    """Property 1: T, M, the Hessians of T, b, R on boxes in X ⊕ E and f + G u on boxes in
    (X ⊕ E) × U — enclosures contain the 200-bit values at corners and interior points, or the
    evaluator raises a justified DomainError."""
    put = vr_plant
    with _recorded(request, put, "interval enclosures contain 200-bit values") as tally:
        unusable = {}

        @_settings(request.config)
        @given(data=st.data())
        def run(data):
            for spec in put.functions:
                if spec.label in unusable:
                    continue
                box = data.draw(vst.boxes(spec.lower, spec.upper), label=f"box of {spec.label}")
                k = len(spec.variables)
                fractions = data.draw(st.lists(st.lists(st.floats(0.0, 1.0), min_size=k, max_size=k),
                                               min_size=POINTS_PER_BOX - _CORNERS, max_size=POINTS_PER_BOX - _CORNERS),
                                      label="interior points (fractions)")
                try:
                    props.check_enclosures(put, spec, box, fractions, tally)
                except props.NotApplicable as exc:
                    unusable[spec.label] = str(exc)

        run()
        for why in unusable.values():
            tally.note(why)
        _skip_unless(tally, "evaluations", "no function could be evaluated")


def test_reach_steps_contain_simulated_states(vr_plant, request):
    """Property 2: validated reach steps RT_tau(S, U) (eq. 12) and their tubes contain DOP853
    simulations from points of S (vertices included) under inputs at vertices of U and inside."""
    put = vr_plant
    with _recorded(request, put, "reach steps contain simulated states") as tally:
        @_settings(request.config)
        @given(data=st.data())
        def run(data):
            S = data.draw(vst.boxes(put.X_lo, put.X_hi, widths=STEP_WIDTHS), label="S")
            U = data.draw(st.one_of(st.none(), vst.boxes(put.U_lo_inner, put.U_hi_inner)),
                          label="U (None: the plant's)")
            ulo, uhi = (put.U_lo_inner, put.U_hi_inner) if U is None else U
            samples = data.draw(st.lists(st.tuples(vst.box_points(*S), vst.box_points(ulo, uhi),
                                                   vst.disturbances(put.plant)),
                                         min_size=SIMULATIONS_PER_STEP, max_size=SIMULATIONS_PER_STEP),
                                label="(x0, u, d)")
            props.check_reach_step(put, S, U, samples, tally)

        run()
        _skip_unless(tally, "validated steps", "no drawn box gave a validated reach step")


def test_error_sets_contain_transformed_estimation_errors(vr_plant, request):
    """Property 3: both forms of E_tilde(S) (eq. 16) contain T(x + e) - T(x) at 200 bits for x
    in S and e in E, vertices included."""
    put = vr_plant
    with _recorded(request, put, "error sets contain T(x+e) - T(x)") as tally:
        @_settings(request.config)
        @given(data=st.data())
        def run(data):
            S = data.draw(vst.boxes(put.X_lo, put.X_hi, widths=ERROR_SET_WIDTHS), label="S")
            samples = data.draw(st.lists(st.tuples(vst.box_points(*S), vst.estimation_errors(put.plant)),
                                         min_size=SAMPLES_PER_ERROR_SET, max_size=SAMPLES_PER_ERROR_SET),
                                label="(x, e)")
            props.check_error_set(put, S, samples, tally)

        run()
        _skip_unless(tally, "box-form containments", "no drawn box gave an error set with a real reference value")


def test_w_sound_contains_sampled_data_mismatches(vr_plant, request):
    """Property 4: W_sound of audit_w on a drawn box of states contains the mismatches of
    simulated sampled-data steps, and the audit's tube the states between samples."""
    put = vr_plant
    with _recorded(request, put, "W_sound contains sampled-data mismatches") as tally:
        @_settings(request.config)
        @given(data=st.data())
        def run(data):
            region = data.draw(vst.boxes(put.X_lo, put.X_hi, widths=AUDIT_WIDTHS), label="region")
            samples = data.draw(st.lists(st.tuples(vst.box_points(*region), vst.estimation_errors(put.plant),
                                                   vst.inputs(put.plant), vst.disturbances(put.plant)),
                                         min_size=SAMPLES_PER_AUDIT, max_size=SAMPLES_PER_AUDIT),
                                label="(x, e, u, d)")
            props.check_w_audit(put, region, samples, tally)

        run()
        _skip_unless(tally, "sampled mismatches", "no drawn region gave an audit with a checked mismatch")


def test_closed_loops_satisfy_lemma3_and_nesting(vr_plant, request):
    """Property 5: if vr.design(plant) is ok, short closed loops satisfy Lemma 3 and nesting;
    a refused design skips this item with the design's reasons."""
    put = vr_plant
    with _recorded(request, put, "closed loops satisfy Lemma 3 and nesting") as tally:
        try:
            props.check_closed_loops(put, tally)
        except props.NotApplicable as exc:
            pytest.skip(str(exc))
