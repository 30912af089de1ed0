"""Synthetic static load tests: what the log contract's topics read when a known joint
stiffness is loaded by a known protocol (the physics behind the virtual rig and the tests).

Model (rigid links, compliant joints, small deflections):

* the motors hold the commanded angles ``q``; the load's wrench ``W`` (acting on the robot at the
  wrench frame, fixed in that frame) and gravity ``g(q)`` (Pinocchio's generalized gravity, the
  torque that holds the arm) turn the links to the equilibrium
  ``theta = q + C (J(theta)^T W(theta) - g(theta))`` with ``C = K_theta^-1`` (solved by
  fixed-point iteration, with ``g(theta) = g(q) + dg/dq (theta - q)``: the deflections are small;
  :mod:`fsw_ident.model.statics`); with joint laws beyond the linear spring (lost motion, a
  stiffness that grows with torque, a gravity compensator: :mod:`fsw_ident.model.joint_laws`)
  ``theta = q + f(J^T W - g(theta) + tau_c(theta))``; a joint with hysteresis follows its
  torque's history through the protocol (:func:`hysteresis_branch`);
* ``/joint_deflection`` logs ``dtheta``; ``/tracker/point`` logs the target frame's origin at the
  link-side angles ``q + dtheta`` by exact forward kinematics; ``/joint_states`` logs ``q`` and the
  drives' torques ``g(q) - J^T W``; ``/ft_sensor/wrench`` logs ``W`` in the sensor frame, plus a
  bias, noise and occasional spikes.

A protocol visits poses; at each it holds unloaded, then for each load direction ramps through the
load increments, holding each, and back to unloaded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_writer import TopicData
from fsw_ident.logs.recording import TopicNames
from fsw_ident.model import hysteresis
from fsw_ident.model.gravity import gravity_and_slope, gravity_torque
from fsw_ident.model.joint_laws import JointModels
from fsw_ident.model.robot import RobotModel
from fsw_ident.model.statics import link_deflection, load_torque


@dataclass(frozen=True)
class LoadProtocol:
    """A static identification protocol.

    Attributes:
        poses: ``(P, n)`` motor-side joint angles, rad.
        loads: ``(D, 6)`` largest wrench of each load direction, N and N*m in the wrench frame.
        increments: fractions of each load held in turn, e.g. ``(0.25, 0.5, 0.75, 1.0)``.
        hold_s, ramp_s, move_s: how long a level is held, a ramp between levels takes, and a move
            between poses takes, s.
        rates_hz: sample rate of each stream: joint_states, wrench, joint_deflection, tracker
            (0 leaves a stream out).
    """

    poses: np.ndarray
    loads: np.ndarray
    increments: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)
    hold_s: float = 2.0
    ramp_s: float = 1.0
    move_s: float = 4.0
    rates_hz: dict[str, float] = field(default_factory=lambda: {
        "joint_states": 500.0, "wrench": 1000.0, "joint_deflection": 500.0, "tracker": 100.0})

    @cached_property
    def schedule(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Piecewise-linear schedule: times (K,) s, joint angles (K, n), load wrench (K, 6)."""
        times, poses, loads = [0.0], [self.poses[0]], [np.zeros(6)]

        def go(duration, pose, load):
            times.append(times[-1] + duration)
            poses.append(pose)
            loads.append(load)

        for index, pose in enumerate(self.poses):
            if index:
                go(self.move_s, pose, np.zeros(6))
            go(self.hold_s, pose, np.zeros(6))
            for load in self.loads:
                for fraction in self.increments:
                    go(self.ramp_s, pose, fraction * load)
                    go(self.hold_s, pose, fraction * load)
                go(self.ramp_s, pose, np.zeros(6))
                go(self.hold_s, pose, np.zeros(6))
        return np.array(times), np.array(poses), np.array(loads)

    @property
    def duration_s(self) -> float:
        return float(self.schedule[0][-1])

    def pose_at(self, t) -> np.ndarray:
        """Commanded joint angles (rad) at protocol time(s) ``t`` (s): (n,) or (N, n)."""
        return _interpolate(self.schedule[0], self.schedule[1], t)

    def load_at(self, t) -> np.ndarray:
        """Applied wrench (N, N*m, wrench frame) at protocol time(s) ``t`` (s): (6,) or (N, 6)."""
        return _interpolate(self.schedule[0], self.schedule[2], t)


@dataclass(frozen=True)
class MeasurementNoise:
    """Noise of the simulated measurements (standard deviations) and sensor faults."""

    force_n: float = 0.5
    torque_nm: float = 0.02
    wrench_bias: tuple[float, ...] = (12.0, -7.0, 20.0, 0.4, -0.3, 0.1)
    spike_probability: float = 1e-3     # per wrench sample: a loose cable
    spike_n: float = 800.0
    joint_angle_rad: float = 2e-6       # motor encoders
    deflection_rad: float = 2e-6        # secondary (link-side) encoders
    tracker_m: float = 15e-6
    effort_nm: float = 20.0


def _interpolate(times, values, at):
    return np.stack([np.interp(at, times, values[:, k]) for k in range(values.shape[1])], axis=-1)


def _per_state(function, *arrays: np.ndarray) -> np.ndarray:
    """``function(*arrays)`` (each (N, ...) -> (N, ...), row by row) evaluated once per run of
    consecutive samples whose rows of every array are equal: the samples of a hold repeat one
    state. The same numbers as evaluating every row, in a fraction of the time."""
    rows = np.column_stack([a.reshape(len(a), -1) for a in arrays])
    new = np.r_[True, np.any(rows[1:] != rows[:-1], axis=1)] if len(rows) else np.ones(0, bool)
    kept = np.flatnonzero(new)
    return function(*(a[kept] for a in arrays))[np.cumsum(new) - 1]


def _sample_times(duration, rate, rng):
    period = 1.0 / rate
    times = np.arange(0.0, duration, period)
    return times + rng.uniform(0, 0.05 * period, size=times.size)   # a little jitter


def _wrench_topic(t, protocol, noise, rng, topic, frame, stamp_ns) -> TopicData:
    """The wrench as a sensor with bias, noise and a loose cable's spikes logs it."""
    wrench = protocol.load_at(t) + np.asarray(noise.wrench_bias)
    wrench[:, :3] += rng.normal(scale=noise.force_n, size=(len(t), 3))
    wrench[:, 3:] += rng.normal(scale=noise.torque_nm, size=(len(t), 3))
    spikes = rng.random(len(t)) < noise.spike_probability
    wrench[spikes, :3] += rng.normal(scale=noise.spike_n, size=(int(spikes.sum()), 3))
    return TopicData(topic, cdr.WRENCH_STAMPED, stamp_ns, frame, {"wrench": wrench})


#: The pieces a move between poses is cut into to follow a joint's torque along it (the torque
#: of a hold or a load ramp at one pose is monotone between the schedule's knots).
MOVE_PIECES = 64


def hysteresis_branch(robot: RobotModel, protocol: LoadProtocol, joint_models: JointModels,
                      wrench_frame: str, t: np.ndarray) -> np.ndarray:
    """``(N, n)`` each joint's hysteresis branch (:mod:`fsw_ident.model.hysteresis`) at the
    protocol times ``t`` (N,) s, sorted: the play operator over the gearbox torques the
    protocol passes through from its start, each joint on its mean curve at time 0. The
    torques are taken at the deflected arm on a grid of the schedule's knots and of
    :data:`MOVE_PIECES` points along each move (a first pass at the commanded angles gives the
    branches to deflect it with); between two grid points the torque is monotone, and at a
    sample it is the commanded angles' plus the grid's difference between the two."""
    times, poses, _ = protocol.schedule
    grid = [times[:1]]
    for m in range(1, len(times)):
        pieces = MOVE_PIECES if np.any(poses[m] != poses[m - 1]) else 1
        grid.append(np.linspace(times[m - 1], times[m], pieces + 1)[1:])
    grid = np.concatenate(grid)
    friction = joint_models.friction_torque

    def commanded_torque(at):
        return _per_state(lambda q, load: (load_torque(robot, q, load, wrench_frame)
                                          - gravity_torque(robot, q)
                                          + joint_models.link_torque(q)),
                         protocol.pose_at(at), protocol.load_at(at))

    q, load = protocol.pose_at(grid), protocol.load_at(grid)
    gravity = gravity_and_slope(robot, q)
    commanded = commanded_torque(grid)
    first = hysteresis.branch(commanded, hysteresis.elastic_torque(commanded, friction),
                              friction)
    deflection = link_deflection(robot, q, load, joint_models, wrench_frame, gravity,
                                 iterations=40, tolerance=1e-14, branch=first)
    deflected = (load_torque(robot, q + deflection, load, wrench_frame) - gravity[0]
                 - np.einsum("nij,nj->ni", gravity[1], deflection)
                 + joint_models.link_torque(q + deflection))
    state = hysteresis.elastic_torque(deflected, friction)
    before = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, len(grid) - 1)
    torque = commanded_torque(t) + (deflected - commanded)[before]
    elastic = np.clip(state[before], torque - friction, torque + friction)
    return hysteresis.branch(torque, elastic, friction)


def simulate_static_test(robot: RobotModel, protocol: LoadProtocol, k_theta: np.ndarray,
                         rng: np.random.Generator, wrench_frame: str = "ft_sensor",
                         target_frame: str = "tcp", tracker_frame: str = "base_link",
                         noise: MeasurementNoise = MeasurementNoise(),
                         topics: TopicNames = TopicNames(), start_s: float = 1.7e9,
                         batch: int = 200_000, with_wrench: bool = True,
                         joint_models: JointModels | None = None) -> list[TopicData]:
    """The log contract's topics of ``protocol`` run on a robot of joint stiffness ``k_theta``
    (``(n,)`` or ``(n, n)``, N*m/rad), ready for :func:`fsw_ident.logs.mcap_writer.write_log`;
    with ``joint_models``, on joints of those laws instead (``k_theta`` is then theirs).

    ``with_wrench=False`` leaves out the wrench topic (the virtual rig measures it through its
    simulated sensor instead)."""
    if joint_models is not None:
        compliance = joint_models
    else:
        k_matrix = np.diag(k_theta) if np.ndim(k_theta) == 1 else np.asarray(k_theta)
        compliance = np.linalg.inv(k_matrix)
    n = robot.n_joints
    out = []

    def stamps(t):
        return np.round((start_s + t) * 1e9).astype(np.int64)

    def streamed(rate_key):
        rate = protocol.rates_hz.get(rate_key, 0.0)
        return _sample_times(protocol.duration_s, rate, rng) if rate > 0 else None

    def deflections(t):
        parts = []
        for begin in range(0, len(t), batch):
            tt = t[begin:begin + batch]
            branch = (hysteresis_branch(robot, protocol, joint_models, wrench_frame, tt)
                      if joint_models is not None and joint_models.friction_torque.any()
                      else np.zeros((len(tt), 0)))
            parts.append(_per_state(
                lambda q, load, branch: link_deflection(
                    robot, q, load, compliance, wrench_frame, gravity_and_slope(robot, q),
                    tolerance=None if joint_models is None else 1e-14,
                    iterations=4 if joint_models is None else 40,
                    branch=branch if branch.size else None),
                protocol.pose_at(tt), protocol.load_at(tt), branch))
        return np.concatenate(parts) if parts else np.zeros((0, n))

    t = streamed("joint_states")
    q = protocol.pose_at(t)
    load = protocol.load_at(t)
    def effort_of(q, load):
        effort = gravity_torque(robot, q) - load_torque(robot, q, load, wrench_frame)
        return effort if joint_models is None else effort - joint_models.link_torque(q)

    effort = _per_state(effort_of, q, load)
    out.append(TopicData(topics.joint_states, cdr.JOINT_STATE, stamps(t), "", {
        "position": q + rng.normal(scale=noise.joint_angle_rad, size=q.shape),
        "velocity": np.zeros((len(t), 0)),
        "effort": effort + rng.normal(scale=noise.effort_nm, size=q.shape)}, robot.joint_names))

    t = streamed("wrench") if with_wrench else None
    if t is not None:
        out.append(_wrench_topic(t, protocol, noise, rng, topics.wrench, wrench_frame,
                                 stamps(t)))
    t = streamed("joint_deflection")
    if t is not None:
        measured = deflections(t) + rng.normal(scale=noise.deflection_rad, size=(len(t), n))
        out.append(TopicData(topics.joint_deflection, cdr.JOINT_STATE, stamps(t), "", {
            "position": measured, "velocity": np.zeros((len(t), 0)),
            "effort": np.zeros((len(t), 0))}, robot.joint_names))

    t = streamed("tracker")
    if t is not None:
        link = protocol.pose_at(t) + deflections(t)
        _, point = robot.frame_pose(link, target_frame)
        tracker = robot.frame(tracker_frame)
        if tracker.parent != -1:
            raise ValueError(f"the tracker frame {tracker_frame} must be fixed to the robot base")
        point = (point - tracker.translation) @ tracker.rotation
        point = point + rng.normal(scale=noise.tracker_m, size=point.shape)
        out.append(TopicData(topics.tracker, cdr.POINT_STAMPED, stamps(t), tracker_frame,
                             {"point": point}))
    return out
