"""Finite-horizon controllability Gramian by Van Loan's block matrix exponential.

W(T) = int_0^T e^{A t} B B^T e^{A^T t} dt exists for any A (no stability needed, unlike the
infinite-horizon Lyapunov form that python-control's gram() uses). Van Loan (1978, IEEE TAC
23(3), "Computing integrals involving the matrix exponential"): with
H = [[-A, Q], [0, A^T]] and expm(H T) = [[F11, F12], [0, F22]], F22 = e^{A^T T} and
int_0^T e^{A t} Q e^{A^T t} dt = F22^T F12.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.linalg import expm

from featherstar.errors import require_positive


def _van_loan(A: np.ndarray, Q: np.ndarray, horizon: float) -> np.ndarray:
    n = A.shape[0]
    H = np.zeros((2 * n, 2 * n))
    H[:n, :n] = -A
    H[:n, n:] = Q
    H[n:, n:] = A.T
    E = expm(H * horizon)
    return E[n:, n:].T @ E[:n, n:]


def finite_horizon_gramian(A, B, horizon: float = 1.0) -> np.ndarray:
    """(n, n) Gramian W(T) of (A (n, n), B (n, m)) over the times 0 to horizon [s]."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or B.ndim != 2 or B.shape[0] != A.shape[0]:
        raise ValueError(f"need A (n, n) and B (n, m), got shapes {A.shape} and {B.shape}")
    require_positive("Gramian horizon", horizon, "s")
    W = _van_loan(A, B @ B.T, horizon)
    return 0.5 * (W + W.T)


@dataclasses.dataclass(frozen=True)
class PairGramians:
    """Gramian pieces for fast evaluation of many input matrices B K with the same (A, B).

    W(B K) = sum_ab (K K^T)_ab G[a, b] with G[a, b] = int e^{At} b_a b_b^T e^{A^T t} dt, so a
    search over configurations needs one matrix exponential per input pair, not per candidate.

    Attributes:
        G: (m, m, n, n) pieces; horizon: [s].
    """

    G: np.ndarray
    horizon: float

    def gramian(self, K: np.ndarray) -> np.ndarray:
        """(..., n, n) Gramian of (A, B K) for K (..., m, k)."""
        N = np.einsum("...ak,...bk->...ab", K, K)
        return np.einsum("...ab,abij->...ij", N, self.G)


def pair_gramians(A, B, horizon: float = 1.0) -> PairGramians:
    """Precompute :class:`PairGramians` for (A (n, n), B (n, m))."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    require_positive("Gramian horizon", horizon, "s")
    n, m = B.shape
    G = np.zeros((m, m, n, n))
    for a in range(m):
        for b in range(a, m):
            if not (B[:, a].any() and B[:, b].any()):
                continue
            Wab = _van_loan(A, np.outer(B[:, a], B[:, b]), horizon)   # Van Loan holds for any Q
            G[a, b] = Wab
            G[b, a] = Wab.T
    return PairGramians(G=G, horizon=float(horizon))
