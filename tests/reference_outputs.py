"""The stiffness file of ``fsw-ident fit`` on the shipped sample and the plan files of
``fsw-plan`` on the shipped seam, as the code wrote them before the package was grouped into
subpackages (issue 22): ``tests/data/reference_outputs/`` holds them, and
``test_reference_outputs.py`` asserts that the code writes the same bytes.

Both commands run in one child process on one BLAS thread (``OPENBLAS_NUM_THREADS=1``), so that the
summation order of a product does not depend on the thread count, from a copy of the checkout's
code and data at a fixed folder (:data:`CHECKOUT`; the outputs once recorded their inputs'
absolute paths, and a reference made by older code still does), at a fixed run time
(``SOURCE_DATE_EPOCH``, :data:`RUN_TIME`: ``plan.mcap``'s stamps start at the plan's run time).
What depends on the run and not on the code is replaced before the comparison: the time a file
was written (``"created"``, local time) and how long the plan took (``"seconds"``).

    python tests/reference_outputs.py [CHECKOUT]   # the reference from that checkout's code
"""

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = Path(__file__).resolve().parent / "data" / "reference_outputs"
SAMPLE = ROOT / "data" / "samples" / "sample.mcap"
#: Where the code and data run from: the same folder for the reference and every comparison.
CHECKOUT = Path(tempfile.gettempdir()) / "fsw-toolkit-reference-outputs"
#: What of a checkout the commands read.
COPIED = ("fsw_ident", "fsw_plan", "data", "protocols")
#: The plan's settings: the shipped cell, seam and nominal stiffness, a small GA.
PLAN_OPTIONS = ("--generations", "4", "--population", "6", "--no-blind-comparison")
#: The run time of both commands (s since 1970-01-01 UTC; SOURCE_DATE_EPOCH).
RUN_TIME = 1_790_000_000
#: The files compared, as named in the reference folder, and where each run writes them.
FILES = {"stiffness.json": "stiffness.json", "plan.csv": "plan/plan.csv",
         "plan.mcap": "plan/plan.mcap", "summary.json": "plan/summary.json"}


def _run(folder, *commands):
    """Run ``commands`` (each a CLI module and its arguments) one after the other in one child
    process (its start and imports paid once), each to exit 0 or the child fails."""
    environment = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                       MKL_NUM_THREADS="1", PYTHONPATH=str(CHECKOUT),
                       SOURCE_DATE_EPOCH=str(RUN_TIME))
    code = "import importlib, sys\n" + "".join(
        f"if importlib.import_module({module!r}).main({list(arguments)!r}) != 0:\n"
        f"    sys.exit({module!r} + ' failed')\n" for module, *arguments in commands)
    subprocess.run([sys.executable, "-c", code], cwd=folder, env=environment, check=True,
                   capture_output=True)


def _normalized(name, data):
    """The bytes with the time of writing and the time taken replaced."""
    if name.endswith(".mcap"):
        return data
    text = re.sub(r'"created": "[^"]*"', '"created": "TIME"', data.decode("utf-8"))
    return re.sub(r'"seconds": [0-9.e+-]+', '"seconds": 0', text).encode("utf-8")


def _copy_checkout(root):
    shutil.rmtree(CHECKOUT, ignore_errors=True)
    for name in COPIED:
        shutil.copytree(Path(root) / name, CHECKOUT / name,
                        ignore=shutil.ignore_patterns("__pycache__"))


def shipped_outputs(folder, root=ROOT):
    """``{name: bytes}`` of the files :data:`FILES` names, written in ``folder`` (a new, empty
    folder) by the code of the checkout ``root`` (copied to :data:`CHECKOUT` first)."""
    folder = Path(folder)
    _copy_checkout(root)
    try:
        sample = CHECKOUT / SAMPLE.relative_to(ROOT)
        _run(folder, ("fsw_ident.cli", "fit", str(sample), "--target-frame", "tracker_target",
                      "-o", "stiffness.json"),
             ("fsw_plan.cli", "--out", "plan", *PLAN_OPTIONS))
    finally:
        shutil.rmtree(CHECKOUT, ignore_errors=True)
    return {name: _normalized(name, (folder / path).read_bytes())
            for name, path in FILES.items()}


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as temporary:
        outputs = shipped_outputs(temporary, Path(sys.argv[1]) if sys.argv[1:] else ROOT)
    REFERENCE.mkdir(parents=True, exist_ok=True)
    for name, data in outputs.items():
        (REFERENCE / name).write_bytes(data)
        print(f"{REFERENCE / name}: {len(data)} bytes")
