"""Closed-form batched linear algebra for 3 x 3 and 2 x 2 matrices (faster than LAPACK calls
per matrix when there are many small ones). All functions take ``(..., k, k)`` arrays."""

from __future__ import annotations

import numpy as np


def inverse_3x3(matrix: np.ndarray) -> np.ndarray:
    """Inverse of ``(..., 3, 3)`` matrices by the adjugate; singular ones give inf/nan."""
    m = np.asarray(matrix, dtype=float)
    a, b, c = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    d, e, f = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    g, h, i = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    co_a, co_b, co_c = e * i - f * h, f * g - d * i, d * h - e * g
    determinant = a * co_a + b * co_b + c * co_c
    adjugate = np.stack([
        np.stack([co_a, c * h - b * i, b * f - c * e], -1),
        np.stack([co_b, a * i - c * g, c * d - a * f], -1),
        np.stack([co_c, b * g - a * h, a * e - b * d], -1)], -2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return adjugate / determinant[..., None, None]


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
