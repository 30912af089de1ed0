"""Robot models from URDF and modified-DH tables, and what they refuse."""

import numpy as np
import pytest
from conftest import ROBOT_MDH, ROBOT_URDF, random_poses

from fsw_ident.errors import InputError
from fsw_ident.model.robot import load_robot

# NOTES.md section 5, written out again here on purpose: (alpha rad, a m, d m, offset rad, sign)
MDH = [(0.0, 0.0, 1.045, 0.0, -1), (-np.pi / 2, 0.5, 0.0, 0.0, 1),
       (0.0, 1.3, 0.0, -np.pi / 2, 1), (-np.pi / 2, -0.055, 1.025, 0.0, -1),
       (np.pi / 2, 0.0, 0.0, 0.0, 1), (-np.pi / 2, 0.0, 0.29, np.pi, -1)]
TOOL_LENGTH = 0.456  # flange to TCP along the flange normal, m


def _mdh_transform(alpha, a, d, theta):
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([[ct, -st, 0, a],
                     [st * ca, ct * ca, -sa, -sa * d],
                     [st * sa, ct * sa, ca, ca * d],
                     [0, 0, 0, 1]])


def _mdh_tcp(q):
    transform = np.eye(4)
    for (alpha, a, d, offset, sign), angle in zip(MDH, q):
        transform = transform @ _mdh_transform(alpha, a, d, offset + sign * angle)
    tool = np.eye(4)
    tool[2, 3] = TOOL_LENGTH
    return transform @ tool


@pytest.mark.parametrize("path", [ROBOT_URDF, ROBOT_MDH])
def test_forward_kinematics_equals_the_modified_dh_table(path):
    robot = load_robot(path)
    for q in random_poses(robot, 25, seed=10):
        rotation, position = robot.frame_pose(q, "tcp")
        expected = _mdh_tcp(q)
        np.testing.assert_allclose(rotation, expected[:3, :3], atol=1e-12)
        np.testing.assert_allclose(position, expected[:3, 3], atol=1e-12)


def test_urdf_and_table_give_the_same_model():
    urdf, table = load_robot(ROBOT_URDF), load_robot(ROBOT_MDH)
    assert urdf.joint_names == table.joint_names
    np.testing.assert_allclose(urdf.lower_limits, table.lower_limits)
    np.testing.assert_allclose(urdf.upper_limits, table.upper_limits)
    q = random_poses(urdf, 10, seed=11)
    for frame in ("flange", "ft_sensor", "tcp"):
        np.testing.assert_allclose(urdf.jacobian(q, frame), table.jacobian(q, frame), atol=1e-12)


def test_shipped_robot_limits_and_frames(robot):
    np.testing.assert_allclose(np.degrees(robot.lower_limits), [-185, -130, -100, -350, -120, -350])
    np.testing.assert_allclose(np.degrees(robot.upper_limits), [185, 20, 144, 350, 120, 350])
    assert robot.tcp_frame == "tcp"
    for frame in ("base_link", "flange", "ft_sensor", "tcp"):
        assert frame in robot.frames
    _, flange = robot.frame_pose(np.zeros(6), "flange")
    np.testing.assert_allclose(flange, [0.5 + 1.3 + 1.025 + 0.29, 0, 1.045 - 0.055], atol=1e-12)


def test_unknown_frame_lists_the_frames(robot):
    with pytest.raises(InputError, match="no frame named 'nozzle'.*tcp"):
        robot.frame("nozzle")


def test_limit_violations_name_the_joint(robot):
    q = np.zeros(6)
    q[2] = np.radians(150)
    assert robot.limit_violations(q) == [(2, q[2])]


def test_joint_order_matches_by_name(robot):
    names = list(reversed(robot.joint_names))
    np.testing.assert_array_equal(robot.joint_order(names, "x"), [5, 4, 3, 2, 1, 0])
    with pytest.raises(InputError, match="x: joint\\(s\\) elbow are not joints"):
        robot.joint_order(list(robot.joint_names[:5]) + ["elbow"], "x")
    with pytest.raises(InputError, match="no value for joint\\(s\\) joint_6"):
        robot.joint_order(robot.joint_names[:5], "x")


URDF_HEAD = '<?xml version="1.0"?>\n<robot name="r"><link name="base"/>'


def _write_urdf(tmp_path, joints):
    """A chain of links with the given joint XML snippets (parent/child filled in)."""
    text = URDF_HEAD
    for i, joint in enumerate(joints, start=1):
        parent = "base" if i == 1 else f"l{i - 1}"
        text += (f'<link name="l{i}"/><joint name="j{i}" {joint[0]}><parent link="{parent}"/>'
                 f'<child link="l{i}"/>{joint[1]}</joint>')
    path = tmp_path / "arm.urdf"
    path.write_text(text + "</robot>")
    return path


REVOLUTE = ('type="revolute"', '<origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 1 1"/>'
            '<limit lower="-2" upper="2" effort="1" velocity="1"/>')


def test_an_arm_with_unaligned_axes_loads(tmp_path):
    import pinocchio as pin
    robot = load_robot(_write_urdf(tmp_path, [REVOLUTE] * 6))
    assert robot.joint_names == tuple(f"j{i}" for i in range(1, 7))
    assert robot.tcp_frame == "l6"
    data = robot.pin_model.createData()
    q = np.linspace(-1, 1, 6)
    expected = pin.computeFrameJacobian(robot.pin_model, data, q,
                                        robot.pin_model.getFrameId("l6"), pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(robot.jacobian(q), expected, atol=1e-12)


@pytest.mark.parametrize("joint, message", [
    (('type="prismatic"', '<axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" '
      'velocity="1"/>'), "joint 'j2' is PZ"),
    (('type="continuous"', '<axis xyz="0 0 1"/>'), "joint 'j2' is RUBZ"),
])
def test_non_revolute_joints_are_refused(tmp_path, joint, message):
    with pytest.raises(InputError, match=message):
        load_robot(_write_urdf(tmp_path, [REVOLUTE, joint]))


def test_files_that_do_not_load(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_robot(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(InputError, match="broken.urdf does not load"):
        load_robot(broken)
    other = tmp_path / "robot.sdf"
    other.write_text("")
    with pytest.raises(InputError, match="expected a .urdf"):
        load_robot(other)


def test_table_errors_name_the_file_and_joint(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text('length_unit = "m"\nangle_unit = "rad"\n[[joints]]\nname = "j1"\nalpha = 0\n')
    with pytest.raises(InputError, match="arm.toml: joint 1: missing 'a'"):
        load_robot(path)
    path.write_text('length_unit = "inch"\nangle_unit = "rad"\n')
    with pytest.raises(InputError, match="length_unit must be one of m, mm"):
        load_robot(path)
    path.write_text("name = [")
    with pytest.raises(InputError, match="not valid TOML"):
        load_robot(path)
