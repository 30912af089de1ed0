"""The joint stiffness fitted from production welds (``fsw-ident fit WELD.mcap...``,
``fsw_ident.lifecycle.weld_calibration``, ``fsw_ident.fit.weld_fit``): the welds recorded by
``fsw_plan.weld.recording`` (another generator than the fit's model) on a robot whose stiffness
differs from the nominal one the welds are fitted about.

The welds are small (every 20th point of the reference plan, the traverse eight times faster, the
streams at a fifth of a cell's rates), as in ``test_monitor.py``; the coverage over many seeded
repetitions is in ``benchmarks/weld_fit_coverage.py``."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import CELL, NOMINAL_K, NOMINAL_STIFFNESS

from fsw_ident.cli import main as ident
from fsw_ident.files.provenance import file_sha256
from fsw_ident.fit.weld_fit import bounded_scale, square_root_system
from fsw_ident.fit.weld_observations import WeldInformation
from fsw_ident.logs import write_log
from fsw_ident.model import JointStiffness, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.weld.recording import CellSensors, weld_topics
from fsw_plan.weld.simulation import ForceProfile
from fsw_plan.weld.verify import plan_poses

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_outputs"
RATES = {"joint_states": 100.0, "wrench": 500.0, "joint_deflection": 100.0, "tracker": 0.0}
PROFILE = ForceProfile(plunge_s=2.0, dwell_s=1.0, exit_s=1.0)
#: The robot the welds were made on: every joint but the last off the nominal stiffness.
TRUTH = NOMINAL_K * np.array([1.06, 0.8, 0.93, 1.1, 0.95, 1.0])


def _weld(path, cell, seed, rates=RATES):
    """The reference plan's weld (every 20th point, eight times faster) on the robot of
    :data:`TRUTH`."""
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::20].reset_index(drop=True)
    poses = plan_poses(cell, table, "plan", REFERENCE)
    traverse = table["time_s"].to_numpy(float)[poses.rows] / 8.0
    truth = JointStiffness(tuple(cell.robot.joint_names), TRUTH)
    return write_log(path, weld_topics(cell, poses, traverse, truth, np.random.default_rng(seed),
                                       PROFILE, CellSensors(rates_hz=rates)))


@pytest.fixture(scope="module")
def welds(tmp_path_factory):
    folder = tmp_path_factory.mktemp("welds")
    cell = load_cell(CELL)
    return [_weld(folder / f"weld-{seed}.mcap", cell, seed) for seed in (11, 12)]


def _fit(capsys, *argv):
    code = ident(["fit", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_the_square_root_system_has_the_informations_sum_of_squares():
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(40, 3)) @ np.diag([1.0, 1e-3, 1e3])
    target = rng.normal(size=40)
    information, moment = rows.T @ rows, rows.T @ target
    matrix, right = square_root_system(information, moment)
    for x in rng.normal(size=(5, 3)):
        direct = np.sum((rows @ x - target) ** 2) - target @ target
        assert np.sum((matrix @ x - right) ** 2) - right @ right == pytest.approx(direct,
                                                                                rel=1e-9)


def _information(scale_truth, k_reference):
    """A weld's information on the scales of ``1 / k_reference`` whose moment is that of
    noise-free data of ``scale_truth``."""
    rng = np.random.default_rng(5)
    design = rng.normal(size=(200, 3))
    information = design.T @ design
    n = len(scale_truth)
    return WeldInformation(("a", "b", "c"), information, information @ scale_truth,
                           np.ones(n), np.zeros(n), np.ones(n), 200, 0, 10, {"joint": 1e-6})


def test_the_bounded_fit_is_the_least_squares_within_the_bounds_and_at_a_bound_beyond():
    k_reference = np.array([4e6, 2e6, 4e6])
    scale, covariance, at_bound = bounded_scale(_information(np.array([0.9, 1.2, 1.0]),
                                                             k_reference),
                                                k_reference, (1e3, 1e11))
    assert np.allclose(scale, [0.9, 1.2, 1.0], rtol=1e-6) and at_bound == []
    assert np.all(np.isfinite(np.diag(covariance)))
    # joint b's truth 2e6 / 1.2 lies below a lower bound of 1.8e6 N*m/rad: it ends at it
    scale, _, at_bound = bounded_scale(_information(np.array([0.9, 1.2, 1.0]), k_reference),
                                       k_reference, (1.8e6, 1e11))
    assert at_bound == [1] and 2e6 / scale[1] == pytest.approx(1.8e6, rel=1e-3)


def test_welds_are_fitted_to_the_robots_stiffness_within_their_stated_std(capsys, tmp_path,
                                                                          welds):
    out = tmp_path / "welds.stiffness.json"
    code, text, err = _fit(capsys, *welds, "--prior", NOMINAL_STIFFNESS, "-o", out)
    assert code == 0, err
    assert "2 weld recording(s), no load plateaus" in text
    assert "from prior" in next(line for line in text.splitlines() if line.startswith("joint_6"))
    fitted = read_stiffness(out)
    metadata = fitted.metadata
    assert metadata["kind"] == "weld fit"
    assert metadata["identified"] == [True] * 5 + [False]
    assert metadata["from_prior"] == [False] * 5 + [True]
    assert "process force does not turn it" in metadata["not_identified"]["joint_6"]
    assert sorted((Path(s["path"]).name, s["sha256"]) for s in metadata["sources"]) == [
        (path.name, file_sha256(path)) for path in welds]
    std = np.array(metadata["k_theta_std"][:5], dtype=float)
    assert np.all(np.abs(fitted.k_theta[:5] - TRUTH[:5]) < 4.0 * std)
    assert np.all(std < 0.005 * TRUTH[:5])           # a measurement, not a wide guess
    assert fitted.k_theta[5] == NOMINAL_K[5]          # joint 6 kept at the prior
    low, high = np.array(metadata["interval95"][:5]).T
    assert np.all((low < TRUTH[:5]) & (TRUTH[:5] < high))


def test_what_monitor_says_the_welds_identify_is_what_their_refit_achieves(capsys, tmp_path,
                                                                           welds):
    """monitor's identifiability of the welds (which joints, how well: the implied stiffness's
    relative std) against the weld fit of the same welds: the same joints identified, and the
    same std within a few per cent (the fit's bounds and linearisation point differ)."""
    implied, fitted = tmp_path / "implied.json", tmp_path / "refit.json"
    assert ident(["monitor", *map(str, welds), "--stiffness", str(NOMINAL_STIFFNESS),
                  "-o", str(implied)]) in (0, 3, 4)
    code, _, err = _fit(capsys, *welds, "--prior", NOMINAL_STIFFNESS, "-o", fitted)
    assert code == 0, err
    said, refit = read_stiffness(implied).metadata, read_stiffness(fitted).metadata
    assert said["identified"] == refit["identified"]
    seen = np.array(said["identified"])
    said_std = np.array(said["relative_std"], dtype=float)[seen]
    refit_std = (np.array(refit["k_theta_std"], dtype=float)[seen]
                 / read_stiffness(fitted).k_theta[seen])
    np.testing.assert_allclose(said_std, refit_std, rtol=0.05)


def test_a_joint_the_welds_do_not_identify_is_refused_without_a_prior(capsys, tmp_path, welds):
    out = tmp_path / "refused.json"
    code, text, err = _fit(capsys, welds[0], "-o", out)
    assert code == 3 and err.count("\n") == 1
    assert "the welds cannot identify joint_6" in err and "--prior" in err
    assert "joint_6" in text and "NOT IDENTIFIED" in text
    assert not out.exists()


def test_load_test_options_are_refused_for_welds(capsys, tmp_path, welds):
    code, _, err = _fit(capsys, welds[0], "--prior", NOMINAL_STIFFNESS, "--cv", "3", "-o",
                        tmp_path / "cv.json")
    assert code == 2 and err.count("\n") == 1
    assert "no load plateaus" in err and "--cv" in err
    assert not (tmp_path / "cv.json").exists()


def test_welds_without_a_deflection_or_without_a_process_force_are_one_line(capsys, tmp_path):
    cell = load_cell(CELL)
    rates = {"joint_states": 20.0, "wrench": 50.0, "joint_deflection": 20.0, "tracker": 0.0}
    no_deflection = _weld(tmp_path / "no-deflection.mcap", cell, 3,
                          {**rates, "joint_deflection": 0.0})
    code, _, err = _fit(capsys, no_deflection, "-o", tmp_path / "a.json")
    assert code == 2 and err.count("\n") == 1
    assert "no messages on topic /joint_deflection" in err
    assert "link-side (secondary) encoders" in err and "laser tracker" in err
    idle = replace(cell, process=replace(cell.process, forging_force=0.0, lateral_force=0.0))
    not_welding = _weld(tmp_path / "not-welding.mcap", idle, 4, rates)
    code, _, err = _fit(capsys, not_welding, "-o", tmp_path / "b.json")
    assert code == 2 and err.count("\n") == 1 and "no process force" in err
    assert not (tmp_path / "a.json").exists() and not (tmp_path / "b.json").exists()


def test_welds_that_stand_still_at_the_plunge_and_exit_are_read_as_welds(capsys, tmp_path):
    """The default force profile holds the robot still for 15 s at the plunge and dwell and 5 s
    at the exit: poses without a loaded plateau, in each weld; still welds."""
    cell = load_cell(CELL)
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::40].reset_index(drop=True)
    poses = plan_poses(cell, table, "plan", REFERENCE)
    traverse = table["time_s"].to_numpy(float)[poses.rows] / 8.0
    truth = JointStiffness(tuple(cell.robot.joint_names), TRUTH)
    rates = {"joint_states": 20.0, "wrench": 100.0, "joint_deflection": 20.0, "tracker": 0.0}
    paths = [write_log(tmp_path / f"weld-{seed}.mcap",
                       weld_topics(cell, poses, traverse, truth, np.random.default_rng(seed),
                                   ForceProfile(), CellSensors(rates_hz=rates)))
             for seed in (1, 2)]
    code, text, err = _fit(capsys, *paths, "--prior", NOMINAL_STIFFNESS, "-o",
                           tmp_path / "k.json")
    assert code == 0, err
    assert "2 weld recording(s), no load plateaus" in text
    assert read_stiffness(tmp_path / "k.json").metadata["identified"][:5] == [True] * 5
