"""The virtual rig's wrench stream in closed form: what polling a simulated sensor over a simulated
bus reads, computed in arrays instead of frame by frame.

In simulated bus time (:class:`fsw_ident.rig.can_bus.BusClock` with ``realtime=False``) the timing
of a polled stream is known in advance (``protocols/netcan.md``): reading ``k`` is asked at ``t_k =
t_0 + period + ... + period`` (summed one period at a time, as
:func:`fsw_ident.rig.ft_acquisition.stream_wrench` sums), its request ends ``frame_bits(0) /
bitrate`` later, when the board reads its gauges, and the two replies follow. When every reading
ends before the next one is due, the board's readings are :meth:`SimulatedSensor.gauge_readings` at
those times, drawn in the same order from the same random stream, and the host's flags and
conversion are the same arithmetic on the same numbers: samples, stamps and link statistics are
those of the frame-by-frame path bit for bit (``tests/test_virtual_rig.py`` compares the two). The
frame-by-frame path stays for wall time and real buses (``fsw-ident acquire``), for a board with
link faults, and for that comparison.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fsw_ident.rig import netcan
from fsw_ident.rig.can_bus import BusClock
from fsw_ident.rig.ft_acquisition import SensorClient, SensorInfo, pipelines, wrench_of
from fsw_ident.rig.ft_sensor import SimulatedSensor


@dataclass(frozen=True)
class PollSchedule:
    """When the readings of a polled stream happen on the bus (s of bus time)."""

    read_s: np.ndarray        # (N,) the board reads its gauges (the samples' stamps)
    end_s: float              # the last reply ends


def poll_schedule(clock: BusClock, rate_hz: float, duration_s: float) -> PollSchedule | None:
    """The readings :func:`fsw_ident.rig.ft_acquisition.stream_wrench` makes polling at ``rate_hz``
    for ``duration_s`` from ``clock.now()``; None where there is no closed form: wall time, a
    rate the stream pipelines (as fast as the bus allows), or a reading that would end after the
    next one is due."""
    if clock.realtime or pipelines(rate_hz, clock.bitrate):
        return None
    period = 1.0 / rate_hz
    start = clock.now()
    end = start + duration_s
    asked = [np.array([start])]
    while asked[-1][-1] < end:              # the first due time at or after the end closes it
        more = max(int((end - asked[-1][-1]) * rate_hz) + 2, 16)
        asked.append(np.add.accumulate(np.concatenate([asked[-1][-1:],
                                                       np.full(more, period)]))[1:])
    asked = np.concatenate(asked)
    count = int(np.searchsorted(asked, end, side="left"))
    read = asked[:count] + netcan.frame_bits(0) / clock.bitrate
    done = (read + netcan.frame_bits(8) / clock.bitrate) + netcan.frame_bits(6) / clock.bitrate
    if np.any(asked[1:count + 1] < done):
        return None
    return PollSchedule(read, float(done[-1]) if count else start)


def stream_polled(schedule: PollSchedule, client: SensorClient, sensor: SimulatedSensor,
                  info: SensorInfo, bias: np.ndarray, clock: BusClock,
                  sink: Callable[[np.ndarray, np.ndarray], None], epoch_s: float = 0.0,
                  batch: int = 1000, progress: Callable[[float], None] | None = None) -> int:
    """:func:`fsw_ident.rig.ft_acquisition.stream_wrench` of ``client`` polling ``sensor`` (alone on
    the bus with it, no link faults; its ``load`` takes an array of times) at the ``schedule``'s
    readings: the same samples handed to ``sink`` in the same batches, the same link statistics
    and board counters, the clock left where the frames would leave it. Returns the number of
    good samples."""
    faults = sensor.faults
    if faults.silent_after is not None or faults.garbage_every or faults.bus_error_every:
        raise ValueError("a board with link faults streams frame by frame")
    read = schedule.read_s
    status, counts = sensor.gauge_readings(read, sensor.load(read))
    gauges = counts.astype(float)
    good = ~client.flag_readings(status, gauges)
    client.stats.requests += len(read)
    sensor.reads += len(read)
    sensor.sent += 2 * len(read)
    clock.account(len(read) * netcan.GAUGE_READING_BITS, schedule.end_s)
    stamps, readings = read[good], gauges[good]
    to_si = info.gauges_to_si()
    for begin in range(0, len(stamps), batch):
        sink(epoch_s + stamps[begin:begin + batch],
             wrench_of(readings[begin:begin + batch], bias, to_si))
    if progress is not None:
        progress(1.0)
    return len(stamps)
