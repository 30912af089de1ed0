"""Speed and memory of reading MCAP logs and of ``fsw-ident fit`` on long recordings.

1. Decodes the wrench and joint-state topics of the one-hour file with our bulk reader and with
   ``mcap-ros2-support``'s decoder (the baseline, on a time-boxed share of the same messages),
   in the same run; prints messages/s of each and the ratio. Issue 3 asks for at least 30x.
2. Runs ``fsw-ident fit`` and ``fsw-ident inspect --target-frame`` (reading, plateaus,
   observations, the fit and its residual checks, without the Type B uncertainty budget) end to
   end (a fresh interpreter, as a user runs them) on recordings of 15 min, 1 h and 4 h (wrench at
   1 kHz, joint states and joint deflection at 500 Hz, tracker at 100 Hz) and prints the median
   wall time, the time per hour of recording and the peak resident memory of each. With
   ``--baseline DIR`` (a checkout of an earlier version, e.g. ``git worktree add ../base
   main``), the same commands run with that version's code too, in turns, on the recordings up
   to ``--baseline-minutes``, and the ratios are printed. Issue 16 asks for at most 500 MB for
   each length, and no more time per hour than before.

    python benchmarks/bench_mcap_fit.py [--minutes 15 60 240] [--repeats R] [--baseline DIR]
                                        [--baseline-minutes M] [--cache DIR]

The recordings are simulated once into ``--cache`` (default: a folder in the temporary folder)
and reused; the 4 h one takes a few minutes, with progress on stderr.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from checkout import check_imports_from, environment
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from fsw_ident.files.shipped import DEFAULT_ROBOT
from fsw_ident.logs import cdr
from fsw_ident.logs.mcap_reader import read_log
from fsw_ident.logs.mcap_writer import LogWriter
from fsw_ident.model.robot import load_robot
from fsw_ident.rig.load_test import LoadProtocol, simulate_static_test

TOPICS = {"/ft_sensor/wrench": cdr.WRENCH_STAMPED, "/joint_states": cdr.JOINT_STATE}
TRUE_K = np.array([1.25e7, 9.8e6, 9.0e6, 8.2e6, 4.0e6, 2.6e6])
RATES = {"joint_states": 500.0, "wrench": 1000.0, "joint_deflection": 500.0, "tracker": 100.0}
POSE_S = 96.0            # one pose of the protocol below: 6 directions, 4 increments, 2 s holds
PIECE_POSES = 19         # poses simulated (and held in memory) at a time
VERSION = 1              # of the simulated recordings in the cache


def protocol_poses(robot, count: int, seed=0) -> np.ndarray:
    """``count`` well-conditioned poses (the first 38 are those of the one-hour protocol)."""
    rng = np.random.default_rng(seed)
    candidates = rng.uniform(robot.lower_limits * 0.6, robot.upper_limits * 0.6, size=(4000, 6))
    condition = np.linalg.cond(robot.jacobian(candidates))
    return candidates[condition < 200][:count]


def piece_protocol(poses: np.ndarray) -> LoadProtocol:
    loads = np.diag([2000.0, 2000.0, 4000.0, 300.0, 300.0, 300.0])
    return LoadProtocol(poses, loads, increments=(0.25, 0.5, 0.75, 1.0), hold_s=2.0, ramp_s=1.0,
                        move_s=4.0, rates_hz=RATES)


def simulate(path: Path, minutes: float) -> None:
    """A recording of about ``minutes``, simulated a piece of poses at a time and written as a
    recorder would (1 MiB zstd chunks); between pieces the robot moves for ``move_s``."""
    robot = load_robot(DEFAULT_ROBOT)
    poses = protocol_poses(robot, max(2, int(round(60.0 * minutes / POSE_S))))
    start, offset, messages = time.perf_counter(), 0.0, 0
    partial = path.with_name(path.name + ".partial")
    partial.unlink(missing_ok=True)
    with LogWriter(partial) as writer:
        for number, first in enumerate(range(0, len(poses), PIECE_POSES)):
            protocol = piece_protocol(poses[first:first + PIECE_POSES])
            topics = simulate_static_test(robot, protocol, TRUE_K,
                                          np.random.default_rng(1 + number),
                                          target_frame="tracker_target", start_s=1.7e9 + offset)
            writer.write_interleaved(topics)
            writer.flush()
            messages += sum(len(t.stamp_ns) for t in topics)
            offset += protocol.duration_s + protocol.move_s
            print(f"  {path.name}: simulated {offset / 60:.0f} of {minutes:.0f} min "
                  f"({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    partial.rename(path)
    print(f"simulated {offset:.0f} s of recording ({messages:,} messages, "
          f"{path.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - start:.0f} s",
          file=sys.stderr)


def recording(cache: Path, minutes: float) -> Path:
    path = cache / f"static-{minutes:g}min-v{VERSION}.mcap"
    if not path.is_file():
        simulate(path, minutes)
    return path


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


def command_run(command: str, path: Path, out: Path, code: Path | None) -> tuple[float, float]:
    """Wall time (s) and peak resident memory (MB) of one ``fsw-ident fit`` (or ``inspect``,
    with the residual checks) in a fresh interpreter, with the code of the checkout ``code``
    (None: this one)."""
    env = dict(os.environ) if code is None else environment(code)
    out.unlink(missing_ok=True)
    arguments = ["-o", str(out)] if command == "fit" else ["--json"]
    start = time.perf_counter()
    process = subprocess.run(
        [sys.executable, "-c", _PEAK_REPORTING, command, str(path), "--target-frame",
         "tracker_target", *arguments], env=env, cwd=out.parent,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - start
    *lines, peak = process.stderr.rstrip("\n").split("\n")
    if process.returncode != 0:
        raise SystemExit(f"fsw-ident {command} {path} failed:\n" + "\n".join(lines))
    return seconds, int(peak.split()[-1]) / 1024.0


#: fsw-ident's main, then the process's own peak resident memory (VmHWM, kB) on stderr's last
#: line: the rusage of a child counts the parent's memory at the fork
_PEAK_REPORTING = """import atexit, sys
def peak():
    for line in open('/proc/self/status'):
        if line.startswith('VmHWM'):
            print('peak', line.split()[1], file=sys.stderr)
atexit.register(peak)
from fsw_ident.cli import main
sys.exit(main(sys.argv[1:]))"""


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[15.0, 60.0, 240.0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", type=Path, help="a checkout of the version to compare with")
    parser.add_argument("--baseline-minutes", type=float, default=60.0,
                        help="the longest recording the baseline runs on (default: 60; the "
                             "version that held whole recordings needs about 2 GB per hour)")
    parser.add_argument("--cache", type=Path,
                        default=Path(tempfile.gettempdir()) / "fsw-toolkit-bench")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    if args.baseline is not None:
        check_imports_from(args.baseline, "fsw_ident")
    paths = {minutes: recording(args.cache, minutes) for minutes in args.minutes}
    hour = paths.get(60.0, paths[max(paths)])
    rate, count = ours(hour, args.repeats)
    reference = baseline(hour, seconds=20.0)
    print(f"decoding /ft_sensor/wrench and /joint_states of {hour.name} ({count:,} messages):")
    print(f"  fsw-toolkit bulk reader  {rate:12,.0f} messages/s (median of {args.repeats})")
    print(f"  mcap-ros2-support        {reference:12,.0f} messages/s (baseline)")
    print(f"  ratio                    {rate / reference:12.1f} x (issue 3: at least 30 x)")
    print(f"\nend to end in a fresh interpreter, median of {args.repeats} (peak RSS: the largest "
          "run); fit: the stiffness file; inspect: --target-frame, with the residual checks"
          + ("" if args.baseline is None else f"; baseline: {args.baseline}"))
    print(f"{'recording':>10} {'MB':>6} {'command':>8} {'version':>9} {'time s':>8} {'s/hour':>7} "
          f"{'peak RSS MB':>12}")
    with tempfile.TemporaryDirectory() as folder:
        for minutes, path in paths.items():
            versions = {"this": None}
            if args.baseline is not None and minutes <= args.baseline_minutes:
                versions["baseline"] = args.baseline
            for command in ("fit", "inspect"):
                runs: dict[str, list[tuple[float, float]]] = {name: [] for name in versions}
                for k in range(args.repeats):
                    for name, code in versions.items():     # in turns: the same machine load
                        runs[name].append(command_run(command, path,
                                                      Path(folder) / f"{name}{k}.json", code))
                medians = {}
                for name, results in runs.items():
                    seconds = statistics.median(t for t, _ in results)
                    peak = max(m for _, m in results)
                    medians[name] = (seconds, peak)
                    print(f"{minutes:>6g} min {path.stat().st_size / 1e6:6.0f} {command:>8} "
                          f"{name:>9} {seconds:8.1f} {3600.0 * seconds / (60.0 * minutes):7.1f} "
                          f"{peak:12.0f}", flush=True)
                if "baseline" in medians:
                    (new_t, new_m), (old_t, old_m) = medians["this"], medians["baseline"]
                    print(f"{'':>10} {'':>6} {'':>8} {'ratio':>9} {new_t / old_t:8.2f} {'':>7} "
                          f"{new_m / old_m:12.2f}", flush=True)
    print("issue 16: peak RSS at most 500 MB for each length, time per hour no more than the "
          "baseline's")


if __name__ == "__main__":
    main()
