"""Exact rational arithmetic for the set layer: the facets of a zonotope, exact support values,
and the rounding of exact values to floats.

Every float is a dyadic rational ``m / 2^k``.  A column of floats scaled by a power of two is a
vector of integers, and scaling a generator by a positive factor changes neither the zonotope's
facet directions nor (after undoing the scale) its support values, so the combinatorial
structure of a zonotope (rank, affine hull, facet normals) is computed here in integer
arithmetic, with no threshold at all: a rank is the exact rank of the float data.
"""

import itertools
import math
from fractions import Fraction

import numpy as np

from ..errors import SetError
from ..intervals.rounding import fraction_enclosure
from .tolerances import MAX_ZONOTOPE_FACETS

__all__ = ["dyadic", "int_det", "int_cross", "int_nullspace", "primitive", "ZonotopeStructure",
           "zonotope_structure", "fraction_down", "fraction_up", "fraction_bounds", "float_direction",
           "exact_dot", "fractions_of", "int_matrix"]


def fractions_of(v):
    """The exact values of a float array, as a list of Fractions."""
    return [Fraction(float(x)) for x in np.asarray(v, dtype=float).reshape(-1)]


def fraction_down(q):
    """Largest float ``<= q`` (q a Fraction, int or float)."""
    return fraction_enclosure(Fraction(q))[0]


def fraction_up(q):
    """Smallest float ``>= q``."""
    return fraction_enclosure(Fraction(q))[1]


def fraction_bounds(q):
    """``(largest float <= q, smallest float >= q)``."""
    return fraction_enclosure(Fraction(q))


def int_matrix(A):
    """``(M, e)`` with ``A = M / 2^e`` exactly: M a nested list of ints, e >= 0 (one exponent)."""
    A = np.asarray(A, dtype=float)
    ratios = [[float(v).as_integer_ratio() for v in row] for row in A]
    e = max((d.bit_length() - 1 for row in ratios for _, d in row), default=0)
    return [[num << (e - (d.bit_length() - 1)) for num, d in row] for row in ratios], e


def dyadic(v):
    """``(ints, shift)`` with ``v_j = ints_j / 2^shift`` exactly, for a float vector ``v``."""
    ratios = [float(x).as_integer_ratio() for x in np.asarray(v, dtype=float).reshape(-1)]
    shift = max((d.bit_length() - 1 for _, d in ratios), default=0)
    return [num << (shift - (d.bit_length() - 1)) for num, d in ratios], shift


def exact_dot(a, v):
    """``a . v`` exactly (a: ints or Fractions, v: floats) as a Fraction."""
    ints, shift = dyadic(v)
    if all(isinstance(x, int) for x in a):
        return Fraction(sum(x * y for x, y in zip(a, ints)), 1 << shift)
    return sum((Fraction(x) * y for x, y in zip(a, ints)), Fraction(0)) / (1 << shift)


def int_det(M):
    """Determinant of a square integer matrix (list of lists), fraction-free (Bareiss)."""
    k = len(M)
    if k == 0:
        return 1
    M = [list(row) for row in M]
    sign = 1
    prev = 1
    for i in range(k - 1):
        if M[i][i] == 0:
            swap = next((r for r in range(i + 1, k) if M[r][i] != 0), None)
            if swap is None:
                return 0
            M[i], M[swap] = M[swap], M[i]
            sign = -sign
        for r in range(i + 1, k):
            for c in range(i + 1, k):
                M[r][c] = (M[r][c] * M[i][i] - M[r][i] * M[i][c]) // prev
        prev = M[i][i]
    return sign * M[k - 1][k - 1]


def int_cross(vectors, n):
    """Generalized cross product of ``n - 1`` integer vectors of length ``n``: the vector of
    signed cofactors, orthogonal to each of them; zero exactly when they are dependent."""
    if n == 1:
        return (1,)
    if n == 2:
        (g,) = vectors
        return (g[1], -g[0])
    if n == 3:
        u, v = vectors
        return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    out = []
    for i in range(n):
        minor = [[vec[r] for vec in vectors] for r in range(n) if r != i]
        out.append((-1) ** i * int_det(minor))
    return tuple(out)


def primitive(v):
    """``v / gcd(v)`` as a tuple of ints (``v`` an integer vector, not zero)."""
    g = 0
    for x in v:
        g = math.gcd(g, x)
    return tuple(x // g for x in v)


def int_nullspace(rows, n):
    """Integer basis of ``{x : r . x = 0 for every row r}`` (rows: integer vectors of length n),
    by exact Gauss-Jordan elimination."""
    M = [[Fraction(x) for x in r] for r in rows]
    pivots = []
    row = 0
    for col in range(n):
        piv = next((r for r in range(row, len(M)) if M[r][col] != 0), None)
        if piv is None:
            continue
        M[row], M[piv] = M[piv], M[row]
        p = M[row][col]
        M[row] = [x / p for x in M[row]]
        for r in range(len(M)):
            if r != row and M[r][col] != 0:
                f = M[r][col]
                M[r] = [x - f * y for x, y in zip(M[r], M[row])]
        pivots.append(col)
        row += 1
        if row == len(M):
            break
    basis = []
    for free in (c for c in range(n) if c not in pivots):
        x = [Fraction(0)] * n
        x[free] = Fraction(1)
        for i, pc in enumerate(pivots):
            x[pc] = -M[i][free]
        lcm = 1
        for v in x:
            lcm = lcm * v.denominator // math.gcd(lcm, v.denominator)
        basis.append(primitive([int(v * lcm) for v in x]))
    return basis


class ZonotopeStructure:
    """Exact combinatorial structure of the zonotope ``{c + G xi : |xi| <= 1}``.

    * ``rank``: the exact rank of ``G``;
    * ``null``: an integer basis of the directions orthogonal to every generator (the zonotope
      lies in the hyperplanes ``nu . x = nu . c``);
    * ``normals``: integer facet-normal candidates (both signs): the zonotope is exactly
      ``{x : nu . x = nu . c for nu in null, a . x <= h(a) for a in normals}``.

    Algorithm: a facet of a zonotope (relative to its affine hull) is parallel to ``rank - 1``
    independent generators, so its normal inside the hull is the generalized cross product of
    those generators and of the ``null`` vectors (n - 1 vectors in all); every nonzero cross
    product of ``rank - 1`` generator directions with ``null`` is a supporting direction.
    Generators are first scaled to integer vectors and parallel ones merged (their directions
    coincide exactly), so the enumeration is over distinct directions.  Exact integer
    arithmetic: no rank threshold.
    """

    def __init__(self, generators):
        G = np.asarray(generators, dtype=float)
        self.n = n = G.shape[0]
        directions = {}
        for k in range(G.shape[1]):
            ints, _ = dyadic(G[:, k])
            if any(ints):
                d = primitive(ints)
                first = next(x for x in d if x != 0)
                directions[d if first > 0 else tuple(-x for x in d)] = None
        self.directions = list(directions)
        self.null = int_nullspace(self.directions, n) if self.directions else [
            tuple(int(i == j) for j in range(n)) for i in range(n)]
        self.rank = n - len(self.null)
        count = math.comb(len(self.directions), self.rank - 1) if self.rank >= 1 else 0
        if count > MAX_ZONOTOPE_FACETS:
            raise SetError(f"zonotope with {len(self.directions)} generator directions in dimension {n}: "
                           f"{count} candidate facets, expected at most {MAX_ZONOTOPE_FACETS} "
                           "(reduce its order first)")
        normals = {}
        if self.rank >= 1:
            for subset in itertools.combinations(self.directions, self.rank - 1):
                a = int_cross(list(subset) + self.null, n)
                if any(a):
                    a = primitive(a)
                    normals[a] = None
                    normals[tuple(-x for x in a)] = None
        self.normals = list(normals)


def zonotope_structure(generators):
    return ZonotopeStructure(generators)


def float_direction(a):
    """A float approximation ``af`` of the integer direction ``a`` scaled by ``2^-e`` (``e`` so that
    ``max |af| ~ 1``), and the exact scaled direction as Fractions: ``(af, exact)``.  Scaling by a
    power of two keeps ``exact`` dyadic."""
    m = max(abs(x) for x in a)
    e = m.bit_length()
    exact = [Fraction(x, 1 << e) for x in a]
    af = np.array([float(q) for q in exact])
    return af, exact
