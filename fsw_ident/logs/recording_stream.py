"""Reading a recording a batch of chunks at a time, so that memory does not grow with the log.

The files are read twice, each time a batch of chunks at a time in time order
(:class:`fsw_ident.logs.mcap_reader.LogStream`):

1. the survey (:mod:`fsw_ident.logs.recording_survey`): every topic's messages counted and
   checked (frames, joint names), its clock chosen (header stamps or log time) and the
   statistics of the whole recording the plateau search needs: the joint states' median sample
   period (the pose search's window) and the wrench's noise level, both exact
   (:mod:`fsw_ident.logs.quantiles`);
2. the plateaus (:mod:`fsw_ident.logs.recording_plateaus`): poses are found as the joint states
   go by (:class:`fsw_ident.logs.plateaus.PoseFinder`); the samples of every topic are kept from
   the start of a pose to its end only, the pose's steady segments and the robust means on them
   are computed, and its samples dropped. If the sorted blocks of the whole recording take at
   most :data:`fsw_ident.logs.recording_survey.KEPT_BYTES`, the survey keeps them and this
   reading takes them instead of the files: a short recording is decoded once. A longer one is
   read again, without comparing its CRCs again.

Each batch's samples are put in time order (a stable sort, as the reader that held whole topics
sorted them): the same order, as long as no batch of a topic starts before the previous one
ended. A topic that does, and a JointState topic whose messages name different joints or carry
NaN positions (several publishers, a dropped encoder), is held whole instead, as before; a
recording of such topics takes memory in proportion to them. The survey takes the clock, the
order and where each statistic's rank lies from the first batch; when the whole recording says
otherwise, it is read again knowing that.

May import: :mod:`fsw_ident.errors`, :mod:`fsw_ident.files`, :mod:`fsw_ident.logs.mcap_reader`,
:mod:`fsw_ident.logs.plateaus`, :mod:`fsw_ident.logs.recording` and the modules of the two
readings: :mod:`fsw_ident.logs.recording_topic`, :mod:`fsw_ident.logs.recording_survey`,
:mod:`fsw_ident.logs.recording_plateaus`.
"""

from __future__ import annotations

from pathlib import Path

from fsw_ident.errors import InputError
from fsw_ident.files.readable import check_readable
from fsw_ident.logs.mcap_reader import LogStream
from fsw_ident.logs.plateaus import PlateauSettings
from fsw_ident.logs.recording import TIME_SOURCES, Recording, TopicNames
from fsw_ident.logs.recording_plateaus import _plateaus
from fsw_ident.logs.recording_survey import _Again, _survey
from fsw_ident.logs.recording_topic import _Hints

#: Readings the survey may take: one, one more for the topics found to need holding, two for
#: the clocks (a lost median offset, then a changed clock) and two for the lost statistics.
_ATTEMPTS = 8


def read_recording(paths: list[str | Path], topics: TopicNames = TopicNames(),
                   require_deflection: bool = True, require_joints: bool = True,
                   time_source: str = "auto", check_crc: bool = True,
                   robot_joints: tuple[str, ...] | None = None, robot_name: str = "",
                   settings: PlateauSettings = PlateauSettings(),
                   other_joints: bool = False,
                   robot_frames: frozenset[str] = frozenset()) -> Recording:
    """Read the log contract's topics from one or more MCAP files, a batch of chunks at a time
    (see the module docstring), and find the poses and plateaus of the test.

    Poses are found on ``robot_joints`` (default: every joint of the joint states); a robot
    joint the joint states lack is refused, unless ``other_joints``: then poses are found on
    the joints there are. ``time_source``: ``auto`` (header stamps unless missing or on another
    clock), ``header`` or ``log`` (see :mod:`fsw_ident.logs.recording`). ``check_crc``: a file
    whose CRCs do not match is refused (default), or read with a warning. ``robot_frames``: the
    robot model's frames; tf transforms between two of them (the robot's own motion, as
    robot_state_publisher broadcasts it) are not kept, as nothing reads them.
    """
    if not paths:
        raise InputError("no log files given")
    paths = [Path(path) for path in paths]
    check_readable(paths, "log")
    if time_source not in TIME_SOURCES:
        raise ValueError(f"time source {time_source!r} is not one of {TIME_SOURCES}")
    hints = _Hints()
    order = _time_order(paths, topics.types(), check_crc)
    for _ in range(_ATTEMPTS):
        try:
            survey = _survey(paths, order, topics, require_deflection, require_joints,
                             time_source, check_crc, robot_joints, robot_name, other_joints,
                             settings, hints, robot_frames)
            break
        except _Again:
            continue
    else:
        raise InputError(f"{paths[0]}: the recording's statistics did not settle in "
                         f"{_ATTEMPTS} readings (its topics change their clocks, order or "
                         "noise too often)")
    statistics = _plateaus(paths, order, topics, check_crc, survey, robot_joints, robot_name,
                           settings)
    summaries = survey.summaries
    recording = Recording(
        joint_states=summaries.get(topics.joint_states), wrench=summaries[topics.wrench],
        joint_deflection=summaries.get(topics.joint_deflection),
        tracker=summaries.get(topics.tracker), sources=survey.sources, topics=survey.present,
        plateaus=statistics, pose_joints=survey.pose_joints, dropped=survey.dropped,
        warnings=survey.warnings, transforms=survey.transforms,
        time_source={topic: "log" if t.use_log else "header" for topic, t in
                     survey.topics.items()})
    for topic, count in survey.dropped.items():
        if count:
            recording.warnings.append(f"{topic}: dropped {count} samples with NaN or infinite "
                                      "values")
    return recording


def _time_order(paths: list[Path], wanted: dict[str, str], check_crc: bool) -> list[int]:
    """The files' numbers in the order of their first log times (a file with neither a summary
    nor a complete chunk last, in the order given)."""
    if len(paths) == 1:
        return [0]
    starts = []
    for path in paths:
        with LogStream(path, wanted, check_crc, digest=False) as stream:
            starts.append(stream.first_log_time())
    return sorted(range(len(paths)), key=lambda k: (starts[k] is None, starts[k] or 0, k))
