"""Does the stiffness fitted from production welds cover the truth within its stated 95 %
interval?

Each repetition welds the shipped seam in the shipped cell ``--welds`` times (the reference plan
of ``tests/data/reference_outputs/plan.csv``, every ``--every``-th point, the traverse
``--speed-up`` times faster, the streams at ``--rate-scale`` times the cell's rates,
``fsw_plan.weld.recording``) on a robot whose true stiffness differs from the nominal one by a
random factor per joint (uniform 0.85 .. 1.15, drawn per repetition), with fresh noise, and fits
the welds about the nominal stiffness (``fsw_ident.lifecycle.weld_calibration.calibrate_welds``,
as ``fsw-ident fit WELD.mcap...`` does). Per joint it counts the repetitions whose 95 % interval
holds the truth:

* the statistical interval (``interval95_statistical``): the simulated F/T sensor has no
  calibration error, so this is the interval the simulation can check;
* the stated interval with the F/T calibration's Type B term (``interval95``, the default 1 %
  at 95 %), when each repetition's sensor also carries a calibration gain error drawn from the
  distribution the Type B term states (normal, relative std 0.5 %), the same for all welds of
  a repetition (one sensor).

A joint the welds do not identify (joint 6 on the shipped seam: the process force acts along
its axis) is left out of the coverage and said so.

    python benchmarks/weld_fit_coverage.py [--repetitions 100] [--welds 10] [--seed 0]

Progress on stderr, the table on stdout.
"""

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from weld_monitoring import shipped_welding

from fsw_ident.lifecycle.calibration import equipment_uncertainty
from fsw_ident.lifecycle.weld_calibration import calibrate_welds
from fsw_ident.logs import write_log
from fsw_ident.model import JointStiffness
from fsw_plan.weld.recording import CellSensors, weld_topics
from fsw_plan.weld.simulation import ForceProfile


def with_gain(topics, topic: str, gain: float):
    """The weld's topics with ``topic``'s values (a wrench) times ``gain``: an F/T sensor whose
    calibration is off by ``gain - 1``."""
    return [replace(t, arrays={"wrench": t.arrays["wrench"] * gain}) if t.topic == topic else t
            for t in topics]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repetitions", type=int, default=100)
    parser.add_argument("--welds", type=int, default=10)
    parser.add_argument("--every", type=int, default=20, help="every n-th seam point")
    parser.add_argument("--speed-up", type=float, default=8.0,
                        help="the traverse this many times faster than the plan's")
    parser.add_argument("--rate-scale", type=float, default=0.2,
                        help="the streams' rates times this")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    cell, nominal, nominal_path, poses, traverse, rates = shipped_welding(
        args.every, args.rate_scale, args.speed_up)
    rates["tracker"] = 0.0
    sensors = CellSensors(rates_hz=rates)
    profile = ForceProfile(plunge_s=2.0, dwell_s=1.0, exit_s=1.0)
    names = tuple(cell.robot.joint_names)
    equipment = equipment_uncertainty()
    gain_std = equipment.ft_scale
    n = len(names)
    statistical, stated, identified = (np.zeros((args.repetitions, n), dtype=bool)
                                       for _ in range(3))
    z = np.full((args.repetitions, n), np.nan)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        for repetition in range(args.repetitions):
            rng = np.random.default_rng([args.seed, repetition])
            truth = nominal.k_theta * rng.uniform(0.85, 1.15, n)
            gain = 1.0 + gain_std * rng.normal()
            paths = []
            for number in range(args.welds):
                topics = weld_topics(cell, poses, traverse, JointStiffness(names, truth), rng,
                                     profile, sensors)
                paths.append(write_log(folder / f"weld-{number:02d}.mcap",
                                       with_gain(topics, "/ft_sensor/wrench", gain)))
            stiffness = calibrate_welds(paths, cell.robot, nominal, nominal_path,
                                        equipment).stiffness
            metadata = stiffness.metadata
            fitted = np.array(metadata["identified"])
            identified[repetition] = fitted
            for flags, key, k_truth in ((statistical, "interval95_statistical", truth * gain),
                                        (stated, "interval95", truth)):
                for i in np.flatnonzero(fitted):
                    low, high = metadata[key][i]
                    flags[repetition, i] = low <= k_truth[i] <= high
            std = np.array([np.nan if v is None else v for v in metadata["k_theta_std"]])
            z[repetition] = (stiffness.k_theta - truth * gain) / std
            for path in paths:
                path.unlink()
            print(f"repetition {repetition + 1}/{args.repetitions}: "
                  f"{time.perf_counter() - started:.0f} s", file=sys.stderr)
    print(f"{args.repetitions} repetitions of {args.welds} welds of {len(poses.rows)} seam "
          f"points (traverse {traverse[-1]:.1f} s), rates "
          + ", ".join(f"{k} {v:g} Hz" for k, v in rates.items() if v)
          + f"; F/T gain error std {100 * gain_std:.2g} %")
    print(f"{'joint':<10} {'identified':>10} {'statistical':>12} {'stated':>8} "
          f"{'RMS z':>6}  (coverage of the truth by the 95 % intervals)")
    for i, name in enumerate(names):
        seen = identified[:, i]
        if not seen.any():
            print(f"{name:<10} {0:>10}  not identified by these welds: left out of the "
                  "coverage")
            continue
        rms_z = float(np.sqrt(np.nanmean(z[seen, i] ** 2)))
        print(f"{name:<10} {int(seen.sum()):>10} {100 * statistical[seen, i].mean():11.1f}% "
              f"{100 * stated[seen, i].mean():7.1f}% {rms_z:6.2f}")
    seen = identified.any(axis=0)
    print(f"all identified joints ({int(identified[:, seen].sum())} joint fits): statistical "
          f"{100 * statistical[:, seen][identified[:, seen]].mean():.1f} %, stated "
          f"{100 * stated[:, seen][identified[:, seen]].mean():.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
