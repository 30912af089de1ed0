"""How often ``fit --model auto`` refuses a recording, and what it writes when it does not: on
the effects the joint laws cover (each must be fitted, never refused) and on effects outside
them (each must be refused, naming the joint), over seeded recordings of the independent
generator (``tests/exact_joint_laws.py``, exact statics with the effect; the test protocol of
``benchmarks/joint_model_choice.py``) or, for the covered effects with ``--source rig``, of the
virtual rig running the shipped ``static-full`` protocol.

    python benchmarks/joint_misfit_refusal.py [--seeds 40] [--effects linear,...,drift]
                                              [--source generator|rig] [--first-seed 1000]

The covered effects are :data:`joint_model_choice.EFFECTS`' (the same robots). Those outside
the laws, each on one joint: ``torque-sign`` (joint 5 20 % stiffer under positive torque than
under negative), ``drift`` (joint 3's compliance growing by 10 % over the test, a thermal
drift), ``torque-curve`` (joint 4's stiffness growing smoothly with the torque, ``tau / k (1 -
(tau / T)^2 / 3)``: with T = 3000 N*m by 31 % at the protocol's largest torque, 1460 N*m,
which the lost-motion law follows to the noise, a wide soft zone then a stiffer slope, so it
is covered and is fitted) and ``torque-curve-steep`` (T = 1500 N*m: 19 times stiffer there,
beyond what the laws follow).

Per effect it prints the share of seeds refused, the share of the refusals whose message
names the effect's joint first, the largest ratio of the written fit's residuals to the
plateaus' scatter, and the error of the effect's joint's k (relative, median and largest) in
what is written: the fit when it is not refused, and what ``--accept-residuals`` writes when
it is (the bias the refusal keeps from leaving with exit 0); for the torque curves against the
stiffness at zero torque, which the written high-load slope is not. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "benchmarks")]

from exact_joint_laws import equilibrium_with_laws  # noqa: E402
from exact_statics import exact_statics_topics  # noqa: E402
from joint_model_choice import (EFFECTS, PROTOCOL, generator_recording,  # noqa: E402
                                rig_recording)
from synthetic import TRUE_K  # noqa: E402

from fsw_ident.errors import CheckFailed  # noqa: E402
from fsw_ident.files.shipped import DEFAULT_ROBOT  # noqa: E402
from fsw_ident.fit.stiffness_fit import FitSettings  # noqa: E402
from fsw_ident.lifecycle.calibration import calibrate_recording  # noqa: E402
from fsw_ident.logs.mcap_writer import write_log  # noqa: E402
from fsw_ident.logs.recording import TopicNames  # noqa: E402
from fsw_ident.logs.recording_stream import read_recording  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402

#: The effects outside the joint laws, and the joint (index) each is on.
OUTSIDE = {"torque-sign": 4, "drift": 2, "torque-curve": 3, "torque-curve-steep": 3}
#: The covered effects' joint whose k the table follows (joint 5 where the effect has none).
COVERED_JOINT = {"linear": 4, "lost-motion": 4, "multilinear": 3, "compensator": 4,
                 "hysteresis": 5, "all": 4}
SIGN_RATIO, DRIFT = 1.2, 0.1
#: The torque scale T of each torque curve, N*m.
CURVE_TORQUE = {"torque-curve": 3000.0, "torque-curve-steep": 1500.0}


def _linear(torque, k):
    return torque / k


def _signed(torque, k):
    return np.where(torque > 0, torque / (SIGN_RATIO * k), torque / k)


def _curved(torque, k, scale):
    return torque / k * (1.0 - (torque / scale) ** 2 / 3.0)


def outside_recording(robot, effect: str, seed: int, folder: Path) -> Path:
    """A recording of the generator with ``effect`` (one of :data:`OUTSIDE`) on its joint."""
    joint = OUTSIDE[effect]
    laws = [partial(_linear, k=k) for k in TRUE_K]
    if effect == "torque-sign":
        laws[joint] = partial(_signed, k=TRUE_K[joint])
    elif effect in CURVE_TORQUE:
        laws[joint] = partial(_curved, k=TRUE_K[joint], scale=CURVE_TORQUE[effect])
    times = PROTOCOL.schedule[0]

    def deflection_of(q, w):
        deflection = equilibrium_with_laws(robot, q, w, "ft_sensor", laws)
        if effect == "drift":                  # the compliance, so the whole deflection, grows
            deflection[:, joint] *= 1.0 + DRIFT * times / times[-1]
        return deflection

    topics = exact_statics_topics(robot, PROTOCOL, TRUE_K, np.random.default_rng(seed),
                                  deflection_of=deflection_of)
    return write_log(folder / f"{effect}-{seed}.mcap", topics)


def one(robot, effect: str, seed: int, folder: Path, recorded=generator_recording) -> dict:
    """The fit of one seed's recording: refused or not, the joint named, the residuals and the
    error of the followed joint's k in what is written; ``recorded`` makes a covered effect's
    recording."""
    if effect in OUTSIDE:
        path, frame, joint = outside_recording(robot, effect, seed, folder), "tracker_target", \
            OUTSIDE[effect]
    else:
        (path, frame), joint = recorded(robot, effect, seed, folder), \
            COVERED_JOINT[effect]
    recording = read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                               robot_name=robot.name, robot_frames=frozenset(robot.frames))
    path.unlink()
    settings = FitSettings(choose_laws=True)
    refusal = None
    try:
        calibration = calibrate_recording(recording, robot, frame, settings)
    except CheckFailed as error:
        refusal = str(error)
        calibration = calibrate_recording(recording, robot, frame, settings,
                                          accept_residuals=True)
    named = re.search(r"(joint_\d+): ", refusal or "")
    return {"refused": refusal is not None,
            "named": named is not None and named.group(1) == robot.joint_names[joint],
            "ratio": max(calibration.result.scatter_ratio.values()),
            "error": calibration.result.k_theta[joint] / TRUE_K[joint] - 1.0,
            "refusal": refusal}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--first-seed", type=int, default=1000)
    parser.add_argument("--effects", default=",".join(EFFECTS + tuple(OUTSIDE)))
    parser.add_argument("--source", choices=("generator", "rig"), default="generator")
    args = parser.parse_args()
    recorded = generator_recording if args.source == "generator" else rig_recording
    if args.source == "rig" and set(args.effects.split(",")) & set(OUTSIDE):
        parser.error("--source rig: the rig makes the covered effects only")
    robot = load_robot(DEFAULT_ROBOT)
    print(f"{'effect':<13} {'seeds':>5} {'refused':>8} {'joint named':>12} "
          f"{'largest RMS/noise':>18} {'k error written (median, max)':>30} {'s per seed':>10}")
    with tempfile.TemporaryDirectory() as folder:
        for effect in args.effects.split(","):
            start = time.perf_counter()
            runs = [one(robot, effect, seed, Path(folder), recorded)
                    for seed in range(args.first_seed, args.first_seed + args.seeds)]
            refused = [r for r in runs if r["refused"]]
            errors = np.abs([100 * r["error"] for r in runs])
            named = (f"{100 * np.mean([r['named'] for r in refused]):.0f}%" if refused else "-")
            print(f"{effect:<13} {len(runs):>5} {100 * len(refused) / len(runs):>7.0f}% "
                  f"{named:>12} {max(r['ratio'] for r in runs):>18.2f} "
                  f"{f'{np.median(errors):.2f} %, {np.max(errors):.2f} %':>30} "
                  f"{(time.perf_counter() - start) / len(runs):>10.1f}", flush=True)
            if refused:
                print(f"  e.g. {refused[0]['refusal']}", flush=True)


if __name__ == "__main__":
    main()
