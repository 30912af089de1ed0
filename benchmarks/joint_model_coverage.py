"""Whether the joint laws' fit reports an honest uncertainty, per parameter and effect.

Over seeded recordings of the independent generator (``benchmarks/joint_model_choice.py``'s
truths and protocol), each effect fitted with its true laws named (``--joint-model``, so the
numbers are the uncertainty's and not the choice's; with ``--choose`` by ``--model auto`` as
that benchmark fits), per parameter with a known truth:

* coverage: the share of seeds whose statistical 95 % interval holds the truth, with its
  binomial standard error at 95 % (``sqrt(0.95 * 0.05 / seeds)``);
* RMS z and mean z, ``z = (estimate - truth) / std`` (an honest std gives 1 and 0), where the
  fit is linear: in the compliance for the k's and the low slope (``c = 1/k``, its std
  ``std_k / k^2``), in the value itself for the width, the torque scale, the breakpoint and the
  friction torque;
* std / spread: the reported std (root mean square over the seeds) over the estimates' own
  standard deviation over the seeds (1 when the std is honest, whatever the truth).

With ``s`` seeds, an honest std gives each parameter's RMS z within about ``1 +- 1/sqrt(2 s)``
(11 % at 40 seeds) and its coverage within ``2 sqrt(0.95 * 0.05 / s)`` of 95 % (6.9 points at
40 seeds) about 95 % of the time. The parameters of one recording are correlated (the k's of
joints seen together, a law's slope and its shape), so the pooled coverage of all the intervals
does not spread as that many independent intervals' would: it is printed beside the spread an
honest std would give (z normal with unit variances and the measured z's correlations,
simulated), for all the seeds and for the first 40 (the issue's count). The effects share the
seeds, and with them the noise of every plateau: the linear joints' k's come out nearly the
same for every effect at a seed, so the effects' coverages are not independent draws either.

    python benchmarks/joint_model_coverage.py [--seeds 40] [--first-seed 1000]
                                              [--effects multilinear,lost-motion,...] [--choose]

About 2 s a seed of ``multilinear`` and 5 to 7 s of ``hysteresis`` on the shared 2-core machine
(the choice doubles it). Progress on stderr.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))

from joint_model_choice import (BREAKPOINT, EFFECTS, LOW_SLOPE, TORQUE_SCALE,  # noqa: E402
                                TRUE_K, WIDTH, covered, generator_recording, truth)

from fsw_ident.errors import UserError  # noqa: E402
from fsw_ident.files.shipped import DEFAULT_ROBOT  # noqa: E402
from fsw_ident.fit.stiffness_fit import FitSettings  # noqa: E402
from fsw_ident.lifecycle.calibration import calibrate_recording  # noqa: E402
from fsw_ident.logs.recording import TopicNames  # noqa: E402
from fsw_ident.logs.recording_stream import read_recording  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402

#: The seeds per effect of the issue's targets (and ``joint_model_choice.py``'s default): the
#: pooled coverage of the first as many is printed too.
ISSUE_SEEDS = 40
#: Each nonlinear law's parameters with a truth (a combined law's are its parts'): (label, key
#: in the file's std and interval95, index in a list there or None, the truth (None: the
#: effect's friction torque at the joint), whether z is taken in the compliance 1/value).
LAW_PARAMETERS = {
    "lost-motion": [("width b", "width_rad", None, WIDTH, False),
                    ("tau0", "torque_scale_nm", None, TORQUE_SCALE, False)],
    "multilinear": [("low slope", "stiffness_nm_per_rad", 0, LOW_SLOPE, True),
                    ("breakpoint", "breakpoints_nm", 0, BREAKPOINT, False)],
    "hysteresis": [("friction", "friction_torque_nm", None, None, False)],
}


def law_value(law, key: str) -> float:
    """The fitted law's value of the file's ``key``."""
    return {"width_rad": law.width, "torque_scale_nm": law.torque_scale,
            "stiffness_nm_per_rad": law.slopes[0] if law.slopes else np.nan,
            "breakpoints_nm": law.breakpoints[0] if law.breakpoints else np.nan,
            "friction_torque_nm": law.friction_torque}[key]


def estimates(robot, effect: str, path: Path, choose: bool) -> dict[str, tuple] | str:
    """Per parameter with a truth: (estimate, std, 95 % interval, truth, in the compliance);
    the error's line when the fit refuses."""
    _, spring, friction, expected = truth(effect)
    names = robot.joint_names
    laws = tuple((names[j], law) for j, law in expected.items())
    settings = (FitSettings(choose_laws=True) if choose else FitSettings(joint_laws=laws))
    recording = read_recording([path], TopicNames(), robot_joints=names, robot_name=robot.name,
                               robot_frames=frozenset(robot.frames))
    try:
        calibration = calibrate_recording(recording, robot, "tracker_target", settings)
    except UserError as error:
        return str(error)
    result = calibration.result
    rows = {}
    for joint in range(len(names)):
        if joint != 1 or spring is None:         # joint 2's k with a compensator: no truth
            rows[f"k joint_{joint + 1}"] = (result.k_theta[joint], result.k_std[joint],
                                            tuple(result.interval95[joint]), TRUE_K[joint], True)
    fit = calibration.joint_models
    chosen = {} if fit is None else fit.laws
    for joint, law in expected.items():
        if chosen.get(joint) != law or law == "compensator":
            continue
        entry = fit.uncertainty[names[joint]]
        for label, key, index, true_value, compliant in (row for part in law.split("+")
                                                         for row in LAW_PARAMETERS[part]):
            true_value = friction[joint] if true_value is None else true_value
            std, interval = entry["std"][key], entry["interval95"][key]
            if index is not None:
                std, interval = std[index], interval[index]
            rows[f"{label} joint_{joint + 1}"] = (law_value(fit.models.laws[joint], key), std,
                                                  tuple(interval), true_value, compliant)
    return rows


def z_scores(values: list[tuple]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A parameter's ``(estimate - truth) / std`` over the seeds, its estimates and stds, where
    the fit is linear in it: in the compliance ``1/value`` for the slopes (the std
    ``std / value^2``)."""
    estimate, std, _, true_value, compliant = zip(*values)
    estimate, std, true_value = (np.array(v, dtype=float) for v in (estimate, std, true_value))
    if compliant[0]:
        estimate, std, true_value = 1.0 / estimate, std / estimate ** 2, 1.0 / true_value
    return (estimate - true_value) / std, estimate, std


def summary(values: list[tuple]) -> dict[str, float]:
    """A parameter's coverage, RMS z, mean z and std / spread over the seeds."""
    z, estimate, std = z_scores(values)
    return {"seeds": len(values), "coverage": float(np.mean([covered(v[2], v[3])
                                                            for v in values])),
            "rms_z": float(np.sqrt(np.mean(z ** 2))), "mean_z": float(np.mean(z)),
            "std_over_spread": float(np.sqrt(np.mean(std ** 2)) / np.std(estimate, ddof=1))}


def honest_coverage(z: np.ndarray, draws: int = 4000) -> np.ndarray:
    """The pooled coverages of ``draws`` simulated runs of as many seeds as ``z`` (seeds,
    parameters) has, had the std been honest: each seed's z normal, of unit variances and the
    correlations of ``z``'s columns (a seed's parameters are correlated, so the binomial spread
    of that many independent intervals is too small)."""
    rng = np.random.default_rng(0)
    simulated = rng.multivariate_normal(np.zeros(z.shape[1]), np.corrcoef(z, rowvar=False),
                                        size=(draws, len(z)))
    return (np.abs(simulated) <= stats.norm.ppf(0.975)).mean(axis=(1, 2))


def pooled(effect: str, names: list[str], fits: list[dict]) -> str:
    """The line of the coverage of every parameter of ``fits`` (one per seed, each with every
    parameter of ``names``), beside what an honest std would give."""
    z = np.column_stack([z_scores([rows[name] for rows in fits])[0]
                         for name in names])                             # (seeds, parameters)
    coverage = np.mean([[covered(rows[name][2], rows[name][3]) for name in names]
                        for rows in fits])
    honest = honest_coverage(z)
    further = np.mean(np.abs(honest - honest.mean()) >= abs(coverage - honest.mean()))
    return (f"{effect:<22} {'pooled':<22} {z.size:>5} {100 * coverage:>8.1f}% "
            f"{np.sqrt(np.mean(z ** 2)):>6.2f} {np.mean(z):>7.2f}   an honest std: "
            f"{100 * honest.mean():.1f} +- {100 * honest.std():.1f} % over {len(fits)} seeds, "
            f"this far from it or further {100 * further:.0f} % of the time")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--first-seed", type=int, default=1000)
    parser.add_argument("--effects", default="multilinear")
    parser.add_argument("--choose", action="store_true",
                        help="fit with --model auto (the choice) instead of the true laws")
    args = parser.parse_args()
    unknown = set(args.effects.split(",")) - set(EFFECTS)
    if unknown:
        parser.error(f"unknown effects {sorted(unknown)} (choose from {', '.join(EFFECTS)})")
    robot = load_robot(DEFAULT_ROBOT)
    binomial = np.sqrt(0.95 * 0.05 / args.seeds)
    print(f"seeds {args.first_seed} .. {args.first_seed + args.seeds - 1}; an honest 95 % "
          f"interval covers 95 +- {100 * binomial:.1f} % (one binomial standard error)")
    print(f"{'effect':<22} {'parameter':<22} {'seeds':>5} {'coverage':>9} {'RMS z':>6} "
          f"{'mean z':>7} {'std/spread':>10}")
    with tempfile.TemporaryDirectory() as folder:
        for effect in args.effects.split(","):
            fits, refused = [], []
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                path, _ = generator_recording(robot, effect, seed, Path(folder))
                rows = estimates(robot, effect, path, args.choose)
                path.unlink()
                (refused if isinstance(rows, str) else fits).append((seed, rows))
                print(f"{effect} seed {seed}", file=sys.stderr, flush=True)
            names = list(dict.fromkeys(name for _, rows in fits for name in rows))
            for name in names:
                row = summary([rows[name] for _, rows in fits if name in rows])
                print(f"{effect:<22} {name:<22} {row['seeds']:>5} "
                      f"{100 * row['coverage']:>8.1f}% {row['rms_z']:>6.2f} "
                      f"{row['mean_z']:>7.2f} {row['std_over_spread']:>10.2f}", flush=True)
            complete = [rows for _, rows in fits if len(rows) == len(names)]
            for count in sorted({min(ISSUE_SEEDS, len(complete)), len(complete)}):
                print(pooled(effect, names, complete[:count]), flush=True)
            for seed, line in refused:
                print(f"  seed {seed} refused: {line}", flush=True)


if __name__ == "__main__":
    main()
