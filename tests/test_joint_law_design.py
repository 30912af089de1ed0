"""``fsw-ident design``'s verdict on whether a protocol tells the joint laws apart, and the steps
it proposes where it cannot."""

import json

import numpy as np
from synthetic import protocol

from fsw_ident.cli import main
from fsw_ident.fit.joint_law_design import joint_law_verdicts

#: One pose whose wrist gravity leaves joints 4 to 6 near zero torque; the moments alone.
POSE = [[0, -60, 90, 0, 45, 0]]
MOMENTS = np.diag([0.0, 0.0, 0.0, 300.0, 300.0, 300.0])[3:]


def _verdicts(robot, loads, increments=(0.3, 1.0)):
    test = protocol(poses_deg=POSE, loads=loads, increments=increments)
    return {v.joint: v for v in joint_law_verdicts(robot, test, "ft_sensor")}


def test_a_protocol_without_unloading_steps_cannot_tell_hysteresis(robot):
    # the moment about z loads joint 6 one way only: every level is reached loading, each
    # unloaded hold unloading, never one level both ways
    one_way = _verdicts(robot, MOMENTS[2:])["joint_6"]
    assert not one_way.loading_and_unloading and not one_way.both_signs
    assert one_way.distinguishes["hysteresis"] is False
    assert {"hysteresis", "lost-motion"} <= set(one_way.missing)
    assert any("negatives of load directions 1" in step for step in one_way.proposals)
    # with its negative, the unloaded holds are reached from above and from below
    both_ways = _verdicts(robot, np.concatenate([MOMENTS[2:], -MOMENTS[2:]]))["joint_6"]
    assert both_ways.loading_and_unloading and both_ways.both_signs
    assert both_ways.distinguishes["hysteresis"] is True
    assert both_ways.distinguishes["lost-motion"] is True
    assert not {"hysteresis", "lost-motion"} & set(both_ways.missing)


def test_lost_motion_needs_small_steps_near_zero_and_is_not_asked_where_gravity_holds(robot):
    loads = np.concatenate([MOMENTS, -MOMENTS])
    large = _verdicts(robot, loads, increments=(1.0,))
    # 300 N*m steps jump over joint 6's zone (+-3 % of its 4000 N*m rating: 120 N*m)
    assert large["joint_6"].zone_nm == 120.0 and large["joint_6"].near_zero == 0
    assert large["joint_6"].missing == ["multilinear", "lost-motion"]       # one level too
    assert any(step.startswith("an increment of") for step in large["joint_6"].proposals)
    small = _verdicts(robot, loads, increments=(0.2, 1.0))
    assert small["joint_6"].near_zero >= 2 and "lost-motion" not in small["joint_6"].missing
    # a second slope needs torque levels more than a zone apart: 0, 60 and 300 N*m are two
    assert small["joint_6"].levels == 2 and small["joint_6"].missing == ["multilinear"]
    assert "3 or more torque levels" in small["joint_6"].proposals[0]
    # joint 2 carries the arm's weight: these moments never bring it near zero torque
    assert not small["joint_2"].reaches_zone and "lost-motion" not in small["joint_2"].missing


def test_design_prints_the_verdicts_of_the_shipped_protocols(capsys):
    assert main(["design", "--json"]) == 0
    laws = {v["joint"]: v for v in json.loads(capsys.readouterr().out)["joint_laws"]}
    # static-full has both signs of the moment about z: joint 6's laws are told apart
    assert laws["joint_6"]["tells_apart"] == {"multilinear": True, "hysteresis": True,
                                             "lost-motion": True}
    assert laws["joint_2"]["near_zero_torque"] is False
