"""Honest uncertainty: the statistical std against recordings of exact statics, the Type B terms
against refits with the systematic error put into the data, the same-sensor rule of the drift
test, and the shipped sample within its stated uncertainty."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import ROOT
from exact_statics import equilibrium, exact_statics_topics
from synthetic import TINY, TRUE_K

from fsw_ident.cli import main
from fsw_ident.fit.stiffness_fit import FitSettings, fit_stiffness
from fsw_ident.fit.systematic_uncertainty import Equipment, systematic_budget
from fsw_ident.lifecycle.calibration import calibrate
from fsw_ident.lifecycle.recalibration import compare_calibrations, same_sensor
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.model.gravity import gravity_and_slope, gravity_torque
from fsw_ident.model.statics import link_deflection
from fsw_ident.model.stiffness_file import JointStiffness

SAMPLE = ROOT / "data" / "samples" / "sample.mcap"
OMEGA = ROOT / "data" / "sensors" / "omega160_si-2500-400.cal"
NAMES = tuple(f"joint_{i}" for i in range(1, 7))


def test_exact_statics_solve_the_equilibrium(robot):
    rng = np.random.default_rng(5)
    q = TINY.poses[rng.integers(len(TINY.poses), size=8)]
    wrench = rng.normal(scale=[2000, 2000, 4000, 300, 300, 300], size=(8, 6))
    deflection = equilibrium(robot, q, wrench, TRUE_K, "ft_sensor")
    theta = q + deflection
    torque = np.einsum("nir,nr->ni", robot.wrench_torque_map(theta, "ft_sensor"), wrench)
    np.testing.assert_allclose(TRUE_K * deflection, torque - gravity_torque(robot, theta),
                               rtol=0, atol=1e-6)               # N*m, of about 1e4
    # the rig's physics linearises gravity about q: the two agree to second order
    linear = link_deflection(robot, q, wrench, np.diag(1 / TRUE_K), "ft_sensor",
                             gravity_and_slope(robot, q))
    assert np.max(np.abs(linear - deflection)) < 1e-3 * np.max(np.abs(deflection))


@pytest.fixture(scope="module")
def exact_fits(tmp_path_factory, robot):
    """Fits of five exact-statics recordings of the tiny protocol, joint-side and tracker."""
    folder = tmp_path_factory.mktemp("exact")
    fits = {"joint": [], "tracker": []}
    for seed in range(5):
        path = write_log(folder / f"{seed}.mcap", exact_statics_topics(
            robot, TINY, TRUE_K, np.random.default_rng(300 + seed)))
        for setup, results in fits.items():
            results.append(calibrate([path], robot, target_frame="tracker_target",
                                     setup=setup).result)
    return fits


def test_the_statistical_std_covers_the_truth_of_exact_statics(exact_fits):
    z, inside = [], []
    for results in exact_fits.values():
        for r in results:
            # in the compliance, in which the fit is linear (std_c = std_k k^2)
            z.append((1 / r.k_theta - 1 / TRUE_K) / (r.k_std / r.k_theta ** 2))
            inside.append((r.interval95[:, 0] <= TRUE_K) & (TRUE_K <= r.interval95[:, 1]))
    z, inside = np.concatenate(z), np.concatenate(inside)
    rms = np.sqrt(np.mean(z ** 2))
    print(f"{z.size} estimates: RMS z {rms:.2f}, {100 * inside.mean():.0f} % inside the 95 % "
          "interval")
    # 60 estimates: the RMS z of honest ones lies within 0.8..1.2 with about 90 % probability;
    # a std too small by 2 fails both
    assert 0.75 < rms < 1.3
    assert inside.mean() >= 0.88


def test_type_b_terms_match_refits_with_the_error_put_into_the_data(robot, tmp_path):
    path = write_log(tmp_path / "one.mcap", exact_statics_topics(
        robot, TINY, TRUE_K, np.random.default_rng(7)))
    u = 0.01
    equipment = Equipment(ft_scale=u, tracker_scale=u, encoder_resolution_rad=None,
                          gravity_model=u)
    for setup in ("joint", "tracker"):
        calibration = calibrate([path], robot, target_frame="tracker_target", setup=setup,
                                equipment=equipment)
        observations, result = calibration.observations, calibration.result
        budget = calibration.budget
        def refit(changed):
            return fit_stiffness(changed, FitSettings()).k_theta

        # the F/T sensor reading 1 % high scales the load's torque J^T W, not the model's
        # gravity change the fit takes off it
        load = observations.torque + observations.gravity_change
        scaled = replace(observations, torque=observations.torque + u * load)
        shift = np.abs(refit(scaled) - result.k_theta)
        np.testing.assert_allclose(shift, budget.k_std["ft_calibration"], rtol=0.05)
        # where the gravity change is small against the load, every k scales by the factor
        np.testing.assert_allclose(budget.k_std["ft_calibration"], u * result.k_theta,
                                   rtol=0.02)

        # the gravity torque change 1 % larger: the k move as the term says
        more_gravity = replace(observations, torque=observations.torque
                               - u * observations.gravity_change)
        shift = np.abs(refit(more_gravity) - result.k_theta)
        np.testing.assert_allclose(shift, budget.k_std["gravity_model"], rtol=0.05,
                                   atol=1e-3 * result.k_std.min())
        if setup == "tracker":
            longer = replace(observations, point=replace(observations.point,
                                                         value=observations.point.value * (1 + u)))
            shift = np.abs(refit(longer) - result.k_theta)
            np.testing.assert_allclose(shift, budget.k_std["tracker_scale"], rtol=0.05)
        else:
            assert np.all(np.isnan(budget.k_std["tracker_scale"]))


def test_the_ft_term_scales_the_load_torque_not_the_gravity_change(robot, tmp_path):
    path = write_log(tmp_path / "one.mcap", exact_statics_topics(
        robot, TINY, TRUE_K, np.random.default_rng(8)))
    calibration = calibrate([path], robot, target_frame="tracker_target", setup="joint")
    observations, result = calibration.observations, calibration.result
    # a heavier arm's share: a gravity change of half the fitted torque, so the load's torque
    # J^T W is 1.5 times it; a 1 % scale error of the wrench then moves every k by 1.5 %
    heavier = replace(observations, gravity_change=0.5 * observations.torque)
    budget = systematic_budget(heavier, result, Equipment(ft_scale=0.01))
    np.testing.assert_allclose(budget.k_std["ft_calibration"], 0.015 * result.k_theta,
                               rtol=1e-6)


def test_encoder_resolution_propagates_as_independent_plateau_errors(robot):
    calibration = calibrate([SAMPLE], robot, target_frame="tracker_target", setup="joint",
                            equipment=Equipment(encoder_resolution_rad=1e-7))
    one = calibration.budget.k_std["encoder_resolution"]
    assert np.all(one > 0)
    zero, twice = (systematic_budget(calibration.observations, calibration.result,
                                     Equipment(encoder_resolution_rad=q)).k_std[
                       "encoder_resolution"] for q in (0.0, 2e-7))
    np.testing.assert_allclose(zero, 0.0, atol=1e-9)
    np.testing.assert_allclose(twice, 2 * one, rtol=1e-9)
    # errors of u on every plateau change, independent: as the plateaus' own noise would be if
    # it were u, so against the statistical std they scale as u over that noise
    result = calibration.result
    noise = calibration.observations.joint_deflection.se * result.noise_scale[
        "joint_deflection"]
    ratio = one / result.k_std
    assert np.all(ratio < 3 * (1e-7 / np.sqrt(6)) / np.median(noise))


def _file(k, std, type_b, serial=None):
    sources = [{"path": "a.mcap", "sha256": "0" * 64}]
    if serial is not None:
        sources.append({"kind": "sensor_calibration", "serial": serial, "sha256": serial * 8})
    return JointStiffness(NAMES, np.array(k, float), {
        "k_theta_std": list(std), "k_theta_std_type_b": list(type_b), "sources": sources})


def test_the_drift_test_uses_the_statistical_std_only_for_the_same_sensor():
    previous = _file([100.0] * 6, [1.0] * 6, [3.0] * 6, serial="FT31020")
    new = _file([104.0] * 6, [1.0] * 6, [4.0] * 6, serial="FT31020")
    assert same_sensor(previous, new)
    z = [c.z for c in compare_calibrations(previous, new, 3.0, 0.0)]
    np.testing.assert_allclose(z, 4 / np.sqrt(2))
    other = _file([104.0] * 6, [1.0] * 6, [4.0] * 6, serial="FT99999")
    assert not same_sensor(previous, other)
    z = [c.z for c in compare_calibrations(previous, other, 3.0, 0.0)]
    np.testing.assert_allclose(z, 4 / np.sqrt(1 + 9 + 1 + 16))
    # the combined std a fit wrote is used as it stands
    combined = JointStiffness(NAMES, np.full(6, 104.0), {**other.metadata,
                                                         "k_theta_std_combined": [2.0] * 6})
    z = [c.z for c in compare_calibrations(previous, combined, 3.0, 0.0)]
    np.testing.assert_allclose(z, 4 / np.sqrt(1 + 9 + 4))
    # files written before the Type B field, and without a sensor: statistical std only
    old = JointStiffness(NAMES, np.full(6, 100.0), {"k_theta_std": [1.0] * 6})
    z = [c.z for c in compare_calibrations(old, other, 3.0, 0.0)]
    np.testing.assert_allclose(z, 4 / np.sqrt(1 + 1 + 16))


def test_the_shipped_sample_is_within_its_stated_uncertainty(capsys, tmp_path):
    out = tmp_path / "sample.json"
    code = main(["fit", str(SAMPLE), "--target-frame", "tracker_target", "-o", str(out)])
    assert code == 0, capsys.readouterr().err
    document = json.loads(out.read_text())
    truth = np.array(json.loads((ROOT / "data" / "samples" / "truth.json").read_text())
                     ["k_theta"])
    k = np.array(document["k_theta"])
    z = (k - truth) / np.array(document["k_theta_std"])
    assert np.all(np.abs(z) < 3), z                 # the statistical std alone
    combined = np.array(document["k_theta_std_combined"])
    interval = np.array(document["interval95"])
    assert np.all((interval[:, 0] < truth) & (truth < interval[:, 1]))
    # the file keeps the statistical std and each term beside it
    assert set(document["type_b"]) == {"ft_calibration", "tracker_scale", "encoder_resolution",
                                       "gravity_model"}
    assert document["type_b"]["ft_calibration"]["input"] == pytest.approx(0.005)   # default
    np.testing.assert_allclose(np.hypot(document["k_theta_std"],
                                        document["k_theta_std_type_b"]), combined, rtol=1e-9)
    # without --sensor the sensor is unknown: no entry in the sources
    assert not [s for s in document["sources"] if s.get("kind") == "sensor_calibration"]


def test_recalibrate_says_which_std_it_compares(capsys, tmp_path):
    first = tmp_path / "first.json"
    assert main(["fit", str(SAMPLE), "--target-frame", "tracker_target", "--sensor", str(OMEGA),
                 "-o", str(first)]) == 0
    capsys.readouterr()
    sensor = [s for s in json.loads(first.read_text())["sources"]
              if s.get("kind") == "sensor_calibration"]
    assert len(sensor) == 1 and sensor[0]["serial"] == "FT31020"
    for sensor, expected in ((["--sensor", str(OMEGA)], "statistical std: the same F/T sensor"),
                             ([], "statistical and Type B std: not known to be the same")):
        code = main(["recalibrate", str(SAMPLE), "--previous", str(first), "--history",
                     str(tmp_path / f"history{len(sensor)}"), "--max-change", "0", *sensor])
        out, err = capsys.readouterr()
        assert code == 0, err
        assert expected in out
        entry = json.loads((tmp_path / f"history{len(sensor)}" / "index.json").read_text())
        assert entry["calibrations"][0]["k_theta_std_type_b"] is not None
