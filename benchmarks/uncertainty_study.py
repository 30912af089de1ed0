"""Does the fit's statistical standard deviation cover the truth, and does ``design`` predict it?

Simulates recordings of the shipped protocols with random poses and fresh noise, fits each from
the joint-side deflection alone and from the tracker alone, and counts, per set-up and joint:

* coverage: the share of estimates whose 95 % interval of the statistical std
  (``k +- t_0.975 * k_theta_std``) holds the truth (an honest std gives 95 %);
* RMS z: ``z = (k - k_true) / k_theta_std`` (an honest std gives 1);
* design ratio: ``fsw-ident design``'s predicted std over the RMS error of the estimates
  about the truth (1 when the design predicts what the fits scatter by).

Sources: ``rig`` (the virtual rig: the sensor board on the simulated CAN bus, with its gauge
noise, quantization and temperature drift), ``exact`` (the tests' exact-statics generator,
independent of the rig's physics). ``--effect`` switches the rig's sensor effects on alone to
find which one a std leaves out:

    python benchmarks/uncertainty_study.py [--source rig|exact] [--recordings N] [--seed S]
        [--protocols sample,recalibration-short,static-full] [--effect all|none|drift|...]

Progress on stderr, the table on stdout. About 5 s per short recording and 40 s per
static-full recording on one core.
"""

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from exact_statics import exact_statics_topics  # noqa: E402
from fsw_ident.calibration import calibrate  # noqa: E402
from fsw_ident.experiment_design import (candidate_poses, evaluate_design,  # noqa: E402
                                         expected_observations, sensor_noise, NoiseModel)
from fsw_ident.ft_sensor import GaugeModel  # noqa: E402
from fsw_ident.load_test import MeasurementNoise  # noqa: E402
from fsw_ident.mcap_log import write_log  # noqa: E402
from fsw_ident.robot import load_robot  # noqa: E402
from fsw_ident.shipped import DEFAULT_ROBOT, data_path  # noqa: E402
from fsw_ident.virtual_rig import load_rig_protocol, run_virtual_rig  # noqa: E402

TRUE_K = np.array([1.25e7, 9.8e6, 7.9e6, 8.1e6, 3.3e6, 2.6e6])      # data/samples/truth.json
SETUPS = {"joint": "joint", "tracker": "tracker"}
_QUIET = GaugeModel(noise_counts=2.0, drift_counts_per_kelvin=(0.0,) * 6)

#: The sensor board's effects, each alone on a quiet board (white gauge noise, rounding).
EFFECTS = {
    "all": GaugeModel(),
    "none": _QUIET,
    "drift": replace(_QUIET, drift_counts_per_kelvin=GaugeModel.drift_counts_per_kelvin,
                     warming_c_per_hour=30 * GaugeModel.warming_c_per_hour),
    "coarse": replace(_QUIET, noise_counts=0.3),
}


def study(args) -> list[dict]:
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
            topics = run_virtual_rig(robot, rig, TRUE_K, seed, gauges=EFFECTS[args.effect]).topics
            wrench_noise = sensor_noise(rig.sensor, EFFECTS[args.effect].noise_counts)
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
                         "identified": fit.identified, "design_std": design.k_std})
        path.unlink()
        print(f"uncertainty study: {number + 1}/{args.recordings} recordings "
              f"({rig.name}, {time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    return rows


def table(rows: list[dict], names: tuple[str, ...]) -> str:
    lines = [f"{'set-up':<8} {'joint':<8} {'estimates':>9} {'coverage %':>10} {'RMS z':>7} "
             f"{'mean z':>7} {'design/RMS err':>14}"]
    for setup in SETUPS:
        chosen = [r for r in rows if r["setup"] == setup]
        all_z, all_inside = [], []
        for j, name in enumerate(names):
            usable = [r for r in chosen if r["identified"][j]]
            if not usable:
                continue
            error = np.array([r["k"][j] - TRUE_K[j] for r in usable])
            std = np.array([r["std"][j] for r in usable])
            quantile = np.array([stats.t.ppf(0.975, r["dof"]) for r in usable])
            z = error / std
            inside = np.abs(z) <= quantile
            # the design's std against the scatter, as relative values (protocols differ)
            ratio = np.sqrt(np.mean((np.array([r["design_std"][j] for r in usable])
                                     / TRUE_K[j]) ** 2) / np.mean((error / TRUE_K[j]) ** 2))
            all_z.append(z)
            all_inside.append(inside)
            lines.append(f"{setup:<8} {name:<8} {len(z):9d} {100 * inside.mean():10.1f} "
                         f"{np.sqrt(np.mean(z ** 2)):7.2f} {z.mean():7.2f} {ratio:14.2f}")
        z, inside = np.concatenate(all_z), np.concatenate(all_inside)
        lines.append(f"{setup:<8} {'all':<8} {len(z):9d} {100 * inside.mean():10.1f} "
                     f"{np.sqrt(np.mean(z ** 2)):7.2f} {z.mean():7.2f}")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", choices=("rig", "exact"), default="rig")
    parser.add_argument("--recordings", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--protocols", default="sample,recalibration-short,static-full")
    parser.add_argument("--effect", choices=sorted(EFFECTS), default="all",
                        help="the rig's sensor effects (default: all on)")
    args = parser.parse_args()
    rows = study(args)
    print(f"{args.recordings} recordings ({args.source}"
          + (f", sensor effects: {args.effect}" if args.source == "rig" else "")
          + f"; protocols {args.protocols}; random poses; seed {args.seed}):")
    print(table(rows, tuple(f"joint_{i}" for i in range(1, 7))))


if __name__ == "__main__":
    main()
