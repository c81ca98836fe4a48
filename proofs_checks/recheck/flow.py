"""A first-order validated enclosure of the flow of ``x' = f(x) + G(x) u (+ d(t))`` with Arb balls.

Over a step of length ``h`` from the box ``B0``, with ``u`` anywhere in the box ``U`` (held or
not): if ``B0 + [0, h] · F(B, U) ⊆ B`` for a box ``B``, every solution starting in ``B0`` stays
in ``B`` on ``[0, h]`` (the Picard operator maps continuous functions with values in ``B`` into
themselves; R. E. Moore, *Interval Analysis*, 1966, ch. 10; N. S. Nedialkov, K. R. Jackson,
G. F. Corliss, Appl. Math. Comput. 105, 1999, sec. 3.1), and ``x(h) ∈ B0 + h · F(B, U)``.
The box at ``h`` is the intersection of that first-order box with Taylor's formula of order
``ORDER`` in centred form (:meth:`Flow._end`; the Taylor coefficients are Lie derivatives,
computed with SymPy).  The input, constant over a period, is carried as extra
states with ``u' = 0``, so that the centred form keeps its correlation with the state.  Cruder than the tool's validated Taylor steps, and
independent of them; a period is covered by ``substeps`` such steps, and a step whose a-priori
box cannot be found is undecided.

With an exogenous disturbance ``d(t) ∈ D`` (a box; any measurable signal) the field's enclosure
gains ``D`` in every Picard image, ``B0 + [0, h] · (F(B, U) + D) ⊆ B`` (the integral of a signal
with values in a box, over an interval of length h, lies in h times the box), and the box at ``h``
is the first-order one alone: Taylor's formula in t would need derivatives of ``d``.
"""

from fractions import Fraction

import sympy

from .balls import Undecided, compile_expr, compile_many, endpoints, evaluate, exact, interval

__all__ = ["Flow"]

INFLATION = Fraction(1, 8)     # a-priori box grown by this fraction of its width (plus a floor) per try
TRIES = 12
ORDER = 4                      # Taylor order of the step's end box
#: a raised order (:meth:`Flow.raised`) is formed only for a field whose Lie derivatives of the
#: flow's own order count at most this many operations: SymPy forms the next ones by
#: differentiating them unexpanded, in 1-8 s on the manipulator, the DC motor, the pendulum and
#: the coupled oscillators (at most 430 operations), in 135 s on the two-link arm (24861)
RAISE_OPS = 4000


def _each(fns):
    """The compiled expressions ``fns`` as one function of the balls (a list of values)."""
    return lambda balls: [f(balls) for f in fns]


def _values(fn, balls):
    """``fn(balls)``; raises :class:`Undecided` on a value that is not finite."""
    out = fn(balls)
    if not all(v.is_finite() for v in out):
        raise Undecided("an enclosure is not finite on this box")
    return out


def _hull(a, b):
    return [min(x, y) for x, y in zip(a[0], b[0])], [max(x, y) for x, y in zip(a[1], b[1])]


class Flow:
    """The vector field of ``y = (x, u)``, ``x' = f(x) + G(x) u``, ``u' = 0``, compiled for balls."""

    def __init__(self, plant, order=ORDER, D=None):
        xs, us = list(plant.states), list(plant.inputs)
        # the disturbance box, added to the state rows of every field enclosure (None: none)
        self.D = None if D is None else (list(D[0]) + [Fraction(0)] * len(us), list(D[1]) + [Fraction(0)] * len(us))
        field = sympy.Matrix(list(plant.f + plant.G * sympy.Matrix(us)) + [sympy.Integer(0)] * len(us))
        ys = xs + us
        self.n, self.N, self.ys, self.order = len(xs), len(ys), ys, order
        self.fns = [compile_expr(e, ys) for e in field]
        self.field_expr = field
        # Lie derivatives of the identity along the field: the Taylor coefficients of y(t), formed
        # up to the highest order asked for (a step may ask for more than ``order``)
        self.lie = [sympy.Matrix(ys)]
        self._lie_to(order)
        self._taylor, self._ops = {}, None

    def raised(self, step):
        """``order + step`` where a higher order can tighten the end box and its Lie derivatives
        are affordable (``RAISE_OPS``), else None (with a disturbance the end box is the
        first-order one alone)."""
        if self.D is not None or step <= 0:
            return None
        if self._ops is None:
            self._ops = sum(sympy.count_ops(e) for e in self.lie[self.order])
        return self.order + step if self._ops <= RAISE_OPS else None

    def _lie_to(self, order):
        while len(self.lie) <= order:
            self.lie.append(self.lie[-1].jacobian(self.ys) * self.field_expr)

    def _taylor_fns(self, h, order=None):
        """``P(y) = Σ_{k<p} h^k/k! L_k(y)``, its Jacobian, and ``h^p/p! L_p`` for one ``h`` and the
        order ``p`` (the flow's own by default), each compiled as one function of the balls of ``y``
        returning the list of values."""
        p = self.order if order is None else order
        if (h, p) not in self._taylor:
            self._lie_to(p)
            hs = sympy.Rational(h.numerator, h.denominator)
            P = sum((self.lie[k] * hs ** k / sympy.factorial(k) for k in range(p)),
                    sympy.zeros(self.N, 1))
            rem = self.lie[p] * hs ** p / sympy.factorial(p)
            if p == self.order:
                self._taylor[h, p] = (_each([compile_expr(e, self.ys) for e in P]),
                                      _each([compile_expr(e, self.ys) for e in P.jacobian(self.ys)]),
                                      _each([compile_expr(e, self.ys) for e in rem]))
            else:
                # a raised order: its Lie derivatives repeat their subexpressions many times over,
                # each evaluated once (SymPy's cse, :func:`~.balls.compile_many`)
                self._taylor[h, p] = (compile_many(list(P), self.ys), compile_many(list(P.jacobian(self.ys)), self.ys),
                                      compile_many(list(rem), self.ys))
        return self._taylor[h, p]

    @staticmethod
    def _balls(box):
        return [interval(a, b) for a, b in zip(*box)]

    def _inflate(self, B, Y0):
        """The next trial a-priori box: the states' ranges grown, the held inputs' kept as in
        ``Y0`` (they do not move: ``u' = 0``; grown, they would widen every first-order box)."""
        n = self.n
        grow = [(b - a) * INFLATION + Fraction(1, 2 ** 40) * (1 + abs(a) + abs(b)) for a, b in zip(*B)]
        return ([a - w for a, w in zip(B[0][:n], grow)] + list(Y0[0][n:]),
                [b + w for b, w in zip(B[1][:n], grow)] + list(Y0[1][n:]))

    def _field(self, B):
        """Exact bounds ``[(lo, hi), …]`` of the field over the box ``B`` of ``y``, the disturbance
        box included."""
        g = [endpoints(v) for v in evaluate(self.fns, self._balls(B))]
        if self.D is None:
            return g
        return [(a + dl, b + dh) for (a, b), dl, dh in zip(g, self.D[0], self.D[1])]

    def _end(self, Y0, h, B, order=None):
        """The box at ``h`` by Taylor's formula of order ``p`` (Lagrange remainder over the a-priori
        box ``B``), the polynomial part in centred form:
        ``y(h) ∈ P(c) + ∇P(Y0) (Y0 − c) + h^p/p! L_p(B)``, ``c`` the centre of ``Y0``."""
        N = self.N
        P, JP, rem = self._taylor_fns(h, order)
        c = [(a + b) / 2 for a, b in zip(*Y0)]
        Pc = _values(P, [exact(v) for v in c])
        Jb = _values(JP, self._balls(Y0))
        S = _values(rem, self._balls(B))
        dev = [interval(a - ci, b - ci) for a, b, ci in zip(Y0[0], Y0[1], c)]
        lo, hi = [], []
        for i in range(N):
            val = Pc[i] + S[i]
            for j in range(N):
                val = val + Jb[i * N + j] * dev[j]
            if not val.is_finite():
                raise Undecided("the step's Taylor enclosure is not finite")
            a, b = endpoints(val)
            lo.append(a)
            hi.append(b)
        return lo, hi

    def apriori(self, B0, U, tau):
        """A box of ``x`` containing every solution from ``B0`` under any constant input in ``U`` on
        ``[0, tau]`` (the Picard a-priori box of one step; no end box)."""
        Y0 = (list(B0[0]) + list(U[0]), list(B0[1]) + list(U[1]))
        h = Fraction(tau)

        def image(B):
            g = self._field(B)
            return ([a + min(Fraction(0), h * f[0]) for a, f in zip(Y0[0], g)],
                    [b + max(Fraction(0), h * f[1]) for b, f in zip(Y0[1], g)])
        B = image(Y0)
        for _ in range(TRIES):
            B = self._inflate(B, Y0)
            new = image(B)
            if all(B[0][i] <= new[0][i] and new[1][i] <= B[1][i] for i in range(self.N)):
                return new[0][:self.n], new[1][:self.n]
            B = new
        raise Undecided("no a-priori enclosure of the flow was found")

    def step(self, Y0, h, order=None):
        """``(enclosure on [0, h], box at h)`` as exact rational boxes of ``y``; raises Undecided.
        ``order``: the Taylor order of the end box (the flow's own by default)."""
        def image(B):
            g = self._field(B)
            return ([a + min(Fraction(0), h * f[0]) for a, f in zip(Y0[0], g)],
                    [b + max(Fraction(0), h * f[1]) for b, f in zip(Y0[1], g)]), g
        B, _ = image(Y0)
        for _ in range(TRIES):
            B = self._inflate(B, Y0)
            new, g = image(B)
            if all(B[0][i] <= new[0][i] and new[1][i] <= B[1][i] for i in range(self.N)):
                first = ([a + h * f[0] for a, f in zip(Y0[0], g)], [b + h * f[1] for b, f in zip(Y0[1], g)])
                if self.D is not None:
                    return new, first
                second = self._end(Y0, h, new, order)
                return new, ([max(a, b) for a, b in zip(first[0], second[0])],
                             [min(a, b) for a, b in zip(first[1], second[1])])
            B = new
        raise Undecided("no a-priori enclosure of the flow was found on a step")

    def period(self, B0, U, tau, substeps, order=None):
        """``(tube, end)``: boxes of ``x`` enclosing every solution from ``B0`` under any constant
        input in ``U`` on ``[0, tau]`` and at ``tau`` (``order``: the Taylor order of the steps'
        end boxes, the flow's own by default)."""
        h = Fraction(tau) / substeps
        Y = (list(B0[0]) + list(U[0]), list(B0[1]) + list(U[1]))
        tube = Y
        for _ in range(substeps):
            enc, Y = self.step(Y, h, order)
            tube = _hull(tube, enc)
        n = self.n
        return (tube[0][:n], tube[1][:n]), (Y[0][:n], Y[1][:n])
