"""Tolerance policy of the set layer: every numerical threshold, named once, each relative to a
named scale.

Float tolerances decide *constructions* (which rows are redundant, when an iteration has
converged, which points of a float hull coincide).  They never decide a certificate:
certificates use the verified bounds of :mod:`.lp`, the outward-rounded arithmetic of
:mod:`.rigor` and the exact rational arithmetic of :mod:`.exact`, which need no tolerance.

The scale every float tolerance refers to is the **frame** of a set (:func:`.lp.polyhedron_frame`):
a centre ``x0`` inside the set and semi-axes ``T`` with ``x = x0 + T y``, so that the set has
extent about 1 in ``y``.  LPs are solved in ``y`` with normalized rows, so a tolerance of
``1e-9`` there means ``1e-9`` of the set's own extent (not of ``|x|``, and not an absolute
number): the same problem at scale ``1e-9`` or ``1e9``, or at an offset, takes the same decisions.
"""

# ---------------------------------------------------------------- LPs (in the frame of the set)
#: Primal/dual feasibility tolerance passed to HiGHS; the LP data are in the frame of the set
#: (rows of unit norm, offsets of order 1), so this is relative to the set's extent.
LP_FEASIBILITY = 1e-9
#: At most this many passes refine a frame (each pass: 2n LPs along the current axes).
MAX_FRAME_PASSES = 5
#: A frame pass has converged when every principal semi-axis it measures is within this factor
#: of the one assumed (in frame units, so the LP data are of order 1).
FRAME_ROUNDED = 4.0
#: Relative thickness (principal semi-axis / largest semi-axis) below which a set counts as
#: flat in that direction for float constructions: its vertices are enumerated inside its
#: affine hull and its volume is 0.  A flat set is not empty: emptiness is LP infeasibility.
FLAT = 1e-9

# ---------------------------------------------------------------- rows of H-polytopes (frame units)
#: A row is redundant when its LP maximum over the other rows is at most ``b_i - REDUNDANCY``,
#: both in the frame of the polytope (offsets relative to its extent): a row redundant by less
#: is kept, so that dropping rows never enlarges a set beyond the LP's accuracy.
REDUNDANCY = 1e-9
#: While testing row i for redundancy, row i itself is kept relaxed by this much (frame units:
#: one extent of the set), which keeps the LP bounded without changing its answer.
REDUNDANCY_RELAXATION = 1.0
#: Float membership slack for points, ``A_i x <= b_i + MEMBERSHIP * ||A_i|| * extent``; not a
#: certificate (:meth:`contains_verified` is).
MEMBERSHIP = 1e-9
#: Float containment slack for sets, relative like :data:`MEMBERSHIP`; not a certificate.
CONTAINMENT = 1e-8
#: Rows of a float hull whose unit normals differ by at most this and whose offsets (frame
#: units) differ by at most this are merged (qhull repeats coplanar simplicial facets).
DUPLICATE_ROW = 1e-12
#: Points of a float vertex enumeration closer than this (frame units, i.e. relative to the
#: set's extent about its centre) are one vertex.
VERTEX_MERGE = 1e-9
#: ``HPolytope.support_upper`` takes its dual vectors from the rows active at the maximizing
#: vertex (no LP) in dimensions up to this, or whenever the vertices are already enumerated ...
VERTEX_DUAL_MAX_DIM = 3
#: ... when the bound they give is within this (frame units: times ``||d||`` and the extent) of
#: the maximum over the vertices; otherwise an LP supplies the dual (the bound is rigorous either
#: way: this decides only its tightness).
VERTEX_DUAL_SLACK = 1e-12
#: Singular values of a point cloud below this times the largest count as zero (affine hull
#: of the points in :meth:`HPolytope.from_vertices`).
RANK = 1e-10
#: ``HPolytope.linear_map`` inverts a square map whose condition number is below this; other
#: maps go through the vertices.
LINEAR_MAP_CONDITION = 1e8

# ---------------------------------------------------------------- zonotopes
#: Float membership slack of a zonotope (LP over generator weights), relative to the zonotope's
#: extent ``max_j sum_k |G_jk|``; not a certificate.
ZONOTOPE_MEMBERSHIP = 1e-9
#: Largest number of zonotope generators expanded into the 2^p sign combinations (vertices).
MAX_EXACT_GENERATORS = 18
#: Largest number of candidate facets (subsets of generator directions) of a zonotope expanded
#: into an H-representation or an exact containment test.
MAX_ZONOTOPE_FACETS = 20000
#: Largest number of n-subsets of generators summed by ``Zonotope.volume``.
MAX_VOLUME_SUBSETS = 1_000_000

# ---------------------------------------------------------------- invariant sets
#: Margin added to the disturbance support in ``max_rpi``, per step, relative to the row norm
#: ``||F_i Phi^t||_1`` times the bounding radius of Y about the origin (the scale of the row's
#: offset): the result is invariant with that slack, so that its certificate does not hinge on
#: rounding.  When the margin would empty the set (a flat maximal RPI set has no slack),
#: ``max_rpi`` builds it without the margin.
RPI_CONSTRUCTION_MARGIN = 1e-9
#: ``max_rpi`` stops when every new row ``F_i Phi^t p <= g_i'`` is implied by the current rows up
#: to this (frame units of Y: relative to Y's extent).  Much smaller than the construction
#: margin, so a row dropped by this test costs less than the margin's slack; positive, so that a
#: maximal RPI set with rows that stay exactly tight (a boundary case) is determined too.
RPI_DETERMINED = 1e-12
#: ``max_rpi`` refuses spectral radii at or above this (the iteration would not terminate).
MAX_SPECTRAL_RADIUS = 0.999
#: Default bound on ``max_rpi`` iterations.
MAX_RPI_ITERATIONS = 500
#: Default bound on the number of terms ``s`` of ``min_rpi_outer``.
MAX_MIN_RPI_TERMS = 500

# ---------------------------------------------------------------- verified LP points
#: A float LP point that violates a row by rounding is pulled toward the Chebyshev centre by the
#: least fraction of the segment the violated rows need; if rounding still leaves it infeasible,
#: the fraction grows by this factor, at most ``FEASIBLE_PULL_TRIES`` times (:func:`.lp.verified_max`).
FEASIBLE_PULL_GROWTH = 8.0
FEASIBLE_PULL_TRIES = 12
#: The smallest pull tried (a fraction of the segment).
FEASIBLE_PULL_MIN = 1e-15
