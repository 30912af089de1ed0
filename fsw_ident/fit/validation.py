"""Validation: how well a joint stiffness predicts the deflections a static load test measured.

For every loaded plateau (a torque well above the wrench noise) the model predicts the change of
the joint deflection, ``dtheta = C tau``, and of the tracker target, ``dp = J_t[:3] C tau``, with
the Jacobians taken at the arm deflected by the same ``C`` (as the fit does), and compares them
with the measured changes. A stiffness file with joint laws predicts each joint's change by its
law, between the gearbox torques of the reference and of the loaded plateau. Per set-up, per
pose and overall:

* ``rms``: root mean square of the prediction error over all components (rad or m);
* ``max``: the largest error of one component;
* ``noise_rms``: the RMS standard error of the measured changes: what a perfect model leaves
  (the ratio ``rms / noise_rms`` is about 1 for a right stiffness, larger for a wrong one);
* ``measured_rms``: the RMS measured change, for scale.

Cross-validation by pose (:func:`cross_validate`): the poses are dealt into K folds; each fold's
poses are predicted by a fit of the other folds. The spread of each k_i over the folds gives the
grouped-jackknife standard deviation ``sqrt((K-1)/K * sum (k_f - mean)^2)`` over the K folds
that identify the joint, an estimate of the full fit's standard deviation that does not trust
the fit's noise model.

Plateaus whose measured change is not finite (a tracker that lost its target during one of the
two plateaus) are left out of the comparison and counted in ``SetupComparison.dropped``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fsw_ident.errors import InputError

if TYPE_CHECKING:                # the fit's modules are imported where used: the demo's and the
    from fsw_ident.fit.observations import Observations  # report's start stays fast
    from fsw_ident.fit.stiffness_fit import FitSettings
    from fsw_ident.model.joint_laws import JointModels
    from fsw_ident.model.robot import RobotModel

#: Display scale and unit of each measured quantity.
DISPLAY = {"joint_deflection": (1e6, "urad"), "tracker": (1e6, "um")}


@dataclass
class SetupComparison:
    """Predicted and measured deflection changes of the loaded plateaus of one set-up:
    ``pose`` (K,) pose index; ``measured``, ``predicted``, ``noise`` (standard errors) (K, d) in
    rad (``joint_deflection``) or m (``tracker``)."""

    setup: str
    pose: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    noise: np.ndarray
    dropped: int = 0

    @classmethod
    def of_finite(cls, setup, pose, measured, predicted, noise) -> "SetupComparison":
        """The comparison of the plateaus whose measurement is finite (the others counted)."""
        keep = np.all(np.isfinite(measured), axis=1) & np.all(np.isfinite(noise), axis=1)
        return cls(setup, pose[keep], measured[keep], predicted[keep], noise[keep],
                   int(np.count_nonzero(~keep)))


@dataclass(frozen=True)
class ErrorSummary:
    """Prediction errors of some plateaus (rad or m): see the module docstring."""

    plateaus: int
    rms: float
    max: float
    noise_rms: float
    measured_rms: float

    @property
    def ratio(self) -> float:
        """``rms / noise_rms``: about 1 when the errors are the measurement's noise."""
        return self.rms / self.noise_rms if self.noise_rms > 0 else float("inf")


def compare_predictions(observations: Observations, robot: RobotModel,
                        compliance: np.ndarray,
                        laws: JointModels | None = None) -> list[SetupComparison]:
    """Predictions of ``compliance`` (n, n), rad/(N*m), against the measurements of the loaded
    plateaus, one comparison per set-up present. With ``laws`` (a stiffness file's joint
    models; ``compliance`` then their high-load slopes') each joint's change is its law's
    between the gearbox torques of the plateau's reference and of the loaded plateau
    (:func:`law_deflection`)."""
    from fsw_ident.fit.observations import predicted_joint_deflection
    from fsw_ident.fit.relinearization import relinearized
    deflected = relinearized(observations, robot, compliance)
    loaded = observations.loaded_mask
    if laws is None:
        joints = predicted_joint_deflection(compliance, deflected.torque)
    else:
        joints = law_deflection(observations, deflected, robot, compliance, laws)
    comparisons = []
    if deflected.joint_deflection is not None:
        measured = deflected.joint_deflection
        comparisons.append(SetupComparison.of_finite(
            "joint_deflection", deflected.pose[loaded], measured.value[loaded],
            joints[loaded], measured.se[loaded]))
    if deflected.point is not None:
        measured = deflected.point
        comparisons.append(SetupComparison.of_finite(
            "tracker", deflected.pose[loaded], measured.value[loaded],
            np.einsum("kri,ki->kr", deflected.target_jacobian, joints)[loaded],
            measured.se[loaded]))
    return comparisons


def law_deflection(observations: Observations, deflected: Observations, robot: RobotModel,
                   compliance: np.ndarray, laws: JointModels) -> np.ndarray:
    """``(K, n)`` each plateau's joint deflection change (rad) by the joint laws: from the
    gearbox torques at the pose's reference (gravity's and the compensators' at its link-side
    angles) to those loaded (the load's torque change added, the compensators' at the loaded
    angles), as the fit's columns take them (:func:`fsw_ident.fit.joint_model_fit.law_data`);
    a joint with hysteresis on the branch its torques' history in the recording gives each
    plateau and its reference, as the fit's column does."""
    from fsw_ident.fit.joint_model_fit import law_data, plateau_branches
    data = law_data(observations, deflected, robot, compliance)
    reference = data.reference_torque + laws.link_torque(data.reference_angle)
    loaded = data.reference_torque + data.torque + laws.link_torque(data.loaded_angle)
    loaded_branch, reference_branch = plateau_branches(data, laws.friction_torque)
    return (laws.deflection(loaded, loaded_branch)
            - laws.deflection(reference, reference_branch))


def summarize(comparison: SetupComparison, rows: np.ndarray | None = None) -> ErrorSummary:
    """The error summary of some plateaus of a comparison (all by default)."""
    rows = slice(None) if rows is None else rows
    error = comparison.predicted[rows] - comparison.measured[rows]
    if error.size == 0:
        return ErrorSummary(0, float("nan"), float("nan"), float("nan"), float("nan"))
    return ErrorSummary(int(error.shape[0]), float(np.sqrt(np.mean(error ** 2))),
                        float(np.abs(error).max()),
                        float(np.sqrt(np.mean(comparison.noise[rows] ** 2))),
                        float(np.sqrt(np.mean(comparison.measured[rows] ** 2))))


def per_pose(comparison: SetupComparison) -> dict[int, ErrorSummary]:
    """The error summary of each pose (by pose index)."""
    return {int(pose): summarize(comparison, comparison.pose == pose)
            for pose in np.unique(comparison.pose)}


@dataclass
class CrossValidation:
    """K-fold cross-validation by pose: ``folds`` (K lists of pose indices); ``k_theta`` (K, n)
    of each fold's fit (diagonal, or the diagonal of a full model); ``identified`` (K, n);
    ``held_out``: per fold, the error summary of each set-up on the fold's own poses."""

    folds: list[list[int]]
    k_theta: np.ndarray
    identified: np.ndarray
    held_out: list[dict[str, ErrorSummary]]

    @property
    def jackknife_std(self) -> np.ndarray:
        """(n,) grouped-jackknife standard deviation of each k_i over the folds that identify it
        (NaN with fewer than two)."""
        result = np.full(self.k_theta.shape[1], np.nan)
        for i in range(self.k_theta.shape[1]):
            values = self.k_theta[self.identified[:, i], i]
            count = len(values)
            if count >= 2:
                result[i] = np.sqrt((count - 1) / count * np.sum((values - values.mean()) ** 2))
        return result


def cross_validate(observations: Observations, robot: RobotModel, settings: FitSettings,
                   folds: int) -> CrossValidation:
    """Fit all poses but one fold's, predict that fold's poses; for each of ``folds`` folds."""
    from fsw_ident.fit.relinearization import relinearized_fit
    poses = np.unique(observations.pose)
    if not 2 <= folds <= len(poses):
        raise InputError(f"--cv {folds}: the recording has {len(poses)} poses with loaded "
                         f"plateaus; choose between 2 and {len(poses)} folds")
    groups = [poses[f::folds].tolist() for f in range(folds)]
    k_values, identified, held_out = [], [], []
    for number, group in enumerate(groups, start=1):
        held = np.isin(observations.pose, group)
        try:
            _, result = relinearized_fit(observations.subset(~held), robot, settings)
        except InputError as error:
            raise InputError(f"--cv {folds}: fold {number} (poses "
                             f"{', '.join(str(p + 1) for p in group)} held out): {error}") from None
        k = result.k_theta if result.model == "diagonal" else np.diag(result.k_theta)
        k_values.append(k)
        identified.append(result.identified)
        held_out.append({c.setup: summarize(c) for c in compare_predictions(
            observations.subset(held), robot, result.supported_compliance)})
    return CrossValidation(groups, np.array(k_values), np.array(identified), held_out)
