"""Sustained acquisition on the virtual CAN bus with real-time bus pacing.

A simulated sensor board answers on python-can's virtual bus; every frame takes the time its bits
take at the bitrate (``fsw_ident.rig.can_bus``), in wall time. The host polls as fast as the bus
allows for 60 s and counts good samples and lost ones. Prints the achieved rate beside the
bitrate-limited maximum (305 bits per gauge reading). Issue 4 asks for at least 95 % of that
maximum with zero lost samples.

    python benchmarks/bench_acquisition.py [--seconds S] [--bitrate B]
"""

import argparse
import time

import can
import numpy as np

from fsw_ident.files.shipped import DEFAULT_SENSOR
from fsw_ident.rig import netcan
from fsw_ident.rig.can_bus import BusClock, PacedBus
from fsw_ident.rig.ft_acquisition import SensorClient, stream_wrench
from fsw_ident.rig.ft_calibration import read_calibration
from fsw_ident.rig.ft_sensor import SimulatedSensor


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--bitrate", type=int, default=1_000_000)
    args = parser.parse_args()
    clock = BusClock(args.bitrate, realtime=True)
    host = can.Bus(interface="virtual", channel="bench-acquisition")
    board = can.Bus(interface="virtual", channel="bench-acquisition")
    sensor = SimulatedSensor(PacedBus(board, clock), read_calibration(DEFAULT_SENSOR),
                             lambda t: np.zeros(6), clock, np.random.default_rng(0)).start()
    try:
        client = SensorClient(PacedBus(host, clock))
        info = client.info()
        bias = client.tare()
        stamps = []
        start = time.perf_counter()
        count = stream_wrench(client, info, bias, clock, np.inf, args.seconds,
                              lambda s, w: stamps.append(s))
        elapsed = time.perf_counter() - start
    finally:
        sensor.stop()
        host.shutdown()
        board.shutdown()
    bits = netcan.GAUGE_READING_BITS
    maximum = args.bitrate / bits
    rate = count / elapsed
    stats = client.stats.summary()
    gaps = np.diff(np.concatenate(stamps))
    print(f"acquisition on the virtual bus at {args.bitrate} bit/s, {elapsed:.1f} s:")
    print(f"  achieved        {rate:9.1f} samples/s")
    print(f"  bus-limited max {maximum:9.1f} samples/s ({bits} bits per reading)")
    print(f"  ratio           {100 * rate / maximum:9.1f} % (issue 4: at least 95 %)")
    print(f"  lost samples    {stats['missing_replies']:9d} (flagged {stats['flagged_samples']}, "
          f"retries {stats['retries']}, ignored frames {stats['ignored_frames']})")
    print(f"  sample interval median {1e6 * np.median(gaps):.0f} us, max {1e6 * gaps.max():.0f} us")


if __name__ == "__main__":
    main()
