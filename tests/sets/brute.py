"""Brute-force references for the set tests: random polytopes, vertices by enumerating all
n-subsets of constraints (independent of qhull), exact rational variants."""

import itertools
from fractions import Fraction

import numpy as np

from verifiedrmpc.sets import HPolytope


def random_polytope(rng, n, m=None):
    """A random bounded full-dimensional H-polytope around the origin (m random facets + a box)."""
    m = m or int(rng.integers(n + 2, 3 * n + 4))
    N = rng.normal(size=(m, n))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    b = rng.uniform(0.5, 1.5, size=m)
    A = np.vstack([N, np.eye(n), -np.eye(n)])
    b = np.concatenate([b, 2.0 * np.ones(2 * n)])
    shift = rng.uniform(-0.3, 0.3, size=n)
    return HPolytope(A, b + A @ shift)


def brute_vertices(A, b, tol=1e-9):
    """All feasible intersections of n constraints (deduplicated)."""
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    m, n = A.shape
    pts = []
    for rows in itertools.combinations(range(m), n):
        M = A[list(rows)]
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        x = np.linalg.solve(M, b[list(rows)])
        if np.all(A @ x <= b + tol * (1 + np.abs(b))):
            pts.append(x)
    pts = np.array(pts)
    key = np.round(pts / 1e-7)
    _, idx = np.unique(key, axis=0, return_index=True)
    return pts[np.sort(idx)]


def brute_support(V, d):
    return np.max(np.atleast_2d(d) @ np.asarray(V).T, axis=1)


def exact_vertices(A, b):
    """Vertices in exact rational arithmetic (A, b with Fraction-convertible entries)."""
    A = [[Fraction(a) for a in row] for row in A]
    b = [Fraction(v) for v in b]
    m, n = len(A), len(A[0])
    out = set()
    for rows in itertools.combinations(range(m), n):
        M = [A[r][:] + [b[r]] for r in rows]
        x = _solve_exact(M, n)
        if x is None:
            continue
        if all(sum(A[i][j] * x[j] for j in range(n)) <= b[i] for i in range(m)):
            out.add(tuple(x))
    return sorted(out)


def _solve_exact(M, n):
    M = [row[:] for row in M]
    for col in range(n):
        piv = next((r for r in range(col, n) if M[r][col] != 0), None)
        if piv is None:
            return None
        M[col], M[piv] = M[piv], M[col]
        for r in range(n):
            if r != col and M[r][col] != 0:
                f = M[r][col] / M[col][col]
                M[r] = [a - f * c for a, c in zip(M[r], M[col])]
    return [M[i][n] / M[i][i] for i in range(n)]


# ----------------------------------------------------------------------------- exact oracles
# Everything below is exact rational arithmetic on the float data (floats convert to Fractions
# exactly), written independently of the package: no LP, no qhull, no tolerance.

def fr(v):
    """Exact Fractions of a float vector (or scalar)."""
    if np.ndim(v) == 0:
        return Fraction(float(v))
    return [Fraction(float(x)) for x in np.asarray(v, dtype=float).reshape(-1)]


def exact_dot(a, x):
    return sum((Fraction(ai) * Fraction(xi) for ai, xi in zip(a, x)), Fraction(0))


def exact_box_support(lower, upper, d):
    """max d.x over the box, exactly."""
    return sum((max(Fraction(dj) * Fraction(float(lo)), Fraction(dj) * Fraction(float(hi)))
                for dj, lo, hi in zip(d, lower, upper)), Fraction(0))


def exact_zonotope_support(c, G, d):
    """d.c + sum_k |d.g_k|, exactly."""
    G = np.asarray(G, dtype=float)
    total = exact_dot(d, fr(c))
    for k in range(G.shape[1]):
        total += abs(exact_dot(d, fr(G[:, k])))
    return total


def exact_polytope_support(vertices, d):
    """max d.v over exact vertices."""
    return max(exact_dot(d, v) for v in vertices)


def exact_cross(vectors, n):
    """Generalized cross product of n-1 rational vectors (cofactor expansion)."""
    if n == 2:
        (g,) = vectors
        return [g[1], -g[0]]
    if n == 3:
        u, v = vectors
        return [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    raise ValueError("exact_cross: only n = 2, 3")


def exact_zonotope_facets(G):
    """Brute force: every nonzero cross product of n - 1 generators (both signs), as Fraction
    vectors; a full-dimensional zonotope is exactly the intersection of {a.x <= h(a)} over them."""
    G = np.asarray(G, dtype=float)
    n = G.shape[0]
    cols = [fr(G[:, k]) for k in range(G.shape[1])]
    out = []
    for subset in itertools.combinations(cols, n - 1):
        a = exact_cross(list(subset), n)
        if any(a):
            out.append(a)
            out.append([-x for x in a])
    return out


def exact_in_zonotope(c, G, p):
    """Exact membership of a rational point in a full-dimensional zonotope (2-D or 3-D)."""
    return all(exact_dot(a, p) <= exact_zonotope_support(c, G, a) for a in exact_zonotope_facets(G))


def exact_in_hpolytope(A, b, p):
    return all(exact_dot(fr(row), p) <= Fraction(float(bi)) for row, bi in zip(np.asarray(A), np.asarray(b)))


def exact_shoelace(vertices):
    """Exact area of a convex polygon from its (unordered) exact vertices."""
    cx = sum(v[0] for v in vertices) / len(vertices)
    cy = sum(v[1] for v in vertices) / len(vertices)
    import math
    pts = sorted(vertices, key=lambda v: math.atan2(float(v[1] - cy), float(v[0] - cx)))
    area = sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
               for i in range(len(pts)))
    return abs(area) / 2


def hausdorff_to_exact(V, exact, scale):
    """Largest distance (inf-norm, relative to scale) from a float vertex to the nearest exact
    vertex and from an exact vertex to the nearest float vertex."""
    E = np.array([[float(x) for x in v] for v in exact])
    V = np.asarray(V, dtype=float)
    d1 = max(np.min(np.abs(E - v).max(axis=1)) for v in V)
    d2 = max(np.min(np.abs(V - e).max(axis=1)) for e in E)
    return max(d1, d2) / scale
