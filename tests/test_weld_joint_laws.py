"""The weld with joint laws beyond the linear spring: the taught state under the arm's weight,
the deflection from it to the loaded state (``fsw_plan.weld.simulation``), the first-order
prediction by the laws (``fsw_plan.index.joint_deflection``) and the compensation."""

import json

import numpy as np
import pytest
import scipy.optimize
from conftest import CELL, NOMINAL_STIFFNESS, ROOT, SEAM, random_poses
from exact_joint_laws import Spring, lost_motion, multilinear
from exact_statics import finite_difference_jacobian

from fsw_ident.model.gravity import gravity_torque
from fsw_ident.model.joint_laws import JointLaw, JointModels
from fsw_ident.model.stiffness_file import JointStiffness, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.robot_stiffness import deflection_model
from fsw_plan.index.deflection import seam_axes
from fsw_plan.index.joint_deflection import joint_deflection, loaded_compliance
from fsw_plan.weld.simulation import (compensated_command, loaded_joints, taught_state,
                                      weld_schedule)
from fsw_plan.weld.verify import PlanPoses, simulate

TRUTH = ROOT / "data" / "samples" / "truth-gearbox.json"
FORCE = np.array([-7500.0, 500.0, 10000.0])        # the shipped process forces, N


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


@pytest.fixture(scope="module")
def truth():
    return read_stiffness(TRUTH)


def _catalogue_laws(document):
    """The truth file's laws written from their definitions (tests/exact_joint_laws.py), and its
    spring, without the toolkit's law classes."""
    k = document["k_theta"]
    entries = document["joint_models"]["joints"]
    laws = []
    for i, name in enumerate(document["joint_names"]):
        entry = entries.get(name, {"law": "linear"})
        if entry["law"] == "lost-motion":
            laws.append(lambda t, k=k[i], e=entry: lost_motion(t, k, e["width_rad"],
                                                                e["torque_scale_nm"]))
        elif entry["law"] == "multilinear":
            laws.append(lambda t, e=entry: multilinear(t, e["stiffness_nm_per_rad"],
                                                       e["breakpoints_nm"]))
        else:
            laws.append(lambda t, k=k[i]: t / k)
    spring = entries["joint_2"]["compensator"]
    return laws, Spring(spring["base_distance_m"], spring["arm_distance_m"],
                        spring["angle_offset_rad"], spring["preload_n"], spring["rate_n_per_m"])


def test_the_weld_equilibrium_agrees_with_an_independent_solve(cell, truth):
    """theta - q = f(J(theta)^T F - g(theta) + tau_c(theta)), solved by scipy's root finder with
    the laws from their catalogue definitions, Pinocchio's exact gravity at theta and a Jacobian
    from central differences of the forward kinematics: from the taught command it holds the
    taught pose without the force, and reaches the weld's equilibrium with it."""
    robot = cell.robot
    laws, spring = _catalogue_laws(json.loads(TRUTH.read_text()))
    theta_taught = random_poses(robot, 2, seed=8)
    force = np.array([FORCE, -FORCE[[2, 0, 1]]])
    joints = deflection_model(truth)
    taught = taught_state(robot, theta_taught, joints)
    theta = loaded_joints(robot, "tcp", taught.command, force, joints, reference=taught)

    def residual(angles, command, load):
        torque = (finite_difference_jacobian(robot, angles, "tcp").T @ load
                  - gravity_torque(robot, angles[None])[0])
        torque[1] += spring.torque(angles[1])
        return angles - command - np.array([law(t) for law, t in zip(laws, torque)])

    for i in range(2):
        unloaded = scipy.optimize.root(residual, taught.command[i], (taught.command[i], 0 * FORCE),
                                       tol=1e-14).x
        assert np.abs(unloaded - theta_taught[i]).max() < 1e-9
        independent = scipy.optimize.root(residual, taught.command[i],
                                          (taught.command[i], force[i]), tol=1e-14).x
        assert np.abs(theta[i] - independent).max() < 1e-8
        assert np.abs(theta[i] - theta_taught[i]).max() > 1e-4      # a real deflection


def _lost_motion_robot(width=2.9e-4, scale=45.0):
    k = read_stiffness(NOMINAL_STIFFNESS).k_theta
    laws = [JointLaw("linear", kk) for kk in k]
    laws[4] = JointLaw("lost-motion", k[4], width, scale)
    return JointModels(tuple(laws)), k



def test_the_tangent_compliance_with_friction_is_the_laws_slope_at_its_springs_torque():
    """Lost motion with a friction torque tau_f, taught at zero torque and loaded by L > tau_f:
    the joint slips onto its loading branch, its spring carries L - tau_f, and its tangent
    compliance is the law's slope there (rad/(N*m), the lost-motion formula by hand), not at L
    where the zone's share is another."""
    friction, scale, width = 20.0, 45.0, 2.9e-4
    models, k = _lost_motion_robot(width, scale)
    laws = list(models.laws)
    laws[4] = JointLaw("lost-motion", k[4], width, scale, friction_torque=friction)
    models = JointModels(tuple(laws))
    taught, load = np.zeros(6), np.zeros(6)
    load[4] = 60.0
    _, loaded = joint_deflection(models, taught, load, np.zeros(6))
    compliance = np.diag(loaded_compliance(models, taught, loaded, np.zeros(6)))
    spring = load[4] - friction
    expected = 1 / k[4] + 0.5 * width / scale / np.cosh(spring / scale) ** 2
    assert compliance[4] == pytest.approx(expected, rel=1e-9)
    at_load = 1 / k[4] + 0.5 * width / scale / np.cosh(load[4] / scale) ** 2
    assert abs(expected - at_load) > 0.1 * at_load

def test_the_soft_zone_counts_when_the_load_reverses_a_joints_torque():
    """One joint analytically: taught at -500 N*m, loaded by +1000 N*m, it turns by the
    slope's 1000/k and (nearly) the whole zone b; loaded by -1000 N*m (no reversal) by the slope
    alone (the zone's tail)."""
    models, k = _lost_motion_robot()
    taught = np.array([0.0, 0.0, 0.0, 0.0, -500.0, 0.0])
    for load, zone in ((1000.0, 2.9e-4), (-1000.0, 0.0)):
        w = np.zeros(6)
        w[4] = load
        turn, loaded = joint_deflection(models, taught, w, np.zeros(6))
        assert loaded[4] == taught[4] + load
        assert turn[4] == pytest.approx(load / k[4] + np.sign(load) * zone, abs=1e-8)
        assert np.allclose(np.delete(turn, 4), np.delete(w / k, 4), rtol=1e-9, atol=0)
        # the tangent compliance at the loaded torque: the slope's, the zone long taken up
        assert np.allclose(np.diag(loaded_compliance(models, taught, loaded, np.zeros(6))), 1 / k,
                           rtol=1e-6)


def test_the_weld_counts_the_zone_from_the_taught_to_the_loaded_state(cell):
    """On the arm, a wrist joint whose gravity torque the process force reverses turns by the
    zone more than a linear joint's, one whose torque keeps its sign does not: the tool moves by
    the joint's Jacobian column times what the zone adds."""
    robot = cell.robot
    models, k = _lost_motion_robot()
    q = random_poses(robot, 40, seed=2)
    force = np.tile(FORCE, (40, 1))
    linear = np.diag(1 / k)
    taught = taught_state(robot, q, models)
    theta = loaded_joints(robot, "tcp", taught.command, force, models, reference=taught)
    theta_linear = loaded_joints(robot, "tcp", q, force, linear)
    load = np.einsum("kri,kr->ki", robot.jacobian(q, "tcp")[:, :3], force)
    before, after = taught.torque[:, 4], taught.torque[:, 4] + load[:, 4]
    reversed_, kept = ((np.sign(before) != np.sign(after)) & (np.minimum(abs(before), abs(after))
                                                             > 300),
                       (np.sign(before) == np.sign(after)) & (abs(before) > 300))
    assert reversed_.sum() >= 3 and kept.sum() >= 3
    extra = (theta - taught.theta) - (theta_linear - q)
    assert np.allclose(extra[reversed_, 4], 2.9e-4 * np.sign(after[reversed_]), rtol=0.01)
    assert np.abs(extra[kept, 4]).max() < 0.01 * 2.9e-4
    # the other joints turn as linear ones, to the weight's slope and the geometry's change
    assert np.abs(np.delete(extra, 4, axis=1)).max() < 0.01 * 2.9e-4 + 3e-3 * np.abs(
        theta_linear - q).max()


def test_linear_laws_weld_as_the_compliance_does(cell):
    """A file whose joint_models are all linear welds by its compliance; the laws' path given
    linear laws from the rigid arm is the same equilibrium."""
    robot = cell.robot
    nominal = read_stiffness(NOMINAL_STIFFNESS)
    document = json.loads(NOMINAL_STIFFNESS.read_text())
    document["joint_models"] = {"version": 1, "joints": {"joint_5": {"law": "linear"}}}
    model = deflection_model(JointStiffness(nominal.joint_names, nominal.k_theta,
                                            {"joint_models": document["joint_models"]}))
    assert isinstance(model, np.ndarray) and np.array_equal(model, nominal.compliance())
    q = random_poses(robot, 4, seed=4)
    force = np.tile(FORCE, (4, 1))
    by_laws = loaded_joints(robot, "tcp", q, force, JointModels.linear(nominal.k_theta))
    assert np.abs(by_laws - loaded_joints(robot, "tcp", q, force, model)).max() < 1e-15
    turn, _ = joint_deflection(model, np.zeros((4, 6)), force[:, :1] * np.ones(6), q)
    assert np.allclose(turn, force[:, :1] * np.ones(6) @ model.T, rtol=1e-15)


def _poses(cell, count, seed):
    """Seam-like poses: random joints, the tool tip the seam point, a normal along the tool."""
    q = random_poses(cell.robot, count, seed=seed)
    rotation, point = cell.robot.frame_pose(q, "tcp")
    axes = seam_axes(-rotation[..., 2], rotation[..., 0])
    identity = np.broadcast_to(np.eye(3), (count, 3, 3))
    return PlanPoses(np.arange(count), np.zeros((count, 2)), q, point, axes, identity,
                     np.zeros((count, 3)))


def test_compensation_with_the_true_laws_lands_on_the_seam(cell, truth):
    """The robot of the gearbox truth, compensated with its own laws, welds to the solver's
    tolerance; uncompensated it misses by its deflection, and compensated with its linear
    high-load slopes by what the soft zones, the low slope and the compensator add."""
    poses = _poses(cell, 6, seed=6)
    schedule = weld_schedule(np.linspace(0.0, 5.0, 6), cell.process)
    linear = JointStiffness(truth.joint_names, truth.k_theta)
    errors = {}
    for name, model in (("plan", None), ("compensated", truth), ("linear", linear)):
        weld = simulate(cell, poses, schedule, truth, model, name)
        errors[name] = 1e3 * np.linalg.norm(weld.error, axis=1).max()
    assert errors["compensated"] < 1e-6
    assert errors["plan"] > 0.3
    assert 0.005 < errors["linear"] < 0.5 * errors["plan"]


def test_compensated_command_converges_under_the_laws(cell, truth):
    robot = cell.robot
    joints = deflection_model(truth)
    q = random_poses(robot, 5, seed=9)
    taught = taught_state(robot, q, joints)
    rotation, position = robot.frame_pose(q, "tcp")
    force = np.tile(FORCE, (5, 1))
    command, iterations = compensated_command(robot, "tcp", taught.command, rotation, position,
                                              force, joints, reference=taught)
    assert iterations <= 8
    loaded = loaded_joints(robot, "tcp", command, force, joints, reference=taught)
    assert np.abs(robot.frame_pose(loaded, "tcp")[1] - position).max() < 1e-9


def test_the_planners_deviation_is_the_exact_weld_from_the_taught_state(cell, truth):
    """WeldProblem with joint laws: every feasible branch's predicted deviation (the Jacobian
    held) against the exact equilibrium from the taught state, to the geometry's first order;
    wrist twins evaluated apart (gravity and joint 5's torque differ); V_f from the tangent
    stiffness at the loaded state, here taken by central differences of the catalogue laws."""
    from fsw_plan.cell.seam import read_seam
    from fsw_plan.index.deflection import process_force
    from fsw_plan.index.evaluate import pose_stiffness
    from fsw_plan.search.weld_problem import ProblemSettings, WeldProblem
    problem = WeldProblem(cell, truth, read_seam(SEAM),
                          ProblemSettings(objective="vf", kfd="compliance")).at_points([40, 200])
    x = np.random.default_rng(3).uniform(problem.lower, problem.upper, (2, 4, 2))
    evaluation = problem.evaluate(x)
    valid = evaluation.valid
    assert valid.sum() >= 4
    q = evaluation.q[valid]
    _, normal, tangent = problem.points(x)
    normals = np.broadcast_to(normal[:, :, None], valid.shape + (3,))[valid]
    tangents = np.broadcast_to(tangent[:, :, None], valid.shape + (3,))[valid]
    force = process_force(normals, tangents, cell.process)
    joints = deflection_model(truth)
    taught = taught_state(cell.robot, q, joints)
    theta = loaded_joints(cell.robot, "tcp", taught.command, force, joints, reference=taught)
    moved = cell.robot.frame_pose(theta, "tcp")[1] - cell.robot.frame_pose(q, "tcp")[1]
    exact = np.einsum("kij,kj->ki", seam_axes(normals, tangents), moved)
    relative = np.linalg.norm(evaluation.deviation[valid] - exact, axis=1) / np.linalg.norm(
        exact, axis=1)
    assert relative.max() < 0.01
    # the tangent stiffness at the loaded torques, by central differences of the laws
    laws, spring = _catalogue_laws(json.loads(TRUTH.read_text()))
    jacobian = cell.robot.jacobian(q, "tcp")
    load = np.einsum("kri,kr->ki", jacobian[:, :3], force)
    _, loaded = joint_deflection(joints, taught.torque, load, q)
    step = 1e-3
    stiffness = np.stack([2 * step / (law(loaded[:, i] + step) - law(loaded[:, i] - step))
                          for i, law in enumerate(laws)], -1)
    stiffness[:, 1] -= (spring.torque(q[:, 1] + step) - spring.torque(q[:, 1] - step)) / (2 * step)
    direct = np.array([pose_stiffness(j[None], np.diag(k), n[None], "compliance").vf[0]
                       for j, k, n in zip(jacobian, stiffness, normals)])
    assert np.allclose(evaluation.vf[valid], direct, rtol=1e-4)


def test_evaluate_reports_the_laws_tangent_stiffness_and_the_deflection(truth, capsys,
                                                                         tmp_path):
    """fsw-plan evaluate with joint laws: the deflection under --wrench from the taught pose
    (the exact equilibrium's, to the geometry's first order) and the joints' tangent stiffness;
    the same file without its laws: its K_theta as it is, another deflection."""
    from fsw_ident.model.robot import load_robot
    from fsw_plan import cli
    robot = load_robot(ROOT / "data" / "robots" / "zk3000_500.urdf")
    q_deg, force = [10, -70, 100, 20, 50, -30], [3000.0, -2000.0, -10000.0]
    slopes = tmp_path / "slopes.json"
    slopes.write_text(json.dumps({"joint_names": list(truth.joint_names),
                                  "k_theta": truth.k_theta.tolist()}))
    results = {}
    for name, path in (("laws", TRUTH), ("linear", slopes)):
        assert cli.main(["evaluate", "--stiffness", str(path), "--q",
                         ",".join(map(str, q_deg)), "--deg", "--normal", "0,0,1", "--wrench",
                         ",".join(map(str, force + [0, 0, 0])), "--json"]) == 0
        results[name] = json.loads(capsys.readouterr().out)
    assert results["laws"]["joint_laws"] and not results["linear"]["joint_laws"]
    assert results["linear"]["joint_stiffness_nm_per_rad"] == truth.k_theta.tolist()
    q = np.radians(q_deg)[None]
    joints = deflection_model(truth)
    taught = taught_state(robot, q, joints)
    theta = loaded_joints(robot, "tcp", taught.command, np.array([force]), joints,
                          reference=taught)
    moved = 1e3 * (robot.frame_pose(theta, "tcp")[1] - robot.frame_pose(q, "tcp")[1])[0]
    deflection = np.array(results["laws"]["deflection_mm"])
    assert np.linalg.norm(deflection - moved) < 0.01 * np.linalg.norm(moved)
    linear = np.array(results["linear"]["deflection_mm"])
    assert np.linalg.norm(deflection - linear) > 0.01 * np.linalg.norm(linear)   # the laws


def test_a_law_too_soft_for_the_statics_is_refused_not_welded(cell, truth):
    """Joint 5 a thousand times softer than the arm's load turns it by (1e3 N*m/rad up to
    5000 N*m): the fixed point cannot follow it; the weld says so (InputError naming the weld
    and the file) instead of returning the last iterate."""
    from fsw_ident.errors import InputError
    document = json.loads(TRUTH.read_text())
    document["joint_models"]["joints"]["joint_5"] = {
        "law": "multilinear", "stiffness_nm_per_rad": [1e3, truth.k_theta[4]],
        "breakpoints_nm": [5000.0]}
    soft = JointStiffness(truth.joint_names, truth.k_theta,
                          {"joint_models": document["joint_models"]})
    poses = _poses(cell, 3, seed=6)
    schedule = weld_schedule(np.linspace(0.0, 2.0, 3), cell.process)
    with pytest.raises(InputError, match=r"weld plan: the true stiffness file's \(--stiffness\) "
                                         "joint laws: the statics did not converge"):
        simulate(cell, poses, schedule, soft, None, "plan")
