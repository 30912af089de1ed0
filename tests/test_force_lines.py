"""What a weld lacks for a joint it does not identify: how the process force's line lies to each
joint's axis (``fsw_ident.fit.force_lines``), the torque a seam would need
(``fsw_ident.lifecycle.monitoring.needed_torque``), and a weld with the tool point off joint 6's
axis, which identifies it as that torque said."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import CELL, NOMINAL_K, NOMINAL_STIFFNESS

from fsw_ident.fit.force_lines import force_lines
from fsw_ident.lifecycle.monitoring import IDENTIFIED, UNSEEN, monitor_welds
from fsw_ident.logs import write_log
from fsw_ident.model import JointStiffness, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.weld.recording import CellSensors, weld_topics
from fsw_plan.weld.simulation import ForceProfile
from fsw_plan.weld.verify import plan_poses

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_outputs"
RATES = {"joint_states": 100.0, "wrench": 500.0, "joint_deflection": 100.0, "tracker": 0.0}


def test_a_force_across_an_axis_at_a_distance():
    """One joint about z through the origin; the frame at (0, 0.3, 0.2) with the world's axes;
    a force along x through the point (0, 0.3, 0.2) + (0, 0.1, 0) passes 0.4 m from the axis,
    across it; along z it runs parallel to it, 0.4 m away."""
    jacobian = np.zeros((2, 6, 1))
    jacobian[:, 3:, 0] = [0.0, 0.0, 1.0]
    jacobian[:, :3, 0] = np.cross([0.0, 0.0, 1.0], [0.0, 0.3, 0.2])
    lever = np.array([0.0, 0.1, 0.0])
    wrench = np.array([np.r_[f, np.cross(lever, f)] for f in ([50.0, 0.0, 0.0],
                                                                [0.0, 0.0, 20.0])])
    distance, angle = force_lines(jacobian, np.broadcast_to(np.eye(3), (2, 3, 3)), wrench)
    assert distance[:, 0] == pytest.approx([0.4, 0.4])
    assert angle[:, 0] == pytest.approx([np.pi / 2, 0.0])


def test_the_torque_about_each_joint_is_the_force_times_distance_times_sine():
    """On the shipped robot at random poses: |J_s^T W| of a pure force (the model's wrench map)
    equals |F| d sin(alpha) from the lines' geometry, for every joint."""
    robot = load_cell(CELL).robot
    rng = np.random.default_rng(7)
    q = rng.uniform(-1.0, 1.0, size=(20, robot.n_joints))
    force = rng.normal(scale=1e3, size=(20, 3))
    point = rng.normal(scale=0.1, size=(20, 3))          # where it acts, sensor axes, m
    wrench = np.column_stack([force, np.cross(point, force)])
    rotation, _ = robot.frame_pose(q, "ft_sensor")
    torque = np.einsum("kir,kr->ki", robot.wrench_torque_map(q, "ft_sensor"), wrench)
    distance, angle = force_lines(robot.jacobian(q, "ft_sensor"), rotation, wrench)
    expected = np.linalg.norm(force, axis=1)[:, None] * distance * np.sin(angle)
    assert np.allclose(np.abs(torque), expected, rtol=1e-9, atol=1e-9)


def _weld(path, cell, welded_by, seed):
    """The reference plan's weld in ``cell``, the joints moving as planned, on the robot of
    ``welded_by`` (a cell whose tool point may lie elsewhere)."""
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::20].reset_index(drop=True)
    poses = plan_poses(cell, table, "plan", REFERENCE)
    traverse = table["time_s"].to_numpy(float)[poses.rows] / 8.0
    truth = JointStiffness(tuple(cell.robot.joint_names), NOMINAL_K)
    return write_log(path, weld_topics(welded_by, poses, traverse, truth,
                                       np.random.default_rng(seed),
                                       ForceProfile(plunge_s=2.0, dwell_s=1.0, exit_s=1.0),
                                       CellSensors(rates_hz=RATES)))


def test_a_tool_point_off_joint_6s_axis_identifies_it_as_the_report_said(tmp_path):
    """The shipped seam's weld does not see joint 6 (its tool point on the axis) and says what
    torque would; the same seam welded with the tool point 20 mm off the axis turns joint 6 by
    more than that, and identifies it, its relative std near what that torque predicts."""
    cell = load_cell(CELL)
    current = read_stiffness(NOMINAL_STIFFNESS)
    seen = monitor_welds([_weld(tmp_path / "on-axis.mcap", cell, cell, 1)], cell.robot, current,
                         NOMINAL_STIFFNESS).visibility[5]
    assert seen.status == UNSEEN and seen.line_distance < 0.001
    robot = cell.robot
    tcp = robot.frames[robot.tcp_frame]
    offset = replace(tcp, translation=tcp.translation + tcp.rotation @ [0.02, 0.0, 0.0])
    off_axis = replace(cell, robot=replace(robot, frames={**robot.frames,
                                                          robot.tcp_frame: offset}))
    moved = monitor_welds([_weld(tmp_path / "off-axis.mcap", cell, off_axis, 1)], robot, current,
                          NOMINAL_STIFFNESS).visibility[5]
    assert moved.status == IDENTIFIED
    assert moved.torque_rms > seen.torque_to_identify
    # the torque needed for 30 % predicts the std the larger torque gives, within a factor 2
    predicted = 0.3 * seen.torque_to_identify / moved.torque_rms
    assert 0.5 < moved.relative_std / predicted < 2.0
