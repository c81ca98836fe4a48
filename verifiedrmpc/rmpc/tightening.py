"""Tightened constraints of the RMPC (paper eqs. 8, 9) as support values, per row, lag and time.

With ``L_0 = I``, ``L_{i+1} = (A + BK) L_i`` and ``Ŵ_{t} = W ⊕ Ẽ_t ⊕ (−A Ẽ_{t−1})`` (eq. 18):

    Z̄_{k+j|k} = Z ⊖ ⊕_{i<j} L_i Ŵ_{k+j−i|k} ⊖ (−Ẽ_{k+j|k})        (j = 0 … N)
    V_{k+j|k} = V̲_{k+j|k} ⊖ ⊕_{i<j} K L_i Ŵ_{k+j−i|k}                (j = 0 … N−1)

For an H-polytope ``{F z <= g}``, ``{F z <= g} ⊖ S = {F z <= g − h_S(F_r)}`` exactly, and the
support of a Minkowski sum is the sum of supports, so a tightened row is ``g_r`` minus a sum of
support values ``h_{Ŵ_t}(L_iᵀ F_rᵀ) = h_W(d) + h_{Ẽ_t}(d) + h_{Ẽ_{t−1}}(−Aᵀ d)`` with
``d = L_iᵀ F_rᵀ``.  The directions are exact rationals (:mod:`.exact`), enclosed, and every support
value is a rigorous upper bound.

The value of each (row, lag, time) term is kept separately, because the controller takes the
minimum with the previous step's value for the same absolute time (nesting) and with the global
value (capping); see :mod:`.controller`.  Every Ŵ set is enlarged by the box ``ε [−1, 1]^n`` so
that the shifted candidate plan of Theorem 1 has slack above its own float rounding.
"""

from dataclasses import dataclass

import numpy as np

from ..sets import rigor
from .exact import enclose, fmatmul, fpower_list, support_upper_interval, to_fractions

__all__ = ["TighteningData", "tightening_data", "error_supports", "ErrorSupports", "w_supports",
           "w_hat_values", "state_tightening", "input_tightening", "GlobalValues", "global_values",
           "box_rows", "split_supports"]


def box_rows(n):
    """``F = [I; −I]`` (exact) of a box ``{F x <= (upper, −lower)}``."""
    return np.vstack([np.eye(n), -np.eye(n)])


@dataclass(frozen=True)
class TighteningData:
    """Enclosed directions of every term (fixed offline).

    ``D`` (k, n) lo/hi stack all directions; slices: ``Z`` (N, rZ) state rows ``L_iᵀ F_Z[r]``,
    ``ZA`` (N, rZ) their ``−Aᵀ`` images, ``E`` (rZ,) the Ẽ term ``−F_Z[r]``, ``V`` (N, rV)
    input rows ``(K L_i)ᵀ F_V[r]``, ``VA`` their ``−Aᵀ`` images.  ``l1`` is an upper bound of
    ``||d||_1`` per direction (for the ε box).  ``L_lo/L_hi`` enclose ``L_0 … L_N``, ``DN_lo/DN_hi``
    ``D_N = [L_N; K L_{N−1}]``, ``A_lo/A_hi`` and ``B_lo/B_hi`` the exact ``A`` and ``B``,
    ``Pz``/``Pv`` (lo/hi) the exact stacked prediction ``z̄ = Pz ẑ + Pv v``, ``j = 0 … N+1``.
    """

    N: int
    n: int
    m: int
    rZ: int
    rV: int
    D_lo: np.ndarray
    D_hi: np.ndarray
    l1: np.ndarray
    L_lo: tuple
    L_hi: tuple
    DN_lo: np.ndarray
    DN_hi: np.ndarray
    A_lo: np.ndarray
    A_hi: np.ndarray
    B_lo: np.ndarray
    B_hi: np.ndarray
    Pz_lo: np.ndarray = None
    Pz_hi: np.ndarray = None
    Pv_lo: np.ndarray = None
    Pv_hi: np.ndarray = None

    def slices(self):
        N, rZ, rV = self.N, self.rZ, self.rV
        a = N * rZ
        return {"Z": (0, a), "ZA": (a, 2 * a), "E": (2 * a, 2 * a + rZ),
                "V": (2 * a + rZ, 2 * a + rZ + N * rV), "VA": (2 * a + rZ + N * rV, 2 * a + rZ + 2 * N * rV)}


def tightening_data(A, B, K, N):
    """Directions for box constraint sets in z (``F_Z = [I; −I]``) and v (``F_V = [I; −I]``).

    ``A``, ``B``: exact (SymPy matrices); ``K``: float gain; ``N``: horizon.
    """
    Af, Bf, Kf = to_fractions(A), to_fractions(B), to_fractions(np.asarray(K, dtype=float))
    n, m = Af.shape[0], Bf.shape[1]
    Acl = Af + fmatmul(Bf, Kf)
    L = fpower_list(Acl, N)
    FZ = to_fractions(box_rows(n))
    FV = to_fractions(box_rows(m))
    Z = [fmatmul(FZ, L[i]) for i in range(N)]                 # (F_Z L_i)[r] = (L_iᵀ F_Zᵀ)ᵀ
    ZA = [-fmatmul(d, Af) for d in Z]                          # (−Aᵀ d)ᵀ = −dᵀ A
    E = -FZ
    V = [fmatmul(FV, fmatmul(Kf, L[i])) for i in range(N)]
    VA = [-fmatmul(d, Af) for d in V]
    rows = [row for block in Z + ZA + [E] + V + VA for row in block]
    D = np.array(rows, dtype=object)
    D_lo, D_hi = enclose(D)
    l1 = rigor.nonneg_sum_upper(np.maximum(np.abs(D_lo), np.abs(D_hi)), axis=1)
    L_enc = [enclose(Li) for Li in L]
    DN = np.vstack([L[N], fmatmul(Kf, L[N - 1])])
    DN_lo, DN_hi = enclose(DN)
    A_lo, A_hi = enclose(Af)
    B_lo, B_hi = enclose(Bf)
    # the nominal prediction z̄ = Pz ẑ + Pv v (j = 0 … N+1), exact, for the rigorous plan check
    Apow = fpower_list(Af, N + 1)
    Pz = np.vstack(Apow)
    Pv = to_fractions(np.zeros(((N + 2) * n, (N + 1) * m)))
    for j in range(1, N + 2):
        for l in range(j):
            Pv[j * n:(j + 1) * n, l * m:(l + 1) * m] = fmatmul(Apow[j - 1 - l], Bf)
    Pz_lo, Pz_hi = enclose(Pz)
    Pv_lo, Pv_hi = enclose(Pv)
    return TighteningData(N=N, n=n, m=m, rZ=2 * n, rV=2 * m, D_lo=D_lo, D_hi=D_hi, l1=l1,
                          L_lo=tuple(e[0] for e in L_enc), L_hi=tuple(e[1] for e in L_enc),
                          DN_lo=DN_lo, DN_hi=DN_hi, A_lo=A_lo, A_hi=A_hi, B_lo=B_lo, B_hi=B_hi,
                          Pz_lo=Pz_lo, Pz_hi=Pz_hi, Pv_lo=Pv_lo, Pv_hi=Pv_hi)


@dataclass(frozen=True)
class ErrorSupports:
    """Support upper bounds of one Ẽ set at every direction: ``Z``, ``ZA`` (N, rZ), ``E`` (rZ,),
    ``V``, ``VA`` (N, rV)."""

    Z: np.ndarray
    ZA: np.ndarray
    E: np.ndarray
    V: np.ndarray
    VA: np.ndarray


def split_supports(data, values):
    """Cut a vector of support values at all directions of ``data`` into an ErrorSupports."""
    s = data.slices()
    N, rZ, rV = data.N, data.rZ, data.rV
    return ErrorSupports(Z=values[slice(*s["Z"])].reshape(N, rZ), ZA=values[slice(*s["ZA"])].reshape(N, rZ),
                         E=values[slice(*s["E"])], V=values[slice(*s["V"])].reshape(N, rV),
                         VA=values[slice(*s["VA"])].reshape(N, rV))


def error_supports(E_set, data):
    """Support bounds of a set (a Zonotope Ẽ) at all the directions of ``data``."""
    return split_supports(data, support_upper_interval(E_set, data.D_lo, data.D_hi))


def w_supports(W, data, eps=0.0):
    """``h_W`` (+ ``ε ||d||_1``) at the state and input directions: ``(Z (N, rZ), V (N, rV))``."""
    values = support_upper_interval(W, data.D_lo, data.D_hi)
    if eps:
        values = rigor.up(values + rigor.mul_upper(eps, data.l1))
    sup = split_supports(data, values)
    return sup.Z, sup.V


def w_hat_values(hW_Z, hW_V, now, before):
    """``h_{Ŵ_t}`` at the state and input directions from the supports of ``Ẽ_t`` (``now``) and
    ``Ẽ_{t−1}`` (``before``): ``(Z (N, rZ), V (N, rV))``, rounded up."""
    Z = rigor.up(rigor.up(hW_Z + now.Z) + before.ZA)
    V = rigor.up(rigor.up(hW_V + now.V) + before.VA)
    return Z, V


def state_tightening(WZ, EZ):
    """``t[j, r] = Σ_{i<j} WZ[j−i][i, r] + EZ[j][r]`` for j = 0 … N (upper bounds).

    ``WZ[t]`` (N, rZ) are the Ŵ support values for time offset t (index 0 unused), ``EZ[t]`` (rZ,)
    the Ẽ_t supports at ``−F_r``.
    """
    N = len(WZ) - 1
    terms = np.zeros((N + 1, N + 1, EZ[0].size))
    for j in range(N + 1):
        for i in range(j):
            terms[j, i] = WZ[j - i][i]
        terms[j, N] = EZ[j]
    return rigor.sum_enclosure(terms, axis=1)[1]          # zeros add nothing to the bound


def input_tightening(WV):
    """``t[j, r] = Σ_{i<j} WV[j−i][i, r]`` for j = 0 … N−1 (upper bounds)."""
    N = len(WV) - 1
    rV = WV[1].shape[1]
    terms = np.zeros((N, max(N - 1, 1), rV))
    for j in range(1, N):
        for i in range(j):
            terms[j, i] = WV[j - i][i]
    out = rigor.sum_enclosure(terms, axis=1)[1]
    out[0] = 0.0                                           # no term at j = 0
    return out


@dataclass(frozen=True)
class GlobalValues:
    """The global (capping) values: ``WZ`` (N, rZ) and ``WV`` (N, rV) for Ŵ_max, ``EZ`` (rZ,) for
    Ẽ_max; ``tZ`` (rZ,) = Σ_{i<N} WZ[i] + EZ and ``tV`` (rV,) = Σ_{i<N−1} WV[i] (the rows of Y)."""

    WZ: np.ndarray
    WV: np.ndarray
    EZ: np.ndarray
    tZ: np.ndarray
    tV: np.ndarray


def global_values(W, E_max, data, eps):
    """Support values of ``Ŵ_max = W ⊕ Ẽ_max ⊕ (−A Ẽ_max)`` (ε-enlarged) and of ``Ẽ_max``."""
    hW_Z, hW_V = w_supports(W, data, eps)
    sup = error_supports(E_max, data)
    WZ, WV = w_hat_values(hW_Z, hW_V, sup, sup)
    tZ = rigor.sum_enclosure(np.vstack([WZ, sup.E[None, :]]), axis=0)[1]
    tV = rigor.sum_enclosure(WV[:data.N - 1], axis=0)[1] if data.N > 1 else np.zeros(data.rV)
    return GlobalValues(WZ=WZ, WV=WV, EZ=sup.E, tZ=tZ, tV=tV)
