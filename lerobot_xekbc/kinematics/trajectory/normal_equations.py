"""The Gauss-Newton normal equations of a whole joint trajectory, kept block-banded.

The unknowns are every frame's joint step (T x n, frame-major) and a few episode-wide variables
(the placement of the target path). Per-frame costs fill the diagonal blocks, temporal costs couple
frames up to two apart, and the episode variables add a dense border: an arrow matrix solved by a
banded Cholesky factorisation and the Schur complement of the border.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

MAX_FRAME_OFFSET = 2  # acceleration couples q(t-1), q(t), q(t+1)


class NormalEquations:
    """H dz = -g for z = (q_0 .. q_{T-1}, p), with H's frame part stored in upper banded form."""

    def __init__(self, frames: int, dof: int, extra: int = 0) -> None:
        self.frames, self.dof, self.extra = frames, dof, extra
        self.size = frames * dof
        self.upper = (MAX_FRAME_OFFSET + 1) * dof - 1
        self.band = np.zeros((self.upper + 1, self.size))
        self.gradient = np.zeros(self.size)
        self.border = np.zeros((self.size, extra))  # H[q, p]
        self.corner = np.zeros((extra, extra))  # H[p, p]
        self.extra_gradient = np.zeros(extra)
        a, b = np.triu_indices(dof)
        self._block_rows = self.upper + a - b  # row of H[a, b] (a <= b) in the band
        self._block_a, self._block_b = a, b

    # accumulation -----------------------------------------------------------------------------
    def add_frame_terms(
        self, jacobians: np.ndarray, residuals: np.ndarray, extra_jacobians: np.ndarray | None = None
    ) -> None:
        """Residuals r_t (T, m) with Jacobians dr_t/dq_t (T, m, n) and optionally dr_t/dp (T, m, k)."""
        blocks = np.einsum("tma,tmb->tab", jacobians, jacobians)
        self.add_frame_blocks(blocks, np.einsum("tma,tm->ta", jacobians, residuals))
        if extra_jacobians is not None:
            self.border += np.einsum("tma,tmk->tak", jacobians, extra_jacobians).reshape(
                self.size, self.extra
            )
            self.corner += np.einsum("tmk,tml->kl", extra_jacobians, extra_jacobians)
            self.extra_gradient += np.einsum("tmk,tm->k", extra_jacobians, residuals)

    def add_frame_blocks(self, blocks: np.ndarray, gradients: np.ndarray) -> None:
        """Per-frame Hessian blocks (T, n, n) and gradients (T, n)."""
        columns = np.arange(self.frames)[:, None] * self.dof + self._block_b[None, :]
        np.add.at(
            self.band,
            (np.broadcast_to(self._block_rows, columns.shape), columns),
            blocks[:, self._block_a, self._block_b],
        )
        self.gradient += gradients.reshape(-1)

    def add_joint_diagonal(self, weights: np.ndarray, residuals: np.ndarray) -> None:
        """Residuals sqrt(w) r on single coordinates with Jacobian sqrt(w): weights, residuals (T, n)."""
        self.band[self.upper] += weights.reshape(-1)
        self.gradient += (weights * residuals).reshape(-1)

    def add_stencil(
        self, coefficients: tuple[float, ...], weights: np.ndarray, residuals: np.ndarray
    ) -> None:
        """Residuals r_{t,j} = sum_k c_k q_{t+k,j} - target, weighted by w_{t,j}: weights and residuals
        have shape (T - len(c) + 1, n)."""
        span = len(coefficients)
        count = self.frames - span + 1
        if count <= 0:
            return
        for k, ck in enumerate(coefficients):
            rows = slice(k * self.dof, (k + count) * self.dof)
            self.gradient[rows] += (ck * weights * residuals).reshape(-1)
            for m in range(k, span):
                cl = coefficients[m]
                offset = (m - k) * self.dof
                columns = slice(m * self.dof, (m + count) * self.dof)
                self.band[self.upper - offset, columns] += (ck * cl * weights).reshape(-1)

    def add_extra_terms(self, jacobian: np.ndarray, residual: np.ndarray) -> None:
        """Residuals on the episode variables alone: Jacobian (m, k), residual (m,)."""
        self.corner += jacobian.T @ jacobian
        self.extra_gradient += jacobian.T @ residual

    # solution --------------------------------------------------------------------------------
    def solve(self, damping: float) -> tuple[np.ndarray, np.ndarray]:
        """The damped Gauss-Newton step (dq (T, n), dp (k,)): (H + damping D) dz = -g, with D the
        diagonal of H floored at 1e-9 (Marquardt scaling)."""
        band = self.band.copy()
        diagonal = np.maximum(band[self.upper], 1e-9)
        band[self.upper] += damping * diagonal
        factor = cholesky_banded(band, lower=False, check_finite=False)
        if self.extra == 0:
            dq = cho_solve_banded((factor, False), -self.gradient, check_finite=False)
            return dq.reshape(self.frames, self.dof), np.zeros(0)
        rhs = np.column_stack((-self.gradient, self.border))
        solved = cho_solve_banded((factor, False), rhs, check_finite=False)
        y, X = solved[:, 0], solved[:, 1:]
        corner = self.corner + damping * np.diag(np.maximum(np.diag(self.corner), 1e-9))
        schur = corner - self.border.T @ X
        dp = np.linalg.solve(schur, -self.extra_gradient - self.border.T @ y)
        dq = y - X @ dp
        return dq.reshape(self.frames, self.dof), dp
