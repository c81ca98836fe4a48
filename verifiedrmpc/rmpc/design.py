"""Offline design pieces that are plain linear algebra: the LQR gain K, the terminal weight Q_f,
the transition matrices L_i (eq. 8), and the extended-state system (Phi, D_N) of the terminal
set (eqs. 10, 11).
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import DimensionError, SolverError
from ..sets.base import as_matrix

__all__ = ["lqr_gain", "terminal_weight", "transition_matrices", "extended_state_matrices",
           "LinearDesign", "linear_design"]


def lqr_gain(A, B, Q, R):
    """Discrete LQR gain ``K`` (``v = K z``, so ``A + B K`` is the closed loop).

    ``K = -(R + B^T P B)^-1 B^T P A`` with ``P`` the stabilizing solution of the discrete
    algebraic Riccati equation (SciPy's ``solve_discrete_are``).
    """
    A = as_matrix(A, "A")
    n = A.shape[0]
    B = as_matrix(B, "B", rows=n)
    Q = as_matrix(Q, "Q", rows=n, cols=n)
    R = as_matrix(R, "R", rows=B.shape[1], cols=B.shape[1])
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"discrete Riccati equation has no stabilizing solution: {exc}") from None
    return -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def terminal_weight(A, B, K, Q, R):
    """``Q_f`` solving ``Q_f - (A+BK)^T Q_f (A+BK) = Q + K^T R K`` (paper, eq. 7a)."""
    Acl = as_matrix(A, "A") + as_matrix(B, "B") @ as_matrix(K, "K")
    return scipy.linalg.solve_discrete_lyapunov(Acl.T, Q + K.T @ R @ K)


def transition_matrices(A, B, K, N):
    """``L_0 = I``, ``L_{i+1} = (A + BK) L_i`` for ``i < N``: a list of N + 1 matrices (eq. 8)."""
    Acl = as_matrix(A, "A") + as_matrix(B, "B") @ as_matrix(K, "K")
    L = [np.eye(Acl.shape[0])]
    for _ in range(N):
        L.append(Acl @ L[-1])
    return L


def extended_state_matrices(A, B, K, N):
    """``Phi = [[A+BK, 0], [K, 0]]`` and ``D_N = [L_N; K L_{N-1}]`` of the extended state
    ``p = (z, v_prev)`` of the terminal set (paper eqs. 10, 11).  ``D_N = Phi^N [I; 0]``."""
    if N < 1:
        raise DimensionError(f"extended_state_matrices: expected N >= 1, got {N}")
    A = as_matrix(A, "A")
    K = as_matrix(K, "K", cols=A.shape[0])
    return _extended_from(transition_matrices(A, B, K, N), K)


def _extended_from(L, K):
    """``(Phi, D_N)`` from the transition matrices ``L_0 .. L_N`` and the gain ``K``."""
    n, m = L[0].shape[0], K.shape[0]
    N = len(L) - 1
    Phi = np.block([[L[1], np.zeros((n, m))], [K, np.zeros((m, m))]])
    D_N = np.vstack([L[N], K @ L[N - 1]])
    return Phi, D_N


@dataclass(frozen=True)
class LinearDesign:
    """Float matrices of the linear part of the design: ``A, B`` (from the exact ones), ``K``,
    ``Q_f``, ``L`` (L_0 .. L_N), ``Phi`` and ``D_N`` of the extended state."""

    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    Q_f: np.ndarray
    L: list
    Phi: np.ndarray
    D_N: np.ndarray
    N: int


def linear_design(lin, Q, R, N, K=None):
    """The :class:`LinearDesign` of a :class:`~verifiedrmpc.symbolic.Linearization`.

    ``K`` is the discrete LQR gain for ``(A, B, Q, R)`` unless given.
    """
    if N < 1:
        raise DimensionError(f"linear_design: expected N >= 1, got {N}")
    A = np.array(lin.A.tolist(), dtype=float)
    B = np.array(lin.B.tolist(), dtype=float)
    Q = as_matrix(Q, "Q", rows=A.shape[0], cols=A.shape[0])
    R = as_matrix(R, "R", rows=B.shape[1], cols=B.shape[1])
    K = lqr_gain(A, B, Q, R) if K is None else as_matrix(K, "K", rows=B.shape[1], cols=A.shape[0])
    L = transition_matrices(A, B, K, N)
    Phi, D_N = _extended_from(L, K)
    return LinearDesign(A=A, B=B, K=K, Q_f=terminal_weight(A, B, K, Q, R), L=L, Phi=Phi, D_N=D_N, N=N)
