"""Static load test logs from exact statics, independent of :mod:`fsw_ident.rig.load_test`.

The virtual rig and the fit share ``fsw_ident.rig.load_test``'s physics; a test of the fit's
uncertainty against it alone could pass with a shared mistake. This generator solves the
equilibrium ``K (theta - q) = J(theta)^T W - g(theta)`` with Pinocchio's exact gravity at the
link-side angles (no linearisation) to machine precision, at every level of the schedule, and
logs it with white noise, a constant wrench bias and rare spikes:

* ``/joint_states``: the commanded angles with encoder noise (no effort);
* ``/ft_sensor/wrench``: the load in the sensor frame, plus bias, noise and spikes;
* ``/joint_deflection``: link minus motor angles with encoder noise;
* ``/tracker/point``: the target frame's origin at the link-side angles, in the base frame,
  with tracker noise.

Between the levels (ramps and moves, which the fit does not use) the angles and the load are
interpolated linearly.
"""

import numpy as np

from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_writer import TopicData
from fsw_ident.model.gravity import gravity_torque
from fsw_ident.rig.load_test import LoadProtocol, MeasurementNoise


def finite_difference_jacobian(robot, angles: np.ndarray, frame: str,
                               step: float = 1e-7) -> np.ndarray:
    """``(3, n)`` the translational Jacobian of ``frame``'s origin at ``angles`` (n,) rad by
    central differences of the forward kinematics (not the model's analytic Jacobian)."""
    columns = []
    for j in range(len(angles)):
        offset = np.zeros(len(angles))
        offset[j] = step
        columns.append((robot.frame_pose(angles + offset, frame)[1]
                        - robot.frame_pose(angles - offset, frame)[1]) / (2 * step))
    return np.stack(columns, -1)


def equilibrium(robot, q: np.ndarray, wrench: np.ndarray, k_theta: np.ndarray,
                wrench_frame: str, tolerance_rad: float = 1e-15,
                iterations: int = 60) -> np.ndarray:
    """``(N, n)`` link minus motor angles (rad) that solve the statics of joints of stiffness
    ``k_theta`` (n,) N*m/rad at motor angles ``q`` (N, n) under wrenches (N, 6) fixed in the
    wrench frame, and gravity: fixed-point iteration until no angle changes by more than
    ``tolerance_rad`` (it contracts by about ``|C dg/dq|``, a few 1e-3 for a heavy arm)."""
    deflection = np.zeros_like(q)
    for _ in range(iterations):
        theta = q + deflection
        torque = (np.einsum("nir,nr->ni", robot.wrench_torque_map(theta, wrench_frame), wrench)
                  - gravity_torque(robot, theta))
        updated = torque / k_theta
        if np.max(np.abs(updated - deflection)) <= tolerance_rad:
            return updated
        deflection = updated
    raise RuntimeError("the statics did not converge")


def exact_statics_topics(robot, protocol: LoadProtocol, k_theta: np.ndarray,
                         rng: np.random.Generator, wrench_frame: str = "ft_sensor",
                         target_frame: str = "tracker_target",
                         noise: MeasurementNoise = MeasurementNoise(),
                         start_s: float = 1.7e9, deflection_of=None) -> list[TopicData]:
    """The log contract's topics of ``protocol`` on joints of diagonal stiffness ``k_theta``
    (n,) N*m/rad, ready for :func:`fsw_ident.logs.mcap_writer.write_log`; ``deflection_of(q,
    wrench)`` ((N, n), (N, 6) -> (N, n) rad), if given, solves the statics instead (joints
    that are not linear springs: ``exact_joint_laws``)."""
    times, poses, loads = protocol.schedule
    knots = (equilibrium(robot, poses, loads, np.asarray(k_theta, float), wrench_frame)
             if deflection_of is None else deflection_of(poses, loads))
    n = robot.n_joints
    out = []

    def sample_times(key):
        rate = protocol.rates_hz.get(key, 0.0)
        t = np.arange(0.0, protocol.duration_s, 1.0 / rate) if rate > 0 else None
        return t

    def stamps(t):
        return np.round((start_s + t) * 1e9).astype(np.int64)

    def at(t, values):
        return np.stack([np.interp(t, times, values[:, j]) for j in range(values.shape[1])],
                        axis=-1)

    t = sample_times("joint_states")
    out.append(TopicData("/joint_states", cdr.JOINT_STATE, stamps(t), "", {
        "position": at(t, poses) + rng.normal(scale=noise.joint_angle_rad, size=(len(t), n)),
        "velocity": np.zeros((len(t), 0)), "effort": np.zeros((len(t), 0))}, robot.joint_names))
    t = sample_times("wrench")
    wrench = at(t, loads) + np.asarray(noise.wrench_bias)
    wrench += rng.normal(size=wrench.shape) * np.array([noise.force_n] * 3 + [noise.torque_nm] * 3)
    spikes = rng.random(len(t)) < noise.spike_probability
    wrench[spikes, :3] += rng.normal(scale=noise.spike_n, size=(int(spikes.sum()), 3))
    out.append(TopicData("/ft_sensor/wrench", cdr.WRENCH_STAMPED, stamps(t), wrench_frame,
                         {"wrench": wrench}))
    t = sample_times("joint_deflection")
    if t is not None:
        measured = at(t, knots) + rng.normal(scale=noise.deflection_rad, size=(len(t), n))
        out.append(TopicData("/joint_deflection", cdr.JOINT_STATE, stamps(t), "", {
            "position": measured, "velocity": np.zeros((len(t), 0)),
            "effort": np.zeros((len(t), 0))}, robot.joint_names))
    t = sample_times("tracker")
    if t is not None:
        _, point = robot.frame_pose(at(t, poses) + at(t, knots), target_frame)
        out.append(TopicData("/tracker/point", cdr.POINT_STAMPED, stamps(t), "base_link",
                             {"point": point + rng.normal(scale=noise.tracker_m,
                                                          size=point.shape)}))
    return out
