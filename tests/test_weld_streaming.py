"""A weld's recording read a batch of chunks at a time (``fsw_ident.logs.recording_series.
SeriesStream``, what ``fsw-ident monitor`` and ``fit`` of welds read) gives what the file read
whole gives, segment by segment (``fsw_ident.fit.weld_observations``)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import CELL, NOMINAL_K, NOMINAL_STIFFNESS

import fsw_ident.fit.weld_observations as weld_observations
from fsw_ident.logs import mcap_chunks
from fsw_ident.logs.mcap_reader import LogStream
from fsw_ident.logs.mcap_writer import LogWriter
from fsw_ident.logs.recording import TopicNames
from fsw_ident.logs.recording_series import SeriesStream, read_series, series_segments
from fsw_ident.model import JointStiffness, read_stiffness
from fsw_plan.cell.cell_file import load_cell
from fsw_plan.weld.recording import CellSensors, weld_topics
from fsw_plan.weld.simulation import ForceProfile
from fsw_plan.weld.verify import plan_poses

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_outputs"
RATES = {"joint_states": 100.0, "wrench": 500.0, "joint_deflection": 100.0, "tracker": 20.0}


def test_a_weld_read_a_few_chunks_at_a_time_gives_what_it_gives_read_whole(tmp_path,
                                                                         monkeypatch):
    """Small chunks, two to a batch, and segments of 3 s: the weld of about 16 s is read in
    many batches and five segments, both set-ups, and its information is the whole file's."""
    cell = load_cell(CELL)
    table = pd.read_csv(REFERENCE / "plan.csv").iloc[::20].reset_index(drop=True)
    poses = plan_poses(cell, table, "plan", REFERENCE)
    traverse = table["time_s"].to_numpy(float)[poses.rows] / 16.0
    truth = JointStiffness(tuple(cell.robot.joint_names), NOMINAL_K * 0.9)
    path = tmp_path / "weld.mcap"
    with LogWriter(path, chunk_size=16 << 10) as writer:
        writer.write_interleaved(weld_topics(cell, poses, traverse, truth,
                                             np.random.default_rng(3),
                                             ForceProfile(plunge_s=2.0, dwell_s=1.0, exit_s=1.0),
                                             CellSensors(rates_hz=RATES)))
    monkeypatch.setattr(mcap_chunks, "_BATCH_CHUNKS", 2)
    monkeypatch.setattr(mcap_chunks, "_BATCH_BYTES", 1)
    monkeypatch.setattr(weld_observations, "SEGMENT_S", 3.0)
    with LogStream(path, TopicNames().types()) as stream:
        assert sum(1 for _ in stream.batches()) > 20
    robot, names = cell.robot, tuple(cell.robot.joint_names)
    compliance = read_stiffness(NOMINAL_STIFFNESS).compliance()
    series = read_series(path, names, robot.name)
    assert len(list(series_segments(series, 3.0, weld_observations.MARGIN_S))) >= 5
    whole = weld_observations.weld_information(series, robot, compliance)
    streamed = weld_observations.streamed_weld_information(SeriesStream(path, names, robot.name),
                                                           robot, compliance)
    assert streamed.samples == whole.samples and streamed.windows == whole.windows
    assert streamed.rejected == whole.rejected and streamed.welds == whole.welds == 1
    assert sorted(streamed.sigma) == ["joint_deflection", "tracker"]
    for key in ("information", "moment", "torque_rms", "predicted_rms", "line_distance"):
        assert np.allclose(getattr(streamed, key), getattr(whole, key), rtol=1e-9, atol=0)
    assert streamed.sigma == pytest.approx(whole.sigma, rel=1e-9)
    # the segments' information adds up to about the weld's the unsegmented reading saw
    scale, covariance = streamed.scale()
    seen = streamed.turned
    assert np.all(np.abs(scale[seen] - 1 / 0.9) < 4 * np.sqrt(np.diag(covariance))[seen])
