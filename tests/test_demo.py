"""``fsw-demo`` end to end with the quick settings, and its refusals."""

import contextlib
import dataclasses
import io
import json
import os
import shlex
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fsw_ident import cli as ident_cli
from fsw_ident.files import data_path
from fsw_plan import cli as plan_cli
from fsw_plan import demo
from fsw_plan.output import demo_results
from fsw_plan.output.demo_results import FILES

#: How far (in standard deviations) the fitted stiffness may lie from the truth.
TOLERANCE_STD = 4.0


@pytest.fixture(scope="module")
def quick_demo(tmp_path_factory):
    """The quick demo run once into a new folder: (folder, exit code, stdout, stderr)."""
    parent = tmp_path_factory.mktemp("demo")
    folder = parent / "demo"
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = demo.main(["--out", str(folder), "--quick", "--seed", "3"])
    return folder, code, out.getvalue(), err.getvalue()


class Elements(HTMLParser):
    """Tags, image sources and links of an HTML document."""

    def __init__(self):
        super().__init__()
        self.tags, self.sources = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.sources += [value for name, value in attrs if name in ("src", "href")]


def test_every_output_exists_and_the_folder_is_complete(quick_demo):
    folder, code, out, err = quick_demo
    assert code == 0, err
    for pattern in FILES:
        assert [path for path in folder.glob(pattern) if path.is_file()], pattern
    assert (folder / "ident" / "gearbox-short.mcap").is_file()
    assert (folder / "held-out" / "sample.mcap").is_file()
    assert [p.name for p in folder.parent.iterdir()] == ["demo"]     # no temporary left over
    for number in range(1, 22):
        assert f"[{number}/21]" in err
    assert str(folder / "report.html") in out


def test_fitted_stiffness_agrees_with_the_truth(quick_demo):
    folder = quick_demo[0]
    fitted = json.loads((folder / "stiffness.json").read_text())
    truth = json.loads((folder / "truth.json").read_text())
    assert fitted["joint_names"] == truth["joint_names"]
    k, std = np.array(fitted["k_theta"]), np.array(fitted["k_theta_std"])
    identified = np.array(fitted["identified"])
    assert identified.all()
    # each joint's gearbox's high-load slope (joint 2's split from its compensator included)
    assert np.all(np.abs(k - truth["k_theta"])[identified] <= TOLERANCE_STD * std[identified])
    nominal = json.loads(demo.data_path("robots", "zk3000_500.stiffness.json").read_text())
    assert np.all(np.abs(np.array(nominal["k_theta"]) - truth["k_theta"]) > 10 * std)
    assert "within 3 std" in quick_demo[2]


def _true_spring_stiffness(spring: dict, theta: float) -> float:
    """The true spring compensator's stiffness at joint angle ``theta`` (N*m/rad, the
    compensator's part of the joint's stiffness k - d tau_c / d theta) by central differences
    of its torque, written out from its geometry (docs/joint-models.md), not the toolkit's."""
    a, r = spring["base_distance_m"], spring["arm_distance_m"]
    length_0 = np.sqrt(a * a + r * r - 2 * a * r * np.cos(spring["angle_offset_rad"]))

    def torque(angle):
        phi = spring["angle_offset_rad"] + angle
        length = np.sqrt(a * a + r * r - 2 * a * r * np.cos(phi))
        force = spring["preload_n"] + spring["rate_n_per_m"] * (length_0 - length)
        return force * a * r * np.sin(phi) / length
    step = 1e-5
    return -(torque(theta + step) - torque(theta - step)) / (2 * step)


def test_the_fit_chooses_the_gearboxes_laws_and_the_linear_fit_is_refused(quick_demo):
    """The fit's file has joint_models, the laws the truth has where the recording tells them
    apart, joint 2's spring as stiff as the truth's over the protocol's range of joint 2; the
    linear fit of the same recording is refused, then written with its residuals."""
    folder, _, out, _ = quick_demo
    fitted = json.loads((folder / "stiffness.json").read_text())
    truth = json.loads((folder / "truth.json").read_text())["joint_models"]["joints"]
    laws = fitted["joint_models"]["joints"]
    assert fitted["joint_models"]["version"] == 1
    assert {name: laws[name]["law"] for name in ("joint_1", "joint_4", "joint_5")} == {
        "joint_1": "multilinear", "joint_4": "lost-motion", "joint_5": "lost-motion"}
    assert "joint_3" not in laws or laws["joint_3"]["law"] == "linear"
    assert laws["joint_6"]["law"] in ("lost-motion", "multilinear")  # seen outside its zone
    for joint in ("joint_4", "joint_5"):
        assert laws[joint]["width_rad"] == pytest.approx(truth[joint]["width_rad"], rel=0.05)
    spring = laws["joint_2"]["compensator"]
    assert spring["form"] == "spring"
    for angle in np.radians([-95.0, -70.0, -45.0, -20.0]):
        assert abs(_true_spring_stiffness(spring, angle)
                   - _true_spring_stiffness(truth["joint_2"]["compensator"], angle)) < 1e-4 * 9.8e6
    chosen = [row for row in fitted["joint_model_choice"] if row["chosen"]]
    assert len(chosen) == 1 and max(chosen[0]["by_pose"], chosen[0]["by_load_step"]) < 1.5
    steps = {step["output"]: step for step in json.loads((folder / "demo.json").read_text())[
        "steps"]}
    refused = steps["fit-linear-refused.txt"]
    assert refused["exit_code"] == 3 and "the gearboxes are not linear springs" in refused[
        "refusal"]
    assert refused["refusal"] in (folder / "fit-linear-refused.txt").read_text()
    linear = json.loads((folder / "stiffness-linear.json").read_text())
    assert "joint_models" not in linear and max(linear["scatter_ratio"].values()) > 5
    for law in ("multilinear", "lost-motion", "linear + compensator (spring)"):
        assert law in out
    html = (folder / "report.html").read_text()
    assert "The gearboxes&#x27; laws, chosen by the data" in html
    assert "the same torque at a base of 1 m: arm_distance_m 2.4," in html
    assert "stiffness.joint-models.png" in html and "the gearboxes are not linear springs" in html


def test_a_harmonic_compensators_joint_is_compared_with_the_truths_whole_stiffness():
    """Where a fit keeps the harmonic form (its k_theta the joint's whole stiffness at the
    reference angle), the truth shown is the true gearbox's k plus the true spring's stiffness
    there, as the spring's geometry gives it."""
    truth = json.loads(data_path("samples", "truth-gearbox.json").read_text())
    angle = -1.0
    stiffness = {"joint_names": truth["joint_names"], "k_theta": [9.69e6] * 6,
                 "k_theta_std": [1e3] * 6, "joint_models": {"version": 1, "joints": {
                     "joint_2": {"law": "linear", "compensator": {
                         "form": "harmonic", "u_cos_nm": 4.8e5, "u_sin_nm": 3.0e5,
                         "reference_angle_rad": angle}}}}}
    results = demo_results.DemoResults(Path("."), None, stiffness, truth, *[None] * 4, {}, {},
                                       {})
    joints = demo_results.joint_results(results)
    whole = 9.8e6 + _true_spring_stiffness(truth["joint_models"]["joints"]["joint_2"][
        "compensator"], angle)
    assert joints[1].truth == pytest.approx(whole, rel=1e-9) and "-57.30 deg" in joints[
        1].truth_basis
    assert joints[0].truth == truth["k_theta"][0] and joints[0].truth_basis is None
    assert demo_results.law_text(stiffness["joint_models"]["joints"]["joint_2"])[0] == (
        "linear + compensator (harmonic)")


def test_a_spring_scaled_to_another_base_has_the_same_torque():
    spring = json.loads(data_path("samples", "truth-gearbox.json").read_text())[
        "joint_models"]["joints"]["joint_2"]["compensator"]
    scaled = demo_results.spring_at_base(spring, 1.0)
    assert scaled["base_distance_m"] == 1.0 and scaled["arm_distance_m"] == pytest.approx(2.4)
    for angle in np.radians([-110.0, -60.0, -20.0]):
        assert _true_spring_stiffness(scaled, angle) == pytest.approx(
            _true_spring_stiffness(spring, angle), rel=1e-6)


def test_the_weld_on_the_true_robot_compensated_with_the_chosen_laws_and_the_linear_fit(
        quick_demo):
    """weld/ is compensated with the chosen laws and, compared, with the linear fit: both
    errors in verify.json, the printed summary and the report; the chosen laws' far smaller."""
    folder, _, out, _ = quick_demo
    record = json.loads((folder / "weld" / "verify.json").read_text())
    assert record["compared_stiffness_file"] == "../stiffness-linear.json"
    chosen = record["welds"]["plan compensated"]["error_mm"]["total"]
    linear = record["welds"]["plan compared"]["error_mm"]["total"]
    uncompensated = record["welds"]["plan"]["error_mm"]["total"]["max"]
    assert chosen["max"] < 0.01 < 0.1 * uncompensated < linear["max"] < uncompensated
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("plan/ welded on the true"))
    assert lines[start + 1].split()[4:7] == [f"{chosen['max']:.4f}", "/", f"{chosen['rms']:.4f}"]
    assert lines[start + 2].split()[3:6] == [f"{linear['max']:.4f}", "/", f"{linear['rms']:.4f}"]
    html = (folder / "report.html").read_text()
    assert "yes, with the linear fit" in html
    for error in (chosen["max"], linear["max"]):
        assert f"<td>{1e3 * error:.3g}</td>" in html or f"<td>{1e3 * error:.0f}</td>" in html


def test_validation_is_held_out_and_explains_the_data(quick_demo):
    folder = quick_demo[0]
    validation = json.loads((folder / "validation.json").read_text())
    assert validation["held_out"]
    held_out = json.loads((folder / "held-out" / "sample.simulation.json").read_text())
    assert held_out["seed"] == 4
    linear = json.loads((folder / "validation-linear.json").read_text())
    assert linear["logs"] == validation["logs"]
    for setup, errors in validation["errors"]["stiffness.json"].items():
        fitted, nominal = errors["overall"], validation["errors"]["nominal"][setup]["overall"]
        assert fitted["rms"] < 2 * fitted["noise_rms"]       # the chosen laws predict it
        assert nominal["rms"] > 5 * fitted["rms"]
        assert linear["errors"]["stiffness-linear.json"][setup]["overall"]["rms"] > 3 * fitted[
            "rms"]


def test_design_verdicts(quick_demo):
    folder = quick_demo[0]
    design = json.loads((folder / "design.json").read_text())
    nano17 = json.loads((folder / "design-nano17.json").read_text())
    assert design["not_identifiable"] == {}
    assert "joint_6" in nano17["not_identifiable"]
    demo_json = json.loads((folder / "demo.json").read_text())
    steps = demo_json["steps"]
    # the Nano17's verdict, the linear fit's refusal, and the monitored weld's: it cannot see
    # joint_6
    assert [s["exit_code"] for s in steps] == [0, 3, 0, 0, 0, 3] + [0] * 13 + [3, 0]
    # the folder is movable: its files name its own files relative to it, and the inputs the
    # commands read are copied into it
    assert demo_json["truth_file"] == "truth.json"
    for step in steps:
        assert not any(token.startswith("/") for token in step["command"].split()), step
    for name in ("gearbox-short.toml", "sample.toml", "nano17_si-25-0.25.cal",
                 "zk3000_500.stiffness.json", "truth.json", "cell.toml", "true-cell.toml"):
        assert (folder / name).is_file()


def test_the_plans_lower_the_predicted_deviation_across_the_seam(quick_demo):
    folder = quick_demo[0]
    seam = pd.read_csv(folder / "seam-quick.csv")
    shipped = pd.read_csv(demo.SEAM)
    assert np.allclose(seam.to_numpy(), shipped.to_numpy()[::3])
    for name in ("plan", "plan-nominal"):
        table = pd.read_csv(folder / name / "plan.csv")
        summary = json.loads((folder / name / "summary.json").read_text())
        assert summary["objective"] == "deflection"
        assert summary["planned"] == summary["points"] == len(table) == len(seam)
        both = table["dev_default_mm"].notna()
        assert both.sum() > 0.5 * len(table)
        assert table["dev_across_mm"][both].mean() < 0.5 * table["dev_default_across_mm"][
            both].mean()
        assert table["dev_mm"][both].mean() < table["dev_default_mm"][both].mean()
    summary = json.loads((folder / "plan" / "summary.json").read_text())
    assert summary["stiffness_file"] == "../stiffness.json"    # relative to the plan folder
    assert "plan/, with the fitted stiffness" in quick_demo[2]


def test_the_plans_keep_every_joint_step_within_the_bound_or_say_so(quick_demo):
    folder, _, _, err = quick_demo
    for name in ("plan", "plan-nominal"):
        step = json.loads((folder / name / "summary.json").read_text())["largest_joint_step_deg"]
        if step["value"] > step["bound"]:
            said = f"{step['joint']} moves {step['value']:.1f} deg"
            assert said in err and said in (folder / f"{name}.txt").read_text()
            assert said in (folder / "report.html").read_text()
        else:
            assert step["bound"] == 10.0


def _summary_and_warning(argv):
    print("the summary")
    print("tool: warning: the plan swings a joint", file=sys.stderr)
    print("tool: 50 %", file=sys.stderr)
    return 0


def test_a_step_shows_its_warnings_and_writes_them_after_its_summary(tmp_path, capsys,
                                                                     monkeypatch):
    monkeypatch.chdir(tmp_path)
    record = demo.run_step(demo.Step("warns", "tool", _summary_and_warning, [], "warns.txt"))
    assert record["warnings"] == ["tool: warning: the plan swings a joint"]
    assert (tmp_path / "warns.txt").read_text() == ("the summary\n"
                                                   "tool: warning: the plan swings a joint\n")
    assert "tool: warning: the plan swings a joint" in capsys.readouterr().err
    record = demo.run_step(demo.Step("json", "tool", _summary_and_warning, [], "warns.json"))
    assert (tmp_path / "warns.json").read_text() == "the summary\n"   # a document stays one
    capsys.readouterr()
    quiet = demo.run_step(demo.Step("quiet", "tool", _summary_and_warning, [], "quiet.txt",
                                    quiet=True))
    assert quiet["warnings"] == [] and capsys.readouterr().err == ""


def _refusal(argv):
    print("tool: error: the residuals are many times the plateaus' own scatter",
          file=sys.stderr)
    return 3


def test_an_expected_refusal_is_kept_and_an_unexpected_success_fails(tmp_path, monkeypatch,
                                                                    capsys):
    monkeypatch.chdir(tmp_path)
    record = demo.run_step(demo.Step("refused", "tool", _refusal, [], "refused.txt",
                                     expected=(3,), quiet=True))
    said = "tool: error: the residuals are many times the plateaus' own scatter"
    assert record["refusal"] == said and record["exit_code"] == 3
    assert (tmp_path / "refused.txt").read_text() == said + "\n"
    assert capsys.readouterr().err == ""                     # quiet: not shown
    with pytest.raises(demo.StepFailed, match=r"exit 0, expected 3\): tool; nothing"):
        demo.run_step(demo.Step("refused", "tool", _summary_and_warning, [], "ok.txt",
                                expected=(3,)))
    assert demo.run_step(demo.Step("ok", "tool", _summary_and_warning, [], "ok.txt"))[
        "refusal"] is None


def test_the_welds_show_nominal_against_fitted_with_and_without_compensation(quick_demo):
    folder, _, out, _ = quick_demo
    fitted = json.loads((folder / "weld" / "verify.json").read_text())
    nominal = json.loads((folder / "weld-nominal" / "verify.json").read_text())
    assert fitted["stiffness_file"] == nominal["stiffness_file"] == "../truth.json"
    assert fitted["compensation_stiffness_file"] == "../stiffness.json"
    assert nominal["compensation_stiffness_file"].endswith("zk3000_500.stiffness.json")
    fitted_error = fitted["welds"]["plan compensated"]["error_mm"]["total"]["max"]
    nominal_error = nominal["welds"]["plan compensated"]["error_mm"]["total"]["max"]
    uncompensated = fitted["welds"]["plan"]["error_mm"]["total"]["max"]
    # compensation with the fitted stiffness removes nearly all of the deviation; with the
    # nominal one, the stiffness error (several % per joint) is left
    assert fitted_error < 0.01 < nominal_error < 0.5 * uncompensated
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("the welds on the"))
    table = "\n".join(lines[start:start + 6])
    for label in ("fitted stiffness", "nominal (Table 1) stiffness", "uncompensated",
                  "compensated"):
        assert label in table


def test_report_embeds_the_plots_and_tables(quick_demo):
    folder = quick_demo[0]
    html = (folder / "report.html").read_text()
    elements = Elements()
    elements.feed(html)
    assert elements.tags.count("img") == len(list(folder.rglob("*.png")))    # every plot
    assert all(source.startswith("data:image/png;base64,") for source in elements.sources)
    assert elements.tags.count("table") >= 6
    for heading in ("Identification", "Validation", "Experiment design", "The plan",
                    "The weld on the simulated robot: nominal against fitted stiffness",
                    "The whole weld as a robot program", "The files of this folder",
                    "where the positioner really is", "The weld in the cell as it really is",
                    "A production weld, monitored"):
        assert heading in html
    assert "joint_6" in html and "is not in this folder" not in html
    assert ".demo." not in html                    # the temporary folder's name does not leak
    assert "the held-out simulated recording" in html


def test_refuses_a_folder_that_is_not_empty(tmp_path, capsys):
    folder = tmp_path / "demo"
    folder.mkdir()
    (folder / "mine.txt").write_text("keep me")
    assert demo.main(["--out", str(folder), "--quick"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "not an empty folder" in err and "Traceback" not in err
    assert [p.name for p in folder.iterdir()] == ["mine.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["demo"]


def test_a_failing_step_leaves_nothing(tmp_path, capsys, monkeypatch):
    bad = tmp_path / "truth.json"
    bad.write_text(json.dumps({"joint_names": ["a"], "k_theta": [1.0]}))
    monkeypatch.setattr(demo, "TRUTH", bad)
    out = tmp_path / "out"
    assert demo.main(["--out", str(out), "--quick"]) == 2
    err = capsys.readouterr().err
    assert "step failed (exit 2): fsw-ident simulate" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["truth.json"]


def test_steps_beside_each_other_run_at_once_and_a_failure_is_reported(tmp_path, capsys,
                                                                       monkeypatch):
    monkeypatch.chdir(tmp_path)
    robot = demo.Step("robot", "fsw-ident", ident_cli.main, ["robot", "--json"], "robot.txt",
                      beside=True)
    steps = [demo.Step("first", "fsw-ident", ident_cli.main, ["robot"], "first.txt"), robot,
             dataclasses.replace(robot, output="again.txt"),
             demo.Step("last", "fsw-ident", ident_cli.main, ["robot"], "last.txt")]
    assert demo.step_groups(steps) == [[0], [1, 2], [3]]
    records = demo.run_steps_beside(steps[1:3])
    assert [r["output"] for r in records] == ["robot.txt", "again.txt"]
    assert json.loads((tmp_path / "again.txt").read_text())["robot"] == "zk3000_500"
    failing = demo.Step("plan", "fsw-plan", plan_cli.main,
                        ["--weights", "0,0,0", "--out", "plan"], "plan.txt", beside=True)
    with pytest.raises(demo.StepFailed) as failure:
        demo.run_steps_beside([robot, failing])
    assert failure.value.exit_code == 2
    assert "step failed (exit 2): fsw-plan --weights 0,0,0" in str(failure.value)
    err = capsys.readouterr().err
    assert "--weights 0,0,0: the deviation weights" in err and "Traceback" not in err
    assert not (tmp_path / "plan").exists()


def _recorded_bytes(path):
    """What a file records that may name a file: its bytes; of an MCAP file its metadata and its
    text messages (the scene's /robot_description), decompressed."""
    if path.suffix != ".mcap":
        return [path.read_bytes()]
    from mcap.reader import make_reader
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        return ([message.data for _, _, message in
                 reader.iter_messages(topics=["/robot_description"])]
                + [repr(m.metadata).encode() for m in reader.iter_metadata()])


def test_no_absolute_path_and_the_moved_folder_runs_again(quick_demo, tmp_path):
    """Nothing in the folder names where it or the toolkit lies; moved elsewhere, its verify
    step runs again in it and its report is made again from another folder."""
    folder = quick_demo[0]
    places = [str(folder.parent).encode(), str(data_path().parent.resolve()).encode()]
    for path in folder.rglob("*"):
        if path.is_file() and path.suffix not in (".png", ".cal"):
            for data in _recorded_bytes(path):
                assert not any(place in data for place in places), path
    moved = tmp_path / "elsewhere" / "renamed"
    moved.parent.mkdir()
    os.rename(folder, moved)
    try:
        steps = json.loads((moved / "demo.json").read_text())["steps"]
        verify = next(shlex.split(step["command"]) for step in steps
                      if step["command"].startswith("fsw-plan verify plan "))
        verify[verify.index("--out") + 1] = "weld-again"
        with contextlib.chdir(moved), contextlib.redirect_stdout(io.StringIO()):
            assert plan_cli.main(verify[1:]) == 0
        assert (json.loads((moved / "weld-again" / "verify.json").read_text())["welds"]
                == json.loads((moved / "weld" / "verify.json").read_text())["welds"])
        with contextlib.chdir(tmp_path), contextlib.redirect_stdout(io.StringIO()):
            assert plan_cli.main(["report", str(Path("elsewhere") / "renamed"), "--out",
                                  "again.html"]) == 0
        assert "The weld on the simulated robot" in (tmp_path / "again.html").read_text()
    finally:
        os.rename(moved, folder)


def test_the_cell_is_calibrated_before_planning_and_the_welds_show_what_it_buys(quick_demo):
    """The calibrated cell puts the table where the simulated true cell has it; the plan made
    with it welds in the true cell to hundredths of a mm, the nominal cell's plan mm off."""
    from fsw_plan.cell.cell_file import load_cell
    folder, _, out, _ = quick_demo
    true, calibrated, nominal = (load_cell(folder / name) for name in
                                 ("true-cell.toml", "cell-calibrated.toml", "cell.toml"))
    grid = np.radians(np.stack(np.meshgrid(np.linspace(0, 90, 7), np.linspace(-180, 180, 13)),
                               axis=-1).reshape(-1, 2))
    corners = np.array([[0.5, 0.5, 0.0], [-0.5, 0.5, 0.0], [0.0, -0.5, 0.1]])

    def table_points(cell):
        rotation, origin = cell.positioner.table_pose(grid)
        return origin[:, None] + np.einsum("mij,kj->mki", rotation, corners)
    error = np.linalg.norm(table_points(calibrated) - table_points(true), axis=-1).max()
    assert error < 0.05e-3
    assert np.linalg.norm(table_points(nominal) - table_points(true), axis=-1).max() > 3e-3
    summary = json.loads((folder / "plan" / "summary.json").read_text())
    assert summary["cell_file"] == "../cell-calibrated.toml"
    welds = {name: json.loads((folder / name / "verify.json").read_text())["welds"]
             for name in ("weld-true-cell", "weld-true-cell-nominal")}
    errors = {name: w["plan compensated"]["error_mm"]["total"]["max"]
              for name, w in welds.items()}
    assert errors["weld-true-cell"] < 0.05 and errors["weld-true-cell-nominal"] > 3.0
    for name in welds:
        record = json.loads((folder / name / "verify.json").read_text())
        assert record["compensation_stiffness_file"] == "../stiffness.json"
    html = (folder / "report.html").read_text()
    for name, max_mm in errors.items():
        assert f"<td>{1e3 * max_mm:.3g}</td>" in html or f"<td>{1e3 * max_mm:.0f}</td>" in html
    assert "cell-calibration.png" in html and "calibrated cell" in out and "nominal cell" in out
    report = json.loads((folder / "cell-calibration.json").read_text())
    assert 0.5 < report["residuals"]["scatter_ratio"] < 2.0 and report["table_frame_fitted"]


def test_one_weld_is_recorded_monitored_and_in_the_history_after_the_fit(quick_demo):
    folder, _, out, _ = quick_demo
    index = json.loads((folder / "history" / "index.json").read_text())
    load_test, weld = index["calibrations"]
    fitted = json.loads((folder / "stiffness.json").read_text())
    assert "kind" not in load_test and load_test["previous"] is None
    assert load_test["k_theta"] == fitted["k_theta"]
    assert weld["kind"] == "weld" and weld["recorded"] > load_test["recorded"]
    status = {c["joint"]: c["status"] for c in weld["changes"]}
    assert status.pop("joint_6") == "NOT IDENTIFIED"          # the weld's force never turns it
    assert set(status.values()) == {"no significant change"}   # the robot did not change
    assert [p.name for p in (folder / "welds").iterdir()] == ["weld-001.mcap"]
    assert "monitored weld" in out
    html = (folder / "report.html").read_text()
    assert "history/history-2.png" in html and "calibration-0002.json" in html
