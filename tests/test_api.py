"""The Python API (docs/api.md): its example script runs, and its calls give what the commands
give."""

import json
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest
from reference_outputs import REFERENCE, SAMPLE

import fsw_ident
import fsw_plan

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "fit_plan_verify.py"


def test_the_example_script_fits_plans_and_welds(tmp_path, monkeypatch, capsys):
    """The script run as ``python fit_plan_verify.py OUT --quick`` runs it (as ``__main__``,
    its own globals), in this process: the suite's imports are not paid for again."""
    out = tmp_path / "example"
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), str(out), "--quick"])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    stdout = capsys.readouterr().out
    for name in ("stiffness.json", "plan/plan.csv", "plan/summary.json", "weld/verify.json"):
        assert (out / name).is_file(), name
    welds = json.loads((out / "weld" / "verify.json").read_text())["welds"]
    # compensated with the stiffness identified from the truth's recording, the weld stays
    # within micrometres of the seam; uncompensated it is off by a millimetre or more
    assert welds["plan compensated"]["error_mm"]["total"]["max"] < 0.01
    assert welds["plan"]["error_mm"]["total"]["max"] > 0.5
    assert "plan compensated" in stdout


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
            "Verification", "calibrate_cell", "CalibratedCell"} <= set(fsw_plan.__all__)


def test_calibrate_cell_gives_what_fsw_plan_calibrate_cell_writes(tmp_path, capsys):
    """The shipped sample's calibration through the API: the command's numbers and files."""
    from fsw_plan.cli import main
    sample = Path(fsw_plan.api.DEFAULT_CELL).parent.parent / "samples" / "cell_calibration.csv"
    calibrated = fsw_plan.calibrate_cell(None, [sample])
    corrections = calibrated.to_frame()
    assert len(corrections) == 14 and set(corrections["unit"]) == {"mm", "deg"}
    assert calibrated.notes == ()                  # three points of known table coordinates
    written = calibrated.write(tmp_path / "api.toml", report=tmp_path / "api.json")
    assert written == [tmp_path / "api.toml", tmp_path / "api.json"]
    assert main(["calibrate-cell", str(fsw_plan.api.DEFAULT_CELL), str(sample), "--out",
                 str(tmp_path / "cli.toml"), "--report", str(tmp_path / "cli.json")]) == 0
    assert capsys.readouterr().out.startswith("\n".join(calibrated.report_lines()[:3]))
    api, cli = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("api", "cli"))
    assert api["out"] == "api.toml" and cli["out"] == "cli.toml"
    del api["out"], cli["out"]
    assert api == cli
    with pytest.raises(fsw_ident.InputError, match="exists already"):
        calibrated.write(tmp_path / "api.toml")
    with pytest.raises(fsw_ident.InputError, match="missing.csv"):
        fsw_plan.calibrate_cell(None, [tmp_path / "missing.csv"])
