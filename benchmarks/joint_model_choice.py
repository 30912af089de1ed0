"""How often ``fit --model auto`` picks the true family of joint law, how often the parameters'
95 % intervals cover the truth, and how well the chosen model predicts held-out poses, over
seeded recordings of the independent generator (``tests/exact_joint_laws.py``: exact statics
with the effect, not the rig's code path) or, with ``--source rig``, of the virtual rig
(``fsw-ident simulate --truth``'s code: the robot's laws in ``fsw_ident.model``, the sensor over
the simulated CAN bus) running the shipped ``static-full`` protocol.

    python benchmarks/joint_model_choice.py [--seeds 40] [--effects linear,lost-motion,...]
                                            [--source generator|rig] [--first-seed 1000]

Effects (each alone, on the test protocol of 5 poses, both signs of the 6 load directions at
0.3 and 1.0 of each load, low rates): ``linear`` (no effect: ``auto`` must not overfit),
``lost-motion`` (joint 5: 1e-4 rad over 50 N*m), ``multilinear`` (joint 4: a third of its
stiffness below 200 N*m), ``compensator`` (joint 2: a spring between links 1 and 2 that changes
its stiffness by 1.4 % over the poses), ``hysteresis`` (joint 6: a friction torque of 10 N*m
beside its spring), ``lost-motion+hysteresis`` (joint 5's soft zone with a friction torque of
8 N*m beside it), ``multilinear+hysteresis`` (joint 4's two slopes with 12 N*m), and ``all`` of
the single effects together. Per effect it prints the
share of seeds whose chosen laws are the truth's, the coverage of the 95 % intervals of the
parameters with a known truth (every k of the linear joints and of the lost-motion and
multilinear and hysteresis ones; the width and torque scale; the low slope and the breakpoint;
the friction torque), the median
held-out RMS / noise of the chosen model (cross-validated over the poses and the load steps,
the choice's own score), and the median and largest RMS / noise of the written stiffness file's
prediction of another recording of the same robot (the next seed's: each recording is made once,
fitted as its own seed and validating the seed before), as ``fsw-ident validate``
predicts it (the worse set-up), beside the true robot's own prediction of it (what the plateaus'
noise model allows). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from exact_joint_laws import (Spring, equilibrium_with_laws, history_with_friction,  # noqa: E402
                              lost_motion, multilinear)
from exact_statics import exact_statics_topics  # noqa: E402
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol  # noqa: E402

from fsw_ident.errors import UserError  # noqa: E402
from fsw_ident.files.shipped import DEFAULT_PROTOCOL, DEFAULT_ROBOT  # noqa: E402
from fsw_ident.fit.observations import build_observations  # noqa: E402
from fsw_ident.fit.stiffness_fit import FitSettings  # noqa: E402
from fsw_ident.fit.validation import compare_predictions, summarize  # noqa: E402
from fsw_ident.lifecycle.calibration import calibrate_recording  # noqa: E402
from fsw_ident.logs.mcap_writer import write_log  # noqa: E402
from fsw_ident.logs.recording import TopicNames  # noqa: E402
from fsw_ident.logs.recording_stream import read_recording  # noqa: E402
from fsw_ident.model.compensator import SpringCompensator  # noqa: E402
from fsw_ident.model.joint_laws import JointLaw, JointModels  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402
from fsw_ident.rig.virtual_rig import load_rig_protocol, run_virtual_rig  # noqa: E402

EFFECTS = ("linear", "lost-motion", "multilinear", "compensator", "hysteresis",
           "lost-motion+hysteresis", "multilinear+hysteresis", "all")
RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
PROTOCOL = protocol(poses_deg=POSES_DEG + [[-20, -100, 120, 40, -70, -30]],
                    loads=np.concatenate([LOADS, -LOADS]), increments=(0.3, 1.0), hold_s=1.3,
                    ramp_s=0.3, move_s=1.5, rates_hz=RATES)
WIDTH, TORQUE_SCALE = 1e-4, 50.0
LOW_SLOPE, BREAKPOINT = TRUE_K[3] / 3, 200.0
SPRING = Spring(0.25, 0.6, 1.0, 1e5, 1e6)
FRICTION = 10.0
#: The friction torques beside joint 5's soft zone and joint 4's two slopes (the combined laws).
LOST_MOTION_FRICTION, MULTILINEAR_FRICTION = 8.0, 12.0


def truth(effect: str):
    """The laws (callables), the spring, the friction torques and the expected ``--model auto``
    choice."""
    laws = [partial(lambda torque, k: torque / k, k=k) for k in TRUE_K]
    expected, spring, friction = {}, None, np.zeros(6)
    if effect in ("lost-motion", "lost-motion+hysteresis", "all"):
        laws[4] = partial(lost_motion, k=TRUE_K[4], width=WIDTH, torque_scale=TORQUE_SCALE)
        expected[4] = "lost-motion"
    if effect in ("multilinear", "multilinear+hysteresis", "all"):
        laws[3] = partial(multilinear, slopes=[LOW_SLOPE, TRUE_K[3]], breakpoints=[BREAKPOINT])
        expected[3] = "multilinear"
    if effect == "lost-motion+hysteresis":
        friction[4] = LOST_MOTION_FRICTION
        expected[4] = effect
    if effect == "multilinear+hysteresis":
        friction[3] = MULTILINEAR_FRICTION
        expected[3] = effect
    if effect in ("compensator", "all"):
        spring = SPRING
        expected[1] = "compensator"
    if effect in ("hysteresis", "all"):
        friction[5] = FRICTION
        expected[5] = "hysteresis"
    return laws, spring, friction, expected


def rig_truth(effect: str) -> JointModels:
    """The rig's robot of ``effect``: the same numbers as :func:`truth`, as the toolkit's laws."""
    laws = [JointLaw("linear", k) for k in TRUE_K]
    compensators = {}
    friction = truth(effect)[2]
    if effect in ("lost-motion", "lost-motion+hysteresis", "all"):
        laws[4] = JointLaw("lost-motion", TRUE_K[4], WIDTH, TORQUE_SCALE,
                           friction_torque=friction[4])
    if effect in ("multilinear", "multilinear+hysteresis", "all"):
        laws[3] = JointLaw("multilinear", TRUE_K[3], slopes=(LOW_SLOPE,),
                           breakpoints=(BREAKPOINT,), friction_torque=friction[3])
    if effect in ("compensator", "all"):
        compensators[1] = SpringCompensator(SPRING.a, SPRING.r, SPRING.offset, SPRING.preload,
                                            SPRING.rate)
    if effect in ("hysteresis", "all"):
        laws[5] = JointLaw("linear", TRUE_K[5], friction_torque=FRICTION)
    return JointModels(tuple(laws), compensators)


def generator_recording(robot, effect: str, seed: int, folder: Path) -> tuple[Path, str]:
    """A recording of the independent generator on the test protocol, and its target frame."""
    laws, spring, friction, _ = truth(effect)

    def deflection_of(q, w):
        if friction.any():
            return history_with_friction(robot, q, w, "ft_sensor", laws, friction, spring)
        return equilibrium_with_laws(robot, q, w, "ft_sensor", laws, spring)

    topics = exact_statics_topics(robot, PROTOCOL, TRUE_K, np.random.default_rng(seed),
                                  deflection_of=deflection_of)
    return write_log(folder / f"{effect}-{seed}.mcap", topics), "tracker_target"


def rig_recording(robot, effect: str, seed: int, folder: Path) -> tuple[Path, str]:
    """A recording of the virtual rig running the shipped protocol, and its target frame."""
    rig = load_rig_protocol(DEFAULT_PROTOCOL, robot)
    run = run_virtual_rig(robot, rig, TRUE_K, seed, joint_models=rig_truth(effect))
    return write_log(folder / f"{effect}-{seed}.mcap", run.topics), rig.target_frame


def covered(interval, value) -> bool:
    low, high = interval
    return (low is None or low <= value) and (high is None or value <= high)


def one(robot, effect: str, path: Path, held_out: Path, target_frame: str) -> dict:
    """The fit of the recording ``path`` and its file's validation on ``held_out``."""
    _, spring, friction, expected = truth(effect)
    recording = read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                               robot_name=robot.name, robot_frames=frozenset(robot.frames))
    try:
        calibration = calibrate_recording(recording, robot, target_frame,
                                          FitSettings(choose_laws=True))
    except UserError as error:
        return {"correct": False, "inside": [], "held_out": np.nan, "error": str(error)}
    chosen = calibration.choice.laws
    row = next(r for r in calibration.choice.table(robot.joint_names) if r["chosen"])
    inside = []
    result = calibration.result
    for joint in range(6):
        if joint != 1 or spring is None:         # joint 2's k with a compensator: no truth
            inside.append(covered(result.interval95[joint], TRUE_K[joint]))
    fit = calibration.joint_models
    for joint, law in chosen.items():
        if law == expected.get(joint) and law != "compensator":
            intervals = fit.uncertainty[robot.joint_names[joint]]["interval95"]
            if "width_rad" in intervals:
                inside.append(covered(intervals["width_rad"], WIDTH))
                inside.append(covered(intervals["torque_scale_nm"], TORQUE_SCALE))
            if "breakpoints_nm" in intervals:
                inside.append(covered(intervals["breakpoints_nm"][0], BREAKPOINT))
                inside.append(covered(intervals["stiffness_nm_per_rad"][0], LOW_SLOPE))
            if "friction_torque_nm" in intervals:
                inside.append(covered(intervals["friction_torque_nm"], friction[joint]))
    return {"correct": chosen == expected, "inside": inside,
            "held_out": row["held_out_rms_over_noise"], "chosen": chosen,
            "validated": validated(robot, calibration, effect, held_out, target_frame)}


def validated(robot, calibration, effect: str, path: Path,
              target_frame: str) -> tuple[float, float]:
    """The written stiffness file's prediction of another recording of the same robot
    (``path``), as ``fsw-ident validate`` predicts it, and the true robot's own (the baseline:
    what the noise model of the plateaus allows): the worse set-up's RMS over the noise."""
    stiffness = calibration.stiffness()
    recording = read_recording([path], TopicNames(), robot_joints=robot.joint_names,
                               robot_name=robot.name, robot_frames=frozenset(robot.frames))
    observations = build_observations(recording, robot, target_frame,
                                      sag_compliance=stiffness.compliance())
    truth_models = rig_truth(effect)

    def worst(compliance, laws):
        return max(summarize(c).ratio
                   for c in compare_predictions(observations, robot, compliance, laws))

    ratios = (worst(stiffness.compliance(), stiffness.nonlinear_joint_models()),
              worst(np.diag(1.0 / TRUE_K), None if truth_models.is_linear else truth_models))
    return ratios


def _median_max(values) -> str:
    values = np.asarray(values, dtype=float)
    return f"{np.nanmedian(values):.2f}, {np.nanmax(values):.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--first-seed", type=int, default=1000)
    parser.add_argument("--effects", default=",".join(EFFECTS))
    parser.add_argument("--source", choices=("generator", "rig"), default="generator")
    args = parser.parse_args()
    recorded = generator_recording if args.source == "generator" else rig_recording
    robot = load_robot(DEFAULT_ROBOT)
    print(f"{'effect':<22} {'seeds':>5} {'true family':>12} {'95 % coverage':>14} "
          f"{'held-out RMS/noise (median)':>28} {'validated (median, max)':>24} "
          f"{'the truth validated':>20} {'s per seed':>10}")
    with tempfile.TemporaryDirectory() as folder:
        for effect in args.effects.split(","):
            start = time.perf_counter()
            runs = []
            path, target_frame = recorded(robot, effect, args.first_seed, Path(folder))
            for seed in range(args.first_seed + 1, args.first_seed + args.seeds + 1):
                held_out, _ = recorded(robot, effect, seed, Path(folder))
                runs.append(one(robot, effect, path, held_out, target_frame))
                print(f"  {effect} seed {seed - 1}: {runs[-1].get('chosen', 'refused')}",
                      file=sys.stderr, flush=True)
                path.unlink()
                path = held_out
            path.unlink()
            inside = [v for r in runs for v in r["inside"]]
            print(f"{effect:<22} {len(runs):>5} "
                  f"{100 * np.mean([r['correct'] for r in runs]):>11.0f}% "
                  f"{100 * np.mean(inside):>13.1f}% "
                  f"{np.nanmedian([r['held_out'] for r in runs]):>28.2f} "
                  f"{_median_max([r.get('validated', (np.nan,) * 2)[0] for r in runs]):>24} "
                  f"{_median_max([r.get('validated', (np.nan,) * 2)[1] for r in runs]):>20} "
                  f"{(time.perf_counter() - start) / len(runs):>10.1f}", flush=True)
            wrong = [r.get("chosen", r.get("error")) for r in runs if not r["correct"]]
            if wrong:
                print(f"  not the truth: {wrong[:5]}", flush=True)


if __name__ == "__main__":
    main()
