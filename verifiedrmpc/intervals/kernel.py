"""Compiled code (Numba): the one-box programs of :mod:`.evaluator`.

The online controller evaluates small programs (the vector field, the Taylor polynomial of the
flow, ``M``, the Hessians) thousands of times per second on one box each; interpreted in Python,
most of that time is spent on the interpreter.  This module runs the *same* programs with the
*same* operations -- the scalar operations of :mod:`.scalar`, which the one-box operations of
:mod:`.fast` adapt for the interpreted programs -- and the mean-value reduction of
:mod:`.programs`, compiled by Numba (:func:`.jit.compiled`: no ``fastmath``).  Every bound is
therefore the very double the Python operation returns: the test-suite checks bit-for-bit
equality against the Python programs on random boxes of every embedded plant, and the soundness
tests of the evaluators run through this path.  The transcendental functions are the C
library's, as ``math``'s are (the same assumption, see :mod:`.fast`).

Only the usual case is compiled.  Whenever the Python program would do something other than
return a result -- an operation may leave its domain (it raises :class:`~.domains.OutsideDomain`,
or the derivative of the mean-value form is undefined), a product of ``0`` and an infinity, a
box with an infinite side -- the kernel reports it and the caller runs the Python program, which
then does exactly what it always does.  Operations outside :data:`KERNEL_OPS` (``log``, ``tan``,
the inverse and hyperbolic functions, ``powr``, ``abs``, ``sign``) are not compiled: a program
that uses one runs in Python.

The kernel is used when Numba can be imported and the environment variable
``VERIFIEDRMPC_KERNEL`` is not ``0``; the compiled machine code is cached on disk in the
directory of :mod:`.jit`, keyed by a hash of every compiled source (the first run after an
installation or an edit compiles for about 15 s).  The compiled paths of the reach layer and of
the controller live in their layers (:mod:`verifiedrmpc.reach.compiled`,
:mod:`verifiedrmpc.rmpc.compiled`) and call the programs and operations here.
"""

import functools
import os
import warnings

import numpy as np

from . import jit, scalar
from .jit import compiled, numba
from .rounding import INF, step

__all__ = ["ENABLED", "KERNEL_OPS", "OK", "FALLBACK", "KernelWarning", "guarded", "cache_is_warm", "step_up",
           "step_dn", "box_step", "fused_step", "run_natural", "run_mean_value", "pack_natural",
           "pack_mean_value", "natural_program", "mean_value_program", "program_rows"]

NINF = -INF

#: Whether compiled programs are used (Numba importable and ``VERIFIEDRMPC_KERNEL`` not ``0``).
ENABLED = numba is not None and os.environ.get("VERIFIEDRMPC_KERNEL", "1") != "0"

OK = 0
FALLBACK = 1                           # the Python program must run (domain, 0 * inf, infinite side)


class KernelWarning(RuntimeWarning):
    """The compiled code failed (Numba could not compile or run it): from then on the process
    runs the interpreted code (the test-suite turns this warning into an error)."""


cache_is_warm = jit.cache_is_warm


def guarded(fn):
    """A compiled path's entry point that returns None (run the interpreted code) when the
    compiled code is off or fails; a failure switches it off for the process, with a
    :class:`KernelWarning`."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        global ENABLED
        if not ENABLED:
            return None
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - any failure of compiled code: the interpreted code decides
            ENABLED = False
            warnings.warn(f"verifiedrmpc: the compiled code failed in {fn.__name__} ({type(exc).__name__}: "
                          f"{str(exc)[:200]}); the interpreted code runs instead", KernelWarning, stacklevel=2)
            return None
    return wrapper


KERNEL_OPS = {"add": 0, "sub": 1, "mul": 2, "div": 3, "neg": 4, "recip": 5, "sqr": 6, "powi": 7,
              "sqrt": 8, "exp": 9, "sin": 10, "cos": 11}


@jit.jitable
def step_up(x):
    """:data:`.rounding.step` toward ``+inf`` (in compiled code the bit-pattern step of :mod:`.jit`)."""
    return step(x, INF)


@jit.jitable
def step_dn(x):
    """:data:`.rounding.step` toward ``-inf``."""
    return step(x, NINF)


# ---------------------------------------------------------------------------- operations
@compiled
def box_step(op, param, al, ah, bl, bh):
    """One one-box operation (:data:`.fast.BOX_OPS`, by its :data:`KERNEL_OPS` code): (lo, hi, ok)."""
    if op == 0:
        return scalar.add(al, ah, bl, bh)
    if op == 1:
        return scalar.sub(al, ah, bl, bh)
    if op == 2:
        return scalar.mul(al, ah, bl, bh)
    if op == 3:
        return scalar.div(al, ah, bl, bh)
    if op == 4:
        return scalar.neg(al, ah)
    if op == 5:
        return scalar.recip(al, ah)
    if op == 6:
        return scalar.sqr(al, ah)
    if op == 7:
        return scalar.powi(al, ah, param)
    if op == 8:
        return scalar.sqrt(al, ah)
    if op == 9:
        return scalar.exp_lo(al), scalar.exp_hi(ah), True
    if op == 10:
        return scalar.sin(al, ah)
    return scalar.cos(al, ah)


@compiled
def fused_step(op, param, al, ah, acl, ach, bl, bh, bcl, bch):
    """One fused operation (:data:`.fast.FUSED_OPS`): (lo, hi, clo, chi, ok)."""
    if op == 0:
        return scalar.fused_add(al, ah, acl, ach, bl, bh, bcl, bch)
    if op == 1:
        return scalar.fused_sub(al, ah, acl, ach, bl, bh, bcl, bch)
    if op == 4:
        return -ah, -al, -ach, -acl, True
    if op == 2:
        return scalar.fused_mul(al, ah, acl, ach, bl, bh, bcl, bch)
    if op == 6:
        return scalar.fused_sqr(al, ah, acl, ach)
    if op == 10:
        return scalar.fused_sin(al, ah, acl, ach)
    if op == 11:
        return scalar.fused_cos(al, ah, acl, ach)
    if op == 3:
        return scalar.fused_div(al, ah, acl, ach, bl, bh, bcl, bch)
    if op == 8:
        return scalar.fused_sqrt(al, ah, acl, ach)
    if op == 9:
        return scalar.fused_exp(al, ah, acl, ach)
    if op == 5:
        return scalar.fused_recip(al, ah, acl, ach)
    return scalar.fused_powi(al, ah, acl, ach, param)      # op == 7


# ------------------------------------------------------------------------------ programs
@compiled
def run_natural(code, tlo, thi, outputs, lo, hi):
    """programs.BoxProgram.run: (status, out_lo, out_hi)."""
    RL = tlo.copy()
    RH = thi.copy()
    n = lo.shape[0]
    for j in range(n):
        RL[j] = lo[j]
        RH[j] = hi[j]
    p = outputs.shape[0]
    out_lo = np.empty(p)
    out_hi = np.empty(p)
    for s in range(code.shape[0]):
        op = code[s, 0]
        out = code[s, 1]
        a = code[s, 2]
        b = code[s, 3]
        rl, rh, ok = box_step(op, code[s, 4], RL[a], RH[a], RL[b], RH[b])
        if not ok:
            return FALLBACK, out_lo, out_hi
        RL[out] = rl
        RH[out] = rh
    for i in range(p):
        out_lo[i] = RL[outputs[i]]
        out_hi[i] = RH[outputs[i]]
    return OK, out_lo, out_hi


@compiled
def run_mean_value(code, n_fused, tmpl, outputs, plan, cover, terms, term_k, lo, hi):
    """programs.MeanValueBoxProgram.run (natural ∩ mean-value form): (status, out_lo, out_hi)."""
    RL = tmpl[0].copy()
    RH = tmpl[1].copy()
    CL = tmpl[2].copy()
    CH = tmpl[3].copy()
    n = lo.shape[0]
    rad = np.empty(n)
    p = outputs.shape[0]
    out_lo = np.empty(p)
    out_hi = np.empty(p)
    for j in range(n):
        l = lo[j]
        h = hi[j]
        c = l + 0.5 * (h - l)
        if c - c != 0.0 or c != c:        # an infinite side: the Python program takes the natural form
            return FALLBACK, out_lo, out_hi
        d = c - l
        e = h - c
        RL[j] = l
        RH[j] = h
        CL[j] = c
        CH[j] = c
        rad[j] = d if d > e else e
    for s in range(code.shape[0]):
        op = code[s, 0]
        out = code[s, 1]
        a = code[s, 2]
        b = code[s, 3]
        if s < n_fused:
            rl, rh, cl, ch, ok = fused_step(op, code[s, 4], RL[a], RH[a], CL[a], CH[a], RL[b], RH[b], CL[b], CH[b])
            if not ok:
                return FALLBACK, out_lo, out_hi
            CL[out] = cl
            CH[out] = ch
        else:
            rl, rh, ok = box_step(op, code[s, 4], RL[a], RH[a], RL[b], RH[b])
            if not ok:
                return FALLBACK, out_lo, out_hi
        RL[out] = rl
        RH[out] = rh
    for i in range(p):
        out_lo[i] = RL[outputs[i]]
        out_hi[i] = RH[outputs[i]]
    for q in range(plan.shape[0]):
        i = plan[q, 0]
        r = plan[q, 1]
        S = 0.0
        for t in range(plan[q, 2], plan[q, 3]):
            kind = terms[t, 0]
            d = rad[terms[t, 1]]
            if kind == 3:                                  # constant partial
                S += term_k[t] * d
                continue
            g = terms[t, 2]
            m = RH[g]
            if -RL[g] > m:
                m = -RL[g]
            if kind == 0:
                S += m * d
            elif kind == 1:
                S += m * d * term_k[t]
            else:
                g2 = terms[t, 3]
                e = RH[g2]
                if -RL[g2] > e:
                    e = -RL[g2]
                S += step_up(step_up(m * e) * d) * term_k[t]
        if S != 0.0:
            S = step_up(S * cover[q, 0] + cover[q, 1])
            cl = step_dn(CL[r] - S)
            ch = step_up(CH[r] + S)
        else:
            cl = CL[r]
            ch = CH[r]
        if cl > RL[r]:
            out_lo[i] = cl
        if ch < RH[r]:
            out_hi[i] = ch
    return OK, out_lo, out_hi


# ------------------------------------------------------------------------------- packing
def _code_rows(tape, steps):
    """``(k, 5)`` int64 rows ``(opcode, out, a, b, param)``, or None if an op is not compiled."""
    n = tape.n_vars
    rows = []
    for _, out, a, b in steps:
        op, _, _, param = tape.code[out - n]
        code = KERNEL_OPS.get(op)
        if code is None:
            return None
        rows.append((code, out, a, b, int(param) if op == "powi" else 0))
    return np.array(rows, dtype=np.int64).reshape(-1, 5)


def pack_natural(tape, template, steps):
    """Arrays of a one-box natural program (see programs.BoxProgram), or None."""
    if not ENABLED:
        return None
    code = _code_rows(tape, steps)
    if code is None:
        return None
    tlo = np.full(tape.n_registers, np.nan)
    thi = np.full(tape.n_registers, np.nan)
    for r, v in enumerate(template):
        if v is not None:
            tlo[r], thi[r] = v[0], v[1]
    return code, tlo, thi, np.array(tape.outputs, dtype=np.int64)


def pack_mean_value(tape, template, steps, n_fused, plan):
    """Arrays of a one-box mean-value program (see programs.MeanValueBoxProgram), or None."""
    if not ENABLED:
        return None
    code = _code_rows(tape, steps)
    if code is None:
        return None
    tmpl = np.full((4, tape.n_registers), np.nan)
    for r, v in enumerate(template):
        if v is not None:
            tmpl[:, r] = v[:4]
    rows, covers, terms, ks = [], [], [], []
    for i, r, cover, unit, scaled, prod, const in plan:
        start = len(terms)
        for j, g in unit:
            terms.append((0, j, g, 0))
            ks.append(1.0)
        for j, k, g in scaled:
            terms.append((1, j, g, 0))
            ks.append(k)
        for j, k, a, b in prod:
            terms.append((2, j, a, b))
            ks.append(k)
        for j, m in const:
            terms.append((3, j, 0, 0))
            ks.append(m)
        rows.append((i, r, start, len(terms)))
        covers.append(cover)
    return (code, int(n_fused), tmpl, np.array(tape.outputs, dtype=np.int64),
            np.array(rows, dtype=np.int64).reshape(-1, 4), np.array(covers, dtype=float).reshape(-1, 2),
            np.array(terms, dtype=np.int64).reshape(-1, 4), np.array(ks, dtype=float))


@guarded
def natural_program(packed, lo, hi):
    """Run a packed natural program on float lists: ``(lo, hi)`` lists, or None (run the Python one)."""
    status, a, b = run_natural(*packed, np.array(lo, dtype=float), np.array(hi, dtype=float))
    if status != OK:
        return None
    return a.tolist(), b.tolist()


@guarded
def mean_value_program(packed, lo, hi):
    """Run a packed mean-value program on float lists: ``(lo, hi)`` lists, or None."""
    status, a, b = run_mean_value(*packed, np.array(lo, dtype=float), np.array(hi, dtype=float))
    if status != OK:
        return None
    return a.tolist(), b.tolist()


@compiled
def run_natural_rows(code, tlo, thi, outputs, lo, hi):
    """:func:`run_natural` on every row of ``lo``, ``hi``: (status per row, out_lo, out_hi)."""
    k = lo.shape[0]
    p = outputs.shape[0]
    status = np.empty(k, dtype=np.int64)
    out_lo = np.empty((k, p))
    out_hi = np.empty((k, p))
    for s in range(k):
        st, a, b = run_natural(code, tlo, thi, outputs, lo[s], hi[s])
        status[s] = st
        out_lo[s] = a
        out_hi[s] = b
    return status, out_lo, out_hi


@compiled
def run_mean_value_rows(code, n_fused, tmpl, outputs, plan, cover, terms, term_k, lo, hi):
    """:func:`run_mean_value` on every row of ``lo``, ``hi``: (status per row, out_lo, out_hi)."""
    k = lo.shape[0]
    p = outputs.shape[0]
    status = np.empty(k, dtype=np.int64)
    out_lo = np.empty((k, p))
    out_hi = np.empty((k, p))
    for s in range(k):
        st, a, b = run_mean_value(code, n_fused, tmpl, outputs, plan, cover, terms, term_k, lo[s], hi[s])
        status[s] = st
        out_lo[s] = a
        out_hi[s] = b
    return status, out_lo, out_hi


@guarded
def program_rows(packed, lo, hi):
    """A packed program (natural or mean-value) on the rows of 2-D float arrays: ``(status,
    out_lo, out_hi)``; rows whose status is not :data:`OK` must be run by the Python program
    (None: all of them)."""
    lo = np.ascontiguousarray(lo, dtype=float)
    hi = np.ascontiguousarray(hi, dtype=float)
    if len(packed) == 4:
        return run_natural_rows(*packed, lo, hi)
    return run_mean_value_rows(*packed, lo, hi)

