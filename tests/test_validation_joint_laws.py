"""``fsw-ident validate`` of a stiffness file with joint laws: held-out plateaus of a robot with
a soft zone (the independent generator's exact statics, ``exact_joint_laws``) are predicted by
the file's laws to the noise, and by its high-load slopes alone far from it."""

import json
from functools import partial

import numpy as np
from exact_joint_laws import equilibrium_with_laws, lost_motion
from exact_statics import exact_statics_topics
from synthetic import LOADS, POSES_DEG, TRUE_K, protocol

from fsw_ident.cli import main
from fsw_ident.fit.observations import build_observations
from fsw_ident.fit.validation import compare_predictions, summarize
from fsw_ident.logs.mcap_writer import write_log
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_stream import read_recording

RATES = {"joint_states": 50.0, "wrench": 100.0, "joint_deflection": 50.0, "tracker": 10.0}
#: Both signs of each load direction, a small step first: joint 5's torque through its zone.
BOTH_SIGNS = protocol(poses_deg=POSES_DEG[:1], loads=np.concatenate([LOADS, -LOADS]),
                      increments=(0.3, 1.0), hold_s=1.3, ramp_s=0.3, move_s=1.5,
                      rates_hz=RATES)
WIDTH, TORQUE_SCALE = 2.9e-4, 45.0


def test_validate_predicts_by_the_files_joint_laws(robot, tmp_path, capsys):
    laws = [partial(lambda torque, k: torque / k, k=k) for k in TRUE_K]
    laws[4] = partial(lost_motion, k=TRUE_K[4], width=WIDTH, torque_scale=TORQUE_SCALE)
    topics = exact_statics_topics(
        robot, BOTH_SIGNS, TRUE_K, np.random.default_rng(5),
        deflection_of=lambda q, w: equilibrium_with_laws(robot, q, w, "ft_sensor", laws))
    log = write_log(tmp_path / "held.mcap", topics)
    document = {"joint_names": list(robot.joint_names), "k_theta": TRUE_K.tolist(),
                "target_frame": "tracker_target",
                "joint_models": {"version": 1, "joints": {"joint_5": {
                    "law": "lost-motion", "width_rad": WIDTH, "torque_scale_nm": TORQUE_SCALE}}}}
    gearbox = tmp_path / "gearbox.json"
    gearbox.write_text(json.dumps(document))
    code = main(["validate", str(gearbox), str(log), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    errors = json.loads(out)["errors"][gearbox.name]
    by_laws = {setup: errors[setup]["overall"]["rms"] / errors[setup]["overall"]["noise_rms"]
               for setup in errors}
    # the same plateaus predicted by the high-load slopes alone (the file without its laws)
    recording = read_recording([log], TopicNames(), robot_joints=robot.joint_names,
                               robot_name=robot.name, robot_frames=frozenset(robot.frames))
    observations = build_observations(recording, robot, "tracker_target",
                                      sag_compliance=np.diag(1 / TRUE_K))
    by_slopes = {c.setup: summarize(c).ratio
                 for c in compare_predictions(observations, robot, np.diag(1 / TRUE_K))}
    for setup in ("joint_deflection", "tracker"):
        assert 0.6 < by_laws[setup] < 1.6, by_laws     # the linear file's test's bounds
    assert by_slopes["joint_deflection"] > 10 * by_laws["joint_deflection"], by_slopes
    assert by_slopes["tracker"] > 1.5 * by_laws["tracker"], by_slopes
