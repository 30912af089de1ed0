"""fsw_plan: from a stiffness file to a weld: the Cartesian stiffness, the stiffness-ellipsoid
index V_f and the tool's deflection, robot and positioner poses along a seam, and the weld on a
simulated robot.

Subpackages, lowest layer first (each imports only those before it, and :mod:`fsw_ident`'s
public names; docs/architecture.md): :mod:`~fsw_plan.kinematics` (OPW, IK),
:mod:`~fsw_plan.index` (K, ellipsoid, V_f, deflection), :mod:`~fsw_plan.cell` (the cell, its
collisions, the seam), :mod:`~fsw_plan.search` (the problem, solvers, the seam's path),
:mod:`~fsw_plan.weld` (exact statics of the weld, verification), :mod:`~fsw_plan.output` (plan
folder, report), then the Python API (:mod:`fsw_plan.api`, whose names are this package's), the
command line (:mod:`fsw_plan.cli`) and the demo (:mod:`fsw_plan.demo`). The math is pure
functions of numpy arrays, vectorised over a leading batch axis.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "api": ["CalibratedCell", "SeamPlan", "Verification", "calibrate_cell", "load_cell",
            "plan_seam", "read_seam", "verify_plan"],
    "cell.robot_stiffness": ["load_stiffness_for"],
    "search.planning": ["PlanSettings"],
    "search.solvers": ["GaSettings"],
    "search.weld_problem": ["ProblemSettings"],
    "weld.simulation": ["ForceProfile"],
})
