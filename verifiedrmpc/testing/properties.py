"""The soundness properties of the suite, as plain checks on one drawn example each.

Each ``check_*`` function takes a :class:`PlantUnderTest`, the drawn data and a :class:`Tally`;
it raises ``AssertionError`` with a witness (the box, the point, the reference value and the
bound it misses) when the library's claim is refuted, and otherwise counts what it checked.
:class:`NotApplicable` says that the claim could not be put to the test on this plant at all
(e.g. a refused design), with the reason.  The pytest items of :mod:`.suite` draw the data
with hypothesis and call these checks; they can also be called from a user's own tests.

1. :func:`check_enclosures` — enclosures of ``T, M, ∇²T_i, b, R`` on boxes in ``X ⊕ E`` and of
   ``f + G u`` on boxes in ``(X ⊕ E) × U`` contain the 200-bit values at corners and interior
   points, or the evaluator raised a justified ``DomainError``;
2. :func:`check_reach_step` — ``RT_τ(S, U)`` (paper eq. 12) and its tube contain DOP853
   simulations;
3. :func:`check_error_set` — both forms of ``Ẽ(S)`` (eq. 16) contain ``T(x+e) − T(x)``;
4. :func:`check_w_audit` — ``W_sound`` contains ``T(x(τ)) − A T(x) − B v`` of simulated
   sampled-data steps, and the audit's tube the states between samples;
5. :func:`check_closed_loops` — Lemma 3 and nesting on short closed loops of an ``ok`` design.
"""

from dataclasses import dataclass, field
from functools import cached_property

import mpmath
import numpy as np
import sympy

from .tolerances import (AUDIT_BUDGET, AUDIT_GRID, CHECK_PREC, CLOSED_LOOP_RUNS, CLOSED_LOOP_STEPS, DENSE_POINTS,
                         HP_ERROR_REL)
from .truth import (DomainConditions, HighPrecision, Reference, SimulationError, Simulator, domain_error_reason,
                    inner_box, mpf_of, outside)

__all__ = ["PlantUnderTest", "FunctionUnderTest", "Tally", "NotApplicable", "check_enclosures",
           "check_reach_step", "check_error_set", "check_w_audit", "check_closed_loops", "reference_points"]


class NotApplicable(Exception):
    """The property cannot be put to the test on this plant (the message says why)."""


def _check(ok, message):
    """Raise ``AssertionError(message())`` unless ``ok`` (the message is built only on failure)."""
    __tracebackhide__ = True
    if not ok:
        raise AssertionError(message())


def _fl(values):
    return None if values is None else [float(v) for v in np.ravel(values)]


def _box_text(lo, hi):
    return "[" + ", ".join(f"[{a!r}, {b!r}]" for a, b in zip(_fl(lo), _fl(hi))) + "]"


@dataclass
class Tally:
    """What a property checked, for the plugin's summary: ``counts`` and a few distinct ``notes``."""

    counts: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def add(self, key, k=1):
        self.counts[key] = self.counts.get(key, 0) + k

    def note(self, text, limit=3):
        if text not in self.notes and len(self.notes) < limit:
            self.notes.append(text)

    def get(self, key):
        return self.counts.get(key, 0)


# --------------------------------------------------------------------------- the plant
@dataclass
class FunctionUnderTest:
    """One emitted function: ``label``, SymPy ``expr`` over ``variables``, and the region
    ``[lower, upper]`` its boxes are drawn in."""

    label: str
    expr: object
    variables: tuple
    lower: np.ndarray
    upper: np.ndarray

    @cached_property
    def reference(self):
        return HighPrecision(self.expr, self.variables)

    @cached_property
    def conditions(self):
        return DomainConditions(self.expr, self.variables)

    @cached_property
    def shape(self):
        return tuple(self.expr.shape) if isinstance(self.expr, sympy.MatrixBase) else ()

    def entry_name(self, i):
        if len(self.shape) == 2 and self.shape[1] > 1:
            return f"{self.label}[{i // self.shape[1] + 1}, {i % self.shape[1] + 1}]"
        if self.shape and max(self.shape) > 1:
            return f"{self.label}[{i + 1}]"
        return self.label


class PlantUnderTest:
    """A plant with its linearization, compiled model and regions, built once (the suite's
    session fixture); the offline design is computed on first use.

    Parameters
    ----------
    plant : Plant or str
        A plant, or an embedded name or file for :func:`verifiedrmpc.load_plant`.
    backend : {"fast", "mpmath"}
    """

    def __init__(self, plant, backend="fast"):
        import verifiedrmpc as vr
        from ..reach import compile_plant
        from ..reach.model import set_box
        self.plant = vr.load_plant(plant)
        self.backend = backend
        self.name = self.plant.name
        self.lin = vr.linearize(self.plant)
        self.model = compile_plant(self.plant, self.lin, backend=backend)
        m = self.model
        self.n, self.m = m.n, m.m
        self.X_lo, self.X_hi = (np.array(v) for v in set_box(self.plant.sets["X"], "sets.X"))
        self.E_lo, self.E_hi = np.array(m.E_lo), np.array(m.E_hi)
        self.XE_lo = np.nextafter(self.X_lo + self.E_lo, -np.inf)
        self.XE_hi = np.nextafter(self.X_hi + self.E_hi, np.inf)
        self.U_lo, self.U_hi = np.array(m.U_lo), np.array(m.U_hi)
        # the float box inside the exact U, ends rounded to the nearest double inside
        self.U_lo_inner, self.U_hi_inner = inner_box(self.plant.sets["U"], "sets.U")
        self._design = None

    def __repr__(self):
        return f"PlantUnderTest({self.name!r}, backend={self.backend!r})"

    @cached_property
    def simulator(self):
        return Simulator(self.plant)

    @cached_property
    def functions(self):
        """The emitted functions of property 1: T, M, the Hessians of T, b, R (over X ⊕ E) and
        f + G u (over (X ⊕ E) × U)."""
        lin, x = self.lin, tuple(self.lin.states)
        region = (self.XE_lo, self.XE_hi)
        out = [FunctionUnderTest("T", lin.T, x, *region), FunctionUnderTest("M", lin.M, x, *region),
               FunctionUnderTest("hessians of T", sympy.Matrix.vstack(*lin.hessians), x, *region),
               FunctionUnderTest("b", lin.b, x, *region), FunctionUnderTest("R", lin.R, x, *region)]
        F = self.plant.f + self.plant.G * sympy.Matrix(lin.inputs)
        out.append(FunctionUnderTest("f + G u", F, x + tuple(lin.inputs), np.concatenate([self.XE_lo, self.U_lo]),
                                     np.concatenate([self.XE_hi, self.U_hi])))
        return out

    @cached_property
    def T_reference(self):
        return HighPrecision(self.lin.T, self.lin.states)

    @cached_property
    def q_reference(self):
        """``q(x, u) = b(x) + R(x) u`` (so that ``v = q(x̂, u)``), over ``(x, u)``."""
        return HighPrecision(self.model.q_expr, tuple(self.lin.states) + tuple(self.lin.inputs))

    @cached_property
    def M_float(self):
        return sympy.lambdify(list(self.lin.states), self.lin.M, "numpy")

    def design(self):
        """``vr.design(plant, backend)``, computed once."""
        if self._design is None:
            import verifiedrmpc as vr
            self._design = vr.design(self.plant, backend=self.backend)
        return self._design


# ----------------------------------------------------------------------- 1. enclosures
def reference_points(lo, hi, fractions, corners=4):
    """Reference points of a box: up to ``corners`` vertices (both ends and alternating
    patterns), then the points at the given ``fractions`` (each in ``[0, 1]^n``)."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    n = lo.size
    pts = [lo.copy(), hi.copy()]
    alt = lo.copy()
    alt[::2] = hi[::2]
    pts.append(alt)
    pts.append(np.where(np.arange(n) % 2 == 0, lo, hi))
    out = []
    for p in pts[:corners]:
        if not any(np.array_equal(p, q) for q in out):
            out.append(p)
    for f in fractions:
        out.append(np.clip(lo + (hi - lo) * np.asarray(f, dtype=float)[:n], lo, hi))
    return out


def _evaluations(put, fn, expr, variables, lo, hi, points):
    """The evaluator paths checked on one box: ``(path, form, thunk, rows lo, rows hi, points)``
    with ``points[r]`` the indices of the reference points that lie in row ``r``."""
    import verifiedrmpc as vr
    out = []
    every = list(range(len(points)))
    if put.backend == "fast":
        rows_lo = np.vstack([lo] + list(points))
        rows_hi = np.vstack([hi] + list(points))
        out.append(("enclose_batch", "both", lambda: fn.enclose_batch(rows_lo, rows_hi), rows_lo, rows_hi,
                    [every] + [[k] for k in every]))
    forms = ("both", "natural", "centred") if put.backend == "fast" else ("both", "natural")
    for form in forms:
        out.append((f"vr.enclose(backend={put.backend!r}, form={form!r})", form,
                    lambda form=form: vr.enclose(expr, variables, lo, hi, backend=put.backend, form=form),
                    lo[None, :], hi[None, :], [every]))
    if put.backend == "mpmath" and points:
        p = points[-1]
        out.append(("vr.enclose(backend='mpmath') on a point", "both",
                    lambda: vr.enclose(expr, variables, p, p, backend="mpmath"), p[None, :], p[None, :],
                    [[len(points) - 1]]))
    return out


def _check_one_enclosure(put, spec, path, elo, ehi, blo, bhi, points, refs, tally):
    """One returned enclosure of one box: no intermediate is undefined at a reference point in
    the box, and every entry contains the 200-bit values there."""
    elo, ehi = np.ravel(elo), np.ravel(ehi)
    size = len(spec.reference.entries)
    where = f"{put.name}: {spec.label} on the box {_box_text(blo, bhi)} ({path})"
    _check(elo.size == size and ehi.size == size,
           lambda: f"{where}: expected {size} entries, got {elo.size} lower and {ehi.size} upper")
    bad = np.flatnonzero(np.isnan(elo) | np.isnan(ehi) | (elo > ehi))
    _check(bad.size == 0, lambda: f"{where}: entry {spec.entry_name(int(bad[0]))} has the enclosure "
                                  f"[{elo[bad[0]]!r}, {ehi[bad[0]]!r}] (NaN or empty)")
    for k in points:
        p = refs[k][0]
        violated = spec.conditions.violations(p)
        _check(not violated, lambda: f"{where}: an enclosure was returned although "
                                     f"{spec.conditions.describe(violated[0], p)}; the evaluator must raise "
                                     "DomainError where an intermediate may leave its real domain")
        for i, ref in enumerate(refs[k][1]):
            if ref is None:
                tally.add("points without a real reference value")
                continue
            miss = outside(ref, elo[i], ehi[i])
            _check(miss is None, lambda: f"{where}: entry {spec.entry_name(i)} at the point {_fl(p)}: the 200-bit "
                                         f"value {miss}")
            tally.add("containments")


def check_enclosures(put, spec, box, fractions, tally):
    """Property 1 for one function and one box: every evaluator path returns an enclosure that
    contains the 200-bit values at the reference points, or raises a justified DomainError.

    The paths: for the ``fast`` backend ``IntervalFunction.enclose_batch`` on the box together
    with the point boxes of the reference points, and ``vr.enclose`` in the forms ``both``,
    ``natural``, ``centred``; for ``mpmath``, ``vr.enclose`` in the forms ``both`` and ``natural``
    and on one point.  A returned enclosure must not be NaN or empty, no intermediate may be
    undefined at a reference point (the evaluators promise a DomainError there), and every entry
    must contain the 200-bit value up to its error bar.  A DomainError must be justified by
    :func:`~verifiedrmpc.testing.truth.domain_error_reason`.

    Parameters
    ----------
    put : PlantUnderTest
    spec : FunctionUnderTest
    box : (lower, upper)
        Inside ``[spec.lower, spec.upper]``.
    fractions : sequence of sequences in [0, 1]
        Interior reference points (see :func:`reference_points`).
    tally : Tally

    Raises
    ------
    NotApplicable
        The function cannot be compiled into an interval evaluator at all.
    """
    from ..errors import DomainError, IntervalError
    from ..intervals import interval_function
    lo, hi = (np.asarray(v, dtype=float) for v in box)
    try:
        fn = interval_function(spec.expr, spec.variables)
    except IntervalError as exc:
        if isinstance(exc, DomainError):
            raise
        raise NotApplicable(f"{spec.label} cannot be compiled into an interval evaluator: {exc}") from None
    points = reference_points(lo, hi, fractions)
    refs = [(p, spec.reference.values(p)) for p in points]
    for path, form, thunk, rows_lo, rows_hi, row_points in _evaluations(put, fn, spec.expr, spec.variables, lo, hi,
                                                                         points):
        try:
            elo, ehi = thunk()
        except DomainError as err:
            if rows_lo.shape[0] > 1:        # a batch: find the rows that raise, one at a time
                results = []
                for r in range(rows_lo.shape[0]):
                    try:
                        results.append(fn.enclose_batch(rows_lo[r:r + 1], rows_hi[r:r + 1]))
                    except DomainError as row_err:
                        results.append(row_err)
            else:
                results = [err]
        else:
            k = rows_lo.shape[0]
            elo, ehi = np.reshape(elo, (k, -1)), np.reshape(ehi, (k, -1))
            results = [(elo[r], ehi[r]) for r in range(k)]
        for r, result in enumerate(results):
            blo, bhi = rows_lo[r], rows_hi[r]
            if isinstance(result, DomainError):
                why = domain_error_reason(result, spec.conditions, blo, bhi, put.backend, form,
                                          [points[k] for k in row_points[r]])
                _check(why is not None, lambda: f"{put.name}: {spec.label} on the box {_box_text(blo, bhi)} ({path}): "
                                                f"DomainError without a reason: no intermediate's argument leaves "
                                                f"its domain there ({result})")
                tally.add("DomainErrors justified")
                if why.startswith("witness"):
                    tally.add("DomainErrors with a witness point")
                continue
            _check_one_enclosure(put, spec, path, result[0], result[1], blo, bhi, row_points[r], refs, tally)
        tally.add("evaluations")


# ------------------------------------------------------------------------ 2. reach steps
def _box_miss(lo, hi, x, err):
    """The first coordinate where ``x ± err`` lies wholly outside ``[lo, hi]``, or None."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    out = np.flatnonzero((x + err < lo) | (x - err > hi))
    return None if out.size == 0 else int(out[0])


def _miss_text(i, lo, hi, x, err):
    side = "below" if x[i] < lo[i] else "above"
    gap = lo[i] - x[i] if side == "below" else x[i] - hi[i]
    return (f"coordinate {i + 1}: {x[i]!r} (simulation error {err[i]:.2g}) is {side} [{float(lo[i])!r}, "
            f"{float(hi[i])!r}] by {gap:.3g}")


def check_reach_step(put, S, U, samples, tally):
    """Property 2: ``reach_step(model, S, U)`` contains the simulated ``x(τ)`` and its tube the
    states between samples, for ``samples`` of ``(x0, u, d)`` with ``x0 ∈ S``, ``u ∈ U`` (or the
    plant's U when ``U`` is None) and ``d ∈ D``.  Returns False when no step was established
    (``ReachError`` or ``DomainError``: nothing to check)."""
    from ..errors import DomainError, ReachError
    from ..reach import reach_step
    try:
        step = reach_step(put.model, S, U=U)
    except (ReachError, DomainError) as exc:
        tally.add("boxes without a validated step")
        tally.note(f"{type(exc).__name__}: {exc}")
        return False
    tally.add("validated steps")
    where = f"{put.name}: reach_step from S = {_box_text(*S)} under U = " + \
            ("the plant's U" if U is None else _box_text(*U))
    for x0, u, d in samples:
        try:
            run = put.simulator.period(x0, u, d, dense=DENSE_POINTS)
        except SimulationError as exc:
            tally.add("simulations failed")
            tally.note(str(exc))
            continue
        i = _box_miss(step.end.lower, step.end.upper, run.x, run.error)
        _check(i is None, lambda: f"{where}, x0 = {_fl(x0)}, u = {_fl(u)}, d = {_fl(d)}: the simulated x(tau) is "
                                  f"outside the reach set RT_tau(S, U) = {_box_text(step.end.lower, step.end.upper)}: "
                                  + _miss_text(i, step.end.lower, step.end.upper, run.x, run.error))
        tally.add("simulated end states")
        for x, err in zip(run.between, run.between_error):
            i = _box_miss(step.tube.lower, step.tube.upper, x, err)
            _check(i is None, lambda: f"{where}, x0 = {_fl(x0)}, u = {_fl(u)}, d = {_fl(d)}: a simulated state "
                                      f"between the samples is outside the tube "
                                      f"{_box_text(step.tube.lower, step.tube.upper)}: "
                                      + _miss_text(i, step.tube.lower, step.tube.upper, x, err))
            tally.add("simulated states between samples")
    return True


# ------------------------------------------------------------------------- 3. error sets
def _transformed_error(put, x, e):
    """``T(x+e) − T(x)`` as References (x + e summed exactly in mpmath)."""
    t1 = put.T_reference.values(x, offset=e)
    t0 = put.T_reference.values(x)
    out = []
    with mpmath.workprec(CHECK_PREC):
        for a, b in zip(t1, t0):
            out.append(None if a is None or b is None else Reference(a.value - b.value, a.error + b.error))
    return out


def _zonotope_lp_gap(Z, point):
    """Float LP: the ∞-norm distance from ``point`` to the zonotope (> 0: outside), or None."""
    import scipy.optimize
    G = np.asarray(Z.generators, dtype=float)
    c = np.asarray(Z.center, dtype=float)
    n, k = G.shape
    # min t  s.t.  |p - c - G xi|_inf <= t,  |xi| <= 1
    cost = np.zeros(k + 1)
    cost[-1] = 1.0
    A = np.vstack([np.hstack([-G, -np.ones((n, 1))]), np.hstack([G, -np.ones((n, 1))])])
    b = np.concatenate([c - point, point - c])
    res = scipy.optimize.linprog(cost, A_ub=A, b_ub=b, bounds=[(-1, 1)] * k + [(0, None)], method="highs")
    return float(res.x[-1]) if res.status == 0 else None


def check_error_set(put, S, samples, tally):
    """Property 3: both forms of ``Ẽ(S) = error_set(model, S)`` contain ``T(x+e) − T(x)`` (200
    bits) for ``samples`` of ``(x, e)`` with ``x ∈ S`` and ``e ∈ E``.

    Zonotope membership is decided with the generator weights of the construction
    ``M_c E ⊕ box(r)``: the first ``n`` generators carry ``ξ = (e − c_E) / r_E`` (``c_E``, ``r_E``
    the centre and radii of the float box of E), the last ``n`` (diagonal) the residual box, so a
    point whose residual leaves that box fails even if other weights would reach it (the
    construction's own claim is refuted; the message says whether an LP finds the point outside
    the zonotope altogether).  Other generator layouts are decided by that LP alone.
    """
    from ..errors import DomainError, ReachError
    from ..reach import error_set
    from ..sets import Box
    try:
        Zs = error_set(put.model, S, form="zonotope")
        Bs = error_set(put.model, S, form="box")
    except (ReachError, DomainError) as exc:
        tally.add("boxes without an error set")
        tally.note(f"{type(exc).__name__}: {exc}")
        return False
    n = put.n
    Ez = Box(put.model.E_lo, put.model.E_hi).to_zonotope()
    cE, rE = np.asarray(Ez.center), np.diag(np.asarray(Ez.generators))
    G = np.asarray(Zs.generators, dtype=float)
    layout = G.shape == (n, 2 * n) and np.count_nonzero(G[:, n:] - np.diag(np.diag(G[:, n:]))) == 0
    where = f"{put.name}: error_set on S = {_box_text(*S)}"
    for x, e in samples:
        zt = _transformed_error(put, x, e)
        if any(r is None for r in zt):
            tally.add("points without a real reference value")
            continue
        for i, r in enumerate(zt):
            miss = outside(r, Bs.lower[i], Bs.upper[i])
            _check(miss is None, lambda: f"{where}, x = {_fl(x)}, e = {_fl(e)}: component {i + 1} of T(x+e) - T(x) "
                                         f"= {miss} of the box form of E_tilde(S)")
            tally.add("box-form containments")
        if layout:
            with mpmath.workprec(CHECK_PREC):
                xi = [mpmath.mpf(0) if rE[j] == 0 else (mpf_of(e[j]) - mpf_of(cE[j])) / mpf_of(rE[j]) for j in range(n)]
                _check(all(abs(v) <= 1 for v in xi), lambda: f"{where}: e = {_fl(e)} is not in the float box of E")
                for i, r in enumerate(zt):
                    rest = r.value - mpf_of(Zs.center[i]) - mpmath.fsum(mpf_of(G[i, j]) * xi[j] for j in range(n))
                    radius = mpf_of(G[i, n + i])
                    clear_miss = abs(rest) - r.error - HP_ERROR_REL * (abs(r.value) + 1) > radius

                    def message(i=i, rest=rest, radius=radius):
                        gap = _zonotope_lp_gap(Zs, np.array([float(v.value) for v in zt]))
                        lp = ("an LP finds the point outside the zonotope altogether (distance "
                              f"{gap:.3g})" if gap is not None and gap > 0 else
                              "an LP reaches the point with other weights, so the construction's residual bound "
                              "is what fails")
                        return (f"{where}, x = {_fl(x)}, e = {_fl(e)}: component {i + 1} of T(x+e) - T(x) = "
                                f"{r.text()} is outside the zonotope form of E_tilde(S) with the construction's "
                                f"weights xi = (e - c_E)/r_E: its residual {mpmath.nstr(rest, 12)} exceeds the "
                                f"radius {float(radius)!r}; {lp}")
                    _check(not clear_miss, message)
                    tally.add("zonotope-form containments")
        else:
            gap = _zonotope_lp_gap(Zs, np.array([float(v.value) for v in zt]))
            scale = 1e-9 * (1.0 + float(np.max(np.abs(G).sum(axis=1))) + float(np.max(np.abs(Zs.center))))
            _check(gap is None or gap <= scale,
                   lambda: f"{where}, x = {_fl(x)}, e = {_fl(e)}: T(x+e) - T(x) is outside the zonotope form of "
                           f"E_tilde(S) by {gap:.3g} (float LP)")
            tally.add("zonotope-form containments (LP)")
    return True


# --------------------------------------------------------------------------- 4. W audit
def _mismatch(put, x, e, u, x1, err1):
    """``w = T(x1) − A T(x) − B v`` with ``v = q(x + e, u)`` (References; ``x1`` simulated with
    the error estimate ``err1``, carried to z-space through ``|M(x1)|``, doubled)."""
    lin = put.lin
    n, m = put.n, put.m
    z1 = put.T_reference.values(x1)
    z0 = put.T_reference.values(x)
    v = put.q_reference.values(np.concatenate([x, u]), offset=np.concatenate([e, np.zeros(m)]))
    if any(r is None for r in z1 + z0 + v):
        return None
    M1 = np.abs(np.asarray(put.M_float(*x1), dtype=float)).reshape(n, n)
    sim_err = 2.0 * M1 @ np.asarray(err1, dtype=float)
    out = []
    with mpmath.workprec(CHECK_PREC):
        for i in range(n):
            val = z1[i].value
            err = z1[i].error + mpf_of(sim_err[i])
            scale = abs(val)
            for j in range(n):
                a = lin.A[i, j]
                if a != 0:
                    a = mpmath.mpf(int(a.p)) / int(a.q)
                    val -= a * z0[j].value
                    err += abs(a) * z0[j].error
                    scale += abs(a * z0[j].value)
            for j in range(m):
                b = lin.B[i, j]
                if b != 0:
                    b = mpmath.mpf(int(b.p)) / int(b.q)
                    val -= b * v[j].value
                    err += abs(b) * v[j].error
                    scale += abs(b * v[j].value)
            out.append(Reference(val, err + HP_ERROR_REL * scale))
    return out


def check_w_audit(put, region, samples, tally):
    """Property 4: ``audit_w(model, region)`` gives a ``W_sound`` that contains the mismatch
    ``T(x(τ)) − A T(x) − B v`` (``v = q(x + e, u)``, 200 bits) of simulated sampled-data steps,
    and a tube that contains the states between samples, for ``samples`` of ``(x, e, u, d)``
    with ``x`` in the region.  Returns False when the audit was not established."""
    from ..errors import DomainError, ReachError
    from ..reach import audit_w
    try:
        audit = audit_w(put.model, region, grid=AUDIT_GRID, budget=AUDIT_BUDGET)
    except (ReachError, DomainError) as exc:
        tally.add("regions without an audit")
        tally.note(f"{type(exc).__name__}: {exc}")
        return False
    tally.add("audits")
    W = audit.W_sound
    where = f"{put.name}: audit_w on the region {_box_text(*region)}"
    for x, e, u, d in samples:
        try:
            run = put.simulator.period(x, u, d, dense=DENSE_POINTS)
        except SimulationError as exc:
            tally.add("simulations failed")
            tally.note(str(exc))
            continue
        w = _mismatch(put, x, e, u, run.x, run.error)
        if w is None:
            tally.add("points without a real reference value")
            continue
        for i, r in enumerate(w):
            miss = outside(r, W.lower[i], W.upper[i])
            _check(miss is None, lambda: f"{where}, x = {_fl(x)}, e = {_fl(e)}, u = {_fl(u)}, d = {_fl(d)}: the "
                                         f"mismatch w_{i + 1} = T(x(tau)) - A T(x) - B v = {miss} of W_sound = "
                                         f"{_box_text(W.lower, W.upper)}")
        tally.add("sampled mismatches")
        for xb, err in zip(run.between, run.between_error):
            i = _box_miss(audit.tube.lower, audit.tube.upper, xb, err)
            _check(i is None, lambda: f"{where}, x = {_fl(x)}, u = {_fl(u)}, d = {_fl(d)}: a simulated state between "
                                      f"the samples is outside the audit's tube "
                                      f"{_box_text(audit.tube.lower, audit.tube.upper)}: "
                                      + _miss_text(i, audit.tube.lower, audit.tube.upper, xb, err))
            tally.add("simulated states between samples")
    return True


# ----------------------------------------------------------------------- 5. closed loops
def check_closed_loops(put, tally, runs=CLOSED_LOOP_RUNS, steps=CLOSED_LOOP_STEPS):
    """Property 5: if ``vr.design(plant)`` is ok, ``runs`` closed loops of ``steps`` steps (the
    noise strategies in turn, initial states at corners, on faces and inside X0) satisfy Lemma 3
    (``x_{k+j} ∈ X_{k+j|k}``) and nesting (:mod:`verifiedrmpc.sim.analysis`).

    Raises
    ------
    NotApplicable
        The design is refused (its reasons are the message).
    """
    from ..rmpc import Controller
    from ..sim import STRATEGIES, initial_state, run_closed_loop
    from ..sim import analysis
    design = put.design()
    if not design.ok:
        raise NotApplicable(f"the design of {put.name} is refused: " + "; ".join(design.reasons))
    controller = Controller(design)
    kinds = ("corner", "face", "interior")
    for run in range(runs):
        noise = STRATEGIES[run % len(STRATEGIES)]
        x0 = initial_state(design, np.random.default_rng(run), kind=kinds[run % len(kinds)])
        rec = run_closed_loop(design, controller, steps, noise, seed=run, x0=x0)
        where = f"{put.name}: closed loop {run + 1} ({noise} estimation errors, x0 = {_fl(x0)}, {steps} steps)"
        l3 = analysis.lemma3(rec, design)
        _check(l3["violations"] == 0, lambda: f"{where}: Lemma 3 fails {l3['violations']} of {l3['checked']} "
                                              f"times; first: {l3['first']}")
        ne = analysis.nesting(rec, design)
        _check(ne["violations"] == 0, lambda: f"{where}: nesting fails {ne['violations']} of {ne['checked']} times "
                                              f"({ne['by_kind']}); first: {ne['first']}")
        _check(l3["checked"] > 0, lambda: f"{where}: the loop took no step, so Lemma 3 was not checked "
                                          f"(sources {rec['source']}, events {rec['events']})")
        tally.add("closed loops")
        tally.add("steps", rec["completed_steps"])
        tally.add("Lemma 3 checks", l3["checked"])
        tally.add("nesting checks", ne["checked"])
