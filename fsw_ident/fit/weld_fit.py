"""The joint stiffness fitted from production welds: the load test's bounded least squares on
the welds' information.

The welds' windows (:mod:`fsw_ident.fit.weld_observations`) are linear in the scales ``s`` of a
reference compliance ``c_ref`` (diagonal), so in the compliances themselves, ``c = s c_ref``:
their sum of squares is ``c^T I_c c - 2 m_c^T c`` plus a constant, with ``I_c = I_s / (c_ref
c_ref^T)`` and ``m_c = m_s / c_ref``. Written as ``|R c - r|^2`` (``R^T R = I_c``, ``R^T r =
m_c``, from the eigenvalues of ``I_c``), it is solved as the load test's is
(:func:`fsw_ident.fit.stiffness_fit.bounded_least_squares`: cvxpy and Clarabel, each ``k``
within the fit's bounds). The joints the force does not turn, or the welds give no information
on, are left out of the solve (NaN). The covariance is the information's inverse: each set-up's
per-sample noise was estimated from its own residuals, so the information is in units of it, as
the load test's after its reweighting.
"""

from __future__ import annotations

import numpy as np

from fsw_ident.fit.stiffness_fit import bounded_least_squares, compliance_basis
from fsw_ident.fit.weld_observations import WeldInformation


def square_root_system(information: np.ndarray, moment: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``R (m, p)`` and ``r (m,)`` with ``R^T R = information (p, p)`` and ``R^T r = moment
    (p,)`` on the directions the information reaches (its eigenvalues above ``1e-12`` of the
    largest): ``|R x - r|^2 = x^T I x - 2 m^T x`` plus a constant."""
    values, vectors = np.linalg.eigh(information)
    reached = values > 1e-12 * max(values[-1], 1e-300)
    root = np.sqrt(values[reached])
    basis = vectors[:, reached].T
    return root[:, None] * basis, (basis @ moment) / root


def bounded_scale(information: WeldInformation, k_reference: np.ndarray,
                  k_bounds: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The scales ``s`` (n,) of the compliances ``1 / k_reference`` (N*m/rad, the stiffness
    the welds' windows were made with) that the welds imply, each ``k_reference / s`` within
    ``k_bounds`` (N*m/rad), by the bounded least squares; their covariance (n, n) (infinite
    variance and ``s`` NaN where the welds give no information,
    :meth:`WeldInformation.scale`); and the joints that ended at a bound."""
    unbounded, covariance = information.scale()
    solved = np.flatnonzero(np.isfinite(unbounded))
    scale = np.full(len(unbounded), np.nan)
    if not solved.size:
        return scale, covariance, []
    c_reference = 1.0 / np.asarray(k_reference, dtype=float)[solved]
    block = information.information[np.ix_(solved, solved)]
    matrix, target = square_root_system(block / np.outer(c_reference, c_reference),
                                        information.moment[solved] / c_reference)
    basis, _ = compliance_basis(len(solved), "diagonal")
    compliance, at_bound = bounded_least_squares(matrix, target, basis, "diagonal", k_bounds, {})
    scale[solved] = compliance / c_reference
    return scale, covariance, [int(solved[m]) for m in at_bound]
