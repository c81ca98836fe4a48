"""The feedback linearization derived again, with SymPy, from the parsed plant.

For outputs ``h_i`` of relative degree ``r_i`` (Isidori, *Nonlinear Control Systems*, 3rd ed.,
1995, sec. 5.1): ``L_g L_f^k h_i ≡ 0`` for ``k < r_i - 1``; the coordinates are
``T = (h_1, L_f h_1, …, L_f^{r_1-1} h_1, h_2, …)``, ``b_i = L_f^{r_i} h_i`` and
``R_ij = L_{g_j} L_f^{r_i-1} h_i``; with ``u = R^{-1}(v - b)`` the coordinates obey
``z' = A_c z + B_c v`` (Brunovsky chains), whose zero-order-hold discretization is exact and
rational: a chain of length ``r`` has ``A_jk = τ^(k-j) / (k-j)!`` and ``B_j = τ^(r-j) / (r-j)!``
(``j, k = 1 … r``, 1-based).
"""

from fractions import Fraction
from math import factorial

import sympy

from .balls import as_expr

__all__ = ["Derivation", "derive", "is_zero"]


def is_zero(expr):
    """True when ``expr`` is identically zero (SymPy simplification, then ``equals``); None if undecided."""
    expr = as_expr(expr)
    if expr == 0:
        return True
    s = sympy.simplify(expr)
    if s == 0:
        return True
    eq = s.equals(0)
    return True if eq else (None if eq is None else False)


def _lie(expr, field, states):
    return sum((sympy.diff(expr, x) * fx for x, fx in zip(states, field)), sympy.Integer(0))


def _tidy(expr):
    """``expr`` or its SymPy simplification, whichever has fewer operations.  An equal expression
    (simplification is exact algebra); the shorter one repeats variables less, so its ball
    extension is tighter: the DC motor's ``L_f h`` is ``xi2 (1 - xi2)`` only after the terms in
    ``xi1`` and ``xi3`` cancel, and without the cancellation its Jacobian row depends on them."""
    s = sympy.simplify(expr)
    return s if sympy.count_ops(s) < sympy.count_ops(expr) else expr


class Derivation:
    """``T``, ``M``, ``b``, ``R`` (SymPy), the relative degrees, the exact ``A``, ``B`` and the
    zero conditions ``L_g L_f^k h_i`` that must vanish identically."""

    def __init__(self, plant, degrees):
        xs = list(plant.states)
        f = list(plant.f)
        G = plant.G
        self.states, self.degrees = xs, list(degrees)
        self.T, self.b, rows, self.zero_conditions = [], [], [], []
        for i, h in enumerate(plant.h):
            lf = _tidy(h)
            for k in range(degrees[i]):
                self.T.append(lf)
                if k < degrees[i] - 1:
                    self.zero_conditions += [_lie(lf, list(G[:, j]), xs) for j in range(G.shape[1])]
                else:
                    rows.append([_lie(lf, list(G[:, j]), xs) for j in range(G.shape[1])])
                lf = _tidy(_lie(lf, f, xs))
            self.b.append(lf)
        self.R = sympy.Matrix(rows)
        self.M = sympy.Matrix([[sympy.diff(t, x) for x in xs] for t in self.T])
        tau = Fraction(str(plant.tau))
        n = sum(degrees)
        self.A = [[Fraction(0)] * n for _ in range(n)]
        self.B = [[Fraction(0)] * len(degrees) for _ in range(n)]
        start = 0
        for i, r in enumerate(degrees):
            for j in range(r):
                for k in range(j, r):
                    self.A[start + j][start + k] = tau ** (k - j) / factorial(k - j)
                self.B[start + j][i] = tau ** (r - j) / factorial(r - j)
            start += r


def derive(plant, degrees):
    """The derivation for the relative degrees the certificate states (verified by the caller)."""
    return Derivation(plant, degrees)
