"""Consistency of the logged joint efforts with the measured wrench: a check of frames and
kinematics. A load ``dW`` on a still arm changes the drives' torques by ``-J^T dW`` (they hold
against it); a wrench in the wrong frame or a wrong kinematic model breaks that."""

from __future__ import annotations

import numpy as np

#: Relative RMS mismatch above which the check warns.
WARN_ABOVE = 0.2


def effort_consistency(effort_change: np.ndarray | None, torque: np.ndarray) -> dict | None:
    """Compare ``(K, n)`` logged effort changes with ``(K, n)`` load torques ``J^T dW``.

    Returns the relative RMS mismatch overall and per joint for the drive convention
    (``effort = -J^T W``), and for the opposite sign; ``None`` without efforts.
    """
    if effort_change is None or len(torque) == 0:
        return None
    scale = np.sqrt(np.mean(torque ** 2))
    per_joint_scale = np.sqrt(np.mean(torque ** 2, axis=0))
    drive = effort_change + torque
    opposite = effort_change - torque
    with np.errstate(divide="ignore", invalid="ignore"):
        per_joint = np.sqrt(np.mean(drive ** 2, axis=0)) / per_joint_scale
    result = {
        "relative_rms": float(np.sqrt(np.mean(drive ** 2)) / scale),
        "relative_rms_opposite_sign": float(np.sqrt(np.mean(opposite ** 2)) / scale),
        "per_joint_relative_rms": [None if not np.isfinite(v) else float(v) for v in per_joint],
    }
    result["consistent"] = result["relative_rms"] <= WARN_ABOVE
    return result


def effort_summary(check: dict | None) -> str:
    """One line for people about the effort check."""
    if check is None:
        return "efforts: none logged, frames and kinematics not cross-checked"
    if check["consistent"]:
        return f"efforts: agree with -J^T dW to {100 * check['relative_rms']:.1f} % RMS"
    if check["relative_rms_opposite_sign"] <= WARN_ABOVE:
        return ("efforts: agree with +J^T dW, the opposite of the drive convention "
                f"({100 * check['relative_rms_opposite_sign']:.1f} % RMS): the controller logs "
                "the load torque, or the wrench sign is flipped")
    return (f"efforts: do NOT match J^T dW ({100 * check['relative_rms']:.0f} % RMS): check the "
            "wrench frame, the sensor mounting and the robot model")
