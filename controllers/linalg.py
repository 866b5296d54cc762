"""Small dense linear algebra on plain Python floats (a few joints: faster than numpy)."""

from __future__ import annotations

__all__ = ["solve_small"]


def solve_small(A: list[list[float]], y: list[float]) -> list[float]:
    """Solve ``A x = y`` for a small dense matrix (Gaussian elimination, partial pivoting)."""
    n = len(y)
    if n == 1:
        return [y[0] / A[0][0]]
    M = [list(row) + [y[i]] for i, row in enumerate(A)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        piv = M[c][c]
        for r in range(c + 1, n):
            f = M[r][c] / piv
            if f:
                Mr, Mc = M[r], M[c]
                for k in range(c, n + 1):
                    Mr[k] -= f * Mc[k]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        acc = M[r][n]
        for k in range(r + 1, n):
            acc -= M[r][k] * x[k]
        x[r] = acc / M[r][r]
    return x
