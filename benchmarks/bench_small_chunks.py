"""Speed of ``fsw-ident inspect`` on a recording written in 1 KiB chunks against the same
recording in the recorder's usual 1 MiB chunks, in the same run.

Some recorders flush tiny chunks (low-latency settings, a small ``--max-cache-size``); the reader
decodes many chunks together so that such files are not read chunk by chunk. Issue 11 asks for
the small-chunk file to be less than 10 times slower.

    python benchmarks/bench_small_chunks.py [--poses P] [--repeats R]
"""

import argparse
import contextlib
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fsw_ident.cli import main as fsw_ident
from fsw_ident.files.shipped import DEFAULT_ROBOT
from fsw_ident.logs.mcap_writer import LogWriter
from fsw_ident.model.robot import load_robot
from fsw_ident.rig.load_test import LoadProtocol, simulate_static_test

TRUE_K = np.array([1.25e7, 9.8e6, 9.0e6, 8.2e6, 4.0e6, 2.6e6])


def write(path: Path, topics, chunk_size: int) -> Path:
    with LogWriter(path, chunk_size=chunk_size) as writer:
        writer.write_interleaved(topics)
    return path


def seconds(path: Path, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            code = fsw_ident(["inspect", str(path), "--json"])
        times.append(time.perf_counter() - start)
        if code != 0:
            raise SystemExit(f"inspect {path} failed with exit code {code}")
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    robot = load_robot(DEFAULT_ROBOT)
    rng = np.random.default_rng(0)
    poses = rng.uniform(robot.lower_limits * 0.5, robot.upper_limits * 0.5,
                        size=(args.poses, robot.n_joints))
    protocol = LoadProtocol(poses, np.diag([2000.0, 2000.0, 4000.0, 300.0, 300.0, 300.0]))
    topics = simulate_static_test(robot, protocol, TRUE_K, rng, target_frame="tracker_target")
    with tempfile.TemporaryDirectory() as folder:
        normal = write(Path(folder) / "normal.mcap", topics, 1 << 20)
        small = write(Path(folder) / "small.mcap", topics, 1 << 10)
        messages = sum(len(t.stamp_ns) for t in topics)
        print(f"fsw-ident inspect, {protocol.duration_s:.0f} s of recording, {messages:,} "
              f"messages (median of {args.repeats}):", file=sys.stderr)
        base, tiny = seconds(normal, args.repeats), seconds(small, args.repeats)
    print(f"  1 MiB chunks  {base:8.2f} s")
    print(f"  1 KiB chunks  {tiny:8.2f} s")
    print(f"  ratio         {tiny / base:8.1f} x (issue 11: less than 10 x)")


if __name__ == "__main__":
    main()
