"""Inverse kinematics: closed form (OPW) and numerical, against the URDF's forward kinematics."""

import dataclasses
from functools import lru_cache

import numpy as np
import pytest
from conftest import CELL, random_poses
from hypothesis import given, settings
from hypothesis import strategies as st

from fsw_ident.errors import InputError
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.kinematics.opw import N_BRANCHES, opw_forward, opw_inverse
from fsw_plan.kinematics.robot_ik import build_ik, inside_limits


@lru_cache(maxsize=1)
def shipped_cell():
    return load_cell(CELL)


@pytest.fixture(scope="module")
def cell():
    return shipped_cell()


def _pose_error(robot, frame, q, rotation, position):
    r, p = robot.frame_pose(q, frame)
    return (np.linalg.norm(p - position, axis=-1),
            np.linalg.norm(r - rotation, axis=(-1, -2)))


def test_every_branch_reproduces_the_pose_through_the_urdf(cell):
    robot, ik = cell.robot, cell.ik
    q = random_poses(robot, 400, seed=3)
    rotation, position = robot.frame_pose(q, ik.frame)
    solutions, valid = ik.solve(rotation, position)
    assert solutions.shape == (400, N_BRANCHES, 6)
    position_error, rotation_error = _pose_error(robot, ik.frame, solutions,
                                                 rotation[:, None], position[:, None])
    assert valid.any(axis=1).all()
    assert position_error[valid].max() < 1e-9 and rotation_error[valid].max() < 1e-9
    inside = np.all((solutions >= robot.lower_limits) & (solutions <= robot.upper_limits), -1)
    assert inside[valid].all()
    # the configuration we started from is one of the solutions (up to whole turns)
    turns = np.angle(np.exp(1j * (solutions - q[:, None])))
    assert np.min(np.max(np.abs(np.where(valid[..., None], turns, 9.0)), -1), 1).max() < 1e-9


def test_all_eight_branches_are_distinct_where_the_arm_reaches_them(cell):
    # without joint limits every branch of a comfortable pose is a true, different solution
    params = cell.ik.opw
    q = np.radians([[10.0, -90.0, 120.0, 30.0, 40.0, 20.0]])
    rotation, position = opw_forward(params, q)
    solutions, reachable = opw_inverse(params, rotation, position)
    assert reachable.all()
    back_r, back_p = opw_forward(params, solutions)
    assert np.abs(back_p - position[:, None]).max() < 1e-12
    assert np.abs(back_r - rotation[:, None]).max() < 1e-12
    pairwise = np.abs(np.angle(np.exp(1j * (solutions[0, :, None] - solutions[0, None]))))
    assert (pairwise.max(-1) + np.eye(8) > 1e-6).all()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6), st.floats(0.05, 3.09),
       st.booleans())
def test_opw_round_trip_property(cell_q, wrist, flip):
    # away from the wrist singularity (q5 = 0 or pi), where joints 4 and 6 are not determined
    params = shipped_cell().ik.opw
    q = np.array(cell_q)
    q[4] = -wrist if flip else wrist
    rotation, position = opw_forward(params, q)
    solutions, reachable = opw_inverse(params, rotation, position)
    back_r, back_p = opw_forward(params, np.where(reachable[:, None], solutions, 0.0))
    assert np.abs(back_p - position)[reachable].max(initial=0) < 1e-9
    assert np.abs(back_r - rotation)[reachable].max(initial=0) < 1e-9
    assert reachable.any()          # q itself reaches its own pose


def test_wrong_opw_parameters_are_refused_against_the_urdf(cell):
    wrong = dataclasses.replace(cell.ik.opw, a2=-0.055)
    with pytest.raises(InputError, match="do not describe robot .* mm"):
        build_ik(cell.robot, "tcp", wrong, "cell file X [robot]")


def test_numerical_fallback_reproduces_poses(cell):
    robot = cell.robot
    ik = build_ik(robot, "tcp", None, "test")
    assert not ik.closed_form
    q = random_poses(robot, 20, seed=5, margin=0.3)
    rotation, position = robot.frame_pose(q, "tcp")
    solutions, valid = ik.solve(rotation, position)
    assert valid.any(axis=1).mean() >= 0.9
    position_error, rotation_error = _pose_error(robot, "tcp", solutions, rotation[:, None],
                                                 position[:, None])
    assert position_error[valid].max() < 1e-8 and rotation_error[valid].max() < 1e-8


def test_angles_move_by_whole_turns_into_the_limits():
    lower, upper = np.radians([0.0, -100.0]), np.radians([400.0, 100.0])
    q = np.radians([[-60.0, 90.0], [170.0, 170.0]])
    moved, valid = inside_limits(q, np.array([True, True]), lower, upper)
    assert np.allclose(np.degrees(moved[0]), [300.0, 90.0]) and valid[0]
    assert not valid[1]             # 170 deg on a +-100 deg joint has no turn that helps


def test_the_wrap_of_the_angles_is_numpys_remainder_bit_for_bit():
    """The IK wraps only the angles outside one turn; the numbers are those of ``%`` on all."""
    from fsw_plan.kinematics.opw import _turns_off
    rng = np.random.default_rng(4)
    angle = rng.uniform(-4 * np.pi, 4 * np.pi, 5000)
    angle[:9] = [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, np.nan, np.nextafter(0, -1),
                 np.nextafter(2 * np.pi, 0)]
    assert _turns_off(angle.copy()).tobytes() == (angle % (2 * np.pi)).tobytes()
