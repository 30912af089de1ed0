"""What a static load test observed: the loaded plateaus, each relative to its pose's reference.

For a loaded plateau ``k`` at pose ``q_k``:

* ``torque``: ``tau_k = J_s(q_k)^T dW_k`` (N*m), ``dW_k`` the wrench change in world axes at the
  wrench frame's origin ``s`` (the sensor logs it in its own axes; we rotate it);
* ``joint_deflection``: the change of link minus motor angle (rad), if logged;
* ``point``: the change of the tracker target's position in world axes (m), if logged;
* ``effort``: the change of the logged drive torques (N*m), if logged.

The model the fit identifies: ``joint_deflection = C tau``, ``point = J_t[:3] C tau``.

Where the Jacobians are taken matters at the level of the deflections themselves (about 1e-3 of
the result for a heavy arm): the load acts on the deflected arm, and the target moves along the
chord between the unloaded and the loaded configuration. :meth:`Observations.linearized_at`
takes the wrench Jacobian at the loaded link-side angles and the target Jacobian half-way (the
error is then of second order in the deflection); :mod:`fsw_ident.fit.relinearization` iterates
it with the fitted compliance.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from fsw_ident.errors import CheckFailed, InputError
from fsw_ident.logs.frames import check_registration, register_points
from fsw_ident.logs.plateaus import RobustMean, Segmentation
from fsw_ident.logs.recording import Recording
from fsw_ident.model.gravity import gravity_torque
from fsw_ident.model.robot import RobotModel


@dataclass
class Delta:
    """Changes of a measured quantity from the reference plateau: ``value`` (K, d), with the
    standard errors of the plateau's mean and of its reference's (K, d). All plateaus of a pose
    share one reference, so their errors are correlated through ``se_reference``."""

    value: np.ndarray
    se_loaded: np.ndarray
    se_reference: np.ndarray

    @property
    def se(self) -> np.ndarray:
        return np.sqrt(self.se_loaded ** 2 + self.se_reference ** 2)

    def subset(self, rows: np.ndarray) -> "Delta":
        return Delta(self.value[rows], self.se_loaded[rows], self.se_reference[rows])


@dataclass
class Observations:
    """The plateaus of a recording other than the references (K of them), each compared with
    its pose's reference, in the robot's joint order."""

    joint_names: tuple[str, ...]
    wrench_frame: str
    target_frame: str | None
    pose: np.ndarray              # (K,) index into poses
    poses: np.ndarray             # (P, n) motor-side angles of each pose, rad
    wrench: np.ndarray            # (K, 6) wrench change in the wrench frame
    torque: np.ndarray            # (K, n)
    torque_noise: np.ndarray      # (K, n) std of the torque from the wrench's standard errors
    target_jacobian: np.ndarray | None   # (K, 3, n) world-aligned, m/rad
    joint_deflection: Delta | None
    reference_deflection: np.ndarray | None   # (K, n) absolute deflection at the reference, rad
    point: Delta | None
    effort: np.ndarray | None     # (K, n)
    segmentation: Segmentation
    samples_used: int
    samples_rejected: int
    #: ``(K, n)`` the change of the gravity torque that :meth:`linearized_at` took off the
    #: load's torque (N*m; None before): its share of the fit rests on the robot's mass model
    gravity_change: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)   # how frames were found, for the warnings
    registered: bool = False      # the tracker's frame was registered from the plateaus

    @property
    def count(self) -> int:
        return len(self.pose)

    @property
    def loaded_mask(self) -> np.ndarray:
        """``(K,)`` the plateaus that carry a load (a torque well above the wrench noise); the
        others are unloaded holds between load directions."""
        with np.errstate(divide="ignore", invalid="ignore"):
            significant = np.abs(self.torque) > 10.0 * self.torque_noise
        return np.any(significant, axis=1)

    @property
    def loaded(self) -> int:
        """How many of the plateaus carry a load (see :attr:`loaded_mask`)."""
        return int(np.count_nonzero(self.loaded_mask))

    def subset(self, rows: np.ndarray) -> "Observations":
        """The observations of some plateaus only (a boolean mask or indices over the K);
        ``poses`` and the segmentation stay those of the whole recording."""
        def pick(array):
            return None if array is None else array[rows]
        return replace(self, pose=self.pose[rows], wrench=self.wrench[rows],
                       torque=self.torque[rows], torque_noise=self.torque_noise[rows],
                       target_jacobian=pick(self.target_jacobian),
                       joint_deflection=(None if self.joint_deflection is None
                                         else self.joint_deflection.subset(rows)),
                       reference_deflection=pick(self.reference_deflection),
                       point=None if self.point is None else self.point.subset(rows),
                       effort=pick(self.effort), gravity_change=pick(self.gravity_change))

    @property
    def q(self) -> np.ndarray:
        """``(K, n)`` motor-side joint angles of each loaded plateau, rad."""
        return self.poses[self.pose]

    def linearized_at(self, robot: RobotModel, reference_offset: np.ndarray,
                      load_deflection: np.ndarray) -> "Observations":
        """The observations at the link-side angles (all (K, n), rad): the wrench's Jacobian at
        ``q + reference_offset + load_deflection``, the target's half-way, and the change of the
        gravity torque between the reference and the loaded configuration taken off the load's
        torque (the equilibrium is ``K (theta - q) = J^T W - g(theta)``)."""
        reference = self.q + reference_offset
        loaded = reference + load_deflection
        torque, target = _linearize(robot, loaded, reference + 0.5 * load_deflection,
                                    self.wrench, self.wrench_frame, self.target_frame)
        gravity_change = gravity_torque(robot, loaded) - gravity_torque(robot, reference)
        return replace(self, torque=torque - gravity_change, target_jacobian=target,
                       gravity_change=gravity_change)


def _linearize(robot, loaded, midway, wrench, wrench_frame, target_frame):
    torque = np.einsum("kir,kr->ki", robot.wrench_torque_map(loaded, wrench_frame), wrench)
    target = None if target_frame is None else robot.jacobian(midway, target_frame)[:, :3, :]
    return torque, target


def predicted_joint_deflection(compliance: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """``(K, n)`` joint deflections (rad) of the model ``dtheta = C tau`` for torques ``(K, n)``
    (N*m) and a compliance ``(n, n)`` (rad/(N*m))."""
    return torque @ compliance.T


def predicted_point(compliance: np.ndarray, target_jacobian: np.ndarray,
                    torque: np.ndarray) -> np.ndarray:
    """``(K, 3)`` target displacements (m) of the model ``dp = J_t[:3] C tau`` for ``(K, 3, n)``
    target Jacobians (m/rad) and torques ``(K, n)`` (N*m)."""
    return np.einsum("kri,ki->kr", target_jacobian,
                     predicted_joint_deflection(compliance, torque))


def load_torque_and_noise(robot: RobotModel, q: np.ndarray, wrench_frame: str,
                          wrench: np.ndarray, wrench_se: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques ``J_s^T dW`` (K, n) of wrench changes (K, 6) in the wrench frame at the
    poses ``q`` (K, n), and their standard deviations from the wrench's standard errors (K, 6)
    (N*m)."""
    to_torque = robot.wrench_torque_map(q, wrench_frame)
    torque = np.einsum("kir,kr->ki", to_torque, wrench)
    return torque, np.sqrt(np.einsum("kir,kr->ki", to_torque ** 2, wrench_se ** 2))


def gravity_sag(robot: RobotModel, q: np.ndarray, compliance: np.ndarray) -> np.ndarray:
    """``(K, n)`` link minus motor angles that gravity alone causes, ``-C g(q)`` (rad)."""
    return -(gravity_torque(robot, q) @ compliance.T)


def _delta(means: RobustMean, loaded: np.ndarray, reference: np.ndarray) -> Delta:
    return Delta(means.mean[loaded] - means.mean[reference], means.se[loaded],
                 means.se[reference])


def build_observations(recording: Recording, robot: RobotModel, target_frame: str | None = None,
                       sag_compliance: np.ndarray | None = None,
                       check_tracker_frame: bool = True) -> Observations:
    """Turn a recording's loaded plateaus (read with ``robot``'s joints) into observations for
    the fit.

    ``robot`` must know the recording's frames (:func:`fsw_ident.logs.frames.recording_frames`); a
    tracker frame it does not know is registered from the unloaded plateaus, with the gravity
    sag of ``sag_compliance`` (n, n) where no joint-side deflection is logged. Without
    ``check_tracker_frame`` the registration's residual and a labelled frame's rotation are not
    checked (for a first fit, before the sag is known: see :func:`first_observations`).
    """
    if recording.joint_states is None:
        raise InputError("no messages on the joint states topic: poses cannot be found")
    if tuple(recording.pose_joints) != tuple(robot.joint_names):
        missing = [name for name in robot.joint_names if name not in recording.pose_joints]
        raise InputError(f"topic {recording.joint_states.topic}: no samples of joint(s) "
                         f"{', '.join(missing) or 'in the order'} of robot {robot.name} "
                         f"(joints present: {', '.join(recording.joint_states.names) or 'none'})")
    wrench_frame = recording.wrench.frame_id
    if wrench_frame not in robot.frames:
        raise InputError(f"topic {recording.wrench.topic}: header.frame_id '{wrench_frame}' is "
                         f"neither a frame of robot {robot.name} nor connected to one in /tf or "
                         "/tf_static")
    statistics = recording.plateaus
    segmentation = statistics.segmentation
    spans = segmentation.plateau_span
    reference_of = np.full(len(spans), -1)
    for index in range(len(spans)):
        pose = segmentation.plateau_pose[index]
        reference_of[index] = np.flatnonzero(
            (segmentation.plateau_pose == pose) & segmentation.is_reference)[0]
    loaded = np.flatnonzero(~segmentation.is_reference)
    reference = reference_of[loaded]
    poses = np.array([pose.q for pose in segmentation.poses]).reshape(-1, robot.n_joints)
    pose_of = segmentation.plateau_pose[loaded]
    q_loaded = poses[pose_of]
    wrench = segmentation.wrench.mean[loaded] - segmentation.wrench.mean[reference]
    used = int(segmentation.wrench.used.sum())
    rejected = int(segmentation.wrench.rejected.sum())
    notes = list(segmentation.notes)

    joint_deflection = reference_deflection = at_references = None
    if recording.joint_deflection is not None:
        if statistics.joint_deflection_error:
            raise InputError(statistics.joint_deflection_error)
        means = statistics.joint_deflection
        joint_deflection = _delta(means, loaded, reference)
        reference_deflection = means.mean[reference]
        at_references = means.mean[segmentation.is_reference]
        used += int(means.used.sum())
        rejected += int(means.rejected.sum())

    point, registered = None, False
    if recording.tracker is not None:
        tracker = recording.tracker
        target_frame = target_frame or wrench_frame
        robot.frame(target_frame)
        means = statistics.tracker
        rotation, note = _tracker_rotation(robot, tracker.topic, tracker.frame_id,
                                           target_frame, segmentation, poses, means,
                                           at_references, sag_compliance,
                                           check_tracker_frame)
        notes += [note] if note else []
        registered = note is not None
        means = replace(means, mean=means.mean @ rotation.T,
                        se=np.sqrt((means.se ** 2) @ (rotation ** 2).T))
        point = _delta(means, loaded, reference)
        used += int(means.used.sum())
        rejected += int(means.rejected.sum())

    effort = None
    if statistics.effort is not None:
        means = statistics.effort
        effort = means.mean[loaded] - means.mean[reference]
    target_frame = target_frame if point is not None else None
    target_jacobian = (None if target_frame is None
                       else robot.jacobian(q_loaded, target_frame)[:, :3, :])
    wrench_se = np.sqrt(segmentation.wrench.se[loaded] ** 2
                        + segmentation.wrench.se[reference] ** 2)
    torque, torque_noise = load_torque_and_noise(robot, q_loaded, wrench_frame, wrench, wrench_se)
    return Observations(robot.joint_names, wrench_frame, target_frame, pose_of, poses, wrench,
                        torque, torque_noise, target_jacobian, joint_deflection,
                        reference_deflection, point, effort, segmentation, used, rejected,
                        notes=notes, registered=registered)


def _tracker_rotation(robot: RobotModel, topic: str, frame_id: str, target_frame: str,
                      segmentation: Segmentation, poses: np.ndarray, means: RobustMean,
                      at_references: np.ndarray | None, sag_compliance: np.ndarray | None,
                      check: bool = True) -> tuple[np.ndarray, str | None]:
    """The rotation from the tracker's frame to the robot base's axes, and a note.

    A frame of the model (or one tf connects to it) must be fixed to the base; it is checked
    against a registration of the unloaded plateaus when there are enough poses (and
    ``check``). A frame the model does not know is registered (see :mod:`fsw_ident.logs.frames`).
    """
    where = f"topic {topic}: frame '{frame_id}'"
    known = robot.frames.get(frame_id)
    if known is not None and known.parent != -1:
        raise InputError(f"{where}: the tracker frame moves with the robot; a tracker is fixed in "
                         "the cell")
    references = np.flatnonzero(segmentation.is_reference)
    points = means.mean[references]
    finite = np.all(np.isfinite(points), axis=1)
    q = poses[segmentation.plateau_pose[references]]
    if at_references is not None:
        q = q + at_references
    elif sag_compliance is not None:
        q = q + gravity_sag(robot, q, sag_compliance)
    _, expected = robot.frame_pose(q[finite], target_frame)
    scatter = float(np.median(means.se[references][finite])) if finite.any() else 0.0
    if known is not None:
        labelled = points[finite] @ known.rotation.T
        if check and len(expected) >= 3:
            try:
                registration = register_points(labelled, expected, where)
            except CheckFailed:
                return known.rotation, None       # too few poses to check the label
            check_registration(registration, frame_id, where, scatter)
        return known.rotation, None
    registration = register_points(points[finite], expected, where)
    if check:
        check_registration(registration, None, where, scatter)
    return registration.rotation, (
        f"tracker frame '{frame_id}' is neither in robot {robot.name} nor in /tf: registered "
        f"on the target {target_frame} from the unloaded plateaus of {registration.points} "
        f"poses, residual {1e3 * registration.residual_rms:.3g} mm RMS (plateau scatter "
        f"{1e6 * scatter:.3g} um)")
