"""``fsw-ident simulate`` of the static-full protocol: the virtual rig as it was (every frame
over python-can's virtual bus, the log handed to the mcap package's Writer one message per call)
against the rig now (the polled stream in closed form, the log laid out in bulk), in one run.

Both paths do what ``fsw-ident simulate`` does after its checks: run the protocol on the virtual
rig (robot side and sensor stream), then write the MCAP log; they run ``--repeats`` times, in
turn, in this process. The table shows the median wall time of each stage and of the whole, and
the ratio; the two logs must be the same bytes. A last line times the command itself, a fresh
process from start-up to the written files. Issue 17 asks for at least 5x.

    python benchmarks/bench_simulate.py [--protocol protocols/NAME.toml] [--repeats N]
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from reference_mcap import ReferenceWriter  # noqa: E402

from fsw_ident.files.shipped import DEFAULT_ROBOT  # noqa: E402
from fsw_ident.logs.mcap_writer import write_log  # noqa: E402
from fsw_ident.model.robot import load_robot  # noqa: E402
from fsw_ident.model.stiffness_file import nominal_stiffness_path, read_stiffness  # noqa: E402
from fsw_ident.rig.virtual_rig import load_rig_protocol, run_virtual_rig  # noqa: E402


def one_run(robot, rig, k_theta, path: Path, before: bool) -> dict[str, float]:
    """Seconds of the rig and of the write, for the path before (``before``) or now."""
    start = time.perf_counter()
    run = run_virtual_rig(robot, rig, k_theta, seed=0, frame_by_frame=before)
    rigged = time.perf_counter()
    metadata = {"robot": robot.name, "protocol": rig.name, "seed": "0"}
    if before:
        writer = ReferenceWriter(path, metadata=metadata)
        writer.write_interleaved(run.topics)
        writer.close()
    else:
        write_log(path, run.topics, metadata=metadata)
    written = time.perf_counter()
    return {"rig": rigged - start, "write": written - rigged, "total": written - start}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "static-full.toml")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    robot = load_robot(DEFAULT_ROBOT)
    k_theta = read_stiffness(nominal_stiffness_path(robot.source)).for_robot(
        robot, "nominal stiffness").k_theta
    rig = load_rig_protocol(args.protocol, robot)
    times = {"before": [], "now": []}
    with tempfile.TemporaryDirectory() as folder:
        logs = {}
        for repeat in range(args.repeats):
            for label in times:
                print(f"{rig.name}: {label}, run {repeat + 1} of {args.repeats} ...",
                      file=sys.stderr, flush=True)
                logs[label] = Path(folder) / f"{label}-{repeat}.mcap"
                times[label].append(one_run(robot, rig, k_theta, logs[label], label == "before"))
        same = logs["before"].read_bytes() == logs["now"].read_bytes()
        command = []
        for repeat in range(args.repeats):
            out = Path(folder) / f"command-{repeat}"
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", "from fsw_ident.cli import main; main()",
                            "simulate", "--protocol", str(args.protocol), "--out", str(out)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
            command.append(time.perf_counter() - start)
    print(f"fsw-ident simulate of {rig.name} ({rig.load.duration_s:.0f} s of recording), "
          f"medians of {args.repeats}:")
    print(f"  {'stage':<8} {'before s':>9} {'now s':>9} {'ratio':>7}")
    for stage in ("rig", "write", "total"):
        before = statistics.median(run[stage] for run in times["before"])
        now = statistics.median(run[stage] for run in times["now"])
        print(f"  {stage:<8} {before:9.2f} {now:9.2f} {before / now:6.1f}x")
    print(f"  the two logs are {'the same bytes' if same else 'DIFFERENT'}")
    print(f"  the command now, a fresh process: {statistics.median(command):.2f} s")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
