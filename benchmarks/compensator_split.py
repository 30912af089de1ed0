"""The compensator's split from the gearbox over seeded recordings of the independent generator:
how often the 95 % intervals of joint 2's gearbox slope, the spring's fitted keys and the
encoder's offset cover the truth, and the split's error where the weld needs it, with the robot's
mass model right and with the links beyond joint 1 heavier than the fit's model says.

The recordings are ``tests/test_compensator_split.py``'s (``exact_joint_laws``: a spring of
0.3 m and 0.7 m, 60 kN, 800 kN/m on joint 2, linear gearboxes, each joint-side encoder off by
0.1 to 0.8 mrad; five poses, joint 2 from -100 to -20 deg, both signs of the three forces),
fitted with ``--joint-model j2=compensator``. Nothing is asserted.

    python benchmarks/compensator_split.py [--seeds 40] [--mass-scale 1.0 1.03]

About 3 s per seed and mass scale on an idle core.
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from test_compensator_split import (ENCODER_OFFSET, SPRING, TRUE_K,  # noqa: E402
                                    fit_compensator, spring_recording)

from fsw_ident.files.shipped import DEFAULT_ROBOT  # noqa: E402
from fsw_ident.fit.compensator_split import BASE_DISTANCE_M  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402

#: Joint 2's range over which the split's error is taken (rad; the shipped weld's is -108 to
#: -90 deg, the recording's -100 to -20).
ANGLES = np.radians(np.linspace(-110.0, -10.0, 21))


def heavier(robot, scale: float):
    """``robot`` with the masses of every link beyond joint 1 times ``scale``."""
    other = copy.deepcopy(robot)
    for i in range(2, other.pin_model.njoints):
        inertia = other.pin_model.inertias[i].copy()
        inertia.mass = inertia.mass * scale
        other.pin_model.inertias[i] = inertia
    return other


def truth() -> dict[str, float]:
    """The generator's values of the fitted keys (the spring with its base at
    BASE_DISTANCE_M: distances over a, the preload times a, the rate times a^2)."""
    a = SPRING.a / BASE_DISTANCE_M
    return {"k": TRUE_K[1], "arm_distance_m": SPRING.r / a, "angle_offset_rad": SPRING.offset,
            "preload_n": SPRING.preload * a, "rate_n_per_m": SPRING.rate * a ** 2,
            "encoder_offset_rad": ENCODER_OFFSET[1]}


def one(robot, generator_robot, seed: int, folder: Path) -> tuple[dict, float, float]:
    """Per key whether its interval covers the truth; the split's largest error over ANGLES
    and the harmonic form's convention's (the compensator's stiffness taken as zero at the
    references' median angle: the truth's there), both relative to the gearbox's slope."""
    calibration = fit_compensator(spring_recording(folder, robot, seed=seed,
                                                   generator_robot=generator_robot), robot)
    fit = calibration.joint_models
    spring = fit.models.compensators[1]
    intervals = dict(fit.uncertainty["joint_2"]["interval95"])
    intervals["k"] = calibration.result.interval95[1]
    values = truth()
    covered = {key: bool(intervals[key][0] <= values[key] <= intervals[key][1])
               for key in values}
    true_stiffness = (SPRING.torque(ANGLES - 1e-6) - SPRING.torque(ANGLES + 1e-6)) / 2e-6
    error = float(np.max(np.abs(spring.stiffness(ANGLES) - true_stiffness)) / TRUE_K[1])
    reference = float(np.median(calibration.observations.poses[:, 1]))
    convention = abs(SPRING.torque(reference - 1e-6) - SPRING.torque(reference + 1e-6)) / 2e-6
    return covered, error, float(convention / TRUE_K[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--mass-scale", type=float, nargs="+", default=[1.0, 1.03])
    args = parser.parse_args()
    robot = load_robot(DEFAULT_ROBOT)
    keys = list(truth())
    print(f"{'mass':>6} {'seeds':>5} " + " ".join(f"{key:>18}" for key in keys)
          + f" {'split error':>12} {'convention':>10}")
    for scale in args.mass_scale:
        generator_robot = robot if scale == 1.0 else heavier(robot, scale)
        covered, errors, conventions = {key: 0 for key in keys}, [], []
        with tempfile.TemporaryDirectory() as folder:
            for seed in range(args.seeds):
                path = Path(folder) / str(seed)
                path.mkdir()
                hits, error, convention = one(robot, generator_robot, seed, path)
                for key in keys:
                    covered[key] += hits[key]
                errors.append(error)
                conventions.append(convention)
        print(f"{scale:>6.3g} {args.seeds:>5} "
              + " ".join(f"{100 * covered[key] / args.seeds:>17.1f}%" for key in keys)
              + f" {max(errors):>12.2e} {max(conventions):>10.2e}", flush=True)


if __name__ == "__main__":
    main()
