"""Settings of the soundness property suite: precisions, simulation tolerances, budgets.

None of these decides soundness in the library's favour: a check reports a violation only when
the reference value (200-bit, or simulated) lies outside the claimed set by more than the
reference's own error bar, so a looser setting can only hide violations, never invent them.
"""

#: Bits of the reference values of expressions (mpmath).
HP_PREC = 200
#: Bits of the second evaluation whose difference from the first bounds the reference's error.
CHECK_PREC = 256
#: Factor on the difference of the two evaluations, plus this relative floor (far below an ulp).
HP_ERROR_FACTOR = 4
HP_ERROR_REL = 2.0 ** -190

#: SciPy DOP853 tolerances of the simulation and of the check run beside it, and the simulation's
#: error estimate (this factor times |accurate - check| plus a relative floor): the campaign's own
#: (:mod:`verifiedrmpc.sim.plant`), one source for both.
from ..sim.plant import ATOL as SIM_ATOL  # noqa: E402,F401 (re-exported)
from ..sim.plant import ATOL_CHECK as SIM_ATOL_CHECK  # noqa: E402,F401 (re-exported)
from ..sim.plant import ERROR_FACTOR as SIM_ERROR_FACTOR  # noqa: E402,F401 (re-exported)
from ..sim.plant import ERROR_REL as SIM_ERROR_REL  # noqa: E402,F401 (re-exported)
from ..sim.plant import RTOL as SIM_RTOL  # noqa: E402,F401 (re-exported)
from ..sim.plant import RTOL_CHECK as SIM_RTOL_CHECK  # noqa: E402,F401 (re-exported)
#: States between samples per period compared with the tube of a reach step or of the W audit:
#: the campaign's own count (:mod:`verifiedrmpc.sim.plant`), one source for both (the suite's
#: dense-output points cost little beside its two DOP853 runs, and more points can only find
#: more violations).
from ..sim.plant import DENSE_POINTS  # noqa: E402,F401 (re-exported)

#: Hypothesis examples per property (``--vr-examples``).
DEFAULT_EXAMPLES = 10
#: Reference points per box (corners first, then interior points).
POINTS_PER_BOX = 8
#: Simulated (x0, u) pairs per reach step, (x, e, u) triples per W audit, (x, e) pairs per Ẽ.
SIMULATIONS_PER_STEP = 6
SAMPLES_PER_AUDIT = 6
SAMPLES_PER_ERROR_SET = 12
#: W audit budget on each sampled region (pieces evaluated; the bound stays sound at any budget).
AUDIT_GRID = 1
AUDIT_BUDGET = 6
#: Short closed loops: runs (one noise strategy each, in order) and steps per run.
CLOSED_LOOP_RUNS = 5
CLOSED_LOOP_STEPS = 8
