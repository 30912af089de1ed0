"""Synthetic static load test logs for the tests (the physics is fsw_ident.rig.load_test)."""

from dataclasses import replace

import numpy as np

from fsw_ident.fit.experiment_design import NoiseModel
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.rig.load_test import LoadProtocol, MeasurementNoise, simulate_static_test

POSES_DEG = [[0, -60, 90, 0, 45, 0], [30, -40, 70, 20, -50, 40],
             [-40, -80, 100, -60, 60, -90], [60, -20, 40, 90, 30, 120]]
#: Largest load per direction in the sensor frame: forces (N), then moments (N*m).
LOADS = np.diag([2000.0, 2000.0, 4000.0, 300.0, 300.0, 300.0])
TRUE_K = np.array([1.25e7, 9.8e6, 9.0e6, 8.2e6, 4.0e6, 2.6e6])
SHORT = LoadProtocol(np.radians(POSES_DEG), LOADS, increments=(0.5, 1.0), hold_s=1.5,
                     ramp_s=0.5, move_s=2.0,
                     rates_hz={"joint_states": 250.0, "wrench": 500.0,
                               "joint_deflection": 250.0, "tracker": 50.0})


def protocol(**changes) -> LoadProtocol:
    """The short test protocol with some fields changed (``poses_deg`` in degrees)."""
    if "poses_deg" in changes:
        changes["poses"] = np.radians(changes.pop("poses_deg"))
    return replace(SHORT, **changes)


def write_synthetic_log(path, robot, k_theta=TRUE_K, seed=0, test_protocol=SHORT,
                        noise=MeasurementNoise(), target_frame="tracker_target", **kwargs):
    """Simulate ``test_protocol`` on ``robot`` with ``k_theta`` and write it to ``path``."""
    topics = simulate_static_test(robot, test_protocol, k_theta, np.random.default_rng(seed),
                                  target_frame=target_frame, noise=noise, **kwargs)
    write_log(path, topics)
    return path


#: Three poses, one increment per load direction: a fast protocol that identifies every joint.
TINY = protocol(poses_deg=POSES_DEG[:3], increments=(1.0,), hold_s=1.3, ramp_s=0.3, move_s=1.0)



def design_noise(noise=MeasurementNoise()):
    """The simulator's noise as the experiment design's noise model."""
    return NoiseModel(np.array([noise.force_n] * 3 + [noise.torque_nm] * 3),
                      noise.deflection_rad, noise.tracker_m)
