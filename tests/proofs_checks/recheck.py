"""Independent re-checks of claim witnesses: 200-bit evaluation of the plant's own formulas,
exact rational arithmetic, and a DOP853 simulation of the true plant.

Nothing here calls the code that produced the witness: the formulas come from the plant file
(SymPy), the sets from the design's stored floats (read as exact rationals) or the file's exact
numbers, so a witness that re-checks here is a fact about the plant, not about the checker.
"""

from fractions import Fraction

import mpmath
import numpy as np
import sympy
from scipy.integrate import solve_ivp

__all__ = ["PREC_BITS", "CLEAR", "mp_function", "mp_bounds", "mp_of", "exact_matrix", "fractions", "dot",
           "zonotope_support", "escapes", "inside", "clip", "simulate"]

#: Working precision of every re-evaluation.
PREC_BITS = 200
#: A witness must clear its bound by more than this: far above the error of a 200-bit
#: evaluation of the O(1) quantities involved, far below any violation a test relies on.
CLEAR = mpmath.mpf(2) ** -100


def mp_function(args, exprs):
    """``values -> [mpf]``: the SymPy expressions evaluated at 200 bits at float or mpf arguments
    (a float converts to mpf exactly; pi and rationals are evaluated at the working precision)."""
    fn = sympy.lambdify(list(args), list(exprs), modules="mpmath")

    def call(values):
        with mpmath.workprec(PREC_BITS):
            out = fn(*[mpmath.mpf(v) for v in values])
            return [mpmath.mpf(v) for v in out]
    return call


def mp_bounds(spec):
    """``(lower, upper)`` of a plant-file box (exact SymPy numbers) at 200 bits."""
    with mpmath.workprec(PREC_BITS):
        lo = [mpmath.mpf(sympy.lambdify((), b, modules="mpmath")()) for b in spec.lower]
        hi = [mpmath.mpf(sympy.lambdify((), b, modules="mpmath")()) for b in spec.upper]
    return lo, hi


def mp_of(q):
    """A Fraction (or float) at 200 bits."""
    with mpmath.workprec(PREC_BITS):
        if isinstance(q, Fraction):
            return mpmath.mpf(q.numerator) / q.denominator
        return mpmath.mpf(q)


def inside(values, lower, upper):
    """Whether ``lower <= values <= upper`` holds exactly (at 200 bits, no tolerance)."""
    with mpmath.workprec(PREC_BITS):
        return all(mpmath.mpf(lo) <= mpmath.mpf(v) <= mpmath.mpf(hi) for v, lo, hi in zip(values, lower, upper))


def clip(values, lower, upper):
    """``values`` moved into ``[lower, upper]`` coordinatewise (mpf): a witness written as an
    outward-rounded float is re-checked at the nearest point of the exact set."""
    with mpmath.workprec(PREC_BITS):
        return [min(max(mpmath.mpf(v), mpmath.mpf(lo)), mpmath.mpf(hi)) for v, lo, hi in zip(values, lower, upper)]


def exact_matrix(M):
    """A SymPy matrix of rationals as nested lists of Fractions."""
    return [[Fraction(int(sympy.Rational(v).p), int(sympy.Rational(v).q)) for v in M.row(i)] for i in range(M.rows)]


def fractions(values):
    """Floats (any nesting of lists / arrays) as exact Fractions."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        return Fraction(float(arr))
    return [fractions(v) for v in arr]


def dot(a, b):
    return sum((x * y for x, y in zip(a, b)), Fraction(0))


def zonotope_support(Z, d):
    """Exact support ``h_Z(d) = d·c + Σ_j |d·g_j|`` of a float zonotope in a float direction."""
    d = fractions(d)
    c = fractions(Z.center)
    G = fractions(np.asarray(Z.generators).T)          # one generator per row
    return dot(d, c) + sum((abs(dot(d, g)) for g in G), Fraction(0))


def escapes(values, lower, upper):
    """``[(i, amount)]``: the coordinates where ``values`` leaves ``[lower, upper]`` by more than
    :data:`CLEAR` (all arguments mpf or floats; compared at 200 bits)."""
    out = []
    with mpmath.workprec(PREC_BITS):
        for i, (v, lo, hi) in enumerate(zip(values, lower, upper)):
            v, lo, hi = mpmath.mpf(v), mpmath.mpf(lo), mpmath.mpf(hi)
            if v > hi + CLEAR:
                out.append((i, v - hi))
            elif v < lo - CLEAR:
                out.append((i, lo - v))
    return out


def simulate(plant, x0, u, times):
    """States of ``x' = f(x) + G(x) u`` (``u`` held) from ``x0`` at ``times`` (DOP853, rtol 1e-12),
    with the largest difference to a second run at rtol 1e-10 as an error estimate."""
    F = plant.f + plant.G * sympy.Matrix(plant.inputs)
    field = sympy.lambdify((list(plant.states), list(plant.inputs)), list(F), modules="numpy")
    u = [float(v) for v in u]

    def rhs(t, x):
        return np.asarray(field(x, u), dtype=float)
    t_end = float(max(times))
    fine = solve_ivp(rhs, (0.0, t_end), np.asarray(x0, dtype=float), method="DOP853", rtol=1e-12, atol=1e-14,
                     dense_output=True)
    coarse = solve_ivp(rhs, (0.0, t_end), np.asarray(x0, dtype=float), method="DOP853", rtol=1e-10, atol=1e-12,
                       dense_output=True)
    states = np.array([fine.sol(t) for t in times])
    error = float(np.max(np.abs(states - np.array([coarse.sol(t) for t in times]))))
    return states, error
