"""Tolerance policy of the reach layer: every numerical threshold, named, in one place.

These numbers steer *constructions* (how much to inflate a trial enclosure, when to give up
and sub-step).  None of them decides soundness: every enclosure is validated by an interval
inclusion test, and a failed test leads to a smaller step or an error, never to a float answer.
Each is relative to the scale of the data it acts on.
"""

#: Default order of the Taylor expansion in time of the validated step (remainder of order + 1).
TAYLOR_ORDER = 4
#: Tape length above which a Taylor coefficient is not used (the order is lowered instead).
MAX_COEFFICIENT_OPS = 2000
#: Epsilon-inflation of a trial a-priori enclosure: relative to its width ...
INFLATION_REL = 0.1
#: ... plus this fraction of the magnitude of its bounds (and the smallest subnormal), so that a
#: zero-width coordinate can be inflated at any scale.
INFLATION_ABS_REL = 2.0 ** -40
#: Picard iterations tried before the step is halved.
PICARD_ITERATIONS = 12
#: Extra contracting iterations once an a-priori enclosure is validated.
PICARD_TIGHTEN = 2
#: A step is halved when its Taylor remainder is wider than this share of the end box.
REMAINDER_SHARE = 0.01
#: At most this many sub-steps per sampling period before :class:`ReachError`.
MAX_SUBSTEPS = 64
#: Pieces of the sampling period for tubes (intersample excursion, z-space form, W audit).
TIME_PIECES = 4
#: Krawczyk iterations in the z-space refinement and in inverse enclosures.
KRAWCZYK_ITERATIONS = 3
#: ``r_bar`` (bound on the float error of z_hat = T(x_hat)): this fraction of 1 + |T| on the region.
R_BAR_REL = 2.0 ** -36
#: Bound on the float error of the applied input, relative to 1 + max |U|, carried by W_sound.
U_ROUNDING_REL = 2.0 ** -36
#: Up to this many boxes the batch functions of the reach layer loop over one-box evaluations
#: (NumPy's per-operation cost dominates small batches); above it they use the NumPy batch path.
ONE_BOX_LIMIT = 64

#: Weight of the sum of relative half-widths beside the common scale ``t`` in the LP that picks a
#: MIMO inner input box (a heuristic: the box is verified afterwards): small, so that the box
#: first keeps the channels' own proportions, then widens where room is left.
INNER_BOX_SUM_WEIGHT = 1e-3

# ---------------------------------------------------------------- inverse enclosures (.inverse)
# Constructions only: Krawczyk's test K(X) ⊆ int X decides whether a box holds the preimage.
#: Float Newton iterations for T(x) = z, stopped once every step is below NEWTON_STEP_REL of
#: 1 + |x|: about five ulps, where further iterations cannot improve a double.
NEWTON_STEPS = 30
NEWTON_STEP_REL = 1e-15
#: First trial box of Krawczyk's test about a Newton point: the linearized spread |J⁻¹| r_z times
#: this (room for the curvature the linearization leaves out) ...
KRAWCZYK_TRIAL_FACTOR = 1.25
#: ... then the spread of a failed trial's Krawczyk image times this (Rump's ε-inflation: the
#: image is the better guess of the preimage's extent; a little more lets it fall inside) ...
KRAWCZYK_INFLATION = 1.1
#: ... each plus this fraction of 1 + |x|, so that a point z (zero spread) still gets a box with
#: an interior; after KRAWCZYK_TRIALS failed trials the z-box is bisected instead.
KRAWCZYK_ABS_REL = 1e-12
KRAWCZYK_TRIALS = 10
#: Defaults of ``inverse_box``: each bound is refined until its piece is narrower than
#: INVERSE_TOL of the search box, within INVERSE_BUDGET pieces per bound (beyond that the bound
#: is still sound, only not converged).
INVERSE_TOL = 1e-6
INVERSE_BUDGET = 400
#: Floor that keeps a width or a weight positive where the inverse search divides or ranks by it
#: (a flat search box, a zero weight): far below any width that matters, and its reciprocal is
#: still a finite double.
POSITIVE_FLOOR = 1e-300
