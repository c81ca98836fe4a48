"""The plant compiled for the reach layer: every map a reach set, an error set, an inner input
box or the W audit needs, as rigorous interval evaluators, built once per plant.

:func:`compile_plant` derives, from a :class:`~verifiedrmpc.plant.Plant` and its
:class:`~verifiedrmpc.symbolic.Linearization`,

* the vector field ``F(x, u) = f(x) + G(x) u`` and its Jacobian in ``x``;
* the Taylor coefficients of the flow in time, ``c_1 = F``, ``c_{i+1} = (dc_i/dx) F`` (the
  Lie series of the solution under a constant input), the Taylor polynomial
  ``P(x, u, t) = x + sum_{i<=k} t^i/i! c_i`` and its displacement ``P - x``;
* ``T``, ``M = dT/dx``, the Hessians of ``T``, ``b``, ``R``, ``q = b + R u`` and its Jacobian,
  the control law ``u(x, v)`` with ``du/dv = R^-1`` and ``u(x, 0)``, and ``e^{A_c t} T(x)``;
* outward float enclosures of the exact sets ``U``, ``E``, ``D``.

Symbolic work happens here only; the evaluators are compiled lazily and cached, so that the
online step does no symbolic work.
"""

import math
from fractions import Fraction
from functools import cached_property

import numpy as np
import sympy

from ..errors import DimensionError, IntervalError, ReachError
from ..intervals import interval_function, kernel
from ..intervals.evaluator import BACKENDS
from .tolerances import MAX_COEFFICIENT_OPS, TAYLOR_ORDER

__all__ = ["CompiledPlant", "compile_plant", "Evaluator", "constant_enclosure", "set_box", "set_box_inner"]

_NON_SMOOTH = (sympy.Abs, sympy.sign, sympy.Piecewise, sympy.Heaviside)


class Evaluator:
    """One compiled map with a backend: ``both`` (natural ∩ mean-value) and ``natural`` on one
    box (float lists in, flat float lists out), ``batch`` on ``(k, n)`` arrays."""

    __slots__ = ("fn", "backend", "both", "natural", "size", "shape")

    def __init__(self, expr, variables, backend):
        if backend not in BACKENDS:
            raise IntervalError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
        self.fn = interval_function(expr, variables)
        self.backend = backend
        self.size = self.fn.size
        self.shape = self.fn.shape
        if backend == "fast":
            self.both = self.fn.enclose_box
            self.natural = self.fn.natural_box
        else:
            self.both = lambda lo, hi: self.fn.reference_box(list(lo), list(hi), form="both")
            self.natural = lambda lo, hi: self.fn.reference_box(list(lo), list(hi), form="natural")

    def boxes(self, lo, hi, form="both"):
        """The same as :meth:`batch` by one-box programs: faster than NumPy for a few boxes (one
        call of the compiled program for all of them when there is one)."""
        prog = self._one_box_program(form)
        out = kernel.program_rows(prog.kernel, lo, hi) if prog is not None and prog.kernel is not None else None
        if out is not None:
            status, a, b = out
            for s in np.flatnonzero(status != kernel.OK):      # what the compiled program hands over
                a[s], b[s] = prog.run(lo[s].tolist(), hi[s].tolist())
            return a, b
        f = self.both if form == "both" else self.natural
        out = [f(l, h) for l, h in zip(lo.tolist(), hi.tolist())]
        return np.array([o[0] for o in out]), np.array([o[1] for o in out])

    def _one_box_program(self, form):
        """The one-box program behind ``both`` / ``natural`` (fast backend), or None."""
        if self.backend != "fast":
            return None
        fn = self.fn
        if form != "both":
            return fn._box
        mv = fn._mv_box
        if mv is None:
            mv = fn._mean_value_box()
        return fn._box if mv is None else mv

    def batch(self, lo, hi, form="both"):
        """Natural ∩ mean-value (or ``form="natural"``) on a batch of boxes; arrays ``(k, size)``."""
        if self.backend == "fast":
            a, b = self.fn.enclose_batch(lo, hi) if form == "both" else self.fn.natural_batch(lo, hi)
        else:
            a, b = self.fn.reference_batch(lo, hi, form=form)
        k = lo.shape[0]
        return a.reshape(k, -1), b.reshape(k, -1)


def constant_enclosure(value):
    """Outward float interval ``(lo, hi)`` of an exact SymPy constant (rational, pi, sin(1)...)."""
    if not isinstance(value, sympy.Basic):         # a Python number (never text: nothing is parsed)
        if not isinstance(value, (int, float, Fraction)) or isinstance(value, bool):
            raise TypeError(f"constant_enclosure: expected a SymPy constant or a number, found {type(value).__name__}")
        value = sympy.Rational(Fraction(value))
    if value.is_Rational:
        from ..intervals.rounding import fraction_enclosure
        return fraction_enclosure(Fraction(int(value.p), int(value.q)))
    fn = interval_function(value, ())
    lo, hi = fn.natural_box([], [])
    return float(lo[0]), float(hi[0])


def set_box_inner(spec, what):
    """SISO/box sets only: the float box *inside* the exact box (ends rounded inward)."""
    if not hasattr(spec, "lower"):
        raise ReachError(f"{what}: expected a box (lower/upper) for an inner bound")
    lo = [constant_enclosure(v)[1] for v in spec.lower]
    hi = [constant_enclosure(v)[0] for v in spec.upper]
    return lo, hi


def set_box(spec, what):
    """Outward float box ``(lo, hi)`` of a plant-file set (a box, or an H-polytope's hull)."""
    if hasattr(spec, "lower"):
        pairs = [constant_enclosure(v) for v in spec.lower], [constant_enclosure(v) for v in spec.upper]
        return [p[0] for p in pairs[0]], [p[1] for p in pairs[1]]
    from ..sets import HPolytope

    A = np.array([[float(a) for a in row] for row in spec.A])
    b_lo_hi = [constant_enclosure(v) for v in spec.b]
    P = HPolytope(A, [hi for _, hi in b_lo_hi])
    try:
        box = P.bounding_box_outer()
    except Exception as exc:  # noqa: BLE001 - any failure means no verified hull
        raise ReachError(f"{what}: no verified bounding box of the H-polytope ({exc})") from None
    return [float(v) for v in box.lower], [float(v) for v in box.upper]


def _lie_coefficients(F, states, order):
    """``c_1 = F``, ``c_{i+1} = (dc_i/dx) F`` for ``i < order + 1`` (flow of x' = F under constant u)."""
    coeffs = [F]
    for _ in range(order):
        coeffs.append(coeffs[-1].jacobian(states) * F)
    return coeffs


class CompiledPlant:
    """Interval evaluators of everything the reach layer evaluates, for one plant and backend.

    Attributes (float lists are outward enclosures of the exact data): ``n``, ``m``,
    ``U_lo/U_hi`` (and ``U_lo_inner/U_hi_inner``, rounded inward), ``E_lo/E_hi``, ``D_lo/D_hi`` (``None`` without ``D``), ``tau`` (Fraction),
    ``order`` (degree k of the Taylor polynomial in time; 0 for non-smooth plants), ``backend``; evaluators are
    properties compiled on first use (see the module docstring).
    """

    def __init__(self, plant, lin, backend="fast", order=None):
        if backend not in BACKENDS:
            raise IntervalError(f"unknown backend {backend!r}: expected one of {', '.join(BACKENDS)}")
        self.plant = plant
        self.lin = lin
        self.backend = backend
        self.states = tuple(lin.states)
        self.inputs = tuple(lin.inputs)
        self.n, self.m = len(self.states), len(self.inputs)
        self.t = sympy.Dummy("t", real=True)
        self.tau = Fraction(int(plant.tau.p), int(plant.tau.q))
        if not hasattr(plant.sets["U"], "lower"):
            from ..errors import PlantError
            raise PlantError(plant.source, "sets.U", "expected a box {lower, upper}: the inner input sets of the method "
                             "need U as a box, found an H-polytope")
        self.U_lo, self.U_hi = set_box(plant.sets["U"], "sets.U")
        self.U_lo_inner, self.U_hi_inner = set_box_inner(plant.sets["U"], "sets.U")
        self.E_lo, self.E_hi = set_box(plant.sets["E"], "sets.E")
        if hasattr(plant.sets["E"], "lower"):
            self.E_lo_inner, self.E_hi_inner = set_box_inner(plant.sets["E"], "sets.E")
        else:                              # an H-polytope E: only its centre is surely inside
            self.E_lo_inner, self.E_hi_inner = [0.0] * self.n, [0.0] * self.n
        if "D" in plant.sets:
            self.D_lo, self.D_hi = set_box(plant.sets["D"], "sets.D")
        else:
            self.D_lo = self.D_hi = None
        u = sympy.Matrix(self.inputs)
        self.F_expr = plant.f + plant.G * u
        smooth = not any(e.has(*_NON_SMOOTH) for e in list(self.F_expr))
        wanted = TAYLOR_ORDER if order is None else int(order)
        if wanted < 0:
            raise DimensionError(f"Taylor order: expected at least 0, found {wanted}")
        # a non-smooth field (abs, sign) has no Taylor series: order 0 (x(h) in S + h F(B))
        self.order = self._usable_order(wanted if smooth else 0)
        self.xu = self.states + self.inputs
        self.xut = self.xu + (self.t,)

    # ------------------------------------------------------------------ construction helpers
    def _usable_order(self, wanted):
        """The largest order <= wanted whose remainder coefficient compiles to a bounded tape."""
        from ..intervals import compile_tape
        coeffs = _lie_coefficients(self.F_expr, self.states, wanted)
        for k in range(wanted, -1, -1):
            try:
                tape = compile_tape(coeffs[k], self.states + self.inputs)
            except IntervalError:
                continue
            if len(tape) <= MAX_COEFFICIENT_OPS:
                self._coeffs = coeffs[:k + 1]
                return k
        raise ReachError(f"{self.plant.name}: the vector field F = f + G u cannot be compiled into an "
                         "interval evaluator")

    def _ev(self, expr, variables):
        return Evaluator(expr, variables, self.backend)

    # ------------------------------------------------------------------ evaluators
    @cached_property
    def F(self):
        return self._ev(self.F_expr, self.xu)

    @cached_property
    def dF_dx(self):
        return self._ev(self.F_expr.jacobian(self.states), self.xu)

    @cached_property
    def remainder_coefficient(self):
        """``c_{k+1}(x, u)``: with ``x`` over an a-priori enclosure it bounds the remainder."""
        return self._ev(self._coeffs[self.order], self.xu)

    def _taylor_sum(self, t):
        total = sympy.zeros(self.n, 1)
        for i in range(1, self.order + 1):
            total += t ** i / sympy.factorial(i) * self._coeffs[i - 1]
        return total

    @cached_property
    def taylor(self):
        """``P(x, u, t) = x + sum_{i<=k} t^i/i! c_i(x, u)`` over variables ``(x, u, t)``."""
        return self._ev(sympy.Matrix(self.states) + self._taylor_sum(self.t), self.xut)

    @cached_property
    def displacement(self):
        """``P(x, u, t) - x`` (without the ``x`` term, so no cancellation) over ``(x, u, t)``."""
        return self._ev(self._taylor_sum(self.t), self.xut)

    def taylor_at(self, h):
        """``P(x, u, h)`` for an exact step ``h`` (a Fraction), over ``(x, u)``; cached per h."""
        cache = self.__dict__.setdefault("_taylor_at", {})
        if h not in cache:
            hs = sympy.Rational(h.numerator, h.denominator)
            cache[h] = self._ev(sympy.Matrix(self.states) + self._taylor_sum(hs), self.xu)
        return cache[h]

    @cached_property
    def T(self):
        return self._ev(self.lin.T, self.states)

    @cached_property
    def T_inv(self):
        """The closed-form ``T^-1(z)`` over the z symbols (``None`` without a closed form)."""
        return None if self.lin.T_inv is None else self._ev(self.lin.T_inv, tuple(self.lin.z))

    @cached_property
    def M(self):
        return self._ev(self.lin.M, self.states)

    @cached_property
    def hessians(self):
        """The Hessians of ``T_1 .. T_n`` stacked, shape ``(n*n, n)``."""
        return self._ev(sympy.Matrix.vstack(*self.lin.hessians), self.states)

    @cached_property
    def b(self):
        return self._ev(self.lin.b, self.states)

    @cached_property
    def R(self):
        return self._ev(self.lin.R, self.states)

    @cached_property
    def q_expr(self):
        return self.lin.b + self.lin.R * sympy.Matrix(self.inputs)

    @cached_property
    def q(self):
        """``q(x, u) = b(x) + R(x) u`` (so that ``z' = A_c z + B_c q``), over ``(x, u)``."""
        return self._ev(self.q_expr, self.xu)

    @cached_property
    def dq_dx(self):
        return self._ev(self.q_expr.jacobian(self.states), self.xu)

    @cached_property
    def control_law(self):
        """``u(x, v) = R(x)^-1 (v - b(x))`` over ``(x, v)``."""
        return self._ev(self.lin.u, self.states + tuple(self.lin.v))

    @cached_property
    def law_gain(self):
        """``du/dv = R(x)^-1`` over ``x`` (the law is affine in v)."""
        return self._ev(self.lin.u.jacobian(list(self.lin.v)), self.states)

    @cached_property
    def law_offset(self):
        """``u(x, 0) = -R(x)^-1 b(x)`` over ``x``."""
        return self._ev(self.lin.u.subs({v: 0 for v in self.lin.v}), self.states)

    def siso_input_bounds(self):
        """SISO: evaluators of ``b + R u_min`` and ``b + R u_max`` with the exact ends of U."""
        cache = self.__dict__.get("_siso_bounds")
        if cache is None:
            spec = self.plant.sets["U"]
            if not hasattr(spec, "lower"):
                raise ReachError("sets.U: the SISO inner input box needs U as an interval (lower/upper)")
            b, R = self.lin.b[0], self.lin.R[0, 0]
            cache = (self._ev(b + R * spec.lower[0], self.states), self._ev(b + R * spec.upper[0], self.states))
            self.__dict__["_siso_bounds"] = cache
        return cache

    @cached_property
    def T_flow(self):
        """``e^{A_c t} T(x)`` over ``(x, t)``: the free part of the z-space solution."""
        return self._ev(self.exp_Ac(self.t) * self.lin.T, self.states + (self.t,))

    def exp_Ac(self, t):
        """``e^{A_c t}`` exactly (``A_c`` is nilpotent)."""
        n = self.n
        out = sympy.zeros(n, n)
        power = sympy.eye(n)
        k = 0
        while power != sympy.zeros(n, n):
            out += power * t ** k / sympy.factorial(k)
            power = power * self.lin.A_c
            k += 1
        return out

    def kernel_integral(self, h, a, b, with_inputs=True):
        """Exact ``int_a^b e^{A_c (h - s)} ds`` (times ``B_c`` when ``with_inputs``), as Fractions.

        ``e^{A_c t} = sum_k A_c^k t^k / k!`` (``A_c`` nilpotent), and
        ``int_a^b (h - s)^k / k! ds = ((h - a)^{k+1} - (h - b)^{k+1}) / (k+1)!``.  Every entry is
        non-negative (the chain's powers are 0/1 matrices and ``a <= b <= h``): this is what
        makes the componentwise bound of a time-varying integrand sound.
        """
        powers = self._ac_powers()
        n = self.n
        cols = self.m if with_inputs else n
        out = [[Fraction(0)] * cols for _ in range(n)]
        for k, (P, PB) in enumerate(powers):
            w = (Fraction(h - a) ** (k + 1) - Fraction(h - b) ** (k + 1)) / math.factorial(k + 1)
            M = PB if with_inputs else P
            for i in range(n):
                for j in range(cols):
                    if M[i][j]:
                        out[i][j] += M[i][j] * w
        return out

    def _ac_powers(self):
        """``[(A_c^k, A_c^k B_c)]`` for ``k = 0, 1, …`` until ``A_c^k = 0`` (exact Fractions)."""
        cache = self.__dict__.get("_powers")
        if cache is None:
            n = self.n
            Ac = [[Fraction(int(v.p), int(v.q)) for v in self.lin.A_c.row(i)] for i in range(n)]
            Bc = [[Fraction(int(v.p), int(v.q)) for v in self.lin.B_c.row(i)] for i in range(n)]
            P = [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]
            cache = []
            while any(any(row) for row in P):
                PB = [[sum(P[i][l] * Bc[l][j] for l in range(n)) for j in range(self.m)] for i in range(n)]
                cache.append((P, PB))
                P = [[sum(P[i][l] * Ac[l][j] for l in range(n)) for j in range(n)] for i in range(n)]
            self.__dict__["_powers"] = cache
        return cache

    def time_enclosure(self, h):
        """Float interval ``[h_lo, h_hi]`` around an exact time (Fraction)."""
        from ..intervals.rounding import fraction_enclosure
        return fraction_enclosure(h)


def compile_plant(plant, lin=None, backend="fast", order=None):
    """Compile a plant for the reach layer (see :class:`CompiledPlant`)."""
    if lin is None:
        from ..symbolic import linearize
        lin = linearize(plant)
    return CompiledPlant(plant, lin, backend=backend, order=order)


def taylor_coefficient_factor(h, k):
    """Outward enclosure of ``h^k / k!`` for an exact ``h`` (Fraction)."""
    from ..intervals.rounding import fraction_enclosure
    return fraction_enclosure(Fraction(h) ** k / math.factorial(k))

