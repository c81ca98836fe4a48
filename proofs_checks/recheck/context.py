"""What every claim check shares: the outcomes, the budgets, the :class:`Context` (the
certificate, the plant and the re-derivation) and small exact helpers on boxes of rationals."""

from fractions import Fraction

import sympy

from .balls import as_expr, constant_bounds, exact, interval
from .linear import box_support, vec

__all__ = ["CONFIRMED", "REFUTED", "NOT", "BUDGET", "flow_of", "SUBSTEPS", "REACH_SUBSTEPS", "REACH_BUDGET", "IMAGE_SUBSTEPS",
           "IMAGE_CELLS", "WIDEN", "W_BUDGET", "Context", "box_hull", "box_add", "box_inside", "intersect", "balls_of", "within",
           "axes_of", "linear_range", "fmt", "pieces_text"]

CONFIRMED, REFUTED, NOT = "confirmed", "refuted", "not confirmed"
BUDGET = 4096
SUBSTEPS = 8
REACH_SUBSTEPS = 1
REACH_BUDGET = 1024
IMAGE_SUBSTEPS = 8
WIDEN = 4                   # the preimage of a Z that leaves X is enclosed in X widened this much
IMAGE_CELLS = 2
W_BUDGET = 4096



class Context:
    """The certificate, the plant, the re-derivation and the boxes the claims are stated on."""

    def __init__(self, cert, plant, der):
        self.cert, self.plant, self.der = cert, plant, der
        self.sets = cert["sets"]
        self.ctrl = cert["controller"]
        # the settings the plant file fixes are read from it (given_sets checks that the
        # certificate states the same): the period, the scheme, the constraint semantics
        self.scheme = plant.scheme
        self.tau = Fraction(str(plant.tau))
        self.constraints = plant.constraints
        self.n = len(plant.states)
        self.cache = {}

    def box(self, name, source=None):
        s = (source or self.sets).get(name)
        if not isinstance(s, dict) or "lower" not in s:
            return None
        return vec(s["lower"]), vec(s["upper"])

    def given(self, name, inner):
        """The plant file's box ``name`` as exact rationals, rounded inward (``inner``) or outward;
        None if the file gives no box (an H-polytope, or W = "auto")."""
        spec = self.plant.sets.get(name)
        if spec is None or not hasattr(spec, "lower"):
            return None
        lo = [constant_bounds(v)[1 if inner else 0] for v in spec.lower]
        hi = [constant_bounds(v)[0 if inner else 1] for v in spec.upper]
        return lo, hi


def flow_of(ctx):
    """The :class:`~.flow.Flow` of the plant with its disturbance box D (rounded outward), or
    None for a D that is not a box (not re-checked yet)."""
    from .flow import Flow
    if ctx.plant.sets.get("D") is None:
        return Flow(ctx.plant)
    D = ctx.given("D", False)
    return None if D is None else Flow(ctx.plant, D=D)


def box_hull(*boxes):
    boxes = [b for b in boxes if b is not None]
    return ([min(b[0][i] for b in boxes) for i in range(len(boxes[0][0]))],
            [max(b[1][i] for b in boxes) for i in range(len(boxes[0][0]))])


def box_add(a, b):
    return [x + y for x, y in zip(a[0], b[0])], [x + y for x, y in zip(a[1], b[1])]


def box_inside(inner, outer):
    return all(o0 <= i0 and i1 <= o1 for i0, i1, o0, o1 in zip(inner[0], inner[1], outer[0], outer[1]))


def balls_of(lo, hi):
    return [interval(a, b) for a, b in zip(lo, hi)]


def within(ball, lo, hi):
    return bool(ball >= exact(lo)) and bool(ball <= exact(hi))


def axes_of(expr, symbols):
    """Indices of the symbols an expression contains (the only coordinates worth cutting)."""
    free = as_expr(expr).free_symbols
    return [i for i, x in enumerate(symbols) if x in free]


def linear_range(expr, symbols, lo, hi):
    """The exact range of an affine expression with rational coefficients over a box, else None
    (a ball of a box touching its face exceeds it by the ball's radius rounding; an affine
    component — often a coordinate itself — is decided exactly instead)."""
    expr = as_expr(expr)
    try:
        poly = sympy.Poly(expr, *symbols)
    except sympy.PolynomialError:
        return None
    if poly.total_degree() > 1 or not all(c.is_Rational for c in poly.coeffs()):
        return None
    const = Fraction(int(sympy.Rational(poly.coeff_monomial(1)).p), int(sympy.Rational(poly.coeff_monomial(1)).q))
    coef = []
    for x in symbols:
        r = sympy.Rational(expr.coeff(x)) if x in expr.free_symbols else sympy.Integer(0)
        coef.append(Fraction(int(r.p), int(r.q)))
    up = const + box_support(coef, lo, hi)
    down = const - box_support([-c for c in coef], lo, hi)
    return down, up


def fmt(q):
    return f"{float(q):.4g}"


def pieces_text(k):
    return f"{k} piece{'s' if k != 1 else ''}"




def intersect(a, b):
    lo = [max(x, y) for x, y in zip(a[0], b[0])]
    hi = [min(x, y) for x, y in zip(a[1], b[1])]
    return None if any(x > y for x, y in zip(lo, hi)) else (lo, hi)

