"""Recordings and their formats: MCAP files read and written in bulk (records and their checks,
chunks, topics, a file without a summary, the writer), ROS 2 CDR, the recording of a static load
test read a batch of chunks at a time in bounded memory (the survey and the plateau reading),
the poses and load plateaus found in it, exact streamed quantiles, frames and ``/tf``, and the
check of the logged efforts against the wrench; a weld's recording as time series, whole or a
batch of chunks at a time, cut into segments; and
what any recording holds, topic by topic.

May import :mod:`fsw_ident.errors`, :mod:`fsw_ident.files` and :mod:`fsw_ident.model`; never the
rig, the fit or anything above them.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submodules=["cdr"], submod_attrs={
    "mcap_reader": ["LogFile", "LogStream", "read_log"],
    "mcap_topics": ["DecodedTopic", "TopicInfo"],
    "mcap_writer": ["MESSAGE_DEFINITIONS", "LogWriter", "TopicData", "write_log"],
    "recording": ["TIME_SOURCES", "Recording", "TopicNames", "joint_series", "transform_series",
                  "vector_series"],
    "recording_stream": ["read_recording"],
    "recording_series": ["RecordingSeries", "SeriesStream", "read_series", "series_segments"],
    "plateaus": ["PlateauSettings", "Pose", "RobustMean", "Segmentation"],
    "quantiles": ["StreamQuantile"],
    "frames": ["Registration", "check_registration", "recording_frames", "register_points",
               "with_tf_frames"],
    "effort_check": ["effort_consistency", "effort_summary"],
    "inventory": ["Inventory", "TopicEntry", "recording_inventory"],
})
