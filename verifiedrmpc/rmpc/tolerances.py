"""Tolerance policy of the RMPC layer: every threshold of the design and the online step, named,
each relative to the scale of the data it acts on.

None of them decides a certificate: the margins below make float solutions and float candidates
*pass* rigorous checks with room to spare, and the checks themselves use outward rounding.
"""

#: ε of the Ŵ enlargement (in z units, relative to the largest half-width of Z): the shifted
#: candidate plan then has slack ε·||d||_1 in every row, far above its float rounding (~1e-16).
EPS_REL = 2.0 ** -30
#: μ, the QP's solve margin, relative to (1 + |right-hand side|) of each row: a float solution
#: that violates rows by the solver's tolerance still meets the unmargined rows.
MU_REL = 1e-6
#: V_inner_global is pulled in by this fraction of its width on each side (so that another
#: enclosure of the same law re-verifies it with room to spare).
V_INNER_SHRINK = 2.0 ** -20
#: Bisection pieces for V_inner_global = V̲(Ω ⊕ E) (offline).
V_INNER_BUDGET = 512
#: The W audit of the final design: initial pieces per axis, total pieces, time pieces.
AUDIT_GRID = 2
AUDIT_BUDGET = 256
AUDIT_TIME_PIECES = 8
#: The cheap W audit used inside the search for Z (sound, looser).
SEARCH_AUDIT_BUDGET = 16
SEARCH_AUDIT_TIME_PIECES = 4
#: The minimum normalized slack of the margin table a candidate Z must leave (the search then
#: maximizes X0; margin beyond this buys nothing, below it the design would be fragile).
MIN_SLACK = 0.05
#: Bisection pieces of V_inner_global while the search screens a candidate Z.
SEARCH_V_BUDGET = 128
#: Coordinate search for Z: multiplicative steps per axis and the evaluation budget.
Z_SEARCH_STEPS = (0.5, 0.7, 0.85, 1.15, 1.4)
Z_SEARCH_EVALUATIONS = 40
#: Bisection steps on a scale factor (Z's largest uniform box, X0).
SCALE_BISECTIONS = 30
#: A Chebyshev radius of P_f counts as positive when its verified lower bound exceeds this
#: fraction of P_f's bounding radius (a thin set is not empty, but it must not be zero).
PF_RADIUS_REL = 1e-12
#: Bisection tolerance of the preimage enclosure while the search screens candidate Z boxes
#: (looser than the final verification's, PREIMAGE_TOL).
Z_VERIFY_TOL = 1e-4
#: The regions (:mod:`.regions`): T⁻¹(Z) ⊆ X is verified with each bound of the preimage's hull
#: refined until its piece is narrower than this fraction of the search box: tighter than the
#: search's Z_VERIFY_TOL, since the hull Ω = T⁻¹(Z) kept here is the one every later set of the
#: design is built on (the check is rigorous at any value, only looser) ...
PREIMAGE_TOL = 1e-7
#: ... and the image of a box under T (X0's, and T⁻¹'s in closed form over Z) is bisected into
#: at most this many pieces (the enclosure is sound at any budget, only looser).
IMAGE_BUDGET = 256
#: A witness that T⁻¹(Z) leaves X starts from a box about the Newton preimage of a corner of Z
#: of radius this fraction of 1 + |x| (far above the Newton point's float error, far below any
#: width that matters), grown tenfold up to WITNESS_TRIALS times until Krawczyk's test proves
#: that it holds the preimage; without a witness the result stays inconclusive.
WITNESS_RADIUS_REL = 1e-9
WITNESS_GROWTH = 10
WITNESS_TRIALS = 6
#: The displacement bound (the intersample excursion) halves a box without an a-priori
#: enclosure at most this deep along a path (a piece keeps at least 2⁻⁸ of the box's volume)
#: before it says none was found.
DISPLACEMENT_DEPTH = 8
#: The tube scheme's error set S: template lengths T (blocks H_0 (A+BK)^t, t <= T) and offset
#: inflations δ tried in order until the set is verified (each a construction; the LP check
#: of every row decides).
S_TEMPLATE_STEPS = (24, 48)
S_DELTAS = (1e-3, 1e-2)
#: Iterations of the float post-fixed-point construction of S, and the relative step by which
#: an offset that is too small is raised (so that the verified inequalities hold with slack).
S_ITERATIONS = 200
S_STEP_REL = 1e-4
#: Terms of the float support sums s*(d) of S, stopped once the directions are below this
#: fraction of their start.
S_TERMS = 2000
S_TERM_REL = 1e-13
#: ρ̄, the rounding budget of the tube scheme's online nominal arithmetic (re-centring, the
#: stored next nominal, the applied v), per coordinate relative to (1 + half-width of Z); every
#: step checks its actual rounding against it.
TUBE_ROUNDING_REL = 2.0 ** -36
#: Bisection pieces of the inner input box of each initial reach set (offline; and while the
#: search screens a candidate Z).
INIT_V_BUDGET = 128
SEARCH_INIT_V_BUDGET = 16
#: The search for X0: rounds (each computes the initial input boxes for a box around the last
#: result, grown by X0_GROWTH), sequential-LP iterations per round and their trust region
#: (a factor on each half-width), and the shrink applied to the result before it is verified.
X0_ROUNDS = 4
X0_SCREEN_ROUNDS = 2
X0_GROWTH = 1.5
X0_SLP_ITERATIONS = 12
X0_TRUST = 1.5
X0_SHRINK = 1.0 - 1e-3
#: ρ of the tube QP's term ρ (1 − λ)², relative to trace(P) (max |Z|)² with P the cost's
#: quadratic form in z̄_0: it only keeps the Hessian positive definite when the kept nominal
#: and the estimate coincide (a float construction; any λ in [0, 1] is sound).
TUBE_LAMBDA_REG = 1e-9
#: … plus this fraction of the re-centring's own cost term ``Δᵀ P Δ``.
TUBE_LAMBDA_REG_REL = 1e-6
#: A search (Z, tune's weights) takes a candidate only if its score is better by more than this
#: (scores are log geometric means and normalized slacks: dimensionless).
SEARCH_IMPROVEMENT = 1e-9
#: X0's LP keeps |M|max a this fraction inside Z's half-widths, and its sequential LPs stop when
#: a round gains less than this in the log of the product of half-widths.
X0_Z_MARGIN = 1e-9
X0_SLP_GAIN = 1e-4
#: ``verifiedrmpc tune``: the fractions of the largest admissible uniform Z its candidates are
#: screened on (when the plant gives no Z), the steps of its coordinate search on the log10
#: weights, and how many of the best screened gains get the full rigorous design.
TUNE_Z_FRACTIONS = (0.6, 0.3)
#: The range of the log10 diagonal weights the coordinate search may reach.
TUNE_LOG_WEIGHTS = (-3.0, 6.0)
TUNE_LOCAL_STEPS = (0.5, 0.2)
TUNE_FINALISTS = 2
#: How many geometric weight patterns every configuration (scheme, τ, N) is screened with, how
#: many of the best configurations get the random weights and the coordinate search, and how
#: many sampling periods a ``--tau LO:HI`` range is tried at.
TUNE_PATTERNS = 6
TUNE_CONFIGS_REFINED = 2
TUNE_TAU_POINTS = 4
