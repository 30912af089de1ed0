from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from fsw_ident.model.robot import load_robot

#: No test asserts on wall-clock time: hypothesis' per-example deadline is off (a busy machine
#: takes longer, not another path).
settings.register_profile("suite", deadline=None)
settings.load_profile("suite")

ROOT = Path(__file__).resolve().parent.parent
ROBOT_URDF = ROOT / "data" / "robots" / "zk3000_500.urdf"
ROBOT_MDH = ROOT / "data" / "robots" / "zk3000_500.mdh.toml"
NOMINAL_STIFFNESS = ROOT / "data" / "robots" / "zk3000_500.stiffness.json"
CELL = ROOT / "data" / "cells" / "zk3000_500_positioner.toml"
SEAM = ROOT / "data" / "seams" / "saddle_s_curve.csv"
NOMINAL_K = np.array([1.14e7, 8.89e6, 8.21e6, 7.44e6, 3.67e6, 2.35e6])


@pytest.fixture(scope="session")
def robot():
    return load_robot(ROBOT_URDF)


def random_poses(robot, count, seed=0, margin=0.05):
    """Joint angles drawn inside the limits, away from the wrist singularity (q5 = 0)."""
    rng = np.random.default_rng(seed)
    low, high = robot.lower_limits + margin, robot.upper_limits - margin
    q = rng.uniform(low, high, size=(count, robot.n_joints))
    q[:, 4] = np.where(np.abs(q[:, 4]) < 0.2, 0.2 * np.sign(q[:, 4] + 1e-12), q[:, 4])
    return q


#: Seeds of the repeated recordings of one unchanged robot.
REPEATED_SEEDS = range(100, 112)


@pytest.fixture(scope="session")
def repeated_fits(tmp_path_factory, robot):
    """12 recordings of the tiny protocol on a robot of stiffness TRUE_K, each fitted from the
    tracker alone and from the joint-side deflection alone: set-up -> list of Calibration."""
    from synthetic import TINY, write_synthetic_log

    from fsw_ident.lifecycle.calibration import calibrate
    folder = tmp_path_factory.mktemp("repeated")
    fits = {"tracker": [], "joint": []}
    for seed in REPEATED_SEEDS:
        log = write_synthetic_log(folder / f"seed{seed}.mcap", robot, seed=seed,
                                  test_protocol=TINY)
        for setup, calibrations in fits.items():
            calibrations.append(calibrate([log], robot, target_frame="tracker_target",
                                          setup=setup))
    return fits


#: The test groups that take longest (the demo's run, the fits of many recordings, the readings
#: of many recordings, the planners), longest first: they are handed out first, so that the
#: workers end with short groups and finish together (xdist gives each worker the next group in
#: the collection's order when it runs short; pyproject's ``--no-loadscope-reorder`` keeps that
#: order rather than xdist's, by the number of tests in a group).
LONG_GROUPS = ("test_demo.py", "test_cell_recordings.py", "repeated_fits",
               "test_identification.py", "test_streamed_reading.py", "test_collision.py",
               "test_virtual_rig.py", "test_planner.py", "test_verify.py", "test_api.py",
               "test_reference_outputs.py", "test_export.py", "test_recalibration.py",
               "test_validation.py")


def _group(item) -> str:
    return item.get_closest_marker("xdist_group").args[0]


def pytest_collection_modifyitems(items):
    """With several workers (pytest-xdist's loadgroup), the tests of one file run on one worker,
    so that its module fixtures are made once; an explicit ``xdist_group`` (tests of several
    files sharing a session fixture) keeps its own. The groups of :data:`LONG_GROUPS` come
    first, in its order; the others follow in the order they were collected."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.name))
    rank = {group: k for k, group in enumerate(LONG_GROUPS)}
    items.sort(key=lambda item: rank.get(_group(item), len(LONG_GROUPS)))
