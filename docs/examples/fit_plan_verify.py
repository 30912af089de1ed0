"""The Python API in one script: a stiffness identified from the shipped sample recording, a seam
planned with it in the shipped cell, and the plan welded on the simulated robot whose true
stiffness made the recording (docs/api.md).

    python docs/examples/fit_plan_verify.py OUT_DIR [--quick]

``OUT_DIR`` (new) receives ``stiffness.json``, the plan folder ``plan/`` and the welds
``weld/``. ``--quick``: a GA of 6 x 4 on every fifth seam point (seconds, not a minute).
"""

import argparse
from pathlib import Path

import fsw_ident
import fsw_plan
from fsw_ident.files import data_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    args.out.mkdir()

    # 1. identify: the sample has joint-side encoders and a tracker on the frame tracker_target
    robot = fsw_ident.load_robot()
    calibration = fsw_ident.fit_recordings([data_path("samples", "sample.mcap")], robot,
                                           target_frame="tracker_target")
    identified = calibration.to_frame()
    print(identified[["k_theta", "k_theta_std_combined", "interval95_low", "interval95_high"]])
    stiffness_file = fsw_ident.write_stiffness(args.out / "stiffness.json",
                                               calibration.stiffness())

    # 2. plan the shipped seam in the shipped cell with it
    seam = fsw_plan.read_seam()
    settings = fsw_plan.PlanSettings()
    if args.quick:
        seam = seam.subset(slice(None, None, 5))
        settings = fsw_plan.PlanSettings(ga=fsw_plan.GaSettings(population=6, generations=4))
    plan = fsw_plan.plan_seam(stiffness=stiffness_file, seam=seam, settings=settings,
                              compare=False)
    table = plan.to_frame()
    print(f"planned {len(table)} seam points: predicted tool deviation mean "
          f"{table['dev_mm'].mean():.2f} mm (default poses {table['dev_default_mm'].mean():.2f})")
    plan.write(args.out / "plan")

    # 3. weld the plan on the simulated robot (its true stiffness), compensated with the fit
    weld = fsw_plan.verify_plan(args.out / "plan", truth=data_path("samples", "truth.json"),
                                compensate=stiffness_file)
    for name, result in weld.summary()["welds"].items():
        total = result["error_mm"]["total"]
        print(f"{name:<20} error against the seam: max {total['max']:.4f} mm, "
              f"RMS {total['rms']:.4f} mm")
    weld.write(args.out / "weld")


if __name__ == "__main__":
    main()
