"""Production welds: the weld recording a cell writes (``fsw_plan.weld.recording``, ``fsw-plan
record``) and its monitoring against the current stiffness (``fsw_ident.fit.weld_observations``,
``fsw_ident.lifecycle.monitoring``, ``fsw-ident monitor``), with the history.

The welds are the reference plan of the shipped seam (every 20th point, the traverse eight times
faster than the travel speed gives, a short plunge, dwell and exit, the joint streams at a fifth
of a cell's rates), so that a weld takes a fraction of a second to simulate; the statistics over
many seeds are in ``benchmarks/weld_monitoring.py``."""

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import CELL, NOMINAL_K, NOMINAL_STIFFNESS

from fsw_ident.cli import main as ident
from fsw_ident.cli.reports import history_table
from fsw_ident.fit.weld_observations import detrended
from fsw_ident.lifecycle.history import append_calibration, read_history
from fsw_ident.logs import write_log
from fsw_ident.model import JointStiffness, gravity_torque, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cli import main as plan
from fsw_plan.weld.recording import (CellSensors, drifted_stiffness, sensor_wrench, weld_state,
                                     weld_topics)
from fsw_plan.weld.simulation import ForceProfile
from fsw_plan.weld.verify import plan_poses

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_outputs"
RATES = {"joint_states": 100.0, "wrench": 500.0, "joint_deflection": 100.0, "tracker": 0.0}
PROFILE = ForceProfile(plunge_s=2.0, dwell_s=1.0, exit_s=1.0)
SOFTER = np.array([1.0, 0.8, 1.0, 1.0, 1.0, 1.0])       # joint 2 20 % softer


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


@pytest.fixture(scope="module")
def welding(cell):
    """The reference plan's poses at every 20th point and their (faster) traverse times."""
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::20].reset_index(drop=True)
    poses = plan_poses(cell, table, "plan", REFERENCE)
    return poses, table["time_s"].to_numpy(float)[poses.rows] / 8.0


def _weld(path, cell, welding, k, seed, sensors=CellSensors(rates_hz=RATES)):
    poses, traverse = welding
    truth = JointStiffness(tuple(cell.robot.joint_names), np.asarray(k, dtype=float))
    write_log(path, weld_topics(cell, poses, traverse, truth, np.random.default_rng(seed),
                                PROFILE, sensors))
    return path


@pytest.fixture(scope="module")
def welds(tmp_path_factory, cell, welding):
    folder = tmp_path_factory.mktemp("welds")
    return {"softer": _weld(folder / "softer.mcap", cell, welding, NOMINAL_K * SOFTER, 1),
            "unchanged": _weld(folder / "unchanged.mcap", cell, welding, NOMINAL_K, 2)}


def _monitor(capsys, *argv):
    code = ident(["monitor", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _status(out, joint):
    """The status column of ``joint`` in the last change table printed."""
    rows = [line for line in out.splitlines() if line.startswith(f"{joint} ")
            and ("change" in line or "DRIFTED" in line or "IDENTIFIED" in line)]
    return rows[-1]


def test_detrending_leaves_what_a_straight_line_per_window_does_not_explain():
    rng = np.random.default_rng(0)
    stamp = np.sort(rng.uniform(0.0, 3.0, 90))
    window = np.floor(stamp).astype(int)
    values = rng.normal(size=(90, 2, 3))
    result = detrended(values, stamp, window)
    for w in range(3):
        rows = window == w
        basis = np.column_stack([np.ones(rows.sum()), stamp[rows]])
        flat = values[rows].reshape(rows.sum(), -1)
        fitted = basis @ np.linalg.lstsq(basis, flat, rcond=None)[0]
        assert np.allclose(result[rows].reshape(rows.sum(), -1), flat - fitted, atol=1e-10)
    line = 2.0 + 0.5 * stamp[:, None] + 0.1 * window[:, None]
    assert np.abs(detrended(line, stamp, window)).max() < 1e-10


def test_the_weld_is_the_static_equilibrium_with_gravity(cell, welding):
    """The link-side angles of the recording balance the sensor's wrench and the arm's weight,
    K (theta - q) = J_s(theta)^T W - g(theta), by the model's wrench map at the sensor and
    Pinocchio's gravity (not the simulation's tool-point Jacobian and linearized gravity)."""
    poses, traverse = welding
    truth = JointStiffness(tuple(cell.robot.joint_names), NOMINAL_K * SOFTER)
    time_s = np.linspace(-15.0, traverse[-1] + 5.0, 60)          # plunge start .. exit end
    q, theta, force = weld_state(cell, poses, traverse, time_s, truth, ForceProfile())
    wrench = sensor_wrench(cell, theta, force, "ft_sensor")
    spring = (theta - q) * NOMINAL_K * SOFTER
    torque = (np.einsum("kir,kr->ki", cell.robot.wrench_torque_map(theta, "ft_sensor"), wrench)
              - gravity_torque(cell.robot, theta))
    assert np.abs(spring - torque).max() < 1e-6 * np.abs(spring).max()
    forging = cell.process.forging_force
    magnitude = np.linalg.norm(force, axis=1)
    assert magnitude.max() == pytest.approx(np.sqrt((1.1 * forging) ** 2
                                                    + (0.75 * forging) ** 2 + 500.0 ** 2),
                                            rel=0.02)
    assert magnitude[0] == magnitude[-1] == 0.0 and np.all(np.abs(theta - q).max(axis=1) > 1e-5)  # sag alone


def test_the_weld_recording_holds_the_cells_topics(cell, welding):
    sensors = CellSensors(rates_hz={"joint_states": 20.0, "wrench": 50.0,
                                    "joint_deflection": 20.0, "tracker": 20.0})
    topics = {t.topic: t for t in weld_topics(cell, *welding, read_stiffness(NOMINAL_STIFFNESS),
                                              np.random.default_rng(0), PROFILE, sensors)}
    assert sorted(topics) == ["/ft_sensor/wrench", "/joint_deflection", "/joint_states",
                              "/tracker/point"]
    assert topics["/joint_states"].names == (tuple(cell.robot.joint_names)
                                             + tuple(cell.positioner.model.joint_names))
    assert topics["/ft_sensor/wrench"].frame_id == "ft_sensor"
    assert topics["/tracker/point"].frame_id == "base_link"
    duration = (welding[1][-1] + 4.0) * 1e9           # plunge, dwell, traverse, exit
    for topic in topics.values():
        span = topic.stamp_ns[-1] - topic.stamp_ns[0]
        assert duration - 0.1e9 < span <= duration


def test_drift_changes_the_stiffness_weld_by_weld():
    truth = JointStiffness(("a", "b"), np.array([10.0, 20.0]))
    assert np.allclose(drifted_stiffness(truth, {"b": -0.01}, 3).k_theta, [10.0, 19.4])
    with pytest.raises(ValueError, match="no joint c"):
        drifted_stiffness(truth, {"c": 0.1}, 1)


def test_a_20_percent_softer_joint_is_flagged_and_its_interval_covers_the_truth(
        capsys, tmp_path, welds):
    history = tmp_path / "history"
    code, out, err = _monitor(capsys, welds["softer"], "--stiffness", NOMINAL_STIFFNESS,
                              "--max-change", "0.03", "--history", history, "-o",
                              tmp_path / "implied.json")
    assert code == 4, err
    implied = read_stiffness(tmp_path / "implied.json")
    assert implied.metadata["from_prior"] == [False] * 5 + [True]
    assert implied.k_theta[1] == pytest.approx(0.8 * NOMINAL_K[1], rel=0.01)
    assert err.count("\n") == 1 and "joint_2 -20.0 %" in err and "joint_6" in err
    assert "DRIFTED" in _status(out, "joint_2")
    entry = read_history(history).entries[0]
    low, high = entry["interval95"][1]
    assert low < 0.8 * NOMINAL_K[1] < high
    assert high - low < 0.05 * NOMINAL_K[1]          # a real measurement, not a wide guess
    assert entry["kind"] == "weld" and entry["drifted"] == ["joint_2"]
    assert entry["identified"] == [True] * 5 + [False]
    for joint in ("joint_1", "joint_3", "joint_5"):
        assert "DRIFTED" not in _status(out, joint)


def test_an_unchanged_robot_is_not_flagged_and_the_unseen_joint_is_said(capsys, welds):
    code, out, err = _monitor(capsys, welds["unchanged"], "--stiffness", NOMINAL_STIFFNESS,
                              "--max-change", "0.03")
    assert code == 3, err                  # no drift, but no verdict on joint 6
    assert "cannot identify joint_6" in err and "DRIFTED" not in out
    assert "NOT IDENTIFIED" in _status(out, "joint_6")
    unseen = [line for line in out.splitlines() if line.strip().startswith("joint_6 ")]
    assert "not seen: its torque" in unseen[-1]
    # which seams would: the force's line meets joint 6's axis; the torque that identifies it
    assert "the tool point lies on its axis: seams welded with the tool point off" in unseen[-1]
    assert "N*m RMS would identify it" in unseen[-1]
    for joint in ("joint_1", "joint_2", "joint_3", "joint_5"):
        line = next(line for line in out.splitlines() if line.strip().startswith(f"{joint} ")
                    and "relative std" in line)
        assert "identified" in line and "not identified" not in line, line


def test_the_implied_change_agrees_with_its_uncertainty(welds, cell):
    """The unchanged robot's implied changes lie within 4 statistical standard deviations (the
    per-sample noise estimated from the weld is the simulated encoders' 2 urad)."""
    from fsw_ident.lifecycle.monitoring import monitor_welds
    current = read_stiffness(NOMINAL_STIFFNESS)
    monitoring = monitor_welds([welds["unchanged"]], cell.robot, current, NOMINAL_STIFFNESS)
    information = monitoring.pooled.information
    assert information.sigma["joint_deflection"] == pytest.approx(2e-6, rel=0.05)
    scale, covariance = information.scale()
    std = np.sqrt(np.diag(covariance))
    seen = information.turned
    assert list(seen) == [True] * 5 + [False]
    assert np.all(np.abs(scale[seen] - 1.0) < 4 * std[seen])
    assert np.all(std[seen] < 0.02)


def test_a_load_test_after_welds_is_compared_with_the_load_test(capsys, tmp_path, welds):
    """History round trip: a load test's entry, then the welds' (atomically: one index write);
    ``history`` lists both kinds on one axis; the latest calibration stays the load test's."""
    history = tmp_path / "history"
    nominal = read_stiffness(NOMINAL_STIFFNESS)
    append_calibration(history, nominal, "zk3000_500",
                       {"recorded": "2026-01-01T00:00:00Z", "k_theta": list(NOMINAL_K),
                        "k_theta_std": [None] * 6, "interval95": [[None, None]] * 6,
                        "identified": [True] * 6})
    code, _, err = _monitor(capsys, welds["unchanged"], welds["softer"], "--stiffness",
                            NOMINAL_STIFFNESS, "--history", history, "--max-change", "0.03")
    assert code == 4, err
    read = read_history(history)
    assert [e.get("kind", "load test") for e in read.entries] == ["load test", "weld", "weld"]
    assert read.latest()[0].name == "calibration-0001.json" and read.orphans() == []
    assert json.loads((history / read.entries[1]["file"]).read_text())["kind"] == "weld"
    listed = history_table(read)
    assert listed.count(" weld ") == 2 and listed.count("load test") == 1


def test_a_failing_index_write_leaves_no_weld_file(capsys, tmp_path, welds, monkeypatch):
    import fsw_ident.lifecycle.history as history_module
    history = tmp_path / "history"

    def refuse(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(history_module, "write_text_atomic", refuse)
    with pytest.raises(OSError):
        ident(["monitor", str(welds["unchanged"]), "--stiffness", str(NOMINAL_STIFFNESS),
               "--history", str(history)])
    capsys.readouterr()
    assert not history.exists()             # the history it would have started: no folder left


def test_recordings_the_monitor_cannot_use_are_one_line(capsys, tmp_path, cell, welding):
    rates = {"joint_states": 20.0, "wrench": 50.0, "joint_deflection": 20.0, "tracker": 0.0}
    no_deflection = _weld(tmp_path / "no-deflection.mcap", cell, welding, NOMINAL_K, 3,
                          CellSensors(rates_hz={**rates, "joint_deflection": 0.0}))
    code, out, err = _monitor(capsys, no_deflection, "--stiffness", NOMINAL_STIFFNESS)
    assert code == 2 and err.count("\n") == 1
    assert "no deflection topic" in err and "link-side" in err and "tracker" in err
    topics = [t for t in weld_topics(cell, *welding, read_stiffness(NOMINAL_STIFFNESS),
                                     np.random.default_rng(4), PROFILE,
                                     CellSensors(rates_hz=rates))
              if t.topic != "/ft_sensor/wrench"]
    no_force = write_log(tmp_path / "no-force.mcap", topics)
    code, out, err = _monitor(capsys, no_force, "--stiffness", NOMINAL_STIFFNESS)
    assert code == 2 and err.count("\n") == 1 and "/ft_sensor/wrench" in err
    assert "process force" in err
    idle = replace(cell, process=replace(cell.process, forging_force=0.0, lateral_force=0.0))
    not_welding = _weld(tmp_path / "not-welding.mcap", idle, welding, NOMINAL_K, 5,
                        CellSensors(rates_hz=rates))
    code, out, err = _monitor(capsys, not_welding, "--stiffness", NOMINAL_STIFFNESS)
    assert code == 2 and err.count("\n") == 1 and "no process force" in err


def test_record_writes_a_weld_of_a_plan_and_refuses_another_cell(capsys, tmp_path, cell):
    folder = tmp_path / "plan"
    folder.mkdir()
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::25]
    table.to_csv(folder / "plan.csv", index=False)
    summary = json.loads((REFERENCE / "summary.json").read_text())
    summary["cell_file"] = str(CELL)
    (folder / "summary.json").write_text(json.dumps(summary))
    out = tmp_path / "welds"
    code = plan(["record", str(folder), "--stiffness", str(NOMINAL_STIFFNESS), "--out", str(out),
                 "--welds", "2", "--drift", "joint_2=-0.05", "--rate", "joint_states=5",
                 "wrench=10", "joint_deflection=5", "--interval-s", "7200"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert sorted(p.name for p in out.iterdir()) == ["weld-001.mcap", "weld-002.mcap"]
    from fsw_ident.logs import read_log
    from fsw_ident.logs.mcap_reader import LogStream
    second = read_log(out / "weld-002.mcap", {"/joint_states": "sensor_msgs/msg/JointState"})
    with LogStream(out / "weld-001.mcap", {}) as first:
        start = first.first_log_time()
    assert second.decoded["/joint_states"].groups[0].log_time[0] - start / 1e9 == \
        pytest.approx(7200.0, abs=0.1)
    other = tmp_path / "other.toml"
    other.write_text(Path(CELL).read_text().replace('name = "zk3000_500 + 2-axis positioner"',
                                                    'name = "another cell"')
                     .replace('"../robots/', f'"{Path(CELL).parent.parent}/robots/')
                     .replace('"positioner_2axis.urdf"', f'"{Path(CELL).parent}/'
                              'positioner_2axis.urdf"')
                     .replace('"saddle_panel.obj"', f'"{Path(CELL).parent}/saddle_panel.obj"'))
    code = plan(["record", str(folder), "--stiffness", str(NOMINAL_STIFFNESS), "--cell",
                 str(other), "--out", str(tmp_path / "other-welds")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "another cell" in err
    assert not (tmp_path / "other-welds").exists()
    shutil.rmtree(out)


def test_a_load_test_recording_of_the_virtual_rig_gives_its_true_stiffness(cell):
    """The windows' comparison on a recording another generator made (the shipped sample: the
    virtual rig's sensor board over the CAN bus, plateaus instead of a weld): each implied k's
    95 % interval (statistical and the F/T calibration's 1 %) holds the sample's truth."""
    from fsw_ident.lifecycle.calibration import equipment_uncertainty
    from fsw_ident.lifecycle.monitoring import monitor_welds
    root = Path(__file__).resolve().parent.parent / "data" / "samples"
    truth = read_stiffness(root / "truth.json")
    monitoring = monitor_welds([root / "sample.mcap"], cell.robot,
                               read_stiffness(NOMINAL_STIFFNESS), NOMINAL_STIFFNESS,
                               equipment_uncertainty())
    implied = monitoring.pooled.implied
    interval = np.array(implied.metadata["interval95"])
    assert all(implied.metadata["identified"])
    assert np.all((interval[:, 0] < truth.k_theta) & (truth.k_theta < interval[:, 1]))
    assert np.all(np.abs(implied.k_theta / truth.k_theta - 1) < 0.02)
