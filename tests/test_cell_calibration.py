"""Cell calibration: the positioner's chain and its Jacobian, the fit against a simulated cell
made by an independent generator (tests/cell_measurements.py), its refusals, the interchange
CSV and fsw-plan calibrate-cell."""

from __future__ import annotations

import functools
import json
import tomllib
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from cell_measurements import (HEADER, REFERENCE_POINTS, measurements, sweep_readings,
                               touch_ups, true_cell, write_csv, write_recording,
                               write_true_cell)

from fsw_ident.errors import InputError
from fsw_ident.files import DEFAULT_CELL, DEFAULT_SEAM, file_sha256
from fsw_ident.rig import MeasurementNoise
from fsw_plan.cell.calibration_points import cell_measurements, read_calibration_points
from fsw_plan.cell.calibration_recording import read_calibration_recording
from fsw_plan.cell.cell_calibration import calibrate
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.cell.positioner_chain import chain_geometry, parameters, predict, table_pose
from fsw_plan.cell.seam import read_seam
from fsw_plan.cli import main, simulate_calibration

NOISE = 2e-5      # m, a laser tracker's per coordinate


@functools.cache
def shipped():
    return load_cell(DEFAULT_CELL)


def _fit_rows(rows, tmp_path, name="m.csv", unknown=(), sigma=NOISE):
    path = write_csv(tmp_path / name, rows, unknown)
    cell = shipped()
    data = cell_measurements([read_calibration_points(path)], cell, sigma, 5e-4)
    return calibrate(chain_geometry(cell.positioner), cell.positioner.model.joint_names, data)


def _over_range(seed=7, n=60):
    """Readings over the positioner's search range and points over its table (m, rad)."""
    rng = np.random.default_rng(seed)
    readings = np.column_stack([rng.uniform(0, np.pi / 2, n), rng.uniform(-np.pi, np.pi, n)])
    points = rng.uniform(-0.5, 0.5, (n, 3)) * [1, 1, 0.2]
    return readings, points


def _error_against(truth, geometry, seed=7):
    readings, points = _over_range(seed)
    predicted = predict(geometry, (), np.zeros(0), readings, points)[0]
    return np.linalg.norm(predicted - truth.points(readings, points), axis=1)


def test_the_chain_is_the_cells_positioner_and_its_jacobian_the_derivative():
    cell = shipped()
    geometry = chain_geometry(cell.positioner)
    readings, points = _over_range(1, 8)
    rotation, origin = table_pose(geometry, readings)
    expected_rotation, expected_origin = cell.positioner.table_pose(readings)
    # two computations of one chain: a nanometre and a nanoradian are far below any measurement
    np.testing.assert_allclose(origin, expected_origin, atol=1e-9)
    np.testing.assert_allclose(rotation, expected_rotation, atol=1e-9)
    chosen = parameters(geometry, cell.positioner.model.joint_names)
    assert len(chosen) == 14 and len(parameters(geometry, ("a", "b"), False)) == 8
    values = np.random.default_rng(2).normal(0, 0.02, len(chosen))
    _, jacobian, by_point = predict(geometry, chosen, values, readings, points)
    step = 1e-6
    for column in range(len(chosen)):
        delta = step * np.eye(len(chosen))[column]
        numeric = (predict(geometry, chosen, values + delta, readings, points)[0]
                   - predict(geometry, chosen, values - delta, readings, points)[0]) / (2 * step)
        np.testing.assert_allclose(jacobian[:, :, column], numeric, atol=1e-8)
    for axis in range(3):
        delta = step * np.eye(3)[axis]
        numeric = (predict(geometry, chosen, values, readings, points + delta)[0]
                   - predict(geometry, chosen, values, readings, points - delta)[0]) / (2 * step)
        np.testing.assert_allclose(by_point[:, :, axis], numeric, atol=1e-8)


def test_a_cell_files_calibrated_keys_are_the_geometry_they_state(tmp_path):
    """The generator's true cell written as a cell file, read by load_cell, places the table
    where the generator's Pinocchio model of it does."""
    truth = true_cell(3)
    cell = load_cell(write_true_cell(tmp_path / "true.toml", truth))
    readings, points = _over_range(4, 20)
    rotation, origin = cell.table_in_robot_base(readings)
    placed = origin + np.einsum("nij,nj->ni", rotation, points)
    assert np.abs(placed - truth.points(readings, points)).max() < 1e-10
    assert np.abs(placed - predict(chain_geometry(cell.positioner), (), np.zeros(0), readings,
                                   points)[0]).max() < 1e-10


def test_noise_free_measurements_give_the_true_cell_exactly(tmp_path):
    truth = true_cell(1)
    calibration = _fit_rows(measurements(truth, 0.0, 0), tmp_path, sigma=NOISE)
    assert np.max(_error_against(truth, calibration.geometry)) < 1e-8
    assert np.max(_error_against(truth, calibration.nominal)) > 3e-3   # the test can fail


def test_noisy_measurements_recover_the_cell_within_the_stated_uncertainty(tmp_path):
    truth = true_cell(2, base_shift=5e-3, base_turn=np.radians(0.5), axis_turn=np.radians(0.3))
    exact = _fit_rows(measurements(truth, 0.0, 0), tmp_path, "exact.csv")
    noisy = _fit_rows(measurements(truth, NOISE, 3), tmp_path, "noisy.csv")
    # the exact fit is the truth in the fit's own corrections
    assert np.all(np.abs(noisy.values - exact.values) < 4.5 * noisy.std)
    assert np.all(noisy.std > 0)
    assert np.max(_error_against(truth, noisy.geometry)) < 5e-5     # 0.05 mm over the range
    readings, points = _over_range()
    assert np.max(noisy.position_std(readings, points)) < 5e-5


def test_unknown_points_are_fitted_and_the_table_frame_kept(tmp_path):
    truth = true_cell(4)
    calibration = _fit_rows(measurements(truth, 0.0, 0), tmp_path, unknown=("A", "B", "C"))
    assert not calibration.table_frame_fitted and len(calibration.parameters) == 8
    # what the fit can tell: the fitted points where the true cell puts the true points
    data = calibration.measurements
    placed = predict(calibration.geometry, (), np.zeros(0), data.readings,
                     calibration.fitted_points[data.point])[0]
    np.testing.assert_allclose(placed, data.measured, atol=1e-9)


def test_the_fit_turns_with_the_world(tmp_path):
    """A rotation and shift of the cell frame moves the calibrated base with it and changes
    no correction (each acts in the frame of its stage)."""
    truth = true_cell(5)
    calibration = _fit_rows(measurements(truth, NOISE, 1), tmp_path)
    turn = pin.exp3(np.array([0.3, -1.1, 0.7]))
    shift = np.array([0.4, -2.0, 0.9])
    data = calibration.measurements
    turned_data = replace(data, measured=data.measured @ turn.T + shift)
    nominal = calibration.nominal
    turned_nominal = replace(nominal, base_rotation=turn @ nominal.base_rotation,
                             base_translation=turn @ nominal.base_translation + shift)
    turned = calibrate(turned_nominal, shipped().positioner.model.joint_names, turned_data)
    np.testing.assert_allclose(turned.values, calibration.values, atol=1e-9)
    np.testing.assert_allclose(turned.std, calibration.std, rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(turned.geometry.base_rotation,
                               turn @ calibration.geometry.base_rotation, atol=1e-10)


@pytest.mark.parametrize("readings, message", [
    (sweep_readings(tilt_deg=(0,), both_deg=()), "the tilt axis (positioner_tilt) was swept "
                                                 "over 0 deg only"),
    (sweep_readings(rotate_deg=(10, 20), both_deg=((30, 5), (60, 15))),
     "the rotate axis (positioner_rotate) was swept over 20 deg only"),
])
def test_an_axis_not_swept_is_refused_by_name(tmp_path, readings, message):
    rows = measurements(true_cell(1), NOISE, 0, readings=readings)
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        _fit_rows(rows, tmp_path)


def test_what_the_sweeps_leave_free_is_named(tmp_path):
    rows = measurements(true_cell(1), NOISE, 0)[:8]      # point A: the tilt sweep, one turn
    with pytest.raises(InputError, match="cannot identify positioner_tilt zero offset; "
                                         "positioner_rotate axis off .*: the rotate axis "
                                         r"\(positioner_rotate\) was never swept alone"):
        _fit_rows(rows, tmp_path)


def test_too_few_measurements_are_refused(tmp_path):
    rows = measurements(true_cell(1), NOISE, 0)[:6]
    with pytest.raises(InputError, match="too few measurements: 6 measured positions for 8 "
                                         "corrections .* measure 8 at least"):
        _fit_rows(rows, tmp_path)


def test_the_likeliest_slip_is_named(tmp_path):
    rows = measurements(true_cell(1), NOISE, 0)
    moved = [dict(row) for row in rows]
    for row in moved[20:30]:                 # point B knocked half-way through its sweep
        row["x_mm"] += 1.5
    with pytest.raises(InputError, match="likeliest cause: point 'B' moved"):
        _fit_rows(moved, tmp_path, "moved.csv")
    swapped = [{**row, "x_mm": row["y_mm"], "y_mm": row["x_mm"]} for row in rows]
    with pytest.raises(InputError, match="likeliest cause: the columns x_mm and y_mm are "
                                         "swapped"):
        _fit_rows(swapped, tmp_path, "swapped.csv")
    metres = [{**row, **{c: row[c] / 1e3 for c in ("x_mm", "y_mm", "z_mm")}} for row in rows]
    with pytest.raises(InputError, match="likeliest cause: the measured x_mm, y_mm, z_mm are "
                                         "in metres"):
        _fit_rows(metres, tmp_path, "metres.csv")


def _csv(tmp_path, lines, header=",".join(HEADER)):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join([header, *lines]) + "\n")
    return path


GOOD = "A,450,50,10,0,0,1842.8,-451.0,1160.8"


@pytest.mark.parametrize("line, message", [
    ("A,450,50,10,zero,0,1842.8,-451.0,1160.8", r"line 3, column theta_p1_deg: 'zero' is not "
                                                "a number"),
    ("A,450,50,10,0,0,true,-451.0,1160.8", "line 3, column x_mm: 'true' is not a number"),
    ("A,450,50,10,0,0,1842.8,nan,1160.8", "line 3, column y_mm: nan is not a finite number"),
    ("A,450,,10,0,0,1842.8,-451.0,1160.8", "line 3: give all of x_table_mm"),
    ("A,450,50,10,0,0,1842.8,-451.0,", "line 3, column z_mm: no value"),
    (",450,50,10,0,0,1842.8,-451.0,1160.8", "line 3, column point: no name"),
    ("A,450,50,10,0,0,1842.8,-451.0,1160.8,7", "line 3: more values than the header"),
    ("A,451,50,10,0,0,1842.8,-451.0,1160.8", "line 3: point 'A' is given at"),
    ("A,450,50,10,170,0,1842.8,-451.0,1160.8", "line 3, column theta_p1_deg: 170 deg is "
                                               "outside the limits of positioner_tilt"),
])
def test_a_bad_line_is_named_with_its_column(tmp_path, line, message):
    with pytest.raises(InputError, match=message):
        path = _csv(tmp_path, [GOOD, line])
        cell_measurements([read_calibration_points(path)], shipped(), NOISE, 5e-4)


def test_a_missing_or_repeated_column_is_named(tmp_path):
    path = _csv(tmp_path, [GOOD], header=",".join(HEADER[:-1]))
    with pytest.raises(InputError, match="no column z_mm"):
        read_calibration_points(path)
    path = _csv(tmp_path, [GOOD + ",1"], header=",".join(HEADER) + ",x_mm")
    with pytest.raises(InputError, match="column x_mm given twice"):
        read_calibration_points(path)


def test_touch_ups_take_the_robots_kinematics(tmp_path):
    cell = shipped()
    joints = np.radians([10.0, -80.0, 95.0, 5.0, 40.0, -15.0])
    tip = 1e3 * cell.robot.frame_pose(joints, cell.ik.frame)[1]
    path = _csv(tmp_path, ["T,,,,20,30,,,," + ",".join(f"{v:g}" for v in np.degrees(joints))],
                header=",".join(HEADER) + "," + ",".join(f"theta_{i}_deg" for i in range(1, 7)))
    rows = read_calibration_points(path)
    data = cell_measurements([rows], cell, NOISE, 5e-4)
    np.testing.assert_allclose(1e3 * data.measured[0], tip, atol=1e-9)
    assert rows.touch_ups.all() and data.sigma[0] == 5e-4


def test_calibrate_cell_writes_a_cell_that_puts_the_seam_where_the_true_cell_has_it(
        tmp_path, capsys):
    truth = true_cell(6, base_shift=5e-3, base_turn=np.radians(0.5))
    measured = write_csv(tmp_path / "points.csv", measurements(truth, NOISE, 2))
    out, report = tmp_path / "calibrated.toml", tmp_path / "report.json"
    assert main(["calibrate-cell", str(DEFAULT_CELL), str(measured), "--out", str(out),
                 "--sigma-mm", "0.02", "--report", str(report), "--plot",
                 str(tmp_path / "calibration.png")]) == 0
    assert (tmp_path / "calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "base along its x" in printed and "over the search range" in printed
    document = json.loads(report.read_text())
    assert document["measurements"][0]["sha256"] == file_sha256(measured)
    assert len(document["corrections"]) == 14 and document["residuals"]["scatter_ratio"] < 3
    text = out.read_text()
    assert file_sha256(measured) in text and file_sha256(DEFAULT_CELL) in text
    assert "# ...so a positive tilt turns the table towards the robot" in text   # kept
    assert tomllib.loads(text)["process"] == tomllib.loads(DEFAULT_CELL.read_text())["process"]
    calibrated, nominal = load_cell(out), shipped()
    again = calibrate(chain_geometry(calibrated.positioner),
                      calibrated.positioner.model.joint_names,
                      cell_measurements([read_calibration_points(measured)], calibrated,
                                        NOISE, 5e-4))
    assert np.abs(again.values).max() < 1e-7        # the written cell is the fit's
    seam = read_seam(DEFAULT_SEAM).points
    at = np.repeat(calibrated.positioner.default[None], len(seam), axis=0)
    true_seam = truth.points(at, seam)
    for cell, low, high in ((calibrated, 0.0, 5e-5), (nominal, 2e-3, np.inf)):
        rotation, origin = cell.table_in_robot_base(at)
        placed = origin + np.einsum("nij,nj->ni", rotation, seam)
        error = np.linalg.norm(placed - true_seam, axis=1).max()
        assert low <= error < high
    assert main(["calibrate-cell", str(DEFAULT_CELL), str(measured), "--out", str(out)]) == 2
    assert "exists already" in capsys.readouterr().err
    assert main(["calibrate-cell", str(DEFAULT_CELL), str(measured), str(measured), "--out",
                 str(tmp_path / "twice.toml")]) == 2
    assert "given twice; each file is read once" in capsys.readouterr().err


def test_calibrate_cell_writes_nothing_on_a_refusal(tmp_path, capsys):
    rows = [row for row in measurements(true_cell(1), NOISE, 0) if row["theta_p1_deg"] == 0]
    measured = write_csv(tmp_path / "points.csv", rows)
    out = tmp_path / "calibrated.toml"
    assert main(["calibrate-cell", str(DEFAULT_CELL), str(measured), "--out", str(out),
                 "--report", str(tmp_path / "r.json"), "--plot", str(tmp_path / "p.png")]) == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "was swept over 0 deg only" in error
    assert list(tmp_path.iterdir()) == [measured]


@pytest.mark.parametrize("key, value, message", [
    ("zero_offsets_deg", "[0.1, true]", "zero_offsets_deg must be a list of 2 finite numbers"),
    ("joint_xyz_m", "[[0.0, 0.0, 0.95]]", r"joint_xyz_m must be \[\[x, y, z\], \[x, y, z\]\]"),
    ("joint_rpy_deg", '[[0, 0, 0], [0, "a", 0]]', "joint_rpy_deg must be"),
    ("table_rpy_deg", "[0, 0]", "table_rpy_deg must be a list of 3 finite numbers"),
])
def test_a_bad_calibrated_key_of_a_cell_file_is_named(tmp_path, key, value, message):
    cells = tmp_path / "cells"          # the shipped cell's files, seen from a new folder
    cells.mkdir()
    (tmp_path / "robots").symlink_to(DEFAULT_CELL.parent.parent / "robots")
    for name in ("positioner_2axis.urdf", "saddle_panel.obj"):
        (cells / name).symlink_to(DEFAULT_CELL.parent / name)
    path = cells / "cell.toml"
    path.write_text(DEFAULT_CELL.read_text().replace(
        'table_frame = "table"', f'table_frame = "table"\n{key} = {value}'))
    with pytest.raises(InputError, match=rf"\[positioner\]: {message}"):
        load_cell(path)


def test_a_recording_gives_one_row_per_pose_the_positioner_held(tmp_path):
    truth, readings = true_cell(1), sweep_readings()
    path = write_recording(tmp_path / "smr_B.mcap", truth, REFERENCE_POINTS["B"], NOISE, 0,
                           readings, hold_s=1.5, move_s=0.5)
    rows = read_calibration_recording(path, shipped())
    assert rows.names == ("smr_B",) * len(readings) and np.isnan(rows.table).all()
    np.testing.assert_allclose(rows.readings, readings, atol=1e-10)   # rad
    expected = truth.points(readings, np.repeat([REFERENCE_POINTS["B"]], len(readings), 0))
    assert np.abs(rows.measured - expected).max() < 4 * NOISE / np.sqrt(6)   # 6+ samples each


def test_a_recording_in_the_trackers_own_frame_is_registered_by_its_tf_static(tmp_path):
    """The tracker's points in its own frame, 4 m off and turned 35 deg, with /tf_static
    placing it on a frame of the robot fixed to its base: the same rows as in the base frame."""
    truth, readings = true_cell(1), sweep_readings()[:4]
    placement = pin.SE3(pin.rpy.rpyToMatrix(np.radians([2.0, -3.0, 35.0])),
                        np.array([4.2, -1.5, 0.3]))
    rows = [read_calibration_recording(write_recording(
        tmp_path / f"{name}.mcap", truth, REFERENCE_POINTS["C"], 0.0, 0, readings, hold_s=1.5,
        move_s=0.5, **change), shipped())
        for name, change in (("base", {}), ("own", dict(tracker_frame="laser_tracker",
                                                        registration=("base_link", placement))))]
    np.testing.assert_allclose(rows[1].measured, rows[0].measured, atol=1e-9)
    on_a_link = write_recording(tmp_path / "link.mcap", truth, REFERENCE_POINTS["C"], 0.0, 0,
                                readings, hold_s=1.5, move_s=0.5, tracker_frame="laser_tracker",
                                registration=("flange", placement))
    with pytest.raises(InputError, match=r"frame 'laser_tracker', not a frame fixed to the "
                                         r"robot's base \(base_link\), and /tf_static does not "
                                         "fix it to one"):
        read_calibration_recording(on_a_link, shipped())


@pytest.mark.parametrize("change, message", [
    (dict(positioner_joints=("turntable_a", "turntable_b")),
     "/joint_states has no positioner joint positioner_tilt, positioner_rotate"),
    (dict(tracker_frame="laser_tracker"), "/tracker/point is in frame 'laser_tracker', not a "
                                          r"frame fixed to the robot's base \(base_link\)"),
])
def test_a_recording_that_cannot_calibrate_is_named(tmp_path, change, message):
    path = write_recording(tmp_path / "smr.mcap", true_cell(1), REFERENCE_POINTS["A"], NOISE, 0,
                           sweep_readings()[:3], hold_s=1.5, move_s=0.5, **change)
    with pytest.raises(InputError, match=rf"recording {path}: {message}"):
        read_calibration_recording(path, shipped())


def test_touch_ups_calibrate_and_say_what_limits_them(tmp_path, capsys):
    truth = true_cell(8)
    measured = write_csv(tmp_path / "touch.csv", touch_ups(truth, 3e-4, 1))
    out = tmp_path / "calibrated.toml"
    assert main(["calibrate-cell", str(DEFAULT_CELL), str(measured), "--out", str(out)]) == 0
    limit = "no better than the robot's absolute accuracy"
    assert limit in capsys.readouterr().out and limit in out.read_text()
    error = _error_against(truth, chain_geometry(load_cell(out).positioner))
    assert error.max() < 1e-3             # 0.3 mm RMS touch-ups: within 1 mm over the range


def test_simulate_calibration_measures_the_true_cell_as_the_independent_generator_does(
        tmp_path, capsys):
    """fsw-plan simulate-calibration's points are where the Pinocchio model of the true cell
    (tests/cell_measurements.py) puts the targets, their scatter the noise asked for; the
    points calibrate the nominal cell to the true one."""
    truth = true_cell(8)
    true_file = write_true_cell(tmp_path / "true.toml", truth)
    exact, noisy = tmp_path / "exact.csv", tmp_path / "noisy.csv"
    assert main(["simulate-calibration", str(true_file), "--out", str(exact), "--noise-mm",
                 "1e-6"]) == 0
    assert "3 targets" in capsys.readouterr().out
    rows = read_calibration_points(exact)
    expected = truth.points(rows.readings, rows.table)
    assert np.abs(rows.measured - expected).max() < 1e-8
    assert np.ptp(np.degrees(rows.readings), axis=0).min() >= 89.0    # each axis swept widely
    assert main(["simulate-calibration", str(true_file), "--out", str(noisy), "--seed",
                 "2"]) == 0
    noisy_rows = read_calibration_points(noisy)
    scatter = (noisy_rows.measured - expected).std()
    tracker = MeasurementNoise().tracker_m                 # the virtual rig's, by default
    assert simulate_calibration.TRACKER_NOISE_MM == pytest.approx(1e3 * tracker, rel=1e-9)
    assert 0.7 * tracker < scatter < 1.3 * tracker and np.allclose(noisy_rows.sigma, tracker)
    out = tmp_path / "calibrated.toml"
    assert main(["calibrate-cell", str(DEFAULT_CELL), str(noisy), "--out", str(out)]) == 0
    capsys.readouterr()
    assert _error_against(truth, chain_geometry(load_cell(out).positioner)).max() < 5e-5
    assert main(["simulate-calibration", str(true_file), "--out", str(noisy)]) == 2
    assert "exists already" in capsys.readouterr().err
    assert main(["simulate-calibration", str(tmp_path / "none.toml"), "--out",
                 str(tmp_path / "x.csv")]) == 2
    assert not (tmp_path / "x.csv").exists()
