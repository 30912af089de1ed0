"""Does the fit's statistical standard deviation cover the truth, and does ``design`` predict it?

Simulates recordings of the shipped protocols with random poses and fresh noise, fits each from
the joint-side deflection alone and from the tracker alone, and counts, per set-up and joint:

* coverage: the share of estimates whose statistical 95 % interval (the fit's, Student's t on
  the compliance ``c = 1/k`` mapped to k) holds the truth (an honest std gives 95 %);
* RMS z: ``z = (k - k_true) / k_theta_std`` (an honest std gives 1), and the same in the
  compliance, ``(c - c_true) / std_c``, in which the fit is linear: where a joint's relative std
  is several % (joints 4 and 6 from the tracker alone), ``k = 1/c`` is skewed over it and z of k
  has heavier tails than z of c;
* design ratio: ``fsw-ident design``'s predicted std over the error of the estimates about
  the truth, in the compliance, as ``1 / RMS(error / design std)`` over the recordings (1 when
  the design predicts what the fits scatter by).

Sources: ``rig`` (the virtual rig: the sensor board on the simulated CAN bus, with its gauge
noise, quantization and temperature drift), ``exact`` (the tests' exact-statics generator,
independent of the rig's physics). ``--effect`` switches the rig's sensor effects on alone to
find which one a std leaves out:

    python benchmarks/uncertainty_study.py [--source rig|exact] [--recordings N] [--seed S]
        [--protocols sample,recalibration-short,static-full] [--effect all|none|bias|drift|rounding[,...]]
    python benchmarks/uncertainty_study.py --recalibration [--recordings 20]
    python benchmarks/uncertainty_study.py --budget [--protocols static-full]

Progress on stderr, the table on stdout. A rig recording with its fits and design takes about
4 s for ``sample``, 15 s for ``recalibration-short`` and 75 s for ``static-full`` on an idle
core (the bus is simulated message by message; twice that on busy cores); exact statics about
2 s for either short protocol. ``--recalibration`` takes 20 short rig
recordings and two ``static-full`` ones without the bus; ``--budget`` one ``static-full``.
"""

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from exact_statics import exact_statics_topics  # noqa: E402

from fsw_ident.files.shipped import DEFAULT_ROBOT, data_path  # noqa: E402
from fsw_ident.fit.experiment_design import (NoiseModel, candidate_poses,  # noqa: E402
                                             evaluate_design, expected_observations,
                                             sensor_noise)
from fsw_ident.lifecycle.calibration import calibrate, equipment_uncertainty  # noqa: E402
from fsw_ident.lifecycle.recalibration import DRIFTED, compare_calibrations  # noqa: E402
from fsw_ident.logs.mcap_writer import write_log  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402
from fsw_ident.rig.ft_sensor import GaugeModel  # noqa: E402
from fsw_ident.rig.load_test import MeasurementNoise, simulate_static_test  # noqa: E402
from fsw_ident.rig.virtual_rig import load_rig_protocol, run_virtual_rig  # noqa: E402

TRUE_K = np.array([1.25e7, 9.8e6, 7.9e6, 8.1e6, 3.3e6, 2.6e6])      # data/samples/truth.json
SETUPS = {"joint": "joint", "tracker": "tracker"}
_WHITE = GaugeModel(noise_counts=2.0, bias_counts=(0.0,) * 6, drift_counts_per_kelvin=(0.0,) * 6)

#: The sensor board's effects, each alone on top of white gauge noise of 2 counts rounded to
#: counts ("none"), or all together as the board has them ("all"): a constant bias, the
#: temperature drift (the board warming 30 times faster than its 1.5 K/h, to make it visible),
#: and the rounding to ADC counts without the dither of the noise (0.3 counts of noise).
EFFECTS = {
    "all": GaugeModel(),
    "none": _WHITE,
    "bias": replace(_WHITE, bias_counts=GaugeModel.bias_counts),
    "drift": replace(_WHITE, drift_counts_per_kelvin=GaugeModel.drift_counts_per_kelvin,
                     warming_c_per_hour=30 * GaugeModel.warming_c_per_hour),
    "rounding": replace(_WHITE, noise_counts=0.3),
}


def study(args, effect: str) -> list[dict]:
    """Fits of ``args.recordings`` fresh recordings with the board's ``effect`` (rig) or of
    exact statics, each from the joint side and from the tracker, beside the design's std."""
    robot = load_robot(DEFAULT_ROBOT)
    rng = np.random.default_rng(args.seed)
    folder = Path(tempfile.mkdtemp(prefix="uncertainty-study-"))
    protocols = [load_rig_protocol(data_path("..", "protocols", f"{name}.toml"), robot)
                 for name in args.protocols.split(",")]
    rows = []
    start = time.perf_counter()
    for number in range(args.recordings):
        rig = protocols[number % len(protocols)]
        poses = candidate_poses(robot, len(rig.load.poses), rng, rig.wrench_frame)
        rig = replace(rig, load=replace(rig.load, poses=poses))
        seed = int(rng.integers(2 ** 31))
        if args.source == "rig":
            topics = run_virtual_rig(robot, rig, TRUE_K, seed, gauges=EFFECTS[effect]).topics
            wrench_noise = sensor_noise(rig.sensor, EFFECTS[effect].noise_counts)
        else:
            topics = exact_statics_topics(robot, rig.load, TRUE_K, np.random.default_rng(seed),
                                          rig.wrench_frame, rig.target_frame)
            noise = MeasurementNoise()
            wrench_noise = np.array([noise.force_n] * 3 + [noise.torque_nm] * 3)
        path = write_log(folder / f"{number}.mcap", topics)
        for setup in SETUPS:
            fit = calibrate([path], robot, target_frame=rig.target_frame, setup=setup).result
            design = evaluate_design(expected_observations(
                robot, rig.load, TRUE_K, NoiseModel(wrench_noise), rig.wrench_frame,
                rig.target_frame, setup), TRUE_K, NoiseModel(wrench_noise))
            rows.append({"protocol": rig.name, "setup": setup, "k": fit.k_theta,
                         "std": fit.k_std, "dof": fit.degrees_of_freedom,
                         "interval": fit.interval95, "identified": fit.identified,
                         "design_std": design.k_std})
        path.unlink()
        print(f"uncertainty study ({effect}): {number + 1}/{args.recordings} recordings "
              f"({rig.name}, {time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    return rows


def table(rows: list[dict], names: tuple[str, ...]) -> str:
    """Per set-up and joint: coverage of the fit's statistical 95 % interval, RMS and mean z of
    k and RMS z of the compliance ``c = 1/k``, and the design ratio (in c)."""
    lines = [f"{'set-up':<8} {'joint':<8} {'estimates':>9} {'coverage %':>10} {'RMS z':>7} "
             f"{'mean z':>7} {'RMS z(c)':>8} {'design/RMS err':>14}"]
    for setup in SETUPS:
        chosen = [r for r in rows if r["setup"] == setup]
        all_z, all_zc, all_inside = [], [], []
        for j, name in enumerate(names):
            usable = [r for r in chosen if r["identified"][j]]
            if not usable:
                continue
            k = np.array([r["k"][j] for r in usable])
            std = np.array([r["std"][j] for r in usable])
            interval = np.array([r["interval"][j] for r in usable])
            z = (k - TRUE_K[j]) / std
            # the fit is linear in c, its std that of c mapped by the delta method
            # (std_k = std_c / c^2), its interval Student's t on c mapped to k
            zc = (1 / k - 1 / TRUE_K[j]) / (std / k ** 2)
            inside = (interval[:, 0] <= TRUE_K[j]) & (TRUE_K[j] <= interval[:, 1])
            # the design's std against the errors, recording by recording (poses differ)
            design_z = (1 / k - 1 / TRUE_K[j]) / (
                np.array([r["design_std"][j] for r in usable]) / TRUE_K[j] ** 2)
            ratio = 1.0 / np.sqrt(np.mean(design_z ** 2))
            all_z.append(z)
            all_zc.append(zc)
            all_inside.append(inside)
            lines.append(f"{setup:<8} {name:<8} {len(z):9d} {100 * inside.mean():10.1f} "
                         f"{np.sqrt(np.mean(z ** 2)):7.2f} {z.mean():7.2f} "
                         f"{np.sqrt(np.mean(zc ** 2)):8.2f} {ratio:14.2f}")
        if not all_z:
            lines.append(f"{setup:<8} no joint identified")
            continue
        z, zc, inside = (np.concatenate(v) for v in (all_z, all_zc, all_inside))
        lines.append(f"{setup:<8} {'all':<8} {len(z):9d} {100 * inside.mean():10.1f} "
                     f"{np.sqrt(np.mean(z ** 2)):7.2f} {z.mean():7.2f} "
                     f"{np.sqrt(np.mean(zc ** 2)):8.2f}")
    return "\n".join(lines)


def summary(studied: dict[str, list[dict]], names: tuple[str, ...]) -> str:
    """One line per effect and set-up: estimates, coverage and RMS z over all joints."""
    lines = [f"{'effect':<9} " + table({}, names).split("\n")[0]]
    for effect, rows in studied.items():
        for line in table(rows, names).split("\n")[1:]:
            if line.split()[1] == "all":
                lines.append(f"{effect:<9} {line}")
    return "\n".join(lines)


def recalibration_study(args) -> str:
    """The drift test on an unchanged robot: ``args.recordings`` recordings of the short
    protocol, each compared with the one before (same sensor, ``--max-change 0``, z 3); then a
    full-protocol calibration against one of the robot with joint_3 5 % softer."""
    robot = load_robot(DEFAULT_ROBOT)
    folder = Path(tempfile.mkdtemp(prefix="recalibration-study-"))
    equipment = equipment_uncertainty(load_rig_protocol(
        data_path("..", "protocols", "recalibration-short.toml"), robot).sensor)

    def calibration(protocol, k_theta, seed, through_bus=True):
        rig = load_rig_protocol(data_path("..", "protocols", f"{protocol}.toml"), robot)
        topics = (run_virtual_rig(robot, rig, k_theta, seed).topics if through_bus else
                  simulate_static_test(robot, rig.load, k_theta, np.random.default_rng(seed),
                                       rig.wrench_frame, rig.target_frame))
        path = write_log(folder / f"{protocol}-{seed}.mcap", topics)
        return calibrate([path], robot, target_frame=rig.target_frame,
                         equipment=equipment).stiffness()

    start = time.perf_counter()
    files = []
    for seed in range(args.seed, args.seed + args.recordings):
        files.append(calibration("recalibration-short", TRUE_K, seed))
        print(f"recalibration study: {len(files)}/{args.recordings} "
              f"({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    z, alarms = [], 0
    for previous, new in zip(files, files[1:]):
        changes = compare_calibrations(previous, new, 3.0, 0.0)
        z += [c.z for c in changes]
        alarms += sum(c.status == DRIFTED for c in changes)
    z = np.array(z)
    lines = [f"recalibrate, unchanged robot, recalibration-short, {len(files) - 1} comparisons "
             f"(same sensor, z threshold 3, --max-change 0): {alarms} alarm(s), RMS z "
             f"{np.sqrt(np.mean(z ** 2)):.2f}, largest |z| {np.abs(z).max():.2f}"]
    softer = TRUE_K.copy()
    softer[2] *= 0.95
    # 13 minutes of recording each: the robot-side physics with a white-noise wrench, not the bus
    before = calibration("static-full", TRUE_K, args.seed + 1000, through_bus=False)
    after = calibration("static-full", softer, args.seed + 1001, through_bus=False)
    lines.append("static-full (without the bus), then the same robot with joint_3 5 % softer:")
    for c in compare_calibrations(before, after, 3.0, 0.0):
        lines.append(f"  {c.name}: change {100 * c.change:+.2f} %, z {c.z:+.1f}, {c.status}")
    return "\n".join(lines)


def budget_table(args) -> str:
    """The uncertainty budget of one recording of the first of ``--protocols`` (shipped poses),
    per set-up: each term's relative standard deviation, largest over the joints, and per
    joint."""
    robot = load_robot(DEFAULT_ROBOT)
    rig = load_rig_protocol(data_path("..", "protocols", f"{args.protocols.split(',')[0]}.toml"),
                            robot)
    topics = simulate_static_test(robot, rig.load, TRUE_K, np.random.default_rng(args.seed),
                                  rig.wrench_frame, rig.target_frame)
    path = write_log(Path(tempfile.mkdtemp(prefix="budget-")) / "budget.mcap", topics)
    lines = [f"uncertainty budget, protocol {rig.name} (shipped poses), one simulated recording "
             f"(seed {args.seed}); relative standard deviation per joint 1..6, %; 'statistical' "
             "as the design predicts it for the rig's sensor board, 'fit' as this fit reports:"]
    noise = NoiseModel(sensor_noise(rig.sensor))
    for setup in ("auto", "joint", "tracker"):
        calibration = calibrate([path], robot, target_frame=rig.target_frame, setup=setup,
                                equipment=equipment_uncertainty(rig.sensor))
        r = calibration.result
        design = evaluate_design(expected_observations(robot, rig.load, TRUE_K, noise,
                                                       rig.wrench_frame, rig.target_frame,
                                                       setup), TRUE_K, noise)
        terms = {"statistical": design.k_std, "fit (statistical)": r.k_std,
                 **calibration.budget.k_std,
                 "Type B total": calibration.budget.total(r),
                 "combined": calibration.combined()[0]}
        lines.append(f"  set-up {setup}:")
        for name, std in terms.items():
            lines.append(f"    {name:<20}" + " ".join(f"{100 * v:8.3g}" if np.isfinite(v)
                                                     else f"{'-':>8}" for v in std / r.k_theta))
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", choices=("rig", "exact"), default="rig")
    parser.add_argument("--recordings", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--protocols", default="sample,recalibration-short,static-full")
    parser.add_argument("--effect", default="all",
                        help="the rig's sensor effects, one of " + ", ".join(EFFECTS)
                             + ", or several separated by commas: a table each and a summary "
                               "(default: all on)")
    parser.add_argument("--recalibration", action="store_true",
                        help="the drift test instead: --recordings short recordings of the "
                             "unchanged robot, then a 5 %% change on the full protocol")
    parser.add_argument("--budget", action="store_true",
                        help="the uncertainty budget of one recording of the first protocol")
    args = parser.parse_args()
    if args.budget:
        print(budget_table(args))
        return
    if args.recalibration:
        print(recalibration_study(args))
        return
    effects = args.effect.split(",") if args.source == "rig" else ["none"]
    unknown = sorted(set(effects) - set(EFFECTS))
    if unknown:
        parser.error(f"--effect: unknown {', '.join(unknown)} (one of {', '.join(EFFECTS)})")
    names = tuple(f"joint_{i}" for i in range(1, 7))
    studied = {}
    for effect in effects:
        studied[effect] = rows = study(args, effect)
        print(f"{args.recordings} recordings ({args.source}"
              + (f", sensor effects: {effect}" if args.source == "rig" else "")
              + f"; protocols {args.protocols}; random poses; seed {args.seed}):")
        print(table(rows, names), flush=True)
    if len(studied) > 1:
        print("summary, all joints:")
        print(summary(studied, names))

if __name__ == "__main__":
    main()
