"""Closed-form batched linear algebra for small matrices (faster than a LAPACK call per matrix
when there are many small ones). Functions take ``(..., k, k)`` arrays."""

from __future__ import annotations

import numpy as np


def symmetric_2x2_eigen(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of symmetric ``(..., 2, 2)`` matrices.

    Returns:
        ``(smaller, larger, angle)``: the eigenvalues, and the angle (rad) of the larger one's
        eigenvector ``(cos angle, sin angle)``; the smaller one's is ``(-sin angle, cos angle)``.
    """
    a, b, c = matrix[..., 0, 0], 0.5 * (matrix[..., 0, 1] + matrix[..., 1, 0]), matrix[..., 1, 1]
    mean = 0.5 * (a + c)
    radius = np.hypot(0.5 * (a - c), b)
    return mean - radius, mean + radius, 0.5 * np.arctan2(2.0 * b, a - c)
