"""Speed of reading MCAP logs and of ``fsw-ident fit`` on one hour of recording.

1. Decodes the wrench and joint-state topics of one file with our bulk reader and with
   ``mcap-ros2-support``'s decoder (the baseline, on a time-boxed share of the same messages),
   in the same run; prints messages/s of each and the ratio. Issue 3 asks for at least 30x.
2. Times ``fsw-ident fit`` end to end (a fresh interpreter, as a user runs it) on one hour of
   recording: wrench at 1 kHz, joint states and joint deflection at 500 Hz, tracker at 100 Hz.
   Issue 3 asks for at most 30 s.

    python benchmarks/bench_mcap_fit.py [--log FILE] [--repeats R]

Without ``--log`` the hour is simulated first (about a minute) into a temporary folder.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from fsw_ident import cdr
from fsw_ident.load_test import LoadProtocol, simulate_static_test
from fsw_ident.mcap_log import read_log, write_log
from fsw_ident.robot import load_robot
from fsw_ident.shipped import DEFAULT_ROBOT

TOPICS = {"/ft_sensor/wrench": cdr.WRENCH_STAMPED, "/joint_states": cdr.JOINT_STATE}
TRUE_K = np.array([1.25e7, 9.8e6, 9.0e6, 8.2e6, 4.0e6, 2.6e6])


def hour_protocol(robot, seed=0) -> LoadProtocol:
    """38 well-conditioned poses, six load directions, four increments: about 3650 s."""
    rng = np.random.default_rng(seed)
    candidates = rng.uniform(robot.lower_limits * 0.6, robot.upper_limits * 0.6, size=(4000, 6))
    condition = np.linalg.cond(robot.jacobian(candidates))
    poses = candidates[condition < 200][:38]
    loads = np.diag([2000.0, 2000.0, 4000.0, 300.0, 300.0, 300.0])
    return LoadProtocol(poses, loads, increments=(0.25, 0.5, 0.75, 1.0), hold_s=2.0, ramp_s=1.0,
                        move_s=4.0, rates_hz={"joint_states": 500.0, "wrench": 1000.0,
                                              "joint_deflection": 500.0, "tracker": 100.0})


def simulate_hour(path: Path) -> None:
    robot = load_robot(DEFAULT_ROBOT)
    protocol = hour_protocol(robot)
    start = time.perf_counter()
    topics = simulate_static_test(robot, protocol, TRUE_K, np.random.default_rng(1),
                                  target_frame="tracker_target")
    write_log(path, topics)
    print(f"simulated {protocol.duration_s:.0f} s of recording "
          f"({sum(len(t.stamp_ns) for t in topics):,} messages, "
          f"{path.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - start:.0f} s",
          file=sys.stderr)


def ours(path: Path, repeats: int) -> tuple[float, int]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        log = read_log(path, TOPICS)
        times.append(time.perf_counter() - start)
    count = sum(log.decoded[topic].count for topic in TOPICS)
    return count / statistics.median(times), count


def baseline(path: Path, seconds: float) -> float:
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        start, count = time.perf_counter(), 0
        for _ in reader.iter_decoded_messages(topics=list(TOPICS)):
            count += 1
            if count % 1000 == 0 and time.perf_counter() - start > seconds:
                break
        return count / (time.perf_counter() - start)


def fit_seconds(path: Path, folder: Path, repeats: int) -> list[float]:
    times = []
    for k in range(repeats):
        out = folder / f"k{k}.json"
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import sys; from fsw_ident.cli import main; "
                        "sys.exit(main(sys.argv[1:]))", "fit", str(path), "--target-frame",
                        "tracker_target", "-o", str(out)], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return times


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--log", type=Path, help="an existing one-hour recording")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        path = args.log or folder / "hour.mcap"
        if args.log is None:
            simulate_hour(path)
        rate, count = ours(path, args.repeats)
        reference = baseline(path, seconds=20.0)
        print(f"decoding /ft_sensor/wrench and /joint_states ({count:,} messages):")
        print(f"  fsw-toolkit bulk reader  {rate:12,.0f} messages/s (median of {args.repeats})")
        print(f"  mcap-ros2-support        {reference:12,.0f} messages/s (baseline)")
        print(f"  ratio                    {rate / reference:12.1f} x (issue 3: at least 30 x)")
        times = fit_seconds(path, folder, args.repeats)
        print(f"fsw-ident fit, end to end on {path.stat().st_size / 1e6:.0f} MB: median "
              f"{statistics.median(times):.1f} s, runs {', '.join(f'{t:.1f}' for t in times)} s "
              "(issue 3: at most 30 s)")


if __name__ == "__main__":
    main()
