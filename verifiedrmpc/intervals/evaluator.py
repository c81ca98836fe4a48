"""Rigorous interval evaluators of SymPy expressions: natural and mean-value forms.

:class:`IntervalFunction` compiles a SymPy scalar or matrix once (a tape, plus a tape of its
Jacobian for the mean-value form) and evaluates it on boxes:

* ``natural_*``: the natural interval extension (the tape run on the box);
* ``centred_*``: the mean-value form ``f(c) + sum_j df/dx_j(X) (X_j - c_j)`` with ``c`` the
  box's midpoint (Moore, Kearfott, Cloud, *Introduction to Interval Analysis*, SIAM 2009, §6.4),
  computed as ``f(c) + [-S, S]``, ``S = sum_j |df/dx_j(X)| r_j`` with ``r_j`` the (rounded up)
  radius of ``X_j`` about ``c_j`` -- the same interval up to the rounding of ``c``;
* ``enclose_*``: both, intersected (each is sound, so the intersection is).

``*_batch`` take ``(k, n)`` arrays of lower and upper corners and return ``(k, *shape)``
arrays; ``*_box`` take one box as sequences of Python floats (NumPy scalars work, more slowly)
and return flat lists, with the least per-call overhead (the online controller's and the reach
layer's path; they check only the dimension, so callers pass ``n`` finite-or-half-infinite
coordinates with lower <= upper, as the batch methods check).  On one box, ``enclose_box`` evaluates the function on the box and at
its centre in one pass (fused operations) and the Jacobian by reverse or forward mode,
whichever program is shorter (:mod:`.derivatives`).

Domains (decorations)
---------------------
Every evaluation -- every backend, form and path -- raises :class:`verifiedrmpc.errors.DomainError`
when an intermediate may leave its real domain on the box (see :mod:`.fast`); nothing is
silently dropped.  The error names the sub-expression (``expression``), the box (``box``), the
operation (``operation``) and the argument's enclosure (``argument``); in a batch, the first
offending box (``box_index``).  :meth:`IntervalFunction.decorated_batch` does not raise: it
returns a ``defined`` mask per box, for callers that bisect to find witnesses.  A derivative
that leaves its domain where the function does not (``sqrt`` at ``0``) only means that the
mean-value form is not available on that box: the result is then the natural form.
"""

import functools
import math

import numpy as np
import sympy

from ..errors import DimensionError, DomainError, IntervalError
from . import batch
from .derivatives import derivative_tape
from .reference import IV, lower, ref_const, upper
from .programs import BatchProgram, BoxProgram, MeanValueBoxProgram, ReferenceProgram
from .rounding import INF, down_array, fraction_enclosure, fraction_magnitude_up, mpf_down, mpf_up, up_array
from .tape import compile_tape

__all__ = ["IntervalFunction", "interval_function", "BACKENDS", "FORMS", "check_backend", "check_form", "check_box"]

BACKENDS = ("fast", "mpmath")
FORMS = ("both", "natural", "centred")
NINF = -INF


def check_backend(backend):
    """Raise IntervalError unless ``backend`` is one of :data:`BACKENDS`."""
    if backend not in BACKENDS:
        raise IntervalError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")


def check_form(form):
    """Raise IntervalError unless ``form`` is one of :data:`FORMS`."""
    if form not in FORMS:
        raise IntervalError(f"unknown form {form!r}: expected one of {', '.join(FORMS)}")


def check_box(lo, hi, n):
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if lo.shape != hi.shape:
        raise DimensionError(f"lower and upper differ in shape: {lo.shape} vs {hi.shape}")
    if lo.shape[-1:] != (n,) or lo.ndim > 2:
        raise DimensionError(f"expected boxes of dimension {n} (shape ({n},) or (k, {n})), got shape {lo.shape}")
    if np.isnan(lo).any() or np.isnan(hi).any():
        raise IntervalError("box corners must not be NaN")
    if (lo > hi).any():
        raise IntervalError("expected lower <= upper at every coordinate")
    if (lo == np.inf).any() or (hi == -np.inf).any():
        raise IntervalError("expected lower < inf and upper > -inf (a box with a point at infinity)")
    return lo, hi


class IntervalFunction:
    """A SymPy scalar, matrix or sequence compiled to rigorous interval evaluators.

    Parameters
    ----------
    expr : sympy.Expr, sympy.MatrixBase or sequence of them
    variables : sequence of sympy.Symbol
        The box's coordinates, in order.
    derivative_mode : {"auto", "forward", "reverse"}
        How the Jacobian program (for the mean-value form) is built; ``"auto"`` keeps the
        shorter of the two (:func:`.derivatives.derivative_tape`).

    All evaluations raise :class:`verifiedrmpc.errors.DomainError` where an intermediate may
    leave its real domain (module docstring); :meth:`decorated_batch` reports it per box.
    """

    def __init__(self, expr, variables, derivative_mode="auto"):
        if derivative_mode not in ("auto", "forward", "reverse"):
            raise IntervalError(f"unknown derivative mode {derivative_mode!r}: expected auto, forward or reverse")
        self.variables = tuple(variables)
        self.expr = expr
        self.derivative_request = derivative_mode
        self.tape = compile_tape(expr, self.variables)
        self.shape = self.tape.shape
        self.size = len(self.tape.outputs)
        self.n = len(self.variables)
        self._box = BoxProgram(self.tape)
        self._batch = BatchProgram(self.tape)
        self._ref = None
        self._derivs = None
        self._derivative_error = None
        self._mv_box = None
        self._mv_batch = None
        self._mv_ref = None

    # ------------------------------------------------------------------- derivatives
    def _derivatives(self):
        """The Jacobian program, or None (``derivative_error`` says why) when there is none."""
        if self._derivs is None and self._derivative_error is None:
            try:
                self._derivs = derivative_tape(self.tape, self.derivative_request)
            except IntervalError as exc:          # e.g. sign(): natural form only
                self._derivative_error = str(exc)
        return self._derivs

    @property
    def derivative_error(self):
        """Why there is no mean-value form (``None`` when there is one)."""
        self._derivatives()
        return self._derivative_error

    @property
    def has_mean_value_form(self):
        return self._derivatives() is not None

    @property
    def derivative_mode(self):
        """``"reverse"`` or ``"forward"``: how the Jacobian program was built (None: no Jacobian)."""
        d = self._derivatives()
        return None if d is None else d.mode

    def _partial_registers(self):
        return [v[1] for v in self._derivs.partials if isinstance(v, tuple)]

    def _mean_value_box(self):
        if self._mv_box is None and self._derivatives() is not None:
            self._mv_box = MeanValueBoxProgram(self._derivs, self._box)
        return self._mv_box

    def _mean_value_batch(self):
        if self._mv_batch is None and self._derivatives() is not None:
            self._mv_batch = BatchProgram(self._derivs.tape, self._partial_registers(), self._derivs.n_primal)
        return self._mv_batch

    def _reference(self):
        if self._ref is None:
            self._ref = ReferenceProgram(self.tape)
        return self._ref

    def _mean_value_ref(self):
        if self._mv_ref is None and self._derivatives() is not None:
            self._mv_ref = ReferenceProgram(self._derivs.tape, self._partial_registers(), self._derivs.n_primal)
        return self._mv_ref

    # --------------------------------------------------------------------- batch (NumPy)
    def natural_batch(self, lo, hi):
        """Natural form on boxes ``(k, n)`` (or one box ``(n,)``)."""
        lo, hi = check_box(lo, hi, self.n)
        a, b = self._natural_flat(np.atleast_2d(lo), np.atleast_2d(hi))
        return self._shape(a, lo.ndim), self._shape(b, lo.ndim)

    def centred_batch(self, lo, hi):
        """Mean-value form on boxes (the natural form where there is none)."""
        lo, hi = check_box(lo, hi, self.n)
        a, b = self._forms_flat(np.atleast_2d(lo), np.atleast_2d(hi), "centred")
        return self._shape(a, lo.ndim), self._shape(b, lo.ndim)

    def enclose_batch(self, lo, hi):
        """Natural and mean-value forms intersected, on boxes."""
        lo, hi = check_box(lo, hi, self.n)
        a, b = self._forms_flat(np.atleast_2d(lo), np.atleast_2d(hi), "both")
        return self._shape(a, lo.ndim), self._shape(b, lo.ndim)

    def decorated_batch(self, lo, hi, form="both", backend="fast"):
        """Enclosures without raising: ``(lo, hi, defined)``.

        ``defined[k]`` is True when every intermediate is defined on box ``k``; there ``lo``,
        ``hi`` enclose the function.  Elsewhere they are ``-inf``, ``inf`` (no claim).
        """
        check_form(form)
        check_backend(backend)
        lo, hi = check_box(lo, hi, self.n)
        lo2, hi2 = np.atleast_2d(lo), np.atleast_2d(hi)
        k = lo2.shape[0]
        out_lo = np.full((k, self.size), -np.inf)
        out_hi = np.full((k, self.size), np.inf)
        if backend == "mpmath":
            defined = np.zeros(k, dtype=bool)
            for row in range(k):
                try:
                    out_lo[row], out_hi[row] = self.reference_box(lo2[row], hi2[row], form=form)
                    defined[row] = True
                except DomainError:
                    pass
            return self._shape(out_lo, lo.ndim), self._shape(out_hi, lo.ndim), (defined[0] if lo.ndim == 1 else defined)
        L, H = self._batch.registers(lo2, hi2)
        alive = self._batch.run_masked(L, H, k)
        if alive.size:
            if form == "natural":
                a, b = self._batch.outputs_of(L, H, alive.size)
            else:
                a, b = self._forms_flat(lo2[alive], hi2[alive], form)
            out_lo[alive] = a
            out_hi[alive] = b
        defined = np.zeros(k, dtype=bool)
        defined[alive] = True
        return self._shape(out_lo, lo.ndim), self._shape(out_hi, lo.ndim), (defined[0] if lo.ndim == 1 else defined)

    def _natural_flat(self, lo, hi):
        L, H = self._batch.registers(lo, hi)
        self._batch.run(L, H, lo, hi)
        return self._batch.outputs_of(L, H, lo.shape[0])

    def _forms_flat(self, lo, hi, form):
        """Natural and mean-value forms (``form`` "centred" or "both") on validated 2-D boxes."""
        prog = self._mean_value_batch()
        if prog is None:
            return self._natural_flat(lo, hi)
        k = lo.shape[0]
        L, H = prog.registers(lo, hi)
        prog.run(L, H, lo, hi)
        nat_lo, nat_hi = prog.outputs_of(L, H, k)
        alive = prog.run_masked(L, H, k, prog.deriv)
        cen_lo = np.full((k, self.size), -np.inf)
        cen_hi = np.full((k, self.size), np.inf)
        if alive.size:
            a, b, ok = self._centred_from(lo[alive], hi[alive], L, H)
            cen_lo[alive[ok]] = a[ok]
            cen_hi[alive[ok]] = b[ok]
        if form == "centred":
            return cen_lo, cen_hi
        return np.maximum(nat_lo, cen_lo), np.minimum(nat_hi, cen_hi)

    def _centred_from(self, lo, hi, L, H):
        """f(c) + [-S, S] per box from the derivative registers; ``ok``: boxes where it exists."""
        k = lo.shape[0]
        finite = np.all(np.isfinite(lo) & np.isfinite(hi), axis=1)
        with np.errstate(invalid="ignore", over="ignore"):
            c = np.where(finite[:, None], lo + 0.5 * (hi - lo), 0.0)
            rad = up_array(np.maximum(c - lo, hi - c))
        rad = np.where(finite[:, None] & (hi > lo), rad, 0.0)
        # f at the centres (where it is defined there: a centre is in its box, so in practice all)
        Lc, Hc = self._batch.registers(c, c)
        at = self._batch.run_masked(Lc, Hc, k)
        ok = np.zeros(k, dtype=bool)
        ok[at] = True
        ok &= finite
        fl = np.full((k, self.size), -np.inf)
        fh = np.full((k, self.size), np.inf)
        if at.size:
            fl[at], fh[at] = self._batch.outputs_of(Lc, Hc, at.size)
        partials = self._derivs.partials
        n = self.n
        S = np.zeros((k, self.size))
        with np.errstate(invalid="ignore", over="ignore"):
            for i in range(self.size):
                for j in range(n):
                    v = partials[i * n + j]
                    if v is None:
                        continue
                    if isinstance(v, tuple):
                        g = np.maximum(-np.asarray(L[v[1]], dtype=float), np.asarray(H[v[1]], dtype=float))
                        t = up_array(g * rad[:, j])
                        kup = fraction_magnitude_up(v[0])
                        if kup != 1.0:
                            t = up_array(t * kup)
                    else:
                        t = up_array(fraction_magnitude_up(v) * rad[:, j])
                    t = np.where(rad[:, j] == 0, 0.0, t)
                    S[:, i] = up_array(S[:, i] + t)
        with np.errstate(over="ignore"):        # an overflow is an infinite, still outward, bound
            sl = np.where(S > 0, down_array(fl - S), fl)
            sh = np.where(S > 0, up_array(fh + S), fh)
        sl = np.where(ok[:, None], sl, -np.inf)
        sh = np.where(ok[:, None], sh, np.inf)
        return sl, sh, ok

    def _shape(self, flat, ndim):
        if ndim == 1:
            return flat[0].reshape(self.shape)
        return flat.reshape((flat.shape[0],) + self.shape)

    # ------------------------------------------------------------------ one box (floats)
    def natural_box(self, lo, hi):
        """Natural form on one box; ``lo``, ``hi`` sequences of floats; returns flat lists."""
        return self._box.run(lo, hi)

    def enclose_box(self, lo, hi):
        """Natural and mean-value forms intersected, one box; returns flat lists."""
        mv = self._mv_box
        if mv is None:
            mv = self._mean_value_box()
            if mv is None:
                return self._box.run(lo, hi)
        return mv.run(lo, hi)

    # -------------------------------------------------------------------------- Jacobian
    def jacobian_batch(self, lo, hi, backend="fast"):
        """Enclosures of the Jacobian on boxes: arrays ``(k, *shape, n)`` (``(*shape, n)`` for one box).

        Raises DomainError where the function or a derivative may be undefined, and
        IntervalError when the expression has no derivative (``sign`` of a variable).
        """
        check_backend(backend)
        lo, hi = check_box(lo, hi, self.n)
        if self._derivatives() is None:
            raise IntervalError(f"no Jacobian: {self._derivative_error}")
        lo2, hi2 = np.atleast_2d(lo), np.atleast_2d(hi)
        k = lo2.shape[0]
        partials = self._derivs.partials
        out_lo = np.zeros((k, len(partials)))
        out_hi = np.zeros((k, len(partials)))
        if backend == "fast":
            prog = self._mean_value_batch()
            L, H = prog.registers(lo2, hi2)
            prog.run(L, H, lo2, hi2)
            prog.run(L, H, lo2, hi2, prog.deriv)
            for e, v in enumerate(partials):
                if v is None:
                    continue
                if isinstance(v, tuple):
                    cl, ch = fraction_enclosure(v[0])
                    a, b = batch.b_mul(cl, ch, np.asarray(L[v[1]], dtype=float), np.asarray(H[v[1]], dtype=float))
                else:
                    a, b = fraction_enclosure(v)
                out_lo[:, e] = a
                out_hi[:, e] = b
        else:
            prog = self._mean_value_ref()
            for row in range(k):
                g = self._ref_partials([float(v) for v in lo2[row]], [float(v) for v in hi2[row]], prog, True)
                out_lo[row] = [mpf_down(lower(v)) for v in g]
                out_hi[row] = [mpf_up(upper(v)) for v in g]
        shape = self.shape + (self.n,)
        if lo.ndim == 1:
            return out_lo[0].reshape(shape), out_hi[0].reshape(shape)
        return out_lo.reshape((k,) + shape), out_hi.reshape((k,) + shape)

    def _ref_partials(self, lo, hi, prog, raising):
        """Reference enclosures of the Jacobian entries on one box (None: derivative undefined)."""
        V = prog.registers(lo, hi)
        prog.run(V, lo, hi)
        if not prog.run(V, lo, hi, prog.deriv, raising=raising):
            return None
        out = []
        for v in self._derivs.partials:
            if v is None:
                out.append(IV.mpf(0))
            elif isinstance(v, tuple):
                out.append(ref_const(v[0]) * V[v[1]])
            else:
                out.append(ref_const(v))
        return out

    # -------------------------------------------------------------------- reference (mpmath)
    def reference_box(self, lo, hi, form="both"):
        """Reference backend on one box; returns float lists (outward-rounded)."""
        check_form(form)
        return self._reference_box([float(v) for v in lo], [float(v) for v in hi], form)

    def _reference_box(self, lo, hi, form, index=None, count=None):
        ref = self._reference()
        V = ref.registers(lo, hi)
        ref.run(V, lo, hi, index=index, count=count)
        vals = [V[r] for r in ref.outputs]
        if form != "natural":
            cen = self._ref_centred(lo, hi)
            if form == "centred":
                vals = cen
            else:
                vals = [IV.mpf([max(lower(v), lower(w)), min(upper(v), upper(w))]) for v, w in zip(vals, cen)]
        return [mpf_down(lower(v)) for v in vals], [mpf_up(upper(v)) for v in vals]

    def _ref_centred(self, lo, hi):
        whole = [IV.mpf(["-inf", "inf"]) for _ in range(self.size)]
        prog = self._mean_value_ref()
        if prog is None:
            return whole
        c = [l + 0.5 * (h - l) for l, h in zip(lo, hi)]
        if not all(math.isfinite(ci) for ci in c):      # infinite side: no mean-value form
            return whole
        g = self._ref_partials(lo, hi, prog, False)
        if g is None:
            return whole
        ref = self._reference()
        V = ref.registers(c, c)
        if not ref.run(V, c, c, raising=False):
            return whole
        fc = [V[r] for r in ref.outputs]
        d = [IV.mpf([l, h]) - IV.mpf(ci) for l, h, ci in zip(lo, hi, c)]
        out = []
        for i in range(self.size):
            s = fc[i]
            for j in range(self.n):
                if self._derivs.partials[i * self.n + j] is not None:
                    s = s + g[i * self.n + j] * d[j]
            out.append(s)
        return out

    def reference_batch(self, lo, hi, form="both"):
        check_form(form)
        lo, hi = check_box(lo, hi, self.n)
        lo2, hi2 = np.atleast_2d(lo), np.atleast_2d(hi)
        out_lo = np.empty((lo2.shape[0], self.size))
        out_hi = np.empty_like(out_lo)
        count = lo2.shape[0]
        for k in range(count):
            a, b = self._reference_box([float(v) for v in lo2[k]], [float(v) for v in hi2[k]], form,
                                       index=k, count=count)
            out_lo[k] = a
            out_hi[k] = b
        return self._shape(out_lo, lo.ndim), self._shape(out_hi, lo.ndim)

    def evaluate(self, lo, hi, backend="fast", form="both"):
        """Enclosure on one box or a batch with the chosen backend and form."""
        check_backend(backend)
        check_form(form)
        if backend == "mpmath":
            return self.reference_batch(lo, hi, form=form)
        if form == "natural":
            return self.natural_batch(lo, hi)
        if form == "centred":
            return self.centred_batch(lo, hi)
        return self.enclose_batch(lo, hi)


def _freeze(expr):
    if isinstance(expr, sympy.MatrixBase):
        return sympy.ImmutableMatrix(expr)
    if isinstance(expr, sympy.Basic):
        return expr
    if hasattr(expr, "__len__") and not isinstance(expr, (str, bytes)):
        return tuple(_freeze(e) for e in expr)
    return expr


@functools.lru_cache(maxsize=256)
def _cached(expr, variables):
    return IntervalFunction(expr, variables)


def interval_function(expr, variables):
    """A cached :class:`IntervalFunction` for ``expr`` (scalar, Matrix or sequence) over ``variables``."""
    return _cached(_freeze(expr), tuple(variables))
