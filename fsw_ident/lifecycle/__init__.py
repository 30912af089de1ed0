"""A robot's calibrations over time: a calibration run (recordings and a robot in, an identified
stiffness and its file out), recalibration against the previous calibration (drift), the monitoring
of production welds against the current calibration, a calibration from production welds, and
the locked history of a cell's calibrations.

May import every layer below it (:mod:`fsw_ident.model`, :mod:`fsw_ident.logs`,
:mod:`fsw_ident.rig`, :mod:`fsw_ident.fit`); never the command line.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "calibration": ["Calibration", "SETUPS", "calibrate", "calibrate_recording",
                    "equipment_uncertainty", "read_test_recording", "without_load_plateaus"],
    "recalibration": ["JointChange", "change_table", "compare_calibrations"],
    "history": ["History", "append_calibration", "append_entries", "read_history"],
    "monitoring": ["JointVisibility", "Monitoring", "WeldComparison", "identifiability",
                   "implied_stiffness", "monitor_welds", "read_welds"],
    "weld_calibration": ["WELD_FIT", "WeldCalibration", "calibrate_welds"],
})
