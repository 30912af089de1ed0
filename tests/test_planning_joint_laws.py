"""The planner's fast path with joint laws: each wrist twin's Jacobian and gravity torques from its
pair's forward kinematics (``fsw_plan.kinematics.wrist_twin``), gravity in closed form from the
joint frames, the compensator's share by Newton's method (``fsw_plan.index.joint_deflection``),
each against the computation it replaces: Pinocchio's gravity at the twin's own angles, the
Jacobian of the twin's angles, the fixed point of the share to 1e-15 rad, and every branch of
``WeldProblem.evaluate`` computed apart."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import CELL, ROBOT_URDF, ROOT, SEAM, random_poses

from fsw_ident.model import hysteresis
from fsw_ident.model.gravity import body_centres, gravity_of_bodies, gravity_torque
from fsw_ident.model.joint_laws import JointLaw, JointModels
from fsw_ident.model.kinematics import joint_frames, world_axes
from fsw_ident.model.robot import load_robot
from fsw_ident.model.statics import equilibrium_deflection
from fsw_ident.model.stiffness_file import JointStiffness, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.robot_stiffness import deflection_model
from fsw_plan.index.deflection import in_seam_axes, process_force
from fsw_plan.index.joint_deflection import joint_deflection, loaded_compliance, taught_torque
from fsw_plan.kinematics.wrist_twin import twins_statics

TRUTH = ROOT / "data" / "samples" / "truth-gearbox.json"


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


def _previous_turn(models, taught, load, theta):
    """The share of a compensator as it was found before: the fixed point of the whole vector
    to 1e-15 rad, the loaded branch by the hysteresis' branch of the change."""
    share = np.zeros(np.shape(load))
    for joint, compensator in models.compensators.items():
        share[..., joint] = compensator.stiffness(theta[..., joint])
    friction = models.friction_torque

    def change(torque):
        elastic = np.clip(taught, torque - friction, torque + friction)
        return (models.deflection(torque, hysteresis.branch(torque, elastic, friction))
                - models.deflection(taught))

    return equilibrium_deflection(lambda d: taught + load - share * d, change, np.shape(load),
                                  60, 1e-15)


def test_gravity_from_the_joint_frames_is_pinocchios(cell):
    q = random_poses(cell.robot, 50, seed=1)
    frames = joint_frames(cell.robot.chain, q)
    closed = gravity_of_bodies(cell.robot, world_axes(cell.robot.chain, frames), frames[1],
                               body_centres(cell.robot, frames))
    pinocchio = gravity_torque(cell.robot, q)
    assert np.abs(pinocchio).max() > 1e3
    assert np.abs(closed - pinocchio).max() < 1e-9 * np.abs(pinocchio).max()


def test_a_wrist_twin_has_the_jacobian_and_gravity_of_its_own_angles(cell):
    """The closed form's branches of random tool poses: each pair's first branch and its twin
    from the first's kinematics, against the Jacobian and Pinocchio's gravity at the twin; the
    wrist's bodies' centres of mass moved off the axes (the shipped arm has joint 5's on the
    wrist centre), so that each body's half turn counts."""
    robot = load_robot(ROBOT_URDF)
    for joint, lever in ((4, [0.03, -0.12, 0.05]), (5, [0.08, 0.06, -0.04]),
                         (6, [0.02, 0.05, 0.3])):
        inertia = robot.pin_model.inertias[joint]
        inertia.lever = np.array(lever)
        robot.pin_model.inertias[joint] = inertia
    rotation, position = robot.frame_pose(random_poses(robot, 20, seed=5), cell.ik.frame)
    q, valid = cell.ik.solve(rotation, position, -10 * np.ones(6), 10 * np.ones(6))
    pairs = q.reshape(20, -1, 2, 6)
    both = valid.reshape(20, -1, 2).all(axis=-1)
    assert both.sum() >= 20
    first, second = pairs[both][:, 0], pairs[both][:, 1]
    rows = np.repeat(np.arange(len(first)), 2)
    twin = np.tile([False, True], len(first))
    jacobian, gravity = twins_statics(robot, cell.ik.frame, first, rows, twin)
    direct = np.stack([first, second], 1).reshape(-1, 6)
    assert np.abs(jacobian - robot.jacobian(direct, cell.ik.frame)).max() < 1e-9
    pinocchio = gravity_torque(robot, direct)
    assert np.abs(gravity - pinocchio).max() < 1e-9 * np.abs(pinocchio).max()
    # the twins' gravity differs: computing it apart is not for nothing
    assert np.abs(pinocchio[1::2] - pinocchio[::2]).max() > 10.0


@pytest.mark.parametrize("gearbox", ["linear", "multilinear"])
def test_the_compensators_share_by_newton_is_the_previous_fixed_point(gearbox):
    """The gearbox truth's laws with friction on every joint (joint 2's compensator beside a
    linear or a multilinear gearbox, the friction's sticking zone reached): Newton's turn
    against the fixed point of the whole vector, to 1e-15 rad each."""
    truth = deflection_model(read_stiffness(TRUTH))
    laws = [replace(law, friction_torque=60.0) for law in truth.laws]
    if gearbox == "multilinear":
        laws[1] = JointLaw("multilinear", laws[1].stiffness, slopes=(4e6,), breakpoints=(2e3,),
                           friction_torque=60.0)
    models = JointModels(tuple(laws), truth.compensators)
    rng = np.random.default_rng(4)
    taught = rng.normal(0.0, 3e3, (400, 6))
    load = rng.normal(0.0, 2e3, (400, 6)) * rng.choice([1e-3, 1.0], (400, 1))
    theta = rng.uniform(-1.5, 0.5, (400, 6))
    turn, loaded = joint_deflection(models, taught, load, theta)
    previous = _previous_turn(models, taught, load, theta)
    assert np.abs(previous).max() > 1e-4 and np.sum(np.abs(load[:, 1]) < 60.0) > 20
    assert np.abs(turn - previous).max() < 1e-10
    share = models.compensators[1].stiffness(theta[:, 1])
    assert np.allclose(loaded[:, 1], taught[:, 1] + load[:, 1] - share * turn[:, 1],
                       rtol=1e-9, atol=1e-9)


def test_every_branch_evaluated_is_its_own_direct_computation(cell):
    """WeldProblem.evaluate with the gearbox truth's laws: each feasible branch's deviation
    (m) and V_f against its own Jacobian, Pinocchio's gravity at its angles and the previous
    fixed point of the share, computed branch by branch."""
    from fsw_plan.cell.seam import read_seam
    from fsw_plan.index.evaluate import pose_stiffness
    from fsw_plan.search.weld_problem import ProblemSettings, WeldProblem
    document = json.loads(TRUTH.read_text())
    document["joint_models"]["joints"]["joint_3"] = {"law": "linear", "friction_torque_nm": 40.0}
    truth = JointStiffness(tuple(document["joint_names"]), np.array(document["k_theta"]),
                           {"joint_models": document["joint_models"]})
    problem = WeldProblem(cell, truth, read_seam(SEAM), ProblemSettings(
        objective="vf", kfd="compliance", clearance=None)).at_points([30, 120, 250])
    x = np.random.default_rng(6).uniform(problem.lower, problem.upper, (3, 6, 2))
    evaluation = problem.evaluate(x)
    valid = evaluation.valid
    twins = valid.reshape(valid.shape[:-1] + (-1, 2)).all(axis=-1)
    assert valid.sum() >= 20 and twins.sum() >= 5
    q = evaluation.q[valid]
    _, normal, tangent = problem.points(x)
    normals = np.broadcast_to(normal[:, :, None], valid.shape + (3,))[valid]
    tangents = np.broadcast_to(tangent[:, :, None], valid.shape + (3,))[valid]
    jacobian = cell.robot.jacobian(q, cell.ik.frame)
    load = np.einsum("kri,kr->ki", jacobian[:, :3], process_force(normals, tangents,
                                                                   cell.process))
    joints = deflection_model(truth)
    taught = taught_torque(gravity_torque(cell.robot, q), joints, q)
    turn = _previous_turn(joints, taught, load, q)
    displacement = np.einsum("kij,kj->ki", jacobian[:, :3], turn)
    deviation = in_seam_axes(displacement, normals, tangents)
    assert np.abs(deviation).max() > 1e-4
    assert np.abs(evaluation.deviation[valid] - deviation).max() < 1e-9
    _, loaded = joint_deflection(joints, taught, load, q)
    compliance = loaded_compliance(joints, taught, loaded, q)
    vf = np.array([pose_stiffness(j[None], np.linalg.inv(c), n[None], "compliance").vf[0]
                   for j, c, n in zip(jacobian, compliance, normals)])
    assert np.allclose(evaluation.vf[valid], vf, rtol=1e-9)
