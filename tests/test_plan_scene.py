"""plan.mcap's scene: /tf, /tf_static and /robot_description, read back by the mcap and
mcap-ros2-support packages (an independent CDR decoder)."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import CELL
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from fsw_ident.logs.mcap_writer import LogWriter
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.output.scene import DEFINITIONS, TF_MESSAGE, WORLD, scene_messages


@pytest.fixture(scope="module")
def cell():
    return load_cell(CELL)


def _pose(transform):
    quaternion = pin.Quaternion(transform.rotation.w, transform.rotation.x, transform.rotation.y,
                                transform.rotation.z)
    pose = np.eye(4)
    pose[:3, :3] = quaternion.toRotationMatrix()
    pose[:3, 3] = [transform.translation.x, transform.translation.y, transform.translation.z]
    return pose


def _decoded(path, static, moving):
    """The TFMessages written to an MCAP file and read back by mcap-ros2-support."""
    with LogWriter(path) as writer:
        writer.write_serialized("/tf_static", TF_MESSAGE, DEFINITIONS[TF_MESSAGE], [0], [static])
        writer.write_serialized("/tf", TF_MESSAGE, DEFINITIONS[TF_MESSAGE],
                                np.arange(1, len(moving) + 1), moving)
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        messages = [(channel.topic, ros) for _, channel, _, ros in
                    reader.iter_decoded_messages(log_time_order=True)]
    return messages[0][1], [ros for topic, ros in messages[1:]]


def test_the_transforms_chain_to_the_tool_and_the_table_as_the_cell_kinematics(cell, tmp_path):
    rng = np.random.default_rng(4)
    lower = np.concatenate([cell.robot.lower_limits, cell.positioner.model.lower_limits])
    upper = np.concatenate([cell.robot.upper_limits, cell.positioner.model.upper_limits])
    joints = rng.uniform(lower, upper, (3, 8))
    description, static, moving = scene_messages(cell, joints, np.array([1, 2, 3]) * 10 ** 9)
    # the description is one URDF of the whole cell: Pinocchio loads it with all 8 joints
    model = pin.buildModelFromXML(description)
    assert model.nq == 8
    static, moving = _decoded(tmp_path / "scene.mcap", static, moving)
    for row, message in enumerate(moving):
        parent_of, pose_of = {}, {}
        for transform in static.transforms + message.transforms:
            parent_of[transform.child_frame_id] = transform.header.frame_id
            pose_of[transform.child_frame_id] = _pose(transform.transform)

        def in_world(frame):
            pose = np.eye(4)
            while frame != WORLD:
                pose = pose_of[frame] @ pose
                frame = parent_of[frame]
            return pose

        tcp = in_world("tcp")
        rotation, translation = cell.robot.frame_pose(joints[row, :6], "tcp")
        expected = cell.robot_base_translation + cell.robot_base_rotation @ translation
        assert np.allclose(tcp[:3, 3], expected, atol=1e-9)
        assert np.allclose(tcp[:3, :3], cell.robot_base_rotation @ rotation, atol=1e-9)
        table = in_world("positioner_table")
        table_rotation, table_translation = cell.positioner.table_pose(joints[row, 6:])
        assert np.allclose(table[:3, 3], table_translation, atol=1e-9)
        assert np.allclose(table[:3, :3], table_rotation, atol=1e-9)


def test_plan_mcap_has_the_scene_topics_latched(tmp_path):
    from fsw_plan import cli
    seam = tmp_path / "seam.csv"
    lines = (CELL.parent.parent / "seams" / "saddle_s_curve.csv").read_text().splitlines()
    seam.write_text("\n".join([lines[0]] + lines[1::60]) + "\n")
    out = tmp_path / "plan"
    assert cli.main(["--seam", str(seam), "--out", str(out), "--generations", "4",
                     "--population", "8", "--no-blind-comparison"]) == 0
    with open(out / "plan.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        channels = {c.topic: c for c in summary.channels.values()}
        counts = summary.statistics.channel_message_counts
        assert {t: counts[c.id] for t, c in channels.items()} == {
            "/robot_description": 1, "/tf_static": 1, "/joint_states": 6, "/tf": 6}
        for topic in ("/robot_description", "/tf_static"):
            assert "durability: 1" in channels[topic].metadata["offered_qos_profiles"]
        messages = {channel.topic: ros for _, channel, _, ros in reader.iter_decoded_messages()}
    assert messages["/robot_description"].data.count("<joint ") >= 10
    assert {t.child_frame_id for t in messages["/tf"].transforms} >= {
        "link_1", "link_6", "positioner_tilt_link", "positioner_table_link"}
