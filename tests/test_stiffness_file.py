"""The stiffness file: reading, checking, writing atomically, never overwriting."""

import json

import numpy as np
import pytest
from conftest import NOMINAL_K, NOMINAL_STIFFNESS, ROBOT_MDH, ROBOT_URDF
from hypothesis import given
from hypothesis import strategies as st

from fsw_ident.errors import InputError
from fsw_ident.model.stiffness_file import (JointStiffness, nominal_stiffness_path, parse_stiffness,
                                            read_stiffness, write_stiffness)

NAMES = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]


def test_shipped_nominal_stiffness_is_table_1():
    stiffness = read_stiffness(NOMINAL_STIFFNESS)
    assert stiffness.joint_names == tuple(NAMES)
    np.testing.assert_array_equal(stiffness.k_theta, NOMINAL_K)
    assert nominal_stiffness_path(ROBOT_URDF) == NOMINAL_STIFFNESS
    assert nominal_stiffness_path(ROBOT_MDH) == NOMINAL_STIFFNESS


@given(st.lists(st.floats(min_value=1e3, max_value=1e9), min_size=6, max_size=6))
def test_diagonal_round_trip(tmp_path_factory, values):
    path = tmp_path_factory.mktemp("k") / "k.json"
    stiffness = JointStiffness(tuple(NAMES), np.array(values), {"note": "x"})
    write_stiffness(path, stiffness)
    back = read_stiffness(path)
    np.testing.assert_array_equal(back.k_theta, values)
    assert back.metadata == {"note": "x"}
    np.testing.assert_allclose(back.compliance() @ back.matrix(), np.eye(6), atol=1e-12)


def test_full_matrix_and_reordering():
    k = np.diag(NOMINAL_K)
    k[0, 1] = k[1, 0] = 1e5
    stiffness = parse_stiffness({"joint_names": NAMES, "k_theta": k.tolist()}, "f")
    assert not stiffness.is_diagonal
    reordered = stiffness.reordered(np.array([1, 0, 2, 3, 4, 5]))
    assert reordered.joint_names[:2] == ("joint_2", "joint_1")
    assert reordered.k_theta[0, 0] == NOMINAL_K[1]
    assert reordered.k_theta[0, 1] == 1e5


@pytest.mark.parametrize("document, message", [
    ({"k_theta": [1.0]}, "missing key 'joint_names'"),
    ({"joint_names": NAMES}, "missing key 'k_theta'"),
    ({"joint_names": NAMES, "k_theta": [1.0] * 5}, "6 numbers or a 6x6 matrix for 6 joints, "
                                                  "got 5 numbers"),
    ({"joint_names": NAMES, "k_theta": [True, 2e6, 3e6, 4e6, 5e6, 6e6]}, "every value a number"),
    ({"joint_names": NAMES, "k_theta": [10 ** 400] + [1e6] * 5}, "beyond the range of numbers"),
    ({"joint_names": NAMES, "k_theta": [1e-320] + [1e6] * 5}, "outside 1e-06 .. 1e\\+15"),
    ({"joint_names": NAMES, "k_theta": (np.eye(6) * 1e7 + 1e308 * (1 - np.eye(6))).tolist()},
     "beyond 1e\\+15"),
    ({"joint_names": NAMES, "k_theta": (np.eye(6) * 1e7 + 1e7 * (1 - np.eye(6))).tolist()},
     "not positive definite|nearly singular"),
    ({"joint_names": [f"j{i}" for i in range(10 ** 6)], "k_theta": [1.0] * 10 ** 6},
     "lists 1000000 joints, more than the 64"),
    ({"joint_names": NAMES, "k_theta": [1.0, 2, 3, 4, 5, -6]}, "must be positive: joint_6"),
    ({"joint_names": NAMES, "k_theta": [1.0, 2, 3, 4, 5, "x"]}, "must be 6 numbers"),
    ({"joint_names": NAMES, "k_theta": [1.0, 2, 3, 4, 5, float("nan")]}, "not finite"),
    ({"joint_names": NAMES, "k_theta": (np.eye(6) + np.triu(np.ones((6, 6)), 1)).tolist()},
     "not symmetric"),
    ({"joint_names": NAMES, "k_theta": np.diag([-1.0, 1, 1, 1, 1, 1]).tolist()},
     "not positive definite"),
    ({"joint_names": ["a", "a"], "k_theta": [1.0, 1.0]}, "a listed twice"),
    ([1, 2], "expected a JSON object"),
])
def test_bad_documents(document, message):
    with pytest.raises(InputError, match=message):
        parse_stiffness(document, "stiffness file f.json")


def test_bad_files_name_the_file(tmp_path):
    with pytest.raises(InputError, match="missing.json: no such file"):
        read_stiffness(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text('{"joint_names": [\n')
    with pytest.raises(InputError, match="broken.json: not valid JSON \\(line 2"):
        read_stiffness(broken)


def test_write_never_overwrites_and_leaves_no_temporary_file(tmp_path):
    path = tmp_path / "k.json"
    first = JointStiffness(tuple(NAMES), NOMINAL_K)
    write_stiffness(path, first)
    with pytest.raises(InputError, match="exists already"):
        write_stiffness(path, JointStiffness(tuple(NAMES), 2 * NOMINAL_K))
    assert json.loads(path.read_text())["k_theta"] == NOMINAL_K.tolist()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.json"]
    write_stiffness(path, JointStiffness(tuple(NAMES), 2 * NOMINAL_K), overwrite=True)
    assert read_stiffness(path).k_theta[0] == 2 * NOMINAL_K[0]
    with pytest.raises(InputError, match="does not exist"):
        write_stiffness(tmp_path / "no" / "k.json", first)


def test_reordering_takes_the_per_joint_metadata_along():
    from fsw_ident.model.stiffness_file import JointStiffness
    names = ("a", "b", "c")
    stiffness = JointStiffness(names, np.array([1.0, 2.0, 3.0]),
                               {"k_theta_std": [0.1, 0.2, 0.3], "identified": [True, False, True],
                                "interval95": [[0, 1], [1, 2], [2, 3]], "sources": [1, 2, 3],
                                "k_theta_std_type_b": [1, 2, 3],
                                "type_b": {"ft_calibration": {"input": 0.005,
                                                              "k_theta_std": [4, 5, 6]}}})
    turned = stiffness.reordered(np.array([2, 0, 1]))
    assert turned.metadata["k_theta_std_type_b"] == [3, 1, 2]
    assert turned.metadata["type_b"] == {"ft_calibration": {"input": 0.005,
                                                            "k_theta_std": [6, 4, 5]}}
    assert turned.joint_names == ("c", "a", "b")
    assert list(turned.k_theta) == [3.0, 1.0, 2.0]
    assert turned.metadata["k_theta_std"] == [0.3, 0.1, 0.2]
    assert turned.metadata["identified"] == [True, True, False]
    assert turned.metadata["interval95"] == [[2, 3], [0, 1], [1, 2]]
    assert turned.metadata["sources"] == [1, 2, 3]          # not per joint: untouched
    assert stiffness.metadata["k_theta_std"] == [0.1, 0.2, 0.3]   # the original is unchanged


GOOD = {"joint_names": ["a", "b"], "k_theta": [1e6, 2e6]}


@pytest.mark.parametrize("key, value", [
    ("k_theta_std", 5.0), ("k_theta_std", [1.0]), ("k_theta_std", ["x", 1.0]),
    ("k_theta_std", [-1.0, 1.0]), ("k_theta_std", [True, 1.0]),
    ("k_theta_std_combined", [1.0, 2.0, 3.0]), ("relative_std", "small"),
    ("interval95", [[1.0, 2.0]]), ("interval95", [[1.0], [1.0, 2.0]]),
    ("interval95_statistical", [["a", 2.0], None]),
    ("identified", [1, 0]), ("from_prior", [True]),
])
def test_per_joint_metadata_of_the_wrong_shape_is_refused(key, value):
    with pytest.raises(InputError, match=f"'{key}' must be 2 .*, one per joint"):
        parse_stiffness({**GOOD, key: value}, "stiffness file k.json")


@pytest.mark.parametrize("key, value", [
    ("k_theta_std", None), ("k_theta_std", [1.0, None]), ("k_theta_std", [[1.0, 0.0], [0.0, 2.0]]),
    ("interval95", [[0.9e6, 1.1e6], None]), ("identified", [True, False]),
])
def test_per_joint_metadata_of_the_right_shape_is_read(key, value):
    assert parse_stiffness({**GOOD, key: value}, "k.json").metadata[key] == value
