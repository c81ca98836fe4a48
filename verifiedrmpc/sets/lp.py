"""Linear programs through SciPy's HiGHS, solved in the frame of the set, and verified bounds on
their optima.

**Frames.**  HiGHS decides feasibility with an absolute tolerance; a polytope of size ``1e-10``
would be "feasible" for any offsets, one of size ``1e9`` could never meet it.  Every float LP
here is therefore solved in the *frame* of its polyhedron (:func:`polyhedron_frame`): with a
centre ``x0`` and semi-axes ``T`` (``x = x0 + T y``) in which the set has extent about 1, and
rows of unit norm, so that :data:`.tolerances.LP_FEASIBILITY` is relative to the set's own
extent, at any scale or offset and for thin sets too.  Only the float LP sees the frame: the
verified bounds below are formed from the original data.

**Verified bounds.**  A float LP optimum never certifies anything.  :func:`verified_max` turns
the solver's dual into a rigorous upper bound (A. Neumaier and O. Shcherbina, "Safe bounds in
linear and mixed-integer linear programming", Math. Programming 99, 2004): for
``max c^T x`` over ``{A x <= b}``, any ``y >= 0`` and ``r = c - A^T y``,
``c^T x = y^T A x + r^T x <= y^T b + r^T x0 + ||r||_1 R`` whenever ``||x - x0||_inf <= R`` on the
feasible set; every quantity is evaluated with outward rounding (:mod:`.rigor`), or exactly in
rational arithmetic (:func:`dual_bound_exact`) where the float bound cannot decide a comparison.
:func:`verified_radius` obtains such an ``R`` from the same kind of bound, with no a-priori box:
if ``s z_j <= U + e ||z||_inf`` for all ``2n`` signed coordinates of ``z = x - x0``, then
``||z||_inf <= U / (1 - e)`` at every feasible point, whenever ``e < 1``.
"""

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.optimize

from ..errors import SolverError
from . import rigor
from .exact import fraction_down, fraction_up
from .tolerances import (FEASIBLE_PULL_GROWTH, FEASIBLE_PULL_MIN, FEASIBLE_PULL_TRIES, FLAT, FRAME_ROUNDED,
                         LP_FEASIBILITY, MAX_FRAME_PASSES)

__all__ = ["LPResult", "VerifiedBound", "Frame", "lp_max", "verified_max", "verified_radius",
           "verified_feasible_point", "polyhedron_frame", "dual_bound_exact", "dual_bounds", "exact_dot_lower",
           "chebyshev_lp"]


@dataclass(frozen=True)
class LPResult:
    """A float LP solution: ``status`` in ``optimal | infeasible | unbounded | error``.

    ``dual`` is a float dual vector for the rows of the *original* ``A`` (``>= 0``), or None.
    """

    status: str
    x: object = None
    value: float = float("nan")
    dual: object = None
    message: str = ""


@dataclass(frozen=True)
class VerifiedBound:
    """Rigorous bounds ``lower <= max c^T x <= upper`` (either may be infinite).

    ``status`` is ``"verified"`` when ``upper`` is finite, else ``"inconclusive"`` (or
    ``"infeasible"`` / ``"unbounded"`` as the float solver reported, which is *not* proof).
    ``dual`` (the float dual used) and ``point`` (an exactly feasible point, or None) let a caller
    redo the bound in exact arithmetic.
    """

    upper: float
    lower: float
    status: str
    float_value: float = float("nan")
    dual: object = None
    point: object = None


@dataclass(frozen=True)
class Frame:
    """Where a polyhedron lives: ``x = center + axes @ y`` maps the set to extent about 1 in y.

    ``status`` is ``bounded``, ``unbounded`` or ``empty`` (float LP decisions, made at the
    resolution :data:`.tolerances.LP_FEASIBILITY` of the set's own extent); ``extent`` is the
    largest principal semi-axis (x units); ``flat`` marks principal axes (columns of ``axes``)
    along which the set's semi-axis is below :data:`.tolerances.FLAT` times ``extent``;
    ``direction`` is a direction of unboundedness when ``status == "unbounded"``.
    """

    status: str
    center: np.ndarray
    axes: np.ndarray
    extent: float
    flat: np.ndarray
    direction: object = None

    @property
    def dim(self):
        return self.center.size

    @property
    def rank(self):
        """Number of non-flat principal directions (the dimension of the set, as a float decision)."""
        return int(np.sum(~self.flat))

    @staticmethod
    def of_box(center, radius):
        """The exact frame of a box or zonotope with that centre and per-axis radius."""
        center = np.asarray(center, dtype=float)
        radius = np.asarray(radius, dtype=float)
        extent = float(radius.max()) if radius.size else 0.0
        if not extent > 0:
            extent = max(float(np.abs(center).max()) if center.size else 0.0, 1.0)
            return Frame("bounded", center, extent * np.eye(center.size), extent, np.ones(center.size, dtype=bool))
        flat = radius <= FLAT * extent
        return Frame("bounded", center, np.diag(np.where(flat, extent, radius)), extent, flat)


_STATUS = {0: "optimal", 2: "infeasible", 3: "unbounded"}


@dataclass(frozen=True)
class _Raw:
    """What one HiGHS call returned: SciPy's status codes (0 optimal, 2 infeasible, 3 unbounded,
    4 other), the primal point and the row duals (HiGHS sign convention: <= 0 for active
    ``<=`` rows of a minimization)."""

    status: int
    x: object = None
    duals: object = None
    message: str = ""


try:                                                       # HiGHS through SciPy's own bindings
    from scipy.optimize._highspy import _core as _highs    # (no per-call option parsing)
except ImportError:                                        # pragma: no cover - older SciPy
    _highs = None


def dense_lp(module, A, r, cost, lower, upper):
    """``min costᵀ x`` over ``A x <= r`` and ``lower <= x <= upper`` (infinite sides as HiGHS's
    infinity) as a ``HighsLp`` of ``module`` (SciPy's bundled HiGHS bindings or the ``highspy``
    package: the same classes): the dense matrix column-wise."""
    A = np.asarray(A, dtype=float)
    m, n = A.shape
    inf = module.kHighsInf
    lp = module.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = m
    lp.a_matrix_.num_col_ = n
    lp.a_matrix_.num_row_ = m
    lp.a_matrix_.format_ = module.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.arange(0, m * n + 1, m, dtype=np.int32)
    lp.a_matrix_.index_ = np.tile(np.arange(m, dtype=np.int32), n)
    lp.a_matrix_.value_ = np.ascontiguousarray(A.T).ravel()
    lp.col_cost_ = np.asarray(cost, dtype=float)
    lp.col_lower_ = np.where(np.isfinite(lower), lower, -inf)
    lp.col_upper_ = np.where(np.isfinite(upper), upper, inf)
    lp.row_lower_ = np.full(m, -inf)
    lp.row_upper_ = np.asarray(r, dtype=float)
    return lp


def _linprog(q, M, r, bounds=None):
    """Raw HiGHS call: ``max q^T y`` s.t. ``M y <= r`` (free variables unless ``bounds``).

    Uses the HiGHS bindings that SciPy ships (a fresh solver per call, so results do not depend
    on earlier calls), or ``scipy.optimize.linprog`` where those are not available; the same
    solver and tolerances either way.
    """
    q = np.asarray(q, dtype=float)
    M = np.asarray(M, dtype=float)
    r = np.asarray(r, dtype=float)
    n = q.size
    m = M.shape[0]
    if _highs is None:                                     # pragma: no cover
        try:
            res = scipy.optimize.linprog(-q, A_ub=M, b_ub=r, bounds=bounds if bounds is not None else [(None, None)] * n,
                                         method="highs", options={"primal_feasibility_tolerance": LP_FEASIBILITY,
                                                                  "dual_feasibility_tolerance": LP_FEASIBILITY})
        except ValueError as exc:
            raise SolverError(f"HiGHS rejected the LP: {exc}") from None
        duals = None if getattr(res, "ineqlin", None) is None else res.ineqlin.marginals
        return _Raw(res.status if res.status in (0, 2, 3) else 4, res.x, duals, res.message)
    inf = _highs.kHighsInf
    lower = np.full(n, -inf)
    upper = np.full(n, inf)
    if bounds is not None:
        for j, (lo, hi) in enumerate(bounds):
            lower[j] = -inf if lo is None else lo
            upper[j] = inf if hi is None else hi
    h = _highs._Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("primal_feasibility_tolerance", LP_FEASIBILITY)
    h.setOptionValue("dual_feasibility_tolerance", LP_FEASIBILITY)
    lp = dense_lp(_highs, M, r, -q, lower, upper)
    if h.passModel(lp) == _highs.HighsStatus.kError:
        raise SolverError("HiGHS rejected the LP (model error)")
    S = _highs.HighsModelStatus
    run = h.run()
    status = h.getModelStatus()
    if run == _highs.HighsStatus.kError or status == S.kNotset:
        # HiGHS's presolve can end in an error on a well-posed LP (seen on a 16-row, 6-variable
        # terminal set of the MIMO plant); the same LP without presolve is solved normally
        h.clearSolver()
        h.setOptionValue("presolve", "off")
        h.run()
        status = h.getModelStatus()
    if status == S.kUnboundedOrInfeasible:
        # presolve did not say which: a feasibility LP (zero objective) decides
        feasible = _linprog(np.zeros(n), M, r, bounds)
        return _Raw(3 if feasible.status == 0 else 2, message="unbounded or infeasible (decided by a feasibility LP)")
    if status == S.kOptimal:
        sol = h.getSolution()
        return _Raw(0, np.array(sol.col_value, dtype=float), np.array(sol.row_dual, dtype=float))
    if status == S.kInfeasible:
        return _Raw(2, message="infeasible")
    if status == S.kUnbounded:
        return _Raw(3, message="unbounded")
    return _Raw(4, message=h.modelStatusToString(status))


def _normalized_rows(A, b, frame):
    """Rows of ``A (x0 + T y) <= b`` scaled to unit norm: ``(M, r, norms, keep)``; ``None`` for
    ``M`` when a zero row makes the system infeasible."""
    if frame is None:
        M, r = A, b
    else:
        M = A @ frame.axes
        r = b - A @ frame.center
    norms = rigor.row_norms(M)
    keep = norms > 0
    if np.any(~keep & (r < 0)):
        return None, None, norms, keep
    return M[keep] / norms[keep, None], r[keep] / norms[keep], norms, keep


def lp_max(c, A, b, bounds=None, frame=None):
    """``max c^T x`` subject to ``A x <= b`` (free variables unless ``bounds``), by HiGHS.

    With a :class:`Frame` (or any object with ``center`` and ``axes``) the LP is solved in the
    frame's coordinates (module docstring); ``bounds`` cannot be combined with a frame.  The
    returned ``x``, ``value`` and ``dual`` refer to the original problem.
    """
    c = np.asarray(c, dtype=float)
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    n = c.size
    if A.shape[0] == 0:
        A = np.zeros((1, n))
        b = np.zeros(1)
    if frame is not None and bounds is not None:
        raise ValueError("lp_max: bounds and a frame cannot be combined")
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(A))):
        raise SolverError("HiGHS rejected the LP: the constraint data must be finite (inf or nan found)")
    M, r, norms, keep = _normalized_rows(A, b, frame)
    if M is None:
        return LPResult(status="infeasible", message="a zero row has a negative offset")
    q = c if frame is None else frame.axes.T @ c
    qn = float(rigor.row_norms(q[None, :])[0])
    if M.shape[0] == 0:
        M = np.zeros((1, q.size))
        r = np.zeros(1)
    res = _linprog(q / qn if qn > 0 else q, M, r, bounds)
    status = _STATUS.get(res.status, "error")
    if status != "optimal":
        return LPResult(status=status, message=res.message)
    y = np.asarray(res.x, dtype=float)
    x = y if frame is None else frame.center + frame.axes @ y
    dual = None
    if res.duals is not None:
        lam = np.maximum(-np.asarray(res.duals, dtype=float), 0.0)
        dual = np.zeros(A.shape[0])
        if lam.size == int(keep.sum()):
            dual[keep] = lam * (qn if qn > 0 else 1.0) / norms[keep]
    return LPResult(status="optimal", x=x, value=float(c @ x), dual=dual)


def chebyshev_lp(A, b, frame=None):
    """Largest Euclidean ball ``{x : ||x - z|| <= rho}`` inside ``{A x <= b}`` (float LP in the
    frame's centre and isotropic scale): ``(status, z, rho)``."""
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    n = A.shape[1]
    x0 = np.zeros(n) if frame is None else frame.center
    s = 1.0 if frame is None else frame.extent
    norms = rigor.row_norms(A)
    keep = norms > 0
    r = b - A @ x0
    if np.any(~keep & (r < 0)):
        return "infeasible", None, -np.inf
    if not np.any(keep):
        return "unbounded", x0, np.inf
    M = A[keep] / norms[keep, None]
    rr = r[keep] / (norms[keep] * s)
    # in y = (x - x0) / s: M y + rho_y <= rr, rho_y >= 0
    c = np.zeros(n + 1)
    c[-1] = 1.0
    res = _linprog(c, np.hstack([M, np.ones((M.shape[0], 1))]), rr, bounds=[(None, None)] * n + [(0.0, None)])
    status = _STATUS.get(res.status, "error")
    if status != "optimal":
        return status, None, (-np.inf if status == "infeasible" else np.inf)
    return "optimal", x0 + s * res.x[:-1], float(s * res.x[-1])


def polyhedron_frame(A, b):
    """The :class:`Frame` of ``{A x <= b}``: a centre and principal semi-axes from LPs.

    Algorithm.  (1) Start from the origin and the isotropic scale ``max_i |b_i| / ||A_i||`` (the
    scale of the data).  In the current frame solve the ``2n`` LPs ``max +-y_k``; centre the
    frame on the box of their optima and scale each axis by its half-width.  Each pass resolves
    the set at ``LP_FEASIBILITY`` of the previous pass's scale, so a tiny or distant set is found
    in two or three passes; stop when every half-width is within
    :data:`.tolerances.FRAME_ROUNDED` of 1.  (2) If the set is still thin in the frame (its
    Chebyshev radius there is below ``1 / FRAME_ROUNDED``: a thin or flat set along a direction
    the axes do not show), rotate: take the principal axes (SVD) of every LP optimum found so
    far, measure the half-width along each by two LPs, and use them as the new semi-axes; repeat
    while that improves the roundness.  A principal direction whose *measured* half-width is
    below :data:`.tolerances.FLAT` times the largest is flat; it keeps the largest half-width, so
    the frame stays invertible.  Infeasibility of an LP makes the set empty (a decision at the
    resolution of that frame), unboundedness unbounded.  At most
    :data:`.tolerances.MAX_FRAME_PASSES` passes of each kind.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    n = A.shape[1]
    norms = rigor.row_norms(A)
    nz = norms > 0
    if np.any(~nz & (b < 0)):
        return Frame("empty", np.zeros(n), np.eye(n), 1.0, np.zeros(n, dtype=bool))
    if not np.any(nz):
        return Frame("unbounded", np.zeros(n), np.eye(n), 1.0, np.zeros(n, dtype=bool), direction=np.eye(n)[0] if n else None)
    sigma = float(np.max(np.abs(b[nz]) / norms[nz]))
    if not (sigma > 0 and np.isfinite(sigma)):
        sigma = 1.0
    frame = Frame("bounded", np.zeros(n), sigma * np.eye(n), sigma, np.zeros(n, dtype=bool))
    found = []                                             # LP optima (x space)
    flat = np.zeros(n, dtype=bool)
    for _ in range(MAX_FRAME_PASSES):                      # (1) axis-aligned refinement
        out = _widths(A, b, frame, np.eye(n))
        if isinstance(out, Frame):
            return out
        mid, half, pts = out
        found.append(pts)
        frame, flat, done = _rescaled(frame, np.eye(n), mid, half)
        if done or not np.any(half > 0):
            break
    for _ in range(MAX_FRAME_PASSES):                      # (2) rotation for thin or flat sets
        M, r, _, _ = _normalized_rows(A, b, frame)
        status, _, rho = chebyshev_lp(M, r)
        if status != "optimal" or rho >= 1.0 / FRAME_ROUNDED or np.all(flat):
            break
        P = np.vstack(found)
        Yp = np.linalg.solve(frame.axes, (P - frame.center).T).T
        U = np.linalg.svd((Yp - Yp.mean(axis=0)).T)[0]
        out = _widths(A, b, frame, U)
        if isinstance(out, Frame):
            return out
        mid, half, pts = out
        found.append(pts)
        new, new_flat, done = _rescaled(frame, U, mid, half)
        M, r, _, _ = _normalized_rows(A, b, new)
        status, _, rho_new = chebyshev_lp(M, r)
        if not (status == "optimal" and (rho_new > rho or np.sum(new_flat) > np.sum(flat))):
            break
        frame, flat = new, new_flat
        if done and (rho_new >= FLAT or np.any(flat)):
            break
    return frame


def _widths(A, b, frame, U):
    """LPs ``max +-u_k . y`` in the frame for the columns ``u_k`` of U: ``(mid, half, points)``
    (the centre and half-width along each column, the optima in x space), or a Frame when an
    LP is infeasible (empty) or unbounded."""
    n = A.shape[1]
    M, r, _, _ = _normalized_rows(A, b, frame)
    pts, hi, lo = [], np.empty(n), np.empty(n)
    for k in range(n):
        for s in (1.0, -1.0):
            q = s * U[:, k]
            res = _linprog(q, M, r)
            status = _STATUS.get(res.status, "error")
            if status == "infeasible":
                return Frame("empty", frame.center, frame.axes, frame.extent, frame.flat)
            if status == "unbounded":
                return Frame("unbounded", frame.center, frame.axes, frame.extent, frame.flat, direction=frame.axes @ q)
            if status != "optimal":
                raise SolverError(f"polyhedron frame: HiGHS failed ({res.message})")
            y = np.asarray(res.x, dtype=float)
            pts.append(frame.center + frame.axes @ y)
            if s > 0:
                hi[k] = U[:, k] @ y
            else:
                lo[k] = U[:, k] @ y
    return 0.5 * (hi + lo), 0.5 * np.maximum(hi - lo, 0.0), np.array(pts)


def _rescaled(frame, U, mid, half):
    """The frame centred at ``U mid`` with semi-axes ``half_k u_k`` (in the old frame's
    coordinates); flat directions (``half <= FLAT * max``) keep the largest half-width.
    Returns ``(frame, flat, done)`` with ``done`` when every half-width was within
    ``FRAME_ROUNDED`` of 1 (the old frame was already well rounded along U)."""
    n = mid.size
    center = frame.center + frame.axes @ (U @ mid)
    hmax = float(half.max())
    if not hmax > 0:
        # a point at the resolution of this frame: keep its scale, every direction flat
        return Frame("bounded", center, frame.axes, frame.extent, np.ones(n, dtype=bool)), np.ones(n, dtype=bool), True
    flat = half <= FLAT * hmax
    h_eff = np.where(flat, hmax, half)
    axes = frame.axes @ U @ np.diag(h_eff)
    lengths = rigor.row_norms(axes.T)
    extent = float(np.max(np.where(flat, 0.0, lengths)))
    done = bool(np.all((h_eff <= FRAME_ROUNDED) & (h_eff >= 1.0 / FRAME_ROUNDED)))
    return Frame("bounded", center, axes, extent, flat), flat, done


def _dual_bound(c, A, b, y, radius, center):
    """Rigorous upper bound ``y^T b + r^T x0 + ||r||_1 R`` with ``r = c - A^T y`` (inf when it
    cannot be formed)."""
    return float(dual_bounds(np.asarray(c, dtype=float)[None, :], A, b, np.asarray(y, dtype=float)[None, :],
                             radius, center)[0])


def dual_bounds(C, A, b, Y, radius, center=None):
    """Rigorous upper bounds of ``max c_k^T x`` over ``{A x <= b}``, one per row of C, from dual
    vectors (rows of Y, clipped at 0: any ``y >= 0`` gives a valid bound), given
    ``||x - center||_inf <= radius`` on the polyhedron: ``y^T b + r^T x0 + ||r||_1 R`` with
    ``r = c - A^T y``, every quantity outward-rounded (module docstring).  Vectorized."""
    C = np.atleast_2d(np.asarray(C, dtype=float))
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    Y = np.maximum(np.atleast_2d(np.asarray(Y, dtype=float)), 0.0)
    # only the rows some y uses: the a-priori rounding bound grows with the length of the sums
    used = np.flatnonzero(np.any(Y > 0, axis=0))
    A, b, Y = A[used], b[used], Y[:, used]
    if used.size == 0:
        A, b, Y = np.zeros((1, C.shape[1])), np.zeros(1), np.zeros((C.shape[0], 1))
    lo, hi = rigor.matvec_enclosure(Y, A)                    # rows: A^T y_k
    with np.errstate(over="ignore", invalid="ignore"):
        r_lo = rigor.dn(C - hi)
        r_hi = rigor.up(C - lo)
    exact_zero = (lo == hi) & (C == hi)
    r_lo = np.where(exact_zero, 0.0, r_lo)
    r_hi = np.where(exact_zero, 0.0, r_hi)
    r1 = rigor.nonneg_sum_upper(rigor.abs_upper(r_lo, r_hi), axis=1)
    total = rigor.matvec_enclosure(Y, b)[1]
    if center is not None:
        shift = np.maximum(rigor.mul_upper(r_lo, center), rigor.mul_upper(r_hi, center))
        total = rigor.add_up(total, rigor.sum_enclosure(shift, axis=1)[1])
    with np.errstate(over="ignore", invalid="ignore"):
        padded = rigor.add_up(total, rigor.mul_upper(r1, radius)) if np.isfinite(radius) else np.full_like(total, np.inf)
    return np.where(r1 == 0.0, total, padded)


def _int_matrix(A):
    """``(ints, shift)`` with ``A = ints / 2^shift`` exactly (ints: nested lists)."""
    A = np.asarray(A, dtype=float)
    ratios = [[float(v).as_integer_ratio() for v in row] for row in A]
    shift = max((d.bit_length() - 1 for row in ratios for _, d in row), default=0)
    return [[num << (shift - (d.bit_length() - 1)) for num, d in row] for row in ratios], shift


def dual_bound_exact(c, A, b, y, radius, center=None):
    """The bound of :func:`_dual_bound` in exact rational arithmetic, as a Fraction (``c`` floats
    or Fractions; ``None`` when ``radius`` is infinite and the residual is not zero).

    Any ``y >= 0`` gives a valid bound, so the float dual of the LP is used as it is; only the
    evaluation is exact.  Used where a float bound leaves a comparison undecided (a zero-slack
    row of a flat set, a support value that is exactly representable).
    """
    A = np.asarray(A, dtype=float)
    y = np.maximum(np.asarray(y, dtype=float), 0.0)
    Ai, sa = _int_matrix(A)
    yi, sy = _int_matrix(y[None, :])
    yi = yi[0]
    m, n = A.shape
    den = 1 << (sa + sy)
    aty = [Fraction(sum(Ai[i][j] * yi[i] for i in range(m) if yi[i]), den) for j in range(n)]
    cq = [q if isinstance(q, Fraction) else Fraction(float(q)) for q in c]
    r = [cj - aj for cj, aj in zip(cq, aty)]
    bi, sb = _int_matrix(np.asarray(b, dtype=float)[None, :])
    total = Fraction(sum(u * v for u, v in zip(yi, bi[0]) if u), 1 << (sy + sb))
    if center is not None:
        total += sum((rj * Fraction(float(x)) for rj, x in zip(r, center)), Fraction(0))
    r1 = sum((abs(rj) for rj in r), Fraction(0))
    if r1 == 0:
        return total
    if not np.isfinite(radius):
        return None
    return total + r1 * Fraction(float(radius))


def verified_feasible_point(A, b, x):
    """True when ``A x <= b`` holds exactly for the float point ``x``.

    Decided in exact rational arithmetic (floats convert to fractions exactly), so points on
    the boundary, where an a-priori error bound cannot decide, are decided too.
    """
    if x is None or not np.all(np.isfinite(x)):
        return False
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    _, hi = rigor.matvec_enclosure(A, np.asarray(x, dtype=float))
    if np.all(hi <= b):
        return True
    xs = [Fraction(float(v)) for v in x]
    for i in np.flatnonzero(hi > b):
        if sum(Fraction(float(a)) * v for a, v in zip(A[i], xs) if a != 0) > Fraction(float(b[i])):
            return False
    return True


def _feasible_near(A, b, x, interior):
    """``x`` if exactly feasible, else ``x`` pulled toward the interior point until it is (the
    float LP point may violate a row by rounding); ``None`` when nothing is found.

    The pull is the least that the rows need: along ``x + t (z - x)`` row i is met once
    ``t >= v_i / (v_i + s_i)`` (``v_i`` its violation at x, ``s_i`` its slack at z), so t starts at
    twice the largest such ratio and grows by :data:`.tolerances.FEASIBLE_PULL_GROWTH` until the
    rounded point is exactly feasible (at most ``FEASIBLE_PULL_TRIES`` times).
    """
    if verified_feasible_point(A, b, x):
        return x
    if x is None:
        return None
    if interior is None:
        status, interior, rho = chebyshev_lp(A, b)
        if status != "optimal" or not rho > 0:
            return None
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    v = rigor.matvec_enclosure(A, x)[1] - b
    slack = b - rigor.matvec_enclosure(A, interior)[1]
    if np.any(slack <= 0):
        return None
    bad = v > 0
    t = float(min(1.0, 2.0 * np.max(v[bad] / (v[bad] + slack[bad])))) if np.any(bad) else 0.0
    t = max(t, FEASIBLE_PULL_MIN)
    for _ in range(FEASIBLE_PULL_TRIES):
        z = x + t * (interior - x)
        if verified_feasible_point(A, b, z):
            return z
        t = min(1.0, t * FEASIBLE_PULL_GROWTH)
    return None


def exact_dot_lower(c, x):
    """Largest double ``<=`` the exact ``c^T x`` (c floats or Fractions, x floats)."""
    total = sum((Fraction(a) * Fraction(float(v)) for a, v in zip(c, x) if a != 0 and v != 0), Fraction(0))
    return fraction_down(total)


def verified_max(c, A, b, radius, lp=None, center=None, frame=None, interior=None, want_lower=True):
    """Rigorous bounds on ``max c^T x`` over ``{A x <= b}``, given ``||x - center||_inf <= radius``
    there (``center`` defaults to the origin).

    The upper bound comes from the LP dual (module docstring); the lower bound from the LP's
    primal point when it is exactly feasible (pulled toward ``interior``, by default the
    Chebyshev centre, if it is not); ``want_lower=False`` skips it (``lower`` is then ``-inf``).
    ``lp`` may pass an already solved LP; ``frame`` is used to solve it.
    """
    c = np.asarray(c, dtype=float)
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    res = lp if lp is not None else lp_max(c, A, b, frame=frame)
    if res.status != "optimal" or res.dual is None:
        return VerifiedBound(upper=np.inf, lower=-np.inf, status=res.status if res.status != "optimal" else "inconclusive")
    upper = _dual_bound(c, A, b, res.dual, radius, center)
    lower = -np.inf
    point = _feasible_near(A, b, res.x, interior) if want_lower else None
    if point is not None:
        lower = exact_dot_lower(c, point)
    status = "verified" if np.isfinite(upper) else "inconclusive"
    return VerifiedBound(upper=upper, lower=lower, status=status, float_value=res.value, dual=res.dual, point=point)


def verified_radius(A, b, center=None, frame=None):
    """Rigorous ``R`` with ``||x - center||_inf <= R`` on ``{A x <= b}`` (``center`` defaults to
    the origin); ``inf`` when none is found.

    Solves the ``2n`` LPs ``max +-z_j`` for ``z = x - center`` over a superset of the shifted
    polyhedron (offsets rounded up) and combines their dual bounds as in the module docstring.
    ``inf`` (no certificate) when an LP is not solved or the residuals are too big.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    n = A.shape[1]
    if center is not None:
        center = np.asarray(center, dtype=float)
        lo, _ = rigor.matvec_enclosure(A, center)
        with np.errstate(over="ignore", invalid="ignore"):
            b = rigor.up(b - lo)
        if not np.all(np.isfinite(b)):
            return np.inf
        if frame is not None:
            frame = Frame(frame.status, frame.center - center, frame.axes, frame.extent, frame.flat)
    U = -np.inf
    e = 0.0
    for j in range(n):
        for s in (1.0, -1.0):
            c = np.zeros(n)
            c[j] = s
            res = lp_max(c, A, b, frame=frame)
            if res.status != "optimal" or res.dual is None:
                return np.inf
            y = res.dual
            lo, hi = rigor.matvec_enclosure(A.T, y)
            r1 = float(rigor.nonneg_sum_upper(rigor.abs_upper(rigor.dn(c - hi), rigor.up(c - lo))))
            _, yb = rigor.matvec_enclosure(y[None, :], b)
            U = max(U, float(yb[0]))
            e = max(e, r1)
    if not e < 0.5 or not np.isfinite(U):
        return np.inf
    U = max(U, 0.0)
    return float(rigor.up(U / rigor.dn(1.0 - e)))


def to_float_bounds(q):
    """``(lo, hi)`` floats enclosing a Fraction (``None`` maps to ``(-inf, inf)``)."""
    if q is None:
        return -np.inf, np.inf
    return fraction_down(q), fraction_up(q)
