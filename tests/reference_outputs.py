"""The stiffness file of ``fsw-ident fit`` on the shipped sample and the plan files of
``fsw-plan`` on the shipped seam, as the code wrote them before the package was grouped into
subpackages (issue 22): ``tests/data/reference_outputs/`` holds them, and
``test_reference_outputs.py`` asserts that the code writes the same bytes.

Both commands run in a child process on one BLAS thread (``OPENBLAS_NUM_THREADS=1``), so that the
summation order of a product does not depend on the thread count. What depends on the run and
not on the code is replaced before the comparison: the checkout's folder (the files record the
paths of their inputs) the time a file was written (``"created"``) and how long the plan took (``"seconds"``).

    python tests/reference_outputs.py      # with the code to take the reference from
"""

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = Path(__file__).resolve().parent / "data" / "reference_outputs"
SAMPLE = ROOT / "data" / "samples" / "sample.mcap"
#: The plan's settings: the shipped cell, seam and nominal stiffness, a small GA.
PLAN_OPTIONS = ("--generations", "4", "--population", "6", "--no-blind-comparison")
#: The files compared, as named in the reference folder, and where each run writes them.
FILES = {"stiffness.json": "stiffness.json", "plan.csv": "plan/plan.csv",
         "plan.mcap": "plan/plan.mcap", "summary.json": "plan/summary.json"}


def _run(folder, *command):
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                       MKL_NUM_THREADS="1")
    code = f"import sys; from {command[0]} import main; sys.exit(main({list(command[1:])!r}))"
    subprocess.run([sys.executable, "-c", code], cwd=folder, env=environment, check=True,
                   capture_output=True)


def _normalized(name, data):
    """The bytes with the checkout's folder, the time of writing and the time taken replaced."""
    if name.endswith(".mcap"):
        return data
    text = data.decode("utf-8").replace(str(ROOT), "ROOT")
    text = re.sub(r'"created": "[^"]*"', '"created": "TIME"', text)
    return re.sub(r'"seconds": [0-9.e+-]+', '"seconds": 0', text).encode("utf-8")


def shipped_outputs(folder):
    """``{name: bytes}`` of the files :data:`FILES` names, written by this checkout's code in
    ``folder`` (a new, empty folder)."""
    folder = Path(folder)
    _run(folder, "fsw_ident.cli", "fit", str(SAMPLE), "--target-frame", "tracker_target",
         "-o", "stiffness.json")
    _run(folder, "fsw_plan.cli", "--out", "plan", *PLAN_OPTIONS)
    return {name: _normalized(name, (folder / path).read_bytes())
            for name, path in FILES.items()}


if __name__ == "__main__":
    import tempfile
    with tempfile.TemporaryDirectory() as temporary:
        outputs = shipped_outputs(temporary)
    REFERENCE.mkdir(parents=True, exist_ok=True)
    for name, data in outputs.items():
        (REFERENCE / name).write_bytes(data)
        print(f"{REFERENCE / name}: {len(data)} bytes")
