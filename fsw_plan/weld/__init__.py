"""The weld: the arm under the FSW process force profile by exact statics, the compensated
command, a plan's welds on a simulated robot (what ``fsw-plan verify`` computes) and those welds
as a cell records them (``fsw-plan record``).

May import :mod:`fsw_plan.cell`, :mod:`fsw_plan.index`, :mod:`fsw_plan.kinematics` and
:mod:`fsw_ident`'s public names; never the output layer.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "simulation": ["ForceProfile", "ReferenceState", "WeldSchedule", "compensated_command",
                   "loaded_joints", "phase_at", "process_force", "rigid_reference",
                   "taught_state", "weld_schedule"],
    "recording": ["CellSensors", "drifted_stiffness", "record_welds", "weld_topics"],
    "verify": ["CASES", "PlanPoses", "Weld", "error_stats", "schedule_commands",
               "verify_plan"],
})
