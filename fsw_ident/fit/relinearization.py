"""The fit re-taken at the deflected arm: the observations are linearized at the commanded
angles, and a heavy arm under load is far enough from them that the Jacobians at the deflected
configuration fit better (the error is then of second order in the deflection)."""

from __future__ import annotations

import numpy as np

from fsw_ident.fit.observations import Observations, gravity_sag, predicted_joint_deflection
from fsw_ident.fit.stiffness_fit import FitResult, FitSettings, fit_stiffness
from fsw_ident.model.robot import RobotModel

#: Fits after the first, each with the Jacobians re-taken at the deflected arm.
RELINEARIZATIONS = 2


def relinearized_fit(observations: Observations, robot: RobotModel, settings: FitSettings,
                     result: FitResult | None = None, prior_k: np.ndarray | None = None,
                     prior_joints: frozenset[str] = frozenset()
                     ) -> tuple[Observations, FitResult]:
    """Fit the observations (taken at the commanded angles), then re-fit twice with the
    Jacobians at the deflected arm; ``result`` is a first fit already made. Returns the
    relinearized observations and the final result."""
    if result is None:
        result = fit_stiffness(observations, settings, prior_k, prior_joints)
    linear = observations
    for _ in range(RELINEARIZATIONS):
        observations = relinearized(linear, robot, result.supported_compliance)
        result = fit_stiffness(observations, settings, prior_k, prior_joints)
    return observations, result


def relinearized(observations: Observations, robot: RobotModel,
                 compliance: np.ndarray) -> Observations:
    """The observations (taken at the commanded angles) with the Jacobians at the arm deflected
    by ``compliance`` (n, n), rad/(N*m): see :meth:`Observations.linearized_at`."""
    return observations.linearized_at(robot, *deflected_configuration(observations, compliance,
                                                                      robot))


def deflected_configuration(observations: Observations, compliance: np.ndarray,
                            robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """Link-side offsets of each loaded plateau: at its reference, and the load's deflection
    (rad), measured where joint-side deflection is logged (a plateau without a sample of it:
    predicted), else predicted with ``compliance`` (n, n; a joint the data do not determine
    should have zeros there)."""
    def sag():
        return gravity_sag(robot, observations.q, compliance)

    def load():
        return predicted_joint_deflection(compliance, observations.torque)

    if observations.reference_deflection is None:
        return sag(), load()
    return (_measured_else(observations.reference_deflection, sag),
            _measured_else(observations.joint_deflection.value, load))


def _measured_else(measured: np.ndarray, predicted) -> np.ndarray:
    """``measured`` where it is finite, else ``predicted()`` (computed only if needed)."""
    finite = np.isfinite(measured)
    return measured.copy() if finite.all() else np.where(finite, measured, predicted())
