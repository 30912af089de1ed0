"""fsw_ident: joint stiffness identification of serial industrial robots, from the CAN bus and
the recording to a stiffness file with honest uncertainty.

Subpackages, lowest layer first (each imports only those before it; docs/architecture.md):
:mod:`~fsw_ident.files` (outputs, digests, shipped data), :mod:`~fsw_ident.model` (the robot,
kinematics, statics, the stiffness file), :mod:`~fsw_ident.logs` (MCAP, CDR, recordings,
plateaus, frames), :mod:`~fsw_ident.rig` (the CAN sensor and the virtual rig),
:mod:`~fsw_ident.fit` (observations, the constrained fit, uncertainty, design, validation),
:mod:`~fsw_ident.lifecycle` (calibration runs, recalibration, history), then the Python API
(:mod:`fsw_ident.api`, whose names are this package's) and the command line
(:mod:`fsw_ident.cli`). :mod:`fsw_plan` imports the subpackages' public names, never the other
way round.
"""

import lazy_loader

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "api": ["fit_recordings", "load_robot"],
    "errors": ["CheckFailed", "DriftAlarm", "InputError", "UnidentifiableError", "UserError"],
    "lifecycle.calibration": ["Calibration"],
    "model.robot": ["RobotModel"],
    "model.stiffness_file": ["JointStiffness", "read_stiffness", "write_stiffness"],
})
