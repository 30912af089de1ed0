"""The simulated weld (``fsw_plan.weld.simulation``) and ``fsw-plan verify`` end to end."""

import json

import numpy as np
import pandas as pd
import pytest
import scipy.optimize
from cell_measurements import true_cell, write_true_cell
from conftest import CELL, NOMINAL_STIFFNESS, SEAM, random_poses
from exact_statics import finite_difference_jacobian

from fsw_ident.logs.mcap_reader import read_log
from fsw_ident.model.stiffness_file import read_stiffness
from fsw_plan import cli
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.seam import COLUMNS, read_seam
from fsw_plan.weld.simulation import (PHASES, ForceProfile, compensated_command, loaded_joints,
                                      weld_schedule)

FORCE = np.array([-7500.0, 500.0, 10000.0])        # the shipped process forces, N


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


def _forces(count, seed=0):
    """Process-sized forces in random directions, N."""
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(count, 3))
    return np.linalg.norm(FORCE) * directions / np.linalg.norm(directions, axis=1,
                                                               keepdims=True)


def test_equilibrium_agrees_with_an_independent_solve(cell):
    """K (theta - q) = J(theta)^T F, solved by scipy's root finder with a Jacobian from central
    differences of the forward kinematics (not the model's analytic Jacobian)."""
    robot = cell.robot
    q = random_poses(robot, 4, seed=3)
    force = _forces(4, seed=3)
    k = read_stiffness(NOMINAL_STIFFNESS)
    theta = loaded_joints(robot, "tcp", q, force, k.compliance())

    for i in range(len(q)):
        def residual(angles, i=i):
            return (k.matrix() @ (angles - q[i])
                    - finite_difference_jacobian(robot, angles, "tcp").T @ force[i])

        independent = scipy.optimize.root(residual, q[i], tol=1e-14).x
        assert np.abs(theta[i] - independent).max() < 1e-9
        assert np.abs(theta[i] - q[i]).max() > 1e-4            # a real deflection was solved


def test_the_compensated_command_lands_the_loaded_tool_on_the_target(cell):
    robot = cell.robot
    q = random_poses(robot, 5, seed=5)
    force = _forces(5, seed=5)
    truth = read_stiffness(NOMINAL_STIFFNESS)
    rotation, position = robot.frame_pose(q, "tcp")
    command, iterations = compensated_command(robot, "tcp", q, rotation, position, force,
                                              truth.compliance())
    assert iterations <= 6                                      # converges fast: a stiff arm
    loaded_rotation, loaded = robot.frame_pose(
        loaded_joints(robot, "tcp", command, force, truth.compliance()), "tcp")
    assert np.abs(loaded - position).max() < 1e-9
    assert np.abs(loaded_rotation - rotation).max() < 1e-9
    uncompensated = robot.frame_pose(loaded_joints(robot, "tcp", q, force,
                                                   truth.compliance()), "tcp")[1]
    assert np.linalg.norm(uncompensated - position, axis=1).min() > 1e-4
    # a model 5 % too stiff: the error left is, to first order, J (C_true - C_model) J^T F
    model = np.linalg.inv(1.05 * truth.matrix())
    command, _ = compensated_command(robot, "tcp", q, rotation, position, force, model)
    loaded = robot.frame_pose(loaded_joints(robot, "tcp", command, force,
                                            truth.compliance()), "tcp")[1]
    jacobian = robot.jacobian(q, "tcp")[:, :3]
    expected = np.einsum("kij,jl,kml,km->ki", jacobian, truth.compliance() - model, jacobian,
                         force)
    assert np.allclose(loaded - position, expected, rtol=0.02,
                       atol=0.02 * np.abs(expected).max())


def test_the_force_profile_plunges_dwells_traverses_and_exits(cell):
    times = np.linspace(0.0, 20.0, 41)
    profile = ForceProfile(fluctuation=0.1, spindle_hz=0.37)
    schedule = weld_schedule(times, cell.process, profile)
    phases = np.array(PHASES)[schedule.phase]
    assert list(dict.fromkeys(phases)) == list(PHASES)
    assert np.all(np.diff(schedule.time_s) > 0)
    forging = cell.process.forging_force
    plunge, traverse = schedule.force_seam[phases == "plunge"], schedule.force_seam[
        phases == "traverse"]
    assert np.all(np.diff(plunge[:, 2]) > 0) and plunge[-1, 2] == forging
    assert np.all(plunge[:, :2] == 0) and np.all(schedule.force_seam[phases == "exit", :2] == 0)
    assert schedule.force_seam[-1, 2] == 0.0
    assert np.allclose(traverse[:, 0], -cell.process.forward_to_normal * forging)
    assert np.allclose(traverse[:, 1], cell.process.lateral_force)
    expected = forging * (1 + 0.1 * np.sin(2 * np.pi * 0.37 * times))
    assert np.allclose(traverse[:, 2], expected)
    assert np.array_equal(schedule.point[phases == "traverse"], np.arange(41))
    assert set(schedule.point[phases == "plunge"]) == {0}
    assert set(schedule.point[phases == "exit"]) == {40}


# --- fsw-plan verify --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def plan_folder(tmp_path_factory):
    """A plan of every 15th point of the shipped seam with the nominal stiffness."""
    folder = tmp_path_factory.mktemp("verify")
    seam = read_seam(SEAM)
    rows = np.column_stack([1e3 * seam.points, seam.normals, seam.tangents])[::15]
    seam_file = folder / "seam.csv"
    seam_file.write_text("\n".join([",".join(COLUMNS)]
                                   + [",".join(f"{v:.9g}" for v in row) for row in rows]) + "\n")
    out = folder / "plan"
    assert cli.main(["--seam", str(seam_file), "--out", str(out), "--generations", "15",
                     "--population", "16"]) == 0
    return out


def _verify(capsys, *argv):
    code = cli.main(["verify", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_verify_agrees_with_the_plan_and_compensation_removes_the_error(plan_folder, capsys,
                                                                        tmp_path):
    out = tmp_path / "weld"
    code, stdout, err = _verify(capsys, plan_folder, "--stiffness", NOMINAL_STIFFNESS,
                                "--fluctuation", "0", "--out", out)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["meshes", "verify.json", "weld.csv",
                                                     "weld.mcap", "weld.png"]
    summary = json.loads((out / "verify.json").read_text())
    # the plan's stiffness is the robot's: the exact weld agrees with its first-order prediction
    assert summary["nominal_forces"]["plan_prediction"]["max_relative_difference"] < 0.05
    samples = pd.read_csv(out / "weld.csv")
    table = pd.read_csv(plan_folder / "plan.csv")
    plan = samples[(samples["weld"] == "plan") & (samples["phase"] == "traverse")]
    assert np.array_equal(plan["index"], table["index"])
    exact = plan[["err_travel_mm", "err_lateral_mm", "err_normal_mm"]].to_numpy()
    predicted = table[["dev_travel_mm", "dev_lateral_mm", "dev_normal_mm"]].to_numpy()
    relative = np.linalg.norm(exact - predicted, axis=1) / np.linalg.norm(predicted, axis=1)
    assert relative.max() < 0.05
    welds = summary["welds"]
    assert list(welds) == ["default", "default compensated", "plan", "plan compensated"]
    for name in ("default compensated", "plan compensated"):
        assert welds[name]["error_mm"]["total"]["max"] < 0.01
        assert welds[name]["error_mm"]["total"]["max"] < 1e-6     # at the solver's tolerance
    assert welds["plan"]["error_mm"]["total"]["max"] > 0.5
    assert "plan compensated" in stdout and "weld.mcap" in stdout
    log = read_log(out / "weld.mcap", {"/weld/plan/tool": "geometry_msgs/msg/PointStamped",
                                       "/weld/seam": "geometry_msgs/msg/PointStamped"})
    tool = log.decoded["/weld/plan/tool"].groups[0].arrays["point"]
    assert np.allclose(1e3 * tool, samples[samples["weld"] == "plan"][
        ["tool_x_mm", "tool_y_mm", "tool_z_mm"]].to_numpy(), atol=1e-6)


def test_a_fitted_stiffness_leaves_an_error_after_compensation(plan_folder, capsys, tmp_path):
    truth = tmp_path / "truth.json"
    nominal = json.loads(open(NOMINAL_STIFFNESS).read())
    truth.write_text(json.dumps({"joint_names": nominal["joint_names"],
                                 "k_theta": [0.9 * k for k in nominal["k_theta"]]}))
    out = tmp_path / "weld"
    code, _, err = _verify(capsys, plan_folder, "--stiffness", truth, "--compensate",
                           NOMINAL_STIFFNESS, "--out", out)
    assert code == 0, err
    welds = json.loads((out / "verify.json").read_text())["welds"]
    plan, compensated = welds["plan"]["error_mm"], welds["plan compensated"]["error_mm"]
    # a model 10 % too stiff leaves about a tenth of the deviation
    ratio = compensated["total"]["rms"] / plan["total"]["rms"]
    assert 0.07 < ratio < 0.14


def _cell_variant(tmp_path, old, new):
    text = open(CELL).read()
    assert old in text
    path = tmp_path / "cell.toml"
    path.write_text(text.replace(old, new).replace('"../', f'"{CELL.parent.parent}/')
                    .replace('urdf = "positioner', f'urdf = "{CELL.parent}/positioner')
                    .replace('mesh = "saddle', f'mesh = "{CELL.parent}/saddle'))
    return path


@pytest.mark.parametrize("case", ["moved positioner", "other cell name", "other joints",
                                  "not a plan folder", "the plan's table", "missing"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(plan_folder, capsys, tmp_path, case):
    argv = [plan_folder, "--stiffness", NOMINAL_STIFFNESS]
    if case == "moved positioner":
        argv += ["--cell", _cell_variant(tmp_path, "base_xyz_m = [1.8, 0.0, 0.0]",
                                         "base_xyz_m = [1.9, 0.0, 0.0]")]
        expected = "was planned for another cell"
    elif case == "other cell name":
        argv += ["--cell", _cell_variant(tmp_path, 'name = "zk3000_500 + 2-axis positioner"',
                                         'name = "cell B"')]
        expected = "was planned in cell 'zk3000_500 + 2-axis positioner', not in 'cell B'"
    elif case == "other joints":
        other = tmp_path / "other.json"
        other.write_text(json.dumps({"joint_names": [f"axis_{i}" for i in range(6)],
                                     "k_theta": [1e7] * 6}))
        argv = [plan_folder, "--stiffness", other]
        expected = "axis_0"
    elif case == "the plan's table":
        argv = [plan_folder / "plan.csv", "--stiffness", NOMINAL_STIFFNESS]
        expected = (f"plan.csv is a file, not a plan folder of fsw-plan (the folder fsw-plan "
                    f"--out wrote); give its folder {plan_folder}")
    elif case == "missing":
        argv = [tmp_path / "nowhere", "--stiffness", NOMINAL_STIFFNESS]
        expected = f"plan folder {tmp_path / 'nowhere'} does not exist"
    else:
        argv = [tmp_path, "--stiffness", NOMINAL_STIFFNESS]
        expected = "is not a plan folder of fsw-plan: plan.csv is missing"
    out = tmp_path / "weld"
    code, stdout, err = _verify(capsys, *argv, "--out", out)
    assert code == 2 and stdout == ""
    assert len(err.strip().splitlines()) == 1 and expected in err and "Traceback" not in err
    assert not out.exists() and not (plan_folder / "verify").exists()


def _plan_copy(plan_folder, tmp_path, cell_file):
    """``plan_folder`` copied with its summary's cell file (and the cell's name) replaced."""
    import shutil
    copy = tmp_path / "plan"
    shutil.copytree(plan_folder, copy, ignore=shutil.ignore_patterns("verify"))
    summary = json.loads((copy / "summary.json").read_text())
    summary["cell_file"] = str(cell_file)
    summary["cell"] = "cell B"
    (copy / "summary.json").write_text(json.dumps(summary))
    return copy


def test_verify_uses_the_plans_own_cell_file_by_default(plan_folder, capsys, tmp_path):
    """The plan's cell is the shipped one under another name: without --cell, verify welds it
    in that cell (the shipped cell would be refused by its name)."""
    variant = _cell_variant(tmp_path, 'name = "zk3000_500 + 2-axis positioner"',
                            'name = "cell B"')
    copy = _plan_copy(plan_folder, tmp_path, variant)
    code, stdout, err = _verify(capsys, copy, "--stiffness", NOMINAL_STIFFNESS)
    assert code == 0, err
    result = json.loads((copy / "verify" / "verify.json").read_text())
    assert (copy / "verify" / result["cell_file"]).resolve() == variant.resolve()


def test_a_plan_whose_cell_file_is_gone_asks_for_cell(plan_folder, capsys, tmp_path):
    copy = _plan_copy(plan_folder, tmp_path, tmp_path / "moved.toml")
    code, stdout, err = _verify(capsys, copy, "--stiffness", NOMINAL_STIFFNESS)
    assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1
    assert "moved.toml" in err and "give the cell with --cell" in err
    assert not (copy / "verify").exists()


def test_a_true_cell_whose_positioner_differs_puts_the_weld_off_the_seam(plan_folder, capsys,
                                                                        tmp_path):
    """Welded in a cell whose positioner is off the plan's (tests/cell_measurements.py), even
    the compensated weld misses the seam by what the positioner is off; in the plan's own cell
    as the true cell it is on it."""
    truth = write_true_cell(tmp_path / "true.toml", true_cell(2))
    results = {}
    for name, cell_file in (("off", truth), ("same", CELL)):
        out = tmp_path / name
        code, stdout, err = _verify(capsys, plan_folder, "--stiffness", NOMINAL_STIFFNESS,
                                    "--fluctuation", "0", "--true-cell", cell_file, "--out", out)
        assert code == 0, err
        results[name] = json.loads((out / "verify.json").read_text())
    assert results["off"]["true_cell_sha256"] != results["same"]["true_cell_sha256"]
    assert "in the true cell" in stdout
    off = results["off"]["welds"]["plan compensated"]["error_mm"]["total"]
    same = results["same"]["welds"]["plan compensated"]["error_mm"]["total"]
    assert same["max"] < 1e-6 and 2.0 < off["rms"] < 30.0


def test_compare_welds_the_same_poses_compensated_with_another_stiffness(plan_folder, capsys,
                                                                        tmp_path):
    """The gearbox truth (joint laws) compensated with itself and, compared, with its linear
    high-load slopes: the laws land on the seam, the slopes leave what the laws add."""
    truth = NOMINAL_STIFFNESS.parent.parent / "samples" / "truth-gearbox.json"
    slopes = tmp_path / "slopes.json"
    document = json.loads(truth.read_text())
    slopes.write_text(json.dumps({"joint_names": document["joint_names"],
                                  "k_theta": document["k_theta"]}))
    out = tmp_path / "weld"
    code, stdout, err = _verify(capsys, plan_folder, "--stiffness", truth, "--compare", slopes,
                                "--out", out)
    assert code == 0, err
    summary = json.loads((out / "verify.json").read_text())
    welds = summary["welds"]
    assert list(welds) == ["default", "default compensated", "plan", "plan compensated",
                           "default compared", "plan compared"]
    assert summary["compared_stiffness_file"] == "../slopes.json"     # seen from the folder
    assert welds["plan compensated"]["error_mm"]["total"]["max"] < 1e-6
    compared = welds["plan compared"]["error_mm"]["total"]["max"]
    assert 0.005 < compared < 0.5 * welds["plan"]["error_mm"]["total"]["max"]
    assert "plan compared" in stdout and "'compared': compensation with" in stdout
    assert set(pd.read_csv(out / "weld.csv")["weld"]) == set(welds)
