"""The Python API (docs/api.md): its example script runs, and its calls give what the commands
give."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reference_outputs import REFERENCE, SAMPLE

import fsw_ident
import fsw_plan

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "fit_plan_verify.py"


def test_the_example_script_fits_plans_and_welds(tmp_path):
    out = tmp_path / "example"
    result = subprocess.run([sys.executable, str(EXAMPLE), str(out), "--quick"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    for name in ("stiffness.json", "plan/plan.csv", "plan/summary.json", "weld/verify.json"):
        assert (out / name).is_file(), name
    welds = json.loads((out / "weld" / "verify.json").read_text())["welds"]
    # compensated with the stiffness identified from the truth's recording, the weld stays
    # within micrometres of the seam; uncompensated it is off by a millimetre or more
    assert welds["plan compensated"]["error_mm"]["total"]["max"] < 0.01
    assert welds["plan"]["error_mm"]["total"]["max"] > 0.5
    assert "plan compensated" in result.stdout


def test_fit_recordings_identifies_what_fsw_ident_fit_does():
    calibration = fsw_ident.fit_recordings([SAMPLE], target_frame="tracker_target")
    written = json.loads((REFERENCE / "stiffness.json").read_text())
    frame = calibration.to_frame()
    assert list(frame.index) == written["joint_names"]
    np.testing.assert_allclose(frame["k_theta"], written["k_theta"], rtol=1e-9)
    np.testing.assert_allclose(frame["interval95_low"], [low for low, _ in written["interval95"]],
                               rtol=1e-9)
    document = json.loads(calibration.to_json())
    assert set(document) == set(written)


def test_the_api_refuses_with_the_commands_messages(tmp_path):
    with pytest.raises(fsw_ident.InputError, match="no such file"):
        fsw_ident.load_robot(tmp_path / "missing.urdf")
    with pytest.raises(fsw_ident.UserError, match="missing.mcap"):
        fsw_ident.fit_recordings([tmp_path / "missing.mcap"])
    with pytest.raises(fsw_ident.InputError, match="stiffness file"):
        fsw_plan.plan_seam(stiffness=tmp_path / "missing.json")


def test_the_packages_name_their_api():
    assert {"fit_recordings", "load_robot", "read_stiffness", "write_stiffness",
            "Calibration"} <= set(fsw_ident.__all__)
    assert {"plan_seam", "verify_plan", "load_cell", "read_seam", "SeamPlan",
            "Verification"} <= set(fsw_plan.__all__)
