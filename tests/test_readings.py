"""Keeps the Table 3 comparison of docs/paper-readings.md true."""

import numpy as np
import pytest
from conftest import NOMINAL_K

from fsw_plan.index.evaluate import pose_stiffness

# spot: (robot angles deg from the paper's Table 3, our V_f block, our V_f compliance)
TABLE_3 = {
    "1 before": ([-1.75, -15.77, 48.52, -4.09, 37.36, 8.13], 2285.6, 1837.2),
    "1 after": ([-3.01, -14.82, 55.02, 6.32, 37.81, -15.77], 1943.6, 1820.0),
    "2 before": ([-3.24, -25.76, 60.05, -10.37, 27.21, 4.86], 2724.8, 2268.4),
    "2 after": ([-2.31, -14.49, 52.43, -0.53, 35.61, -10.51], 2341.2, 1865.6),
    "3 before": ([-11.35, -22.33, 65.51, -50.67, 25.73, 13.27], 1070.8, 2247.7),
    "3 after": ([-1.21, -14.21, 50.15, -5.48, 34.41, 15.64], 2556.9, 1903.9),
}


@pytest.mark.parametrize("spot", TABLE_3)
def test_table_3_poses_give_the_documented_index(robot, spot):
    angles, vf_block, vf_compliance = TABLE_3[spot]
    q = np.radians(angles)
    rotation, _ = robot.frame_pose(q)
    normal = -rotation[:, 2]
    for reading, documented in (("block", vf_block), ("compliance", vf_compliance)):
        result = pose_stiffness(robot.jacobian(q), np.diag(NOMINAL_K), normal, reading)
        assert float(result.vf) == pytest.approx(documented, abs=0.05)
