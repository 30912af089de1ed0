"""The command-line tools, in-process and through the installed console scripts."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import NOMINAL_K, ROBOT_MDH

from fsw_ident.cli import main as ident_main
from fsw_plan.cli import main as plan_main
from fsw_plan.index.evaluate import pose_stiffness

POSE = "-1.75,-15.77,48.52,-4.09,37.36,8.13"


def evaluate(capsys, *extra):
    code = plan_main(["evaluate", "--q", POSE, "--deg", "--normal", "0,0,1", *extra])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_output_is_the_chain_at_that_pose(capsys, robot):
    code, out, err = evaluate(capsys, "--json")
    assert code == 0 and err == ""
    report = json.loads(out)
    for key in ("K_fd", "semi_axes", "lambda_t1", "lambda_t2", "lambda_t3", "vf"):
        assert key in report
    q = np.radians([float(v) for v in POSE.split(",")])
    expected = pose_stiffness(robot.jacobian(q), np.diag(NOMINAL_K), np.array([0, 0, 1.0]))
    np.testing.assert_allclose(report["K_fd"], expected.k_fd, rtol=1e-12)
    assert report["lambda_t1"] == pytest.approx(expected.section.lambda_t1 / 1e3)
    assert report["lambda_t3"] == pytest.approx(expected.section.lambda_t3 / 1e3)
    assert report["vf"] == pytest.approx(float(expected.vf))
    assert report["semi_axes"] == sorted(report["semi_axes"], reverse=True)
    assert report["lambda_t1"] >= report["lambda_t2"]


def test_options_change_what_they_should(capsys, tmp_path):
    base = json.loads(evaluate(capsys, "--json")[1])
    compliance = json.loads(evaluate(capsys, "--json", "--kfd", "compliance")[1])
    flange = json.loads(evaluate(capsys, "--json", "--frame", "flange")[1])
    loaded = json.loads(evaluate(capsys, "--json", "--wrench", "0,0,10000,0,0,0")[1])
    magnitude = json.loads(evaluate(capsys, "--json", "--vf", "magnitude")[1])
    assert compliance["vf"] != base["vf"]
    np.testing.assert_allclose(flange["K_fd"], base["K_fd"], rtol=1e-9)  # block: tool length
    assert loaded["vf"] != pytest.approx(base["vf"], rel=1e-9)
    assert magnitude["vf"] == pytest.approx(np.hypot(base["lambda_t1"], base["lambda_t3"]))
    stiffer = tmp_path / "stiffer.json"
    stiffer.write_text(json.dumps({"joint_names": [f"joint_{i}" for i in range(6, 0, -1)],
                                   "k_theta": (2 * NOMINAL_K[::-1]).tolist()}))
    doubled = json.loads(evaluate(capsys, "--json", "--stiffness", str(stiffer))[1])
    np.testing.assert_allclose(doubled["K_fd"], 2 * np.array(base["K_fd"]), rtol=1e-12)
    table = json.loads(evaluate(capsys, "--json", "--robot", str(ROBOT_MDH))[1])
    assert table["vf"] == pytest.approx(base["vf"], rel=1e-12)
    # lambda_t1 along the travel direction: along the section's major axis it is the paper's
    along = ",".join(map(str, base["direction_t1"]))
    travel = json.loads(evaluate(capsys, "--json", "--vf", "travel", f"--travel={along}")[1])
    assert travel["vf"] == pytest.approx(base["vf"], rel=1e-9)
    across = ",".join(map(str, base["direction_t2"]))
    minor = json.loads(evaluate(capsys, "--json", "--vf", "travel", f"--travel={across}")[1])
    ratio = base["lambda_t2"] / base["lambda_t3"]
    assert minor["vf"] == pytest.approx(np.hypot(base["lambda_t2"], base["lambda_t3"])
                                        * np.exp(-abs(ratio - 0.75)), rel=1e-9)


def test_table_output(capsys):
    code, out, err = evaluate(capsys)
    assert code == 0
    for text in ("K_fd (block reading), N/mm", "lambda_t1 =", "lambda_t3 =", "V_f (paper"):
        assert text in out


def _write(tmp_path, name, document):
    path = tmp_path / name
    path.write_text(json.dumps(document))
    return str(path)


def bad_inputs(tmp_path):
    names = [f"joint_{i}" for i in range(1, 7)]
    return {
        "unknown frame": (["--frame", "nozzle"], "no frame named 'nozzle'"),
        "wrong count": (["--q", "1,2,3"], "--q: expected 6 values, got 3"),
        "outside limits": (["--q", "0,0,150,0,30,0"], "joint_3 = 150 deg is outside its limits"),
        "singular": (["--q", "0,-60,90,0,0,0"], "singular at frame tcp (Jacobian condition"),
        "zero normal": (["--normal", "0,0,0"], "--normal: the surface normal must not be zero"),
        "not numbers": (["--normal", "0,a,1"], "--normal: '0,a,1' is not a comma-separated"),
        "missing key": (["--stiffness", _write(tmp_path, "a.json", {"joint_names": names})],
                        "a.json: missing key 'k_theta'"),
        "other joints": (["--stiffness", _write(tmp_path, "b.json", {
            "joint_names": names[:5] + ["wrist"], "k_theta": NOMINAL_K.tolist()})],
            "b.json: joint(s) wrist are not joints of robot zk3000_500"),
        "non-positive": (["--stiffness", _write(tmp_path, "c.json", {
            "joint_names": names, "k_theta": [1e7, 1e7, 0, 1e7, 1e7, 1e7]})],
            "c.json: stiffness must be positive: joint_3 (0)"),
        "not spd": (["--stiffness", _write(tmp_path, "d.json", {
            "joint_names": names, "k_theta": (np.ones((6, 6)) * 1e6).tolist()})],
            "d.json: full 'k_theta' is not positive definite"),
        "no robot": (["--robot", str(tmp_path / "none.urdf")], "none.urdf: no such file"),
        "unstable load": (["--wrench", "0,0,-1e8,0,0,0"], "under this load the arm is unstable"),
        "travel variant without travel": (["--vf", "travel"], "--vf travel needs the travel"),
        "travel along the normal": (["--vf", "travel", "--travel", "0,0,2"],
                                    "must not be along the normal"),
    }


BAD_INPUTS = ["unknown frame", "wrong count", "outside limits", "singular", "zero normal",
              "not numbers", "missing key", "other joints", "non-positive", "not spd", "no robot",
              "unstable load", "travel variant without travel", "travel along the normal"]


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_input_is_one_line_and_exit_code_2(capsys, tmp_path, case):
    arguments, message = bad_inputs(tmp_path)[case]
    code, out, err = evaluate(capsys, *arguments)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("fsw-plan: error: ")
    assert message in err
    assert "Traceback" not in err


def test_fsw_ident_robot(capsys):
    assert ident_main(["robot", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [j["name"] for j in summary["joints"]] == [f"joint_{i}" for i in range(1, 7)]
    assert summary["tcp_frame"] == "tcp"
    assert summary["joints"][0]["nominal_k_theta"] == NOMINAL_K[0]
    assert ident_main(["robot", str(ROBOT_MDH)]) == 0
    assert "joint_6" in capsys.readouterr().out


def _console_script(name):
    script = Path(sys.executable).with_name(name)
    return str(script) if script.exists() else shutil.which(name)


@pytest.mark.skipif(_console_script("fsw-plan") is None, reason="package not installed")
def test_console_scripts_run_as_a_user_would(tmp_path):
    env = {**os.environ, "PYTHONPATH": ""}
    done = subprocess.run([_console_script("fsw-plan"), "evaluate", "--q", POSE, "--deg",
                           "--normal", "0,0,1", "--json"], capture_output=True, text=True,
                          cwd=tmp_path, env=env, check=False)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["vf"] > 0
    failed = subprocess.run([_console_script("fsw-plan"), "evaluate", "--q", "0,0,0", "--normal",
                             "0,0,1"], capture_output=True, text=True, cwd=tmp_path, env=env,
                            check=False)
    assert failed.returncode == 2
    assert failed.stderr.strip() == "fsw-plan: error: --q: expected 6 values, got 3"
    version = subprocess.run([_console_script("fsw-ident"), "--version"], capture_output=True,
                             text=True, cwd=tmp_path, env=env, check=False)
    assert version.returncode == 0 and version.stdout.startswith("fsw-ident ")
