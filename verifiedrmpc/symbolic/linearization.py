"""Input-output feedback linearization of ``x' = f(x) + G(x) u``, ``y = h(x)``.

Lie derivatives, vector relative degree, ``T``, ``M = dT/dx``, the Hessians of each ``T_i``,
``b(x) = L_f^rho h`` (the paper's alpha), the decoupling matrix ``R(x)`` (the paper's beta),
``u(x, v) = R(x)^-1 (v - b(x))``, a closed-form ``T^-1`` where the triangular structure allows,
and the exact zero-order-hold matrices ``A = e^{A_c tau}``, ``B = int_0^tau e^{A_c s} ds B_c``.

References
----------
A. Isidori, *Nonlinear Control Systems*, 3rd ed., Springer 1995, sections 4.1 and 5.1
(relative degree, normal form, decoupling matrix).
"""

import random
from dataclasses import dataclass

import mpmath
import sympy

from ..errors import LinearizationError
from .numeric import point_value

__all__ = [
    "Linearization",
    "lie_derivative",
    "is_identically_zero",
    "relative_degree",
    "brunovsky_matrices",
    "discretize_brunovsky",
    "closed_form_inverse",
    "quadratic_inverses",
    "invert_for",
    "BranchCondition",
    "region_samples",
    "linearize",
]


def lie_derivative(expr, field, states):
    """``L_field expr = (d expr / dx) . field`` for a scalar ``expr`` and a column ``field``."""
    return sum((sympy.diff(expr, s) * field[i] for i, s in enumerate(states)), sympy.Integer(0))


#: Expressions up to this many operations are simplified; larger ones are kept as they are
#: (``simplify`` can take unbounded time on large expressions).
SIMPLIFY_LIMIT = 60
#: The quadratic formula is used for T^-1 only on quadratics of at most this many operations.
SOLVE_LIMIT = 40
#: A derived expression with more operations than this is refused (expression swell).
MAX_DERIVED_OPS = 20000


#: ... and at most this deep (nested functions make trigsimp slow even on few operations).
SIMPLIFY_DEPTH = 10


def expression_depth(expr):
    """Height of the expression tree (a symbol or number has depth 0)."""
    depth, stack = 0, [(expr, 0)]
    while stack:
        e, d = stack.pop()
        depth = max(depth, d)
        stack.extend((a, d + 1) for a in e.args)
    return depth


def simplify_bounded(expr):
    """``sympy.simplify`` for small, shallow expressions; others are returned unchanged.

    Simplification only shortens the derived expressions; nothing depends on it for
    correctness, and ``simplify`` can take unbounded time on large or deeply nested input.
    """
    if sympy.count_ops(expr) > SIMPLIFY_LIMIT or expression_depth(expr) > SIMPLIFY_DEPTH:
        return expr
    return sympy.simplify(expr)


def _check_size(expr, what):
    ops = sympy.count_ops(expr)
    if ops > MAX_DERIVED_OPS:
        raise LinearizationError(f"{what} has {ops} operations (at most {MAX_DERIVED_OPS}): the symbolic "
                                 "derivation swells; simplify the plant's expressions")
    return expr


def is_identically_zero(expr, symbols, samples=6, seed=0):
    """Decide ``expr == 0`` as a function: ``True``, ``False``, or raise if undecidable.

    ``True`` only when SymPy simplifies it to 0; ``False`` when it is clearly non-zero (30-digit
    value above 1e-15) at one of a few seeded random rational points.
    """
    if expr == 0:
        return True
    rng = random.Random(seed)
    for _ in range(samples):
        point = {s: sympy.Rational(rng.randint(-900, 900), 1000) for s in symbols}
        try:
            value = point_value(expr, point)
        except (TypeError, ValueError, ZeroDivisionError):
            continue
        if mpmath.isfinite(value) and abs(value) > 1e-15:
            return False
    if sympy.count_ops(expr) <= SIMPLIFY_LIMIT and sympy.simplify(expr) == 0:
        return True
    raise LinearizationError(f"cannot decide whether {expr} is identically zero")


@dataclass(frozen=True)
class Linearization:
    """The SymPy results of :func:`linearize`.

    ``T`` (``z = T(x)``), ``M = dT/dx``, ``hessians`` (one per component of ``T``), ``b`` and
    ``R`` (``y^(rho) = b(x) + R(x) u``), ``u`` (``u(x, v) = R^-1 (v - b)`` in the symbols
    ``v``), ``T_inv`` (closed form in the symbols ``z``, or ``None``), ``A_c``, ``B_c`` (the
    Brunovsky form) and the exact zero-order-hold ``A``, ``B`` for the period ``tau``.
    ``T_inv_conditions`` are the :class:`BranchCondition` under which ``T_inv(T(x)) = x``
    (empty when ``T_inv`` is ``None`` or when every step holds on the whole real line).
    """

    states: tuple
    inputs: tuple
    v: tuple
    relative_degree: tuple
    T: sympy.Matrix
    M: sympy.Matrix
    hessians: tuple
    b: sympy.Matrix
    R: sympy.Matrix
    u: sympy.Matrix
    T_inv: object
    z: tuple
    A_c: sympy.Matrix
    B_c: sympy.Matrix
    A: sympy.Matrix
    B: sympy.Matrix
    tau: sympy.Rational
    T_inv_conditions: tuple = ()

    @property
    def n(self):
        return len(self.states)

    @property
    def m(self):
        return len(self.inputs)


def relative_degree(f, G, h, states):
    """Vector relative degree ``rho_i`` = least ``r`` with ``L_G L_f^{r-1} h_i != 0``.

    Returns ``(rho, chains, R_rows)``: ``chains[i] = [h_i, L_f h_i, ..., L_f^{rho_i} h_i]`` and
    ``R_rows[i] = L_G L_f^{rho_i - 1} h_i`` (a list of ``m`` expressions).
    """
    n = len(states)
    m = G.shape[1]
    rho, chains, rows = [], [], []
    for i in range(h.shape[0]):
        hi = sympy.expand(h[i])
        if not (hi.free_symbols & set(states)):
            raise LinearizationError(f"output {i + 1} (y{i + 1} = {h[i]}) does not depend on the state")
        chain = [hi]
        found = None
        for r in range(1, n + 1):
            row = [simplify_bounded(lie_derivative(chain[-1], G[:, j], states)) for j in range(m)]
            next_link = _check_size(simplify_bounded(lie_derivative(chain[-1], f, states)),
                                    f"L_f^{r} h_{i + 1}")
            chain.append(next_link)
            if not all(is_identically_zero(e, states) for e in row):
                found = r
                rows.append(row)
                break
        if found is None:
            raise LinearizationError(
                f"output {i + 1} (y{i + 1} = {h[i]}) has no relative degree: L_G L_f^r h is zero for r < {n}")
        rho.append(found)
        chains.append(chain)
    total = sum(rho)
    if total < n:
        raise LinearizationError(
            f"relative degrees {tuple(rho)} sum to {total} < n = {n}: the plant has zero dynamics "
            "and is not feedback linearizable by this output (choose another output)")
    if total > n:
        raise LinearizationError(f"relative degrees {tuple(rho)} sum to {total} > n = {n}")
    return tuple(rho), chains, rows


def brunovsky_matrices(rho):
    """``A_c``, ``B_c`` of the Brunovsky form ``z' = A_c z + B_c v``: one integrator chain per output."""
    n, m = sum(rho), len(rho)
    A_c = sympy.zeros(n, n)
    B_c = sympy.zeros(n, m)
    start = 0
    for i, r in enumerate(rho):
        for k in range(r - 1):
            A_c[start + k, start + k + 1] = 1
        B_c[start + r - 1, i] = 1
        start += r
    return A_c, B_c


def discretize_brunovsky(A_c, B_c, tau):
    """Exact zero-order hold: ``A = sum_k (A_c tau)^k / k!``, ``B = sum_k A_c^k tau^{k+1}/(k+1)! B_c``.

    ``A_c`` is nilpotent (``A_c^n = 0``), so both series are finite and the results exact.
    """
    n = A_c.shape[0]
    A = sympy.zeros(n, n)
    S = sympy.zeros(n, n)
    power = sympy.eye(n)
    k = 0
    while power != sympy.zeros(n, n):
        A += power * tau ** k / sympy.factorial(k)
        S += power * tau ** (k + 1) / sympy.factorial(k + 1)
        power = power * A_c
        k += 1
    return A, S * B_c


_INVERSES = {
    sympy.sin: sympy.asin, sympy.asin: sympy.sin, sympy.cos: sympy.acos, sympy.acos: sympy.cos,
    sympy.tan: sympy.atan, sympy.atan: sympy.tan, sympy.exp: sympy.log, sympy.log: sympy.exp,
    sympy.sinh: sympy.asinh, sympy.tanh: sympy.atanh,
}

_HALF_PI = sympy.pi / 2
#: For each peeled function f, where its argument y must lie for ``f^-1(f(y)) = y`` (kind,
#: lower, upper), or ``None`` when the identity holds for every real y in f's domain.
_BRANCHES = {
    sympy.sin: ("closed", -_HALF_PI, _HALF_PI, "asin(sin(y)) = y"),
    sympy.cos: ("closed", sympy.Integer(0), sympy.pi, "acos(cos(y)) = y"),
    sympy.tan: ("open", -_HALF_PI, _HALF_PI, "atan(tan(y)) = y"),
    sympy.asin: ("closed", sympy.Integer(-1), sympy.Integer(1), "sin(asin(y)) = y"),
    sympy.acos: ("closed", sympy.Integer(-1), sympy.Integer(1), "cos(acos(y)) = y"),
    sympy.log: ("open", sympy.Integer(0), sympy.oo, "exp(log(y)) = y"),
    sympy.atan: None, sympy.exp: None, sympy.sinh: None, sympy.tanh: None,
}


@dataclass(frozen=True)
class BranchCondition:
    """A condition under which one peeled step of the closed-form ``T^-1`` undoes its operation.

    ``T^-1(T(x)) = x`` holds at every point ``x`` where all the conditions of a
    :class:`Linearization` hold (see :func:`invert_for`).

    Attributes
    ----------
    expression : sympy.Expr
        A sub-expression of ``T`` in the states.
    kind : {"closed", "open", "nonzero"}
        ``lower <= expression <= upper``, ``lower < expression < upper``, or ``expression != 0``
        (``lower``, ``upper`` unused).
    lower, upper : sympy.Expr
        Exact bounds (``-oo``/``oo`` for none).
    step : str
        The identity the condition makes true, e.g. ``"asin(sin(y)) = y"``.
    """

    expression: sympy.Expr
    kind: str
    lower: sympy.Expr = -sympy.oo
    upper: sympy.Expr = sympy.oo
    step: str = ""

    def allowed_text(self):
        """The allowed set as text: ``[-pi/2, pi/2]``, ``(0, oo)``, ``!= 0``."""
        if self.kind == "nonzero":
            return "!= 0"
        left, right = ("[", "]") if self.kind == "closed" else ("(", ")")
        if self.kind == "closed" and self.upper == sympy.oo:
            right = ")"
        return f"{left}{self.lower}, {self.upper}{right}"

    def __str__(self):
        where = f"{self.expression} != 0" if self.kind == "nonzero" else f"{self.expression} in {self.allowed_text()}"
        return f"{where} ({self.step})" if self.step else where


def _condition(conditions, expression, kind, lower=-sympy.oo, upper=sympy.oo, step=""):
    if conditions is None:
        return
    if kind == "nonzero" and expression.is_number and expression.is_zero is False:
        return
    item = BranchCondition(expression, kind, lower, upper, step)
    if item not in conditions:
        conditions.append(item)


def invert_for(expr, var, target, conditions=None):
    """Solve ``expr = target`` for ``var`` by peeling operations, or ``None``.

    Works when ``var`` occurs in exactly one branch at every level of ``expr``: sums and
    products with terms free of ``var``, odd integer powers, square roots, reciprocals, and the
    elementary functions with a principal inverse (``sin -> asin``, ``exp -> log``, ...); even
    powers are not inverted.  The principal branch is returned.  Bounded time: one pass down
    the expression.  (``sympy.solve`` can run for minutes on such equations.)

    When ``conditions`` is a list, one :class:`BranchCondition` is appended for each peeled step
    that undoes its operation only on part of the real line: for ``expr = f(y)`` with ``y`` the
    sub-expression containing ``var``, ``f^-1(f(y)) = y`` needs ``y`` in ``[-pi/2, pi/2]``
    (``sin``), ``[0, pi]`` (``cos``), ``(-pi/2, pi/2)`` (``tan``), ``[-1, 1]`` (``asin``,
    ``acos``), ``(0, oo)`` (``log``), ``[0, oo)`` (``sqrt``, undone by squaring), ``y != 0``
    (reciprocal, negative odd power), and a product ``c * y`` needs ``c != 0``.  The other
    steps (sums, odd positive powers, ``exp``, ``atan``, ``sinh``, ``tanh``) hold for every real
    ``y``.  At a point where every condition holds, substituting ``target = expr`` into the
    result gives back ``var``: each peeled step then returns exactly the sub-expression it
    peeled (induction from the outside in).  Symbols of ``expr`` other than ``var`` are
    treated as known values.
    """
    while expr != var:
        if expr.is_Add or expr.is_Mul:
            inside = [a for a in expr.args if a.has(var)]
            if len(inside) != 1:
                return None
            rest = expr.func(*[a for a in expr.args if not a.has(var)])
            if expr.is_Mul:
                _condition(conditions, rest, "nonzero", step="(c*y)/c = y")
            target = target - rest if expr.is_Add else target / rest
            expr = inside[0]
        elif expr.is_Pow:
            base, e = expr.args
            if e.has(var) or not e.is_Rational:
                return None
            if e.is_Integer and int(e) % 2 == 1:
                if int(e) < 0:
                    _condition(conditions, base, "nonzero", step=f"y = (y**{e})**(1/{e})")
                target = sympy.real_root(target, int(e)) if int(e) > 0 else sympy.real_root(1 / target, -int(e))
            elif e == sympy.Rational(1, 2):
                _condition(conditions, base, "closed", sympy.Integer(0), sympy.oo, "sqrt(y)**2 = y")
                target = target ** 2
            else:
                return None
            expr = base
        elif expr.func in _INVERSES and len(expr.args) == 1:
            branch = _BRANCHES[expr.func]
            if branch is not None:
                kind, lower, upper, step = branch
                _condition(conditions, expr.args[0], kind, lower, upper, step)
            target = _INVERSES[expr.func](target)
            expr = expr.args[0]
        else:
            return None
    return target


def quadratic_inverses(expr, var, target):
    """Both roots of ``expr = target`` for ``expr`` of degree 2 in ``var``, with their conditions.

    With ``expr = a var**2 + b var + c`` (``a, b, c`` free of ``var``), the roots are
    ``(-b + s sqrt(b**2 - 4 a (c - target))) / (2 a)`` for ``s = +1, -1``.  At
    ``target = expr`` the square root is ``|2 a var + b|``, so root ``s`` gives back ``var``
    exactly where ``s (2 a var + b) >= 0`` (and ``a != 0``).  Returns a list of
    ``(root, [BranchCondition, ...])``.
    """
    a, b, c = sympy.Poly(expr, var).all_coeffs()
    disc = sympy.sqrt(b ** 2 - 4 * a * (c - target))
    out = []
    for s in (1, -1):
        conditions = []
        _condition(conditions, a, "nonzero", step="a != 0 of a x**2 + b x + c")
        _condition(conditions, s * (2 * a * var + b), "closed", sympy.Integer(0), sympy.oo,
                   f"sqrt((2 a x + b)**2) = {'' if s > 0 else '-'}(2 a x + b)")
        out.append(((-b + s * disc) / (2 * a), conditions))
    return out


def closed_form_inverse(T, states, z, samples, conditions=None):
    """Closed-form ``T^-1`` by solving the triangular structure one unknown at a time.

    Repeatedly picks a component of ``T(x) = z`` that depends on exactly one unsolved state,
    solves it by :func:`invert_for` (or, for a polynomial of degree 2 in the unknown, by
    :func:`quadratic_inverses`), and keeps a real branch that round-trips,
    ``x_var = T^-1(T(x))_var``, at every point of ``samples`` (exact points of the region of
    use, e.g. from :func:`region_samples`).  Sampling only *chooses* the branch; it proves
    nothing.  Returns a column Matrix in ``z``, or ``None`` when the structure is not
    triangular, a component cannot be solved, or no branch round-trips; later layers then
    enclose ``T^-1`` numerically.

    When ``conditions`` is a list, the :class:`BranchCondition` of every step of the chosen
    branches is appended to it, in the states: each component is peeled with the states solved
    before it kept as symbols, so at a point where all conditions hold every step recovers its
    state exactly (by induction over the solving order) and ``T^-1(T(x)) = x``.  The
    verification on a box is :func:`verifiedrmpc.reach.regularity.inverse_branch_check`.
    """
    solution = {}
    found = []
    remaining = list(range(len(states)))
    z_values = [[point_value(T[i], dict(zip(states, p))) for i in range(len(states))] for p in samples]
    while remaining:
        progress = False
        for idx in list(remaining):
            deps = [s for s in states if s not in solution and T[idx].has(s)]
            if len(deps) != 1:
                continue
            var = deps[0]
            candidates = []
            steps = []
            peeled = invert_for(T[idx], var, z[idx], steps)
            if peeled is not None:
                candidates.append((peeled, steps))
            elif (T[idx].is_polynomial(var) and sympy.degree(T[idx], var) == 2
                  and sympy.count_ops(T[idx]) <= SOLVE_LIMIT):
                candidates = quadratic_inverses(T[idx], var, z[idx])
            chosen = None
            for cand, cand_conditions in candidates:
                cand = cand.subs(solution)
                if cand.has(sympy.I) or cand.free_symbols - set(z):
                    continue
                if all(_round_trips(cand, z, zv, p[states.index(var)]) for zv, p in zip(z_values, samples)):
                    chosen = (cand, cand_conditions)
                    break
            if chosen is None:
                return None
            solution[var] = chosen[0]
            found.extend(c for c in chosen[1] if c not in found)
            remaining.remove(idx)
            progress = True
        if not progress:
            return None
    if conditions is not None:
        conditions.extend(found)
    return sympy.Matrix([_simplify_real(solution[s]) for s in states])


def _simplify_real(expr):
    """:func:`simplify_bounded`, unless it introduces a ``Piecewise`` (SymPy rewrites the real cube
    root ``sign(z)*Abs(z)**(1/3)`` as one with a complex intermediate ``z**(2/3)``)."""
    out = simplify_bounded(expr)
    return expr if out.has(sympy.Piecewise) and not expr.has(sympy.Piecewise) else out


def _round_trips(candidate, z, z_value, x_value):
    try:
        value = complex(point_value(candidate, dict(zip(z, z_value))))
    except (TypeError, ValueError, ZeroDivisionError):
        return False
    return abs(value.imag) < 1e-20 and abs(value.real - float(x_value)) < 1e-15 * (1 + abs(float(x_value)))


def region_samples(plant, count=5, seed=1):
    """Seeded exact points of the plant's X: the first is the centre (the origin for an H-polytope).

    A box gives its centre and ``count`` points at coordinates ``lower + t (upper - lower)`` with
    ``t`` drawn from ``{0.1, 0.101, ..., 0.9}``.  An H-polytope gives the origin (which it
    contains, as the loader checks) and those of ``count`` perturbations of it, each coordinate
    in ``[-0.01, 0.01]``, that satisfy its inequalities exactly; there may be fewer than
    ``count + 1`` points.  For decisions that sampling may make (choosing a branch, a witness
    of a difference), never for proofs.
    """
    spec = plant.sets["X"]
    rng = random.Random(seed)
    if hasattr(spec, "lower"):
        lo, hi = spec.lower, spec.upper
        pts = [tuple((l + h) / 2 for l, h in zip(lo, hi))]
        for _ in range(count):
            pts.append(tuple(l + (h - l) * sympy.Rational(rng.randint(100, 900), 1000) for l, h in zip(lo, hi)))
        return pts
    pts = [tuple(sympy.Integer(0) for _ in range(plant.n))]
    for _ in range(count):
        p = tuple(sympy.Rational(rng.randint(-10, 10), 1000) for _ in range(plant.n))
        if all(_exactly_le(sum((a * c for a, c in zip(row, p)), sympy.Integer(0)), b) for row, b in zip(spec.A, spec.b)):
            pts.append(p)
    return pts


def _exactly_le(lhs, rhs):
    try:
        return bool(sympy.Le(lhs, rhs))
    except TypeError:          # undecidable comparison: treat the point as outside
        return False


def linearize(plant):
    """Feedback linearize a :class:`~verifiedrmpc.plant.Plant`.

    Vector relative degree, ``T``, ``M``, the Hessians, ``b``, ``R``, ``u(x, v)``, a closed-form
    ``T^-1`` with its branch conditions where the triangular structure allows, and the exact
    ``A``, ``B`` (Isidori 1995, sections 4.1 and 5.1).

    Returns
    -------
    Linearization

    Raises
    ------
    LinearizationError
        Zero dynamics (relative degrees summing to less than ``n``), a decoupling matrix that is
        identically singular, or an output that does not depend on the state; the message
        starts with the plant's file (``plant.source``).
    """
    try:
        return _linearize(plant)
    except LinearizationError as exc:
        if exc.source is not None:
            raise
        raise LinearizationError(exc.reason, source=plant.source or plant.name) from None


def _linearize(plant):
    states = tuple(plant.states)
    f, G, h = plant.f, plant.G, plant.h
    n, m = len(states), G.shape[1]
    rho, chains, rows = relative_degree(f, G, h, states)
    T = sympy.Matrix([chains[i][k] for i in range(m) for k in range(rho[i])])
    b = sympy.Matrix([chains[i][rho[i]] for i in range(m)])
    R = sympy.Matrix(rows)
    det = simplify_bounded(R.det())
    if is_identically_zero(det, states):
        raise LinearizationError(f"the decoupling matrix R(x) = {R.tolist()} is identically singular")
    taken = {s.name for s in states} | {u.name for u in plant.inputs}
    v = tuple(sympy.Symbol(_fresh(f"v{i + 1}", taken), real=True) for i in range(m))
    z = tuple(sympy.Symbol(_fresh(f"z{i + 1}", taken), real=True) for i in range(n))
    vv = sympy.Matrix(v)
    if m == 1:
        u = sympy.Matrix([simplify_bounded((vv[0] - b[0]) / R[0, 0])])
    else:
        u = (R.adjugate() * (vv - b) / det).applyfunc(simplify_bounded)
    M = T.jacobian(states)
    hessians = tuple(sympy.hessian(T[i], states) for i in range(n))
    A_c, B_c = brunovsky_matrices(rho)
    A, B = discretize_brunovsky(A_c, B_c, plant.tau)
    conditions = []
    T_inv = closed_form_inverse(T, states, z, region_samples(plant), conditions)
    return Linearization(states=states, inputs=tuple(plant.inputs), v=v, relative_degree=rho,
                         T=T, M=M, hessians=hessians, b=b, R=R, u=u, T_inv=T_inv, z=z,
                         A_c=A_c, B_c=B_c, A=A, B=B, tau=plant.tau,
                         T_inv_conditions=tuple(conditions) if T_inv is not None else ())


def _fresh(name, taken):
    while name in taken:
        name = name + "_"
    taken.add(name)
    return name
