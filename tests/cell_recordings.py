"""Recordings of a static load test as real ROS 2 cells write them, made from the log contract's
topics (``simulate_static_test``): extra joints, several publishers, NaN efforts, tf frames,
other clocks. Each function takes the list of ``TopicData`` and returns a new one."""

from dataclasses import replace

import numpy as np

from fsw_ident.logs import cdr
from fsw_ident.logs.frames import quaternion_matrix
from fsw_ident.logs.mcap_writer import TopicData

OTHER_JOINTS = ("positioner_tilt", "positioner_rotate", "gripper_finger")


def _joint_states(topics):
    return next(t for t in topics if t.topic == "/joint_states")


def _others(topics, topic):
    return [t for t in topics if t.topic != topic]


def _topic(topics, topic):
    return next(t for t in topics if t.topic == topic)


def with_other_joints(topics):
    """One broadcaster for robot, positioner and gripper: the others first, at fixed angles."""
    states = _joint_states(topics)
    n = len(states.stamp_ns)
    extra = np.tile([0.3, -1.2, 0.01], (n, 1))
    arrays = {"position": np.hstack([extra, states.arrays["position"]]),
              "velocity": np.zeros((n, 0)),
              "effort": np.hstack([np.zeros((n, 3)), states.arrays["effort"]])}
    return _others(topics, "/joint_states") + [
        replace(states, arrays=arrays, names=OTHER_JOINTS + states.names)]


def two_publishers(topics):
    """The robot's driver and the positioner's publish on /joint_states in turn."""
    states = _joint_states(topics)
    n = len(states.stamp_ns)
    positioner = TopicData("/joint_states", cdr.JOINT_STATE, states.stamp_ns + 1_000_000, "",
                           {"position": np.tile([0.3, -1.2], (n, 1)),
                            "velocity": np.zeros((n, 2)), "effort": np.zeros((n, 2))},
                           OTHER_JOINTS[:2])
    return topics + [positioner]


def shuffled_names(topics, seed=0):
    """Every message names the joints (the robot's and others) in its own random order."""
    rng = np.random.default_rng(seed)
    states = _joint_states(with_other_joints(topics))
    n, width = states.arrays["position"].shape
    order = np.argsort(rng.random((n, width)), axis=1)
    keys, groups = np.unique(order, axis=0, return_inverse=True)
    out = _others(topics, "/joint_states")
    for key_index, key in enumerate(keys):
        rows = np.flatnonzero(groups.ravel() == key_index)
        out.append(replace(states, stamp_ns=states.stamp_ns[rows],
                           arrays={name: values[rows][:, key] if values.shape[1] else
                                   values[rows] for name, values in states.arrays.items()},
                           names=tuple(states.names[k] for k in key)))
    return out


def nan_effort_and_velocity(topics):
    """``joint_state_broadcaster`` without effort and velocity interfaces: NaN in every message."""
    states = _joint_states(topics)
    nan = np.full(states.arrays["position"].shape, np.nan)
    return _others(topics, "/joint_states") + [
        replace(states, arrays={"position": states.arrays["position"], "velocity": nan,
                                "effort": nan})]


#: Where a laser tracker stands in the cell: its frame in the robot base frame.
TRACKER_ROTATION_RPY_DEG = (2.0, -3.0, 35.0)
TRACKER_TRANSLATION_M = np.array([4.2, -1.5, 0.3])


def _rotation(rpy_deg):
    roll, pitch, yaw = np.radians(rpy_deg)
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    return (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
            @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


def _quaternion(rotation):
    """x y z w of a rotation matrix (checked against quaternion_matrix)."""
    w = np.sqrt(max(1e-12, 1 + np.trace(rotation))) / 2
    x = (rotation[2, 1] - rotation[1, 2]) / (4 * w)
    y = (rotation[0, 2] - rotation[2, 0]) / (4 * w)
    z = (rotation[1, 0] - rotation[0, 1]) / (4 * w)
    quaternion = np.array([x, y, z, w])
    assert np.allclose(quaternion_matrix(quaternion), rotation)
    return quaternion


def tracker_in_own_frame(topics, frame="laser_tracker", label=None, with_tf=True,
                         rpy_deg=TRACKER_ROTATION_RPY_DEG):
    """The tracker's points in its own frame (placed by ``rpy_deg`` and
    :data:`TRACKER_TRANSLATION_M` in ``base_link``), labelled ``label`` (default: the frame);
    with ``with_tf`` the transform ``base_link -> frame`` is latched once in /tf_static."""
    tracker = _topic(topics, "/tracker/point")
    rotation = _rotation(rpy_deg)
    points = (tracker.arrays["point"] - TRACKER_TRANSLATION_M) @ rotation   # R^T (p - t)
    out = _others(topics, "/tracker/point") + [
        replace(tracker, frame_id=label or frame, arrays={"point": points})]
    if with_tf:
        out.append(_static_transform(topics, "base_link", frame, rotation,
                                     TRACKER_TRANSLATION_M))
    return out


def _static_transform(topics, parent, child, rotation, translation):
    """``parent -> child`` latched once in /tf_static, before the first message."""
    start = int(min(t.stamp_ns[0] for t in topics)) - 1_000_000
    message = cdr.encode_tf_message(start, [(parent, child, translation, _quaternion(rotation))])
    return TopicData("/tf_static", cdr.TF_MESSAGE, np.array([start]), "", {}, encoded=[message])


def wrench_in_tf_frame(topics, frame="ati_sensor", rpy_deg=(0.0, 0.0, 90.0),
                       translation=(0.0, 0.0, 0.02)):
    """The wrench in a sensor frame that only /tf_static places (``ft_sensor -> frame``)."""
    wrench = _topic(topics, "/ft_sensor/wrench")
    rotation, offset = _rotation(rpy_deg), np.asarray(translation)
    force, moment = wrench.arrays["wrench"][:, :3], wrench.arrays["wrench"][:, 3:]
    # the same wrench about the new origin, in the new axes: M' = M - offset x F
    moment_there = moment - np.cross(offset, force)
    values = np.hstack([force @ rotation, moment_there @ rotation])
    return _others(topics, "/ft_sensor/wrench") + [
        replace(wrench, frame_id=frame, arrays={"wrench": values}),
        _static_transform(topics, "ft_sensor", frame, rotation, offset)]


def wrench_rotated(topics, degrees=4.0):
    """The wrench logged in a frame turned ``degrees`` about z from the one it is labelled."""
    wrench = _topic(topics, "/ft_sensor/wrench")
    rotation = _rotation((0.0, 0.0, degrees))
    values = wrench.arrays["wrench"]
    rotated = np.hstack([values[:, :3] @ rotation, values[:, 3:] @ rotation])
    return _others(topics, "/ft_sensor/wrench") + [replace(wrench, arrays={"wrench": rotated})]


def shifted_stamps(topics, topic, seconds, log_time=True):
    """``topic``'s header stamps moved by ``seconds`` (its log times stay the true times)."""
    data = _topic(topics, topic)
    return _others(topics, topic) + [
        replace(data, stamp_ns=data.stamp_ns + int(seconds * 1e9),
                log_time_ns=data.stamp_ns if log_time else None)]


def zero_stamps(topics):
    """Every header stamp zero; the recorder's log times are the true times."""
    return [replace(t, stamp_ns=np.zeros_like(t.stamp_ns), log_time_ns=t.stamp_ns)
            for t in topics]


def device_clock(topics, topic="/ft_sensor/wrench", uptime_s=5321.25):
    """``topic`` stamped by its device's time since power-on."""
    data = _topic(topics, topic)
    start = data.stamp_ns[0]
    return _others(topics, topic) + [
        replace(data, stamp_ns=data.stamp_ns - start + int(uptime_s * 1e9),
                log_time_ns=data.stamp_ns)]
