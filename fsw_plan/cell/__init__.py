"""The cell and what is welded in it: the cell file (robot, positioner, placement, process), its
collision bodies and the queries on them (Pinocchio and coal, with cheap bounds first), the
seam from CAM, the stiffness file for the cell's robot, check-cell's view of the bodies, and the
cell's calibration (the positioner's chain fitted to points measured on its table, written as a
new cell file).

May import :mod:`fsw_plan.kinematics`, :mod:`fsw_plan.index` and :mod:`fsw_ident`'s public
names.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "cell_file": ["Cell", "ControllerAxes", "Positioner", "Process", "load_cell"],
    "collision": ["CellGeometry", "share_cores", "smallest_pair"],
    "seam": ["MAX_SEAM_POINTS", "Seam", "read_seam", "seam_warnings"],
    "body_view": ["close_pairs", "plot_bodies"],
    "robot_stiffness": ["deflection_model", "load_stiffness_for", "robot_warnings"],
    "positioner_chain": ["ChainGeometry", "Parameter", "chain_geometry", "corrected",
                         "parameters", "predict", "table_pose"],
    "cell_calibration": ["CellCalibration", "Measurements", "calibrate", "sweeps"],
    "calibration_points": ["PointRows", "cell_measurements", "read_calibration_points"],
    "calibration_recording": ["read_calibration_recording", "still_poses"],
    "calibrated_cell_file": ["calibrated_cell_text", "geometry_keys", "relocated_cell_text"],
    "calibration_sweeps": ["TARGETS", "calibration_csv", "procedure_readings", "tracker_points"],
    "calibration_report": ["parameter_lines", "report_document", "residual_lines",
                           "seam_errors", "search_readings"],
    "calibration_plot": ["plot_calibration"],
})
