"""A gravity compensator's stiffness split from its gearbox's, by the joint-side encoders' absolute
readings.

A load step, with the motors held, turns joint ``j`` by ``dtau / (k + s_c(theta))``: load changes
(what the tracker and the deflection changes see) give only the sum of the gearbox's slope ``k``
and the compensator's stiffness ``s_c = -d tau_c / d theta`` at each pose, and the harmonic form
of :func:`fsw_ident.fit.joint_model_fit.fit_joint_models` fixes the split by a convention. A
joint-side encoder reads, at every plateau, the absolute link-minus-motor angle up to its zero
offset ``o`` (rad, unknown)::

    m = o + (tau_g + G o + tau_c(theta - o)) / k,    tau_g = -g(theta_R) + dtau

(``tau_g`` the gearbox torque without the compensator, N*m: gravity's at the pose's reference
from the robot's mass model, plus the load's change with gravity's change taken off, zero at a
reference; ``theta`` the link-side angle as read, ``q + m``, so ``theta - o`` the true one;
``G = dg_j / dtheta_j`` there, which takes the offset off gravity's angle too; the other
joints' offsets, each its readings' mean less its fitted law's deflection, are taken off
gravity's angles the same way, before the fit). Across poses the readings follow the
compensator's torque itself, whose change between two poses is the integral of its stiffness
between them, so ``k`` and ``s_c`` separate where the form of ``tau_c`` is right between the
poses.

The form fitted is the physical spring of :class:`fsw_ident.model.compensator.SpringCompensator`.
Its torque is unchanged when both distances are scaled by ``lam``, the preload by ``1/lam`` and
the rate by ``1/lam^2``, and when the two distances are swapped, so the base distance is fixed at
:data:`BASE_DISTANCE_M` (a convention) and the search starts the arm's beyond it. For fixed ``(r, phi0)`` the
readings are linear in ``(o, 1/k, F0/k, rate/k)``: a grid over the geometry solves those by
linear least squares, then all six parameters are refined together (``scipy.optimize
.least_squares``); their covariance is the Jacobian's, the readings' noise taken from the
residuals (as the linear fit reweights each set-up to its residuals).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize, stats

from fsw_ident.fit.joint_model_fit import JointModelFit, scaled_lstsq
from fsw_ident.fit.observations import Observations
from fsw_ident.model.compensator import SpringCompensator
from fsw_ident.model.gravity import gravity_and_slope
from fsw_ident.model.joint_laws import COMPENSATOR_KEYS, JointModels
from fsw_ident.model.robot import RobotModel

#: The spring's base distance (m): its torque fixes only the ratio of the two distances.
BASE_DISTANCE_M = 1.0
#: The geometry's grid: the arm's distance (m, from the base distance on) and the angle offset.
ARM_GRID = BASE_DISTANCE_M * np.geomspace(1.05, 8.0, 12)
ANGLE_GRID = np.linspace(-np.pi, np.pi, 48, endpoint=False)
#: Above this RMS of the whitened residuals the spring does not explain the readings, and the
#: harmonic form's convention is kept.
MAX_RESIDUAL_RATIO = 5.0
#: The parameters, in the order of :attr:`SpringSplit.values`.
PARAMETERS = ("c", "offset_rad", "arm_distance_m", "angle_offset_rad", "preload_n",
              "rate_n_per_m")


@dataclass(frozen=True)
class AbsoluteReadings:
    """Joint ``j``'s joint-side readings at every plateau (N,), the references once each:
    ``reading`` the absolute link minus motor angle (rad, with the encoder's zero offset),
    ``se`` its standard error (rad), ``gearbox_torque`` ``tau_g`` (N*m, the module's),
    ``angle`` the link-side angle as read (rad, the offset included) and ``gravity_slope``
    ``G`` (N*m/rad) there."""

    reading: np.ndarray
    se: np.ndarray
    gearbox_torque: np.ndarray
    angle: np.ndarray
    gravity_slope: np.ndarray


def absolute_readings(observations: Observations, robot: RobotModel, models: JointModels,
                      joint: int) -> AbsoluteReadings | None:
    """Joint ``joint``'s absolute readings at the observations' plateaus (their joint-side
    deflections and references), the torques and gravity's slope by ``robot`` at the link-side
    angles with the other joints' offsets taken off (each estimated by its law in ``models``);
    None without joint-side deflection."""
    if observations.joint_deflection is None or observations.reference_deflection is None:
        return None
    offsets = np.zeros(len(observations.joint_names))
    for _ in range(2):          # the offsets move the angles the torques are taken at: again
        reading, se, torque, angles = _plateaus(observations, robot, offsets)
        offsets = np.nanmean(reading - models.deflection(torque), axis=0)
        offsets[joint] = 0.0
        offsets[~np.isfinite(offsets)] = 0.0
    reading, se, torque, angles = _plateaus(observations, robot, offsets)
    _, slope = gravity_and_slope(robot, angles)
    keep = np.isfinite(reading[:, joint]) & np.isfinite(se[:, joint]) & (se[:, joint] > 0)
    return AbsoluteReadings(reading[keep, joint], se[keep, joint], torque[keep, joint],
                            angles[keep, joint], slope[keep, joint, joint])


def _plateaus(observations: Observations, robot: RobotModel, offsets: np.ndarray):
    """``(N, n)`` each plateau's readings, their standard errors, the gearbox torques without
    compensators (N*m) and the link-side angles (rad), the references first (once each), the
    angles those read less ``offsets`` (n,); a plateau without a reading is NaN there (its
    angles taken at no deflection)."""
    change = observations.joint_deflection
    reference = np.nan_to_num(observations.reference_deflection) - offsets
    load = np.nan_to_num(change.value)
    loaded = observations.linearized_at(robot, reference, load)
    reference_angle = observations.q + reference
    reference_torque = -gravity_and_slope(robot, reference_angle, slope=False)[0]
    _, first = np.unique(observations.pose, return_index=True)
    reading = np.concatenate([observations.reference_deflection[first],
                              observations.reference_deflection + change.value])
    se = np.concatenate([change.se_reference[first], change.se_loaded])
    torque = np.concatenate([reference_torque[first], reference_torque + loaded.torque])
    angles = np.concatenate([reference_angle[first], reference_angle + load])
    return reading, se, torque, angles


@dataclass(frozen=True)
class SpringSplit:
    """The fitted gearbox slope ``stiffness`` (N*m/rad), the ``compensator``, the encoder's
    ``offset`` (rad), the parameters' ``values`` (:data:`PARAMETERS`) and their statistical
    ``covariance``, the degrees of freedom and the RMS of the whitened residuals."""

    stiffness: float
    compensator: SpringCompensator
    offset: float
    values: np.ndarray
    covariance: np.ndarray
    degrees_of_freedom: int
    residual_ratio: float

    def std(self, name: str) -> float:
        """The standard deviation of parameter ``name`` (:data:`PARAMETERS`)."""
        m = PARAMETERS.index(name)
        return float(np.sqrt(max(self.covariance[m, m], 0.0)))

    @property
    def stiffness_std(self) -> float:
        """The gearbox slope's standard deviation (N*m/rad)."""
        return self.std("c") * self.stiffness ** 2


def _spring(arm: float, angle_offset: float, preload: float, rate: float) -> SpringCompensator:
    return SpringCompensator(BASE_DISTANCE_M, arm, angle_offset, preload, rate)


def _predicted(values: np.ndarray, readings: AbsoluteReadings) -> np.ndarray:
    c, offset, arm, angle_offset, preload, rate = values
    torque = _spring(arm, angle_offset, preload, rate).torque(readings.angle - offset)
    return offset + c * (readings.gearbox_torque + readings.gravity_slope * offset + torque)


def _linear_at(arm: float, angle_offset: float, readings: AbsoluteReadings):
    """The readings' least squares in ``(o, c, c F0, c rate)`` at a geometry: its chi^2 and
    the six parameters."""
    theta = readings.angle
    unit_preload = _spring(arm, angle_offset, 1.0, 0.0).torque(theta)
    unit_rate = _spring(arm, angle_offset, 0.0, 1.0).torque(theta)
    matrix = np.column_stack([np.ones_like(theta), readings.gearbox_torque, unit_preload,
                              unit_rate]) / readings.se[:, None]
    target = readings.reading / readings.se
    offset, c, c_preload, c_rate = scaled_lstsq(matrix, target)
    residual = matrix @ np.array([offset, c, c_preload, c_rate]) - target
    return float(residual @ residual), np.array([c, offset, arm, angle_offset,
                                                 c_preload / c, c_rate / c])


def fit_spring_split(readings: AbsoluteReadings) -> SpringSplit:
    """The gearbox slope, the spring and the encoder's offset that explain joint ``j``'s absolute
    readings (see the module docstring)."""
    start = min((_linear_at(arm, angle, readings) for arm in ARM_GRID for angle in ANGLE_GRID),
                key=lambda found: found[0])[1]
    scale = np.abs(start) + np.array([0.0, 1e-6, 0.0, 0.0, 1.0, 1.0])
    found = optimize.least_squares(
        lambda values: (_predicted(values, readings) - readings.reading) / readings.se,
        start, x_scale=scale, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    values = found.x
    dof = readings.reading.size - len(PARAMETERS)
    chi2 = float(found.fun @ found.fun)
    variance_factor = chi2 / max(dof, 1)            # the readings' noise from the residuals
    jacobian = found.jac * scale                       # the parameters scaled for the inverse
    covariance = np.linalg.pinv(jacobian.T @ jacobian) * variance_factor * np.outer(scale, scale)
    c, offset, arm, angle_offset, preload, rate = values
    return SpringSplit(1.0 / c, _spring(arm, angle_offset, preload, rate), float(offset),
                       values, covariance, dof, float(np.sqrt(chi2 / readings.reading.size)))


def split_compensator(observations: Observations, fit: JointModelFit,
                      robot: RobotModel) -> tuple[JointModelFit, list[str]]:
    """``fit`` with each compensator joint's gearbox slope and spring from its absolute readings
    (:func:`fit_spring_split`) in place of the harmonic form's convention, with their std and
    95 % intervals, and a note (for the warnings) per joint left with the convention: without
    joint-side deflection (a tracker sees load changes only), with too few readings, or where
    the spring does not explain them (or gives no positive gearbox slope with a std)."""
    notes = []
    for joint in [j for j, law in fit.laws.items() if law == "compensator"]:
        name = observations.joint_names[joint]
        readings = absolute_readings(observations, robot, fit.models, joint)
        if readings is None or readings.reading.size <= len(PARAMETERS):
            notes.append(_convention_note(name, "without joint-side readings at enough plateaus"))
            continue
        split = fit_spring_split(readings)
        if (not split.residual_ratio <= MAX_RESIDUAL_RATIO or not split.stiffness > 0
                or not split.stiffness_std > 0):
            notes.append(_convention_note(
                name, f"a spring does not explain its joint-side readings (RMS "
                      f"{split.residual_ratio:.3g} times their scatter)"))
            continue
        laws = list(fit.models.laws)
        laws[joint] = replace(laws[joint], stiffness=split.stiffness)
        models = JointModels(tuple(laws), {**fit.models.compensators, joint: split.compensator})
        fit = replace(fit, models=models, result=_with_slope(fit.result, joint, split),
                      uncertainty={**fit.uncertainty, name: _uncertainty(split)})
    return fit, notes


def _convention_note(name: str, reason: str) -> str:
    return (f"{name}: {reason}, its compensator is the harmonic form, whose split from the "
            "gearbox is a convention (k_theta the whole stiffness at the poses' median angle): a "
            "compensation that moves its motor sees it (docs/joint-models.md)")


def _uncertainty(split: SpringSplit) -> dict:
    """The file's ``std`` and ``interval95`` of the spring's fitted keys (the base distance is
    the convention, not fitted) and the encoder's offset."""
    quantile = stats.t.ppf(0.975, split.degrees_of_freedom)
    keys = dict(zip(PARAMETERS[2:], COMPENSATOR_KEYS["spring"][1:]))
    std, interval = {}, {}
    for name, key in [*keys.items(), ("offset_rad", "encoder_offset_rad")]:
        value = float(split.values[PARAMETERS.index(name)])
        std[key] = split.std(name)
        interval[key] = [value - quantile * split.std(name), value + quantile * split.std(name)]
    return {"std": std, "interval95": interval}


def _with_slope(result, joint: int, split: SpringSplit):
    """The fit's result with joint ``joint``'s slope the split's (its covariance with the other
    joints' compliances left out: the joint-side readings of one joint alone give it)."""
    quantile = stats.t.ppf(0.975, split.degrees_of_freedom)
    k, c, c_std = split.stiffness, 1.0 / split.stiffness, split.std("c")
    arrays = {name: np.array(getattr(result, name), dtype=float, copy=True)
              for name in ("k_theta", "k_std", "relative_std", "interval95", "compliance",
                           "covariance")}
    arrays["k_theta"][joint] = k
    arrays["k_std"][joint] = split.stiffness_std
    arrays["relative_std"][joint] = split.stiffness_std / k
    arrays["interval95"][joint] = [1.0 / (c + quantile * c_std),
                                   1.0 / (c - quantile * c_std) if c > quantile * c_std
                                   else np.inf]
    arrays["compliance"][joint, joint] = c
    arrays["covariance"][joint, :] = arrays["covariance"][:, joint] = 0.0
    arrays["covariance"][joint, joint] = c_std ** 2
    return replace(result, **arrays)
